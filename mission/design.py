"""``mission design``: a controller file (``companion.controller_config``) from a JSBSim airframe.

Steps (every number from the model, none typed by hand):

1. Trim the aircraft straight and level at the calibrated airspeed and altitude
   (``plant_bridge.jsbsim_aircraft.JsbsimAircraft``) and linearize it there (FGLinearization:
   states vt, alpha, theta, q, rpm, beta, phi, p, psi, r, lat, lon, alt; inputs throttle,
   aileron, elevator, rudder in MAVLink signs, normalized).
2. Lateral (3.5.3-3.5.4): A_p, B_p on x_p = [beta, p, r, phi], u = [aileron, rudder]. Neglected
   (a decoupled design, as in the thesis): the longitudinal states and psi (psi enters nothing;
   on c172p the largest neglected entries are dp'/dalpha ~ -2 s^-2 and dp'/dthrottle ~ -0.4 s^-2,
   propeller torque and slipstream), the elevator and throttle columns of the lateral rows and
   the lateral states in the longitudinal rows. ``LateralModel.neglected`` reports the
   largest of each. LQR (``companion.lateral.lqr_gain``) on the integrator-augmented model with
   Bryson-like weights (see ``LateralWeights``), Q = I for Eq 2.3, the thesis's IR-MRAC gains
   with Gamma retuned (``DESIGN_GAINS``).
3. Longitudinal (chapter 6): the model on body states [u, w, theta, q, h] by the linearized
   change of variables u = V cos(alpha), w = V sin(alpha), with V the *true* airspeed, the one
   the specific energies of Eq 6.14 are made of (``companion.core`` converts the calibrated
   airspeed VFR_HUD reports, and the calibrated commands, with ``companion.airdata``; the
   model's ``airspeed_mps`` is the true airspeed at trim). Engine rpm: eliminated by
   folding its steady-state gain: FGLinearization re-settles the engines after every
   perturbation (``FGStateSpace::run`` calls ``GetSteadyState``), so the throttle column of B
   already holds the steady-state thrust and the rpm column of A is zero (checked here; if a
   model couples rpm into the other rows the state is residualized instead). The thrust lag the
   fold hides (c172p: ~1.2 s, measured from a throttle step) is why the energy bandwidths are
   set well below 1/lag. Thrust per unit throttle = m dV_t'/dthrottle / cos(alpha) (c172p:
   4.30 kN; two trims at +-1 deg flight path give 4.28 kN from ``propulsion/engine/thrust-lbs``),
   mass from ``inertia/mass-slugs``.
4. Limits: surfaces at +-1 absolute (throttle 0..1), the longitudinal limits as the room trim
   leaves; envelope from trims: the lowest and highest trimmable airspeeds at the altitude
   (bisection), command limits inside them with a stall margin of 1.3.
"""

from __future__ import annotations

import argparse
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from companion.actuators import SurfaceLimit
from companion.control.cmrac import CMRACGains
from companion.control.energy.params import (
    AirframeModel,
    ControllerParams,
    ControllerSwitches,
    EnergyParams,
    FlightPathParams,
    Limits,
    PitchSASParams,
)
from companion.control.ir_mrac import IRMRACGains
from companion.control.mrac import MRACGains
from companion.controller_config import (
    CommandLimits,
    ControllerConfig,
    LongitudinalDesign,
    Surfaces,
    Trim,
    save_controller,
)
from companion.lateral import LAWS, LateralDesign, LateralGains, augment, lqr_gain
from companion.supervisor import SafetyLimits
from plant_bridge.jsbsim_aircraft import JsbsimAircraft, TrimError

