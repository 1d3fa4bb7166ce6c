"""Trimming a JSBSim aircraft (level flight, or at rest on its gear) and linearizing it there."""

from __future__ import annotations

import jsbsim
import numpy as np

from plant_bridge.aircraft import Controls
from plant_bridge.jsbsim_faults import FT, KT
from plant_bridge.jsbsim_loading import captured_jsbsim_log

_TRIM_ACCEL_TOL_FPS2 = 0.1
_TRIM_ANGACC_TOL_RPS2 = 0.01
_TRIM_SPEED_TOL = 0.02


class TrimError(ValueError):
    """The aircraft does not trim in straight and level flight at the requested condition."""


def _run_trim(fdm: jsbsim.FGFDMExec, mode: int, what: str, condition: str) -> None:
    """Apply the initial condition, start the engines and run JSBSim's trim ``mode``."""
    if not fdm.run_ic():
        raise TrimError(f"JSBSim rejected the initial condition: {condition}")
    fdm["propulsion/set-running"] = -1
    with captured_jsbsim_log() as log:
        try:
            fdm["simulation/do_simple_trim"] = mode
        except jsbsim.BaseError as error:
            raise TrimError(f"no {what} for {condition}: {error} ({log.text()})") from None


def rest_on_ground(fdm: jsbsim.FGFDMExec, condition: str) -> Controls:
    """JSBSim's ground trim (at rest on the gear), engine running; the commands (all zero)."""
    fdm["ic/h-agl-ft"] = 0.0
    fdm["ic/vc-kts"] = 0.0
    _run_trim(fdm, 2, "rest on the gear", condition)
    return Controls()


def trim_level(fdm: jsbsim.FGFDMExec, pm: jsbsim.FGPropertyManager, condition: str,
               airspeed_mps: float, altitude_m: float
               ) -> tuple[Controls, tuple[float, float, float]]:
    """Straight and level trim at ``airspeed_mps`` calibrated and ``altitude_m`` MSL (the
    position set before): the absolute commands (aircraft.py signs) and the roll, pitch and yaw
    ``*-trim-cmd-norm`` JSBSim's trim wrote. TrimError if the residual accelerations, the
    airspeed or a saturated control say it did not trim."""
    # setting the latitude re-derives vc from vt, so the airspeed goes last
    fdm["ic/h-sl-ft"] = altitude_m / FT
    fdm["ic/vc-kts"] = airspeed_mps / KT
    for gear in ("gear/gear-cmd-norm", "gear/gear-pos-norm"):
        if pm.hasNode(gear):
            fdm[gear] = 0.0
    _run_trim(fdm, 1, "straight and level trim", condition)
    residual = {name: fdm[f"accelerations/{name}"] for name in (
        "udot-ft_sec2", "vdot-ft_sec2", "wdot-ft_sec2",
        "pdot-rad_sec2", "qdot-rad_sec2", "rdot-rad_sec2")}
    linear = max(abs(v) for k, v in residual.items() if "ft" in k)
    angular = max(abs(v) for k, v in residual.items() if "rad" in k)
    speed_error = abs(fdm["velocities/vc-fps"] * FT - airspeed_mps) / airspeed_mps
    if (linear > _TRIM_ACCEL_TOL_FPS2 or angular > _TRIM_ANGACC_TOL_RPS2
            or speed_error > _TRIM_SPEED_TOL):
        raise TrimError(f"no straight and level trim for {condition}: residual "
                        f"accelerations {residual}, airspeed error {speed_error:.1%}")
    roll_t, pitch_t, yaw_t = (fdm[f"fcs/{a}-trim-cmd-norm"] if pm.hasNode(
        f"fcs/{a}-trim-cmd-norm") else 0.0 for a in ("roll", "pitch", "yaw"))
    engines = fdm.get_propulsion().get_num_engines()
    trim = Controls(
        aileron=fdm["fcs/aileron-cmd-norm"] + roll_t,
        elevator=-(fdm["fcs/elevator-cmd-norm"] + pitch_t),
        rudder=-(fdm["fcs/rudder-cmd-norm"] + yaw_t),
        throttle=fdm["fcs/throttle-cmd-norm[0]"] if engines else 0.0,
    )
    surfaces = (trim.aileron, trim.elevator, trim.rudder)
    if max(abs(s) for s in surfaces) >= 1.0 or not 0.0 <= trim.throttle < 1.0:
        raise TrimError(f"no straight and level trim for {condition}: controls "
                        f"saturate ({trim})")
    return trim, (roll_t, pitch_t, yaw_t)


def linearize(fdm: jsbsim.FGFDMExec, dt_s: float
              ) -> tuple[np.ndarray, np.ndarray, list[str], list[str]]:
    """JSBSim's FGLinearization at the current state (the trim point right after build).

    Returns ``(A, B, state_names, input_names)`` with SI units (ft -> m) and inputs in the
    aircraft.py signs (``throttle, aileron, elevator, rudder``: JSBSim's elevator and rudder
    columns negated). Fault hooks are part of the model, so a fault in force is linearized
    too; plant-side delay and rate limit are not. FGLinearization leaves dt at 0: reset to
    ``dt_s`` here.
    """
    linearization = jsbsim.FGLinearization(fdm)
    fdm.set_dt(dt_s)
    A = np.array(linearization.system_matrix, dtype=float)
    B = np.array(linearization.input_matrix, dtype=float)
    scale = np.array([FT if unit in ("ft", "ft/s") else 1.0 for unit in linearization.x_units])
    A = scale[:, None] * A / scale[None, :]
    B = scale[:, None] * B
    unit_tags = {"ft/s": "mps", "ft": "m", "rad": "rad", "rad/s": "rps", "rev/min": "rpm"}
    names = [f"{n.lower()}_{unit_tags.get(u, u.replace('/', 'p'))}"
             for n, u in zip(linearization.x_names, linearization.x_units, strict=True)]
    input_signs = {"ThtlCmd": ("throttle", 1.0), "DaCmd": ("aileron", 1.0),
                   "DeCmd": ("elevator", -1.0), "DrCmd": ("rudder", -1.0)}
    inputs = []
    for column, name in enumerate(linearization.u_names):
        label, sign = input_signs.get(name, (name.lower(), 1.0))
        B[:, column] *= sign
        inputs.append(label)
    return A, B, names, inputs
