"""What the JSBSim aircraft reports, from one read of its properties per integration step: the
measured state (sensor faults applied) and the truth, and the sensor noise drawn for it."""

from __future__ import annotations

import math

import numpy as np

from plant_bridge.aircraft import AircraftState, Controls
from plant_bridge.jsbsim_faults import FT, INCH, SLUG

READ = ("position/lat-geod-deg", "position/long-gc-deg", "position/h-sl-ft",
        "position/h-agl-ft", "attitude/phi-rad", "attitude/theta-rad", "attitude/psi-rad",
        "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec",
        "velocities/vc-fps", "velocities/vt-fps", "velocities/vg-fps", "velocities/h-dot-fps",
        "velocities/v-north-fps", "velocities/v-east-fps", "velocities/v-down-fps",
        "aero/alpha-rad", "aero/beta-rad", "forces/fbx-total-lbs", "forces/fby-total-lbs",
        "forces/fbz-total-lbs", "inertia/mass-slugs", "inertia/cg-x-in",
        "atmosphere/total-wind-north-fps", "atmosphere/total-wind-east-fps",
        "atmosphere/total-wind-down-fps")
"""The JSBSim properties read once per step, in the order of the functions' ``values``."""
HEALTH = ("velocities/vt-fps", "position/h-sl-ft", "attitude/phi-rad", "attitude/theta-rad",
          "velocities/p-rad_sec", "velocities/q-rad_sec", "velocities/r-rad_sec")
"""Checked after every ``step`` call, so that a diverged simulation raises, not NaN silently."""
NOISE_BLOCK = 256
"""Sets of sensor noise drawn at once (the same stream as one set at a time)."""


class SensorNoise:
    """Standard normal draws for gyro x/y/z, airspeed and baro, one set per integration step,
    from ``numpy.random.default_rng(seed)``."""

    def __init__(self, seed: int) -> None:
        self._rng = np.random.default_rng(seed)
        self._step = -1
        self._now = [0.0] * 5
        self._ahead: list[list[float]] = []

    def at(self, step: int) -> list[float]:
        """The set of integration step ``step`` (a new one whenever the step changed)."""
        if self._step != step:
            if not self._ahead:
                self._ahead = self._rng.standard_normal((NOISE_BLOCK, 5)).tolist()
                self._ahead.reverse()
            self._now = self._ahead.pop()
            self._step = step
        return self._now


def measured_state(values: list[float], t_s: float, faults: dict[str, float],
                   noise: list[float], surfaces: Controls, on_ground: bool) -> AircraftState:
    """The state the sensors measure: gyro noise and bias, airspeed noise, baro noise."""
    (lat, lon, h_sl, h_agl, phi, theta, psi, p, q, r, vc, _vt, vg, h_dot, v_n, v_e, v_d,
     alpha, beta, fx, fy, fz, mass, *_) = values
    f = faults
    gyro_std = f["SIM_GYR_NOISE"]
    baro = f["SIM_BARO_NOISE"] * noise[4]
    return AircraftState(
        t_s=t_s,
        lat_deg=lat,
        lon_deg=lon,
        alt_msl_m=h_sl * FT + baro,
        alt_agl_m=h_agl * FT + baro,
        roll_rad=phi,
        pitch_rad=theta,
        yaw_rad=math.remainder(psi, 2 * math.pi),
        p_rps=p + f["SIM_GYR_BIAS_X"] + gyro_std * noise[0],
        q_rps=q + f["SIM_GYR_BIAS_Y"] + gyro_std * noise[1],
        r_rps=r + f["SIM_GYR_BIAS_Z"] + gyro_std * noise[2],
        airspeed_mps=vc * FT + f["SIM_ASPD_NOISE"] * noise[3],
        groundspeed_mps=vg * FT,
        climb_mps=h_dot * FT,
        v_north_mps=v_n * FT,
        v_east_mps=v_e * FT,
        v_down_mps=v_d * FT,
        alpha_rad=alpha,
        beta_rad=beta,
        ax_mps2=fx / mass * FT,
        ay_mps2=fy / mass * FT,
        az_mps2=fz / mass * FT,
        surfaces=surfaces,
        on_ground=on_ground,
    )


def true_state(values: list[float], t_s: float, surfaces: Controls, actuator: list[float],
               faults: dict[str, float], cg_ref_x_in: float) -> dict[str, float]:
    """True state, wind, mass properties, surface positions, actuators and every fault."""
    (_lat, _lon, h_sl, h_agl, phi, theta, psi, p, q, r, vc, vt, _vg, _h_dot, _v_n, _v_e,
     _v_d, alpha, beta, _fx, _fy, _fz, mass, cg_x, wind_n, wind_e, wind_d) = values
    truth = {
        "t_s": t_s,
        "roll_rad": phi,
        "pitch_rad": theta,
        "yaw_rad": math.remainder(psi, 2 * math.pi),
        "p_rps": p,
        "q_rps": q,
        "r_rps": r,
        "alpha_rad": alpha,
        "beta_rad": beta,
        "airspeed_cas_mps": vc * FT,
        "airspeed_tas_mps": vt * FT,
        "alt_msl_m": h_sl * FT,
        "alt_agl_m": h_agl * FT,
        "wind_north_mps": wind_n * FT,
        "wind_east_mps": wind_e * FT,
        "wind_down_mps": wind_d * FT,
        "mass_kg": mass * SLUG,
        "cg_x_shift_m": -(cg_x - cg_ref_x_in) * INCH,
        "surface_aileron": surfaces.aileron,
        "surface_elevator": surfaces.elevator,
        "surface_rudder": surfaces.rudder,
        "surface_throttle": surfaces.throttle,
        "actuator_aileron": float(actuator[0]),
        "actuator_elevator": float(actuator[1]),
        "actuator_rudder": float(actuator[2]),
        "actuator_throttle": float(actuator[3]),
    }
    truth.update(faults)
    return truth