LATERAL_STATES = ("beta_rad", "p_rps", "r_rps", "phi_rad")
LATERAL_INPUTS = ("aileron", "rudder")
LONGITUDINAL_STATES = ("vt_mps", "alpha_rad", "theta_rad", "q_rps", "alt_m")
LONGITUDINAL_INPUTS = ("throttle", "elevator")
RPM_STATE_PREFIX = "rpm"
STALL_MARGIN = 1.3
# The thesis's F-4 gains (3.5.5) with Gamma 2 -> 10 for mrac, cmrac and ir_mrac (cmrac's
# gamma_c its own default 1; cg_mrac chapter 7's of CGMRACLateralGains). Why Gamma 10: on the
# c172p the regressor entries are small (beta ~0.05 rad, r ~0.1 rad/s, RBF activations
# 0.1-0.6), so Gamma 2 learns the aileron loss slowly; a larger Gamma costs the standard MRAC
# time-delay margin. omega_f 8 rad/s: the fastest reference-model mode (roll) is ~8 rad/s.
DESIGN_GAINS = LateralGains(mrac=MRACGains(Gamma=10.0),
                            cmrac=CMRACGains(Gamma=10.0),
                            ir_mrac=IRMRACGains(Gamma=10.0))


class DesignError(ValueError):
    """The airframe cannot be designed for at the requested condition (one-line message)."""


@dataclass(frozen=True)
class LateralWeights:
    """Diagonal LQR weights on [beta, p, r, phi, z_beta, z_phi] and on [aileron, rudder].

    Bryson's rule, 1 / (acceptable size)^2, then tuned on the c172p so that the reference
    model's bank response to a step has a 10-90 % rise of about 2 s with no overshoot and the
    sideslip stays a few tenths of a degree: beta 2 deg (800), p 1 rad/s (1), r 10 deg/s
    (30), phi 13 deg (20); the integrators z_beta 1.8 deg s (1000) and z_phi 10 deg s (30) set
    how fast a steady error is removed (z_phi sets the bank bandwidth); aileron 0.7 (2) and
    rudder 0.5 (4) of full travel: a 60 deg bank reversal asks for about 0.6 aileron on the
    nominal airframe, which leaves room for trim (0.03) and for part of a loss of aileron
    effectiveness before the surface saturates.
    """

    states: tuple[float, float, float, float, float, float] = (800.0, 1.0, 30.0, 20.0,
                                                                  1000.0, 30.0)
    inputs: tuple[float, float] = (2.0, 4.0)


@dataclass(frozen=True)
class LateralModel:
    A_p: np.ndarray
    B_p: np.ndarray
    neglected: dict[str, float] = field(default_factory=dict)


@dataclass(frozen=True)
class Envelope:
    min_trim_airspeed_mps: float
    max_trim_airspeed_mps: float


def _index(names: Sequence[str], wanted: Sequence[str], what: str) -> list[int]:
    missing = [w for w in wanted if w not in names]
    if missing:
        raise DesignError(f"the linearization has no {what} {missing} (has {list(names)})")
    return [list(names).index(w) for w in wanted]


def lateral_model(A: np.ndarray, B: np.ndarray, states: Sequence[str],
                  inputs: Sequence[str]) -> LateralModel:
    """A_p, B_p on [beta, p, r, phi] x [aileron, rudder] and the largest neglected couplings."""
    ix = _index(states, LATERAL_STATES, "lateral states")
    iu = _index(inputs, LATERAL_INPUTS, "lateral inputs")
    lon = _index(states, LONGITUDINAL_STATES[:4], "longitudinal states")
    ilon = _index(inputs, LONGITUDINAL_INPUTS, "longitudinal inputs")
    neglected = {
        "lateral_rows_longitudinal_states": float(np.abs(A[np.ix_(ix, lon)]).max()),
        "lateral_rows_throttle_elevator": float(np.abs(B[np.ix_(ix, ilon)]).max()),
        "longitudinal_rows_lateral_states": float(np.abs(A[np.ix_(lon, ix)]).max()),
        "longitudinal_rows_aileron_rudder": float(np.abs(B[np.ix_(lon, iu)]).max()),
    }
    return LateralModel(A[np.ix_(ix, ix)].copy(), B[np.ix_(ix, iu)].copy(), neglected)


def eliminate_rpm(A: np.ndarray, B: np.ndarray, states: Sequence[str],
                  tol: float = 1e-4) -> tuple[np.ndarray, np.ndarray, list[str]]:
    """Remove the engine rpm states. Where no other row depends on an rpm state (every entry of
    its column below ``tol`` per rpm: 100 rpm moves no other derivative by 0.01 SI units;
    c172p: 2e-6) it is dropped: FGLinearization settles the engines at each perturbation, so
    its throttle column is already the steady-state gain. Otherwise it is residualized,
    x_r' = 0: A <- A_xx - A_xr A_rr^-1 A_rx, B <- B_x - A_xr A_rr^-1 B_r."""
    names = list(states)
    r = [i for i, n in enumerate(names) if n.startswith(RPM_STATE_PREFIX)]
    keep = [i for i in range(len(names)) if i not in r]
    if not r:
        return A.copy(), B.copy(), names
    A_xx, A_xr = A[np.ix_(keep, keep)], A[np.ix_(keep, r)]
    B_x = B[keep]
    if np.abs(A_xr).max() <= tol:
        return A_xx.copy(), B_x.copy(), [names[i] for i in keep]
    A_rr, A_rx, B_r = A[np.ix_(r, r)], A[np.ix_(r, keep)], B[r]
    if np.max(np.linalg.eigvals(A_rr).real) >= 0:
        raise DesignError("the engine rpm dynamics are not stable: cannot residualize them")
    S = A_xr @ np.linalg.inv(A_rr)
    return A_xx - S @ A_rx, B_x - S @ B_r, [names[i] for i in keep]


def longitudinal_model(aircraft: JsbsimAircraft, A: np.ndarray, B: np.ndarray,
                       states: Sequence[str], inputs: Sequence[str],
                       limits: Limits) -> AirframeModel:
    """The chapter 6 ``AirframeModel`` on [u, w, theta, q, h] (true-airspeed based)."""
    A, B, states = eliminate_rpm(A, B, states)
    ix = _index(states, LONGITUDINAL_STATES, "longitudinal states")
    iu = _index(inputs, LONGITUDINAL_INPUTS, "longitudinal inputs")
    A5, B5 = A[np.ix_(ix, ix)], B[np.ix_(ix, iu)]
    truth = aircraft.truth()
    V_t = truth["airspeed_tas_mps"]
    alpha, theta, h = truth["alpha_rad"], truth["pitch_rad"], truth["alt_msl_m"]
    mass = truth["mass_kg"]
    thrust_per_throttle = mass * B5[0, 0] / math.cos(alpha)
    if not thrust_per_throttle > 0:
        raise DesignError(f"throttle does not accelerate {aircraft.aircraft!r} at trim "
                          f"(dV/dthrottle = {B5[0, 0]:.3g} m/s^2)")
    # [u, w, theta, q, h] = J [V_t, alpha, ...] linearized about (V_t, alpha)
    J = np.eye(5)
    J[0, :2] = [math.cos(alpha), -V_t * math.sin(alpha)]
    J[1, :2] = [math.sin(alpha), V_t * math.cos(alpha)]
    A_body = J @ A5 @ np.linalg.inv(J)
    B_body = J @ B5
    trim = aircraft.trim
    return AirframeModel(
        A=A_body, B=B_body, state_order=("u", "w", "theta", "q", "h"), airspeed_mps=V_t,
        alpha_rad=alpha, theta_rad=theta, altitude_m=h, mass_kg=mass,
        thrust_per_throttle_n=thrust_per_throttle, throttle_trim=trim.throttle,
        elevator_trim=trim.elevator, limits=limits)


PITCH_RATE_SHARE = 0.175
"""The OCM element's limiting pitch-rate gain (``pitch_sas.ocm_limit_gains``) as a share of
the inversion's K_sp,q (Eq 6.4, 6.8, 6.11): the delay rule of ``PitchSASParams``, at most half,
here chosen so that the pitch loop's delay margin lies above the last delay band's top (0.13 s).
Measured on the c172p in process (the 240 s default flight, nominal lateral law, SIM_ACT_DELAY
from t = 0; clean: the elevator at a limit in no frame): share 0.47 (nu 110) clean at 0.10 s,
cycling at 0.12 s; 0.23 (nu 220) clean at 0.14 s; 0.17 (nu 300) clean at 0.15 s, cycling at
0.16 s, the nominal lateral law's own stable margin."""


def ocm_nu(model: AirframeModel, sas: PitchSASParams) -> float:
    """The OCM's nu (Eq 6.8) by ``PITCH_RATE_SHARE``, rounded up to a multiple of 10."""
    from companion.control.energy.pitch_sas import design_pitch_sas, ocm_limit_gains

    design = design_pitch_sas(model, sas)
    per_unit_nu = abs(float(ocm_limit_gains(design, 1.0)[2]))
    return 10.0 * math.ceil(per_unit_nu / (PITCH_RATE_SHARE * abs(float(design.K_sp[2]))) / 10)


# outer adaptive element's rate (1/s) and OCM corner (rad/s), see ``longitudinal_params``
OUTER_RATE_RPS = 0.6
OUTER_CORNER_RPS = 3.0


def longitudinal_limits(trim: Trim) -> Limits:
    """The room trim leaves on the absolute ranges (throttle 0..1, elevator +-1)."""
    return Limits(delta_th_min=-trim.throttle, delta_th_max=1.0 - trim.throttle,
                  delta_e_min=-1.0 - trim.elevator, delta_e_max=1.0 - trim.elevator)


def longitudinal_params(model: AirframeModel, dt: float) -> ControllerParams:
    """Bandwidths for the airframe with loop separation three (energy <- flight path <- pitch).

    Pitch: omega_sp,d 1.3 x the airframe's short period (at least 9 rad/s, the 6.4 default),
    zeta 0.8, the OCM's nu by the delay rule (``ocm_nu``). Flight path: omega_sp,d / 3.
    Energy: omega_H = omega_L = 0.3 rad/s: below the flight-path loop by far more than three,
    because the throttle reaches thrust through the engine's rpm lag (~1.2 s on the c172p) that
    the steady-state model folds away; at 0.3 rad/s that lag costs ~20 deg of phase in the
    throttle channel.

    Outer adaptation (6.19) on, with gains from ``OUTER_RATE_RPS`` and ``OUTER_CORNER_RPS``
    (``companion.control.energy.outer_gains_for``; the figures of ``EnergyParams``). The same
    lag caps them: a low corner leaves the element an integrator through the lag and the
    throttle in a limit cycle; the corner at ten times omega_H, 3 rad/s (the element then acts
    as a fast-settling proportional term on the energy error), with the rate at 0.6 /s, is
    clean, and leaves margin for the MAVLink loop's extra latency (the measurements: the
    README's results)."""
    from companion.control.energy import outer_gains_for
    from companion.control.energy.energy import design_outer_loop
    from companion.control.energy.pitch_sas import short_period_model

    A_sp, _, _ = short_period_model(model)
    omega_air = float(np.max(np.abs(np.linalg.eigvals(A_sp))))
    omega_sp = max(9.0, 1.3 * omega_air)
    omega_gamma = omega_sp / 3.0
    omega_e = min(0.3, omega_gamma / 3.0)
    energy = EnergyParams(omega_H=omega_e, omega_L=omega_e, separation=3.0)
    gamma_o, nu_o = outer_gains_for(design_outer_loop(model, energy), OUTER_RATE_RPS,
                                    OUTER_CORNER_RPS)
    sas = PitchSASParams(omega_sp_d=omega_sp, zeta_sp_d=0.8)
    return ControllerParams(
        sas=replace(sas, nu=ocm_nu(model, sas)),
        flight_path=FlightPathParams(omega_gamma=omega_gamma, separation=3.0),
        energy=replace(energy, gamma_o=gamma_o, nu_o=nu_o),
        switches=ControllerSwitches(inner_adaptation=True, outer_adaptation=True),
        dt=dt)


def trim_envelope(aircraft: str, airspeed_mps: float, altitude_m: float,
                  iterations: int = 6) -> Envelope:
    """Lowest and highest calibrated airspeeds (within 0.4..2 x the design airspeed) at which
    the aircraft still trims straight and level, by bisection."""
    def trims(v: float) -> bool:
        try:
            JsbsimAircraft(aircraft, airspeed_mps=v, altitude_m=altitude_m)
        except TrimError:
            return False
        return True

    def edge(inside: float, outside: float) -> float:
        if trims(outside):
            return outside
        for _ in range(iterations):
            mid = 0.5 * (inside + outside)
            inside, outside = (mid, outside) if trims(mid) else (inside, mid)
        return inside

    return Envelope(edge(airspeed_mps, 0.4 * airspeed_mps), edge(airspeed_mps, 2.0 * airspeed_mps))


def lateral_design(model: LateralModel, dt: float, law: str,
                   weights: LateralWeights = LateralWeights(),
                   gains: LateralGains = DESIGN_GAINS,
                   rbf_scale: tuple[float, float, float, float] = (0.05, 1.0, 0.3, 0.6)
                   ) -> LateralDesign:
    """LQR K on the augmented model, Q = I (Eq 2.3), the adaptive gains and RBF scales.

    ``rbf_scale``: the expected range of [beta, p, r, phi] in a bank-step flight (rad, rad/s),
    so that the 2^4 RBF centres at +-1 (3.5.2's grid, width 1) cover it."""
    K = lqr_gain(model.A_p, model.B_p, weights.states, weights.inputs)
    A, B, _ = augment(model.A_p, model.B_p)
    eig = np.linalg.eigvals(A - B @ K)
    if np.max(eig.real) >= 0:
        raise DesignError(f"the lateral reference model is not stable (eigenvalues {eig})")
    return LateralDesign(A_p=model.A_p, B_p=model.B_p, K=K, Q=np.eye(6), dt=dt, law=law,
                         gains=gains,
                         rbf_scale=rbf_scale)


def design_controller(aircraft: str, airspeed_mps: float, altitude_m: float,
                      law: str = "ir_mrac", *, rate_hz: float = 50.0,
                      weights: LateralWeights = LateralWeights(),
                      gains: LateralGains = DESIGN_GAINS,
                      envelope: bool = True) -> ControllerConfig:
    """The controller file for ``aircraft`` trimmed at ``airspeed_mps`` (calibrated) and
    ``altitude_m``; ``DesignError``/``ValueError`` with one line on a bad name or failed trim."""
    if law not in LAWS:
        raise DesignError(f"law must be one of {', '.join(LAWS)}, got {law!r}")
    try:
        ac = JsbsimAircraft(aircraft, airspeed_mps=airspeed_mps, altitude_m=altitude_m)
    except TrimError as exc:
        raise DesignError(f"cannot design {aircraft!r}: {exc}") from None
    A, B, states, inputs = ac.linearize()
    dt = 1.0 / rate_hz
    t = ac.trim
    trim = Trim(aileron=t.aileron, elevator=t.elevator, rudder=t.rudder, throttle=t.throttle)
    lateral = lateral_design(lateral_model(A, B, states, inputs), dt, law, weights, gains)
    model = longitudinal_model(ac, A, B, states, inputs, longitudinal_limits(trim))
    longitudinal = LongitudinalDesign(model, longitudinal_params(model, dt))
    if envelope:
        env = trim_envelope(aircraft, airspeed_mps, altitude_m)
    else:
        env = Envelope(0.5 * airspeed_mps, 1.5 * airspeed_mps)
    v_min_cmd = STALL_MARGIN * env.min_trim_airspeed_mps
    v_max_cmd = env.max_trim_airspeed_mps
    if not v_min_cmd < airspeed_mps < v_max_cmd:
        raise DesignError(f"{airspeed_mps:g} m/s is outside the commandable range "
                          f"{v_min_cmd:.1f}..{v_max_cmd:.1f} m/s of {aircraft!r} at "
                          f"{altitude_m:g} m (stall margin {STALL_MARGIN})")
    safety = SafetyLimits(engage_mode=0, max_bank_rad=math.radians(60.0),
                          min_airspeed_mps=1.1 * env.min_trim_airspeed_mps,
                          max_airspeed_mps=1.1 * env.max_trim_airspeed_mps)
    commands = CommandLimits(max_bank_deg=45.0, max_sideslip_deg=5.0,
                             min_airspeed_mps=v_min_cmd, max_airspeed_mps=v_max_cmd,
                             min_altitude_m=max(100.0, altitude_m - 900.0),
                             max_altitude_m=altitude_m + 1000.0)
    surfaces = Surfaces(aileron=SurfaceLimit(-1.0, 1.0), elevator=SurfaceLimit(-1.0, 1.0),
                        rudder=SurfaceLimit(-1.0, 1.0), throttle=SurfaceLimit(0.0, 1.0))
    return ControllerConfig(aircraft=aircraft, lateral=lateral, longitudinal=longitudinal,
                            rate_hz=rate_hz, trim=trim, surfaces=surfaces, safety=safety,
                            commands=commands)


def design_header(aircraft: str, airspeed_mps: float, altitude_m: float, law: str,
                  out: str | Path, note: str = "") -> str:
    """The comment block written on top of a designed controller file."""
    lines = [
        f"Controller for {aircraft} trimmed at {airspeed_mps:g} m/s calibrated, {altitude_m:g} m.",
        "Written by (regenerate with):",
        f"  mission design --aircraft {aircraft} --airspeed-mps {airspeed_mps:g} "
        f"--altitude-m {altitude_m:g} --law {law} --out {out}",
        "(mission/design.py: JSBSim trim + FGLinearization; lateral LQR on [beta, p, r, phi]",
        "+ integrators, Q = I, the thesis's IR-MRAC gains with Gamma 10; chapter 6 model on",
        "[u, w, theta, q, h] with the engine rpm folded into its steady-state thrust gain.)",
    ]
    if note:
        lines += note.splitlines()
    return "\n".join(lines)


AIRFRAME_NOTES = {
    "F4N": ("F4N: the JSBSim model has a built-in yaw damper (systems/FCS-yaw.xml: rudder +=\n"
            "2.0 x r, clipped to +-0.1, above 60 kt EAS). It is part of the linearized plant\n"
            "(A_p's r column) and its rudder shows in the applied surface position.\n"
            "The thesis's case: 186 m/s true at 24000 ft = about 130 m/s calibrated."),
}


def _design_command(args: argparse.Namespace) -> int:
    if args.controller or args.delay_band or args.delay_s:
        from .design_delay import run_delay_design

        return run_delay_design(args)
    missing = [f"--{n.replace('_', '-')}" for n in ("aircraft", "airspeed_mps", "altitude_m")
               if getattr(args, n) is None]
    if missing:
        print(f"mission design: error: {', '.join(missing)} required", file=sys.stderr)
        return 2
    config = design_controller(args.aircraft, args.airspeed_mps, args.altitude_m, args.law)
    header = design_header(args.aircraft, args.airspeed_mps, args.altitude_m, args.law,
                           args.out or "FILE", AIRFRAME_NOTES.get(args.aircraft, ""))
    if args.out:
        save_controller(config, args.out, header)
        print(f"mission design: wrote {args.out}")
    else:
        from companion.dataclass_toml import dumps, to_table

        print("".join(f"# {line}\n" for line in header.splitlines()) + dumps(to_table(config)),
              end="")
    return 0


def add_design_parser(subparsers) -> argparse.ArgumentParser:
    """``mission design``: add the sub-command to ``mission``'s sub-parsers."""
    p = subparsers.add_parser("design", help="design a controller file from a JSBSim airframe")
    p.add_argument("--aircraft", help="JSBSim model name or path (e.g. c172p)")
    p.add_argument("--airspeed-mps", type=float, help="calibrated airspeed, m/s")
    p.add_argument("--altitude-m", type=float, help="altitude MSL, m")
    p.add_argument("--law", default="ir_mrac", choices=LAWS, help="lateral law (default ir_mrac)")
    p.add_argument("--out", help="controller TOML to write (default: print it; with "
                                 "--controller: that file)")
    g = p.add_argument_group("delay-aware gains (mission.design_delay), on an existing file")
    g.add_argument("--controller", help="controller file to add delay bands to")
    g.add_argument("--delay-band", action="append", metavar="LO,HI",
                   help="a band of loop delay, s (repeat)")
    g.add_argument("--delay-s", action="append", type=float, metavar="D",
                   help="a delay, s: the band 0.8 D .. 1.25 D (repeat)")
    g.add_argument("--band-law", action="append", help="law to design bands for (repeat; "
                                                       "default ir_mrac)")
    g.add_argument("--ref-delay-s", type=float, help="largest delay the file's gains do no "
                   "harm at (default: the file's [margins.<law>] no_harm_s)")
    g.add_argument("--scenario", help="check flight (default: the default scenario)")
    g.add_argument("--check-dir", help="check flights' folder (default runs/design_delay/)")
    g.add_argument("--workers", type=int, default=1, help="parallel check flights")
    g.add_argument("--no-check", action="store_true", help="the rule only, no check flights")
    p.set_defaults(func=_design_command)
    return p
