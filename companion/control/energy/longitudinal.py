"""``AdaptiveEnergyController``: the adaptive energy-based longitudinal controller of
chapter 6 (Figure 6.1) composed from its loops:

    (V_cmd, h_cmd) -> energies (6.14) -> outer loop (6.17-6.19) -> delta_th, dgamma_cmd
    -> flight-path PI (6.3.2) -> theta_cmd -> pitch SAS (6.4, 6.8) -> delta_e

from telemetry-like inputs (airspeed, altitude, climb rate, pitch, pitch rate, alpha and the
throttle and elevator actually applied). Inputs and outputs are absolute, in the model's input
units; everything inside is a perturbation from the model's trim.

Limits and anti-windup: throttle and elevator are clipped to the model's limits, the flight
path command to +-gamma_cmd_max and the pitch command to [theta_cmd_min, theta_cmd_max].
Every integrator and adaptive element is protected by freezing: the flight-path integrator by
conditional integration, the energy integrator z when its increment would push a saturated
channel further, the outer adaptation while any outer channel is saturated, the inner
adaptation while the elevator is saturated. Saturation is judged from the applied inputs the
telemetry reports (a limit the autopilot imposes counts too) and from the controller's own
clipping. Speed priority (not in the text; PX4's TECS has the same "underspeed" logic): while
the throttle is at a limit the flight-path command is bounded by the one that holds the
airspeed, so an energy demand the engine cannot meet is taken from the altitude; measured
without it, a climb command ramp beyond the throttle's reach traded airspeed down to a stall.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ..validation import NonFiniteError
from .energy import (
    CommandShaper,
    EnergyLoop,
    EnergyLoopOutput,
    design_outer_loop,
    outer_adaptation_figures,
    specific_energies,
)
from .flight_path import FlightPathPI, design_flight_path_pi
from .params import AirframeModel, ControllerParams, Limits
from .pitch_sas import PitchSAS, PitchSASOutput, design_pitch_sas


@dataclass(frozen=True)
class LongitudinalInputs:
    """One telemetry sample and the commands (SI, radians, absolute values)."""

    airspeed_mps: float
    altitude_m: float
    climb_mps: float
    pitch_rad: float
    pitch_rate_rps: float
    alpha_rad: float
    throttle_applied: float
    elevator_applied: float
    airspeed_cmd_mps: float
    altitude_cmd_m: float

    def check(self) -> None:
        for name in _INPUT_NAMES:
            value = getattr(self, name)
            if not math.isfinite(value):
                raise NonFiniteError(f"longitudinal input {name} is not finite: {value}")
        if self.airspeed_mps <= 0.0:
            raise ValueError(f"airspeed_mps must be positive, got {self.airspeed_mps}")
        if self.airspeed_cmd_mps <= 0.0:
            raise ValueError(f"airspeed_cmd_mps must be positive, got {self.airspeed_cmd_mps}")


_INPUT_NAMES = tuple(f.name for f in fields(LongitudinalInputs))


@dataclass(frozen=True)
class LongitudinalOutputs:
    """Throttle and elevator to command (absolute, clipped) and which limits were hit
    (+1 upper, -1 lower, 0 none)."""

    throttle: float
    elevator: float
    throttle_saturated: int
    elevator_saturated: int
    theta_cmd_saturated: int
    gamma_cmd_saturated: int


def clip_flagged(value: float, lo: float, hi: float) -> tuple[float, int]:
    """``value`` clipped to [lo, hi] and which limit it hit (+1 upper, -1 lower, 0 none)."""
    if value > hi:
        return hi, 1
    if value < lo:
        return lo, -1
    return value, 0


# Throttle-hold detection (not in the text): an applied throttle more than HOLD_TOLERANCE
# (normalized) from our own last command is the autopilot holding it; an applied input within
# LIMIT_TOLERANCE of a limit is at the limit.
HOLD_TOLERANCE = 1e-3
LIMIT_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ThrottleHold:
    """What throttle-hold detection saw over the last interval: ``held`` +1 when the autopilot
    gave less throttle than we commanded, -1 more, 0 neither; ``saturated`` the outer loop's
    throttle saturation (+1 upper, -1 lower, 0 none) at the plant or by our own clipping."""

    held: int
    saturated: int


def detect_throttle_hold(applied: float, last_command: float, own_saturation: int,
                         limits: Limits) -> ThrottleHold:
    """``applied``, ``last_command``: throttle perturbations from trim; ``own_saturation``:
    our clipping of the last command."""
    held = 0
    if applied < last_command - HOLD_TOLERANCE:
        held = 1
    elif applied > last_command + HOLD_TOLERANCE:
        held = -1
    saturated = own_saturation
    if applied >= limits.delta_th_max - LIMIT_TOLERANCE or held > 0:
        saturated = 1
    elif applied <= limits.delta_th_min + LIMIT_TOLERANCE or held < 0:
        saturated = -1
    return ThrottleHold(held, saturated)


@dataclass(frozen=True)
class EnergyDebug:
    """The energy loop's sample (6.3.1): specific energies (6.14) of the state and of the
    shaped command (m), the shaped commands (m/s, m) and the loop's output split."""

    H_s: float
    L_s: float
    H_s_cmd: float
    L_s_cmd: float
    airspeed_cmd_shaped: float
    altitude_cmd_shaped: float
    output: EnergyLoopOutput


def speed_priority(dgamma: float, throttle_raw: float, throttle: float,
                   throttle_applied: float, throttle_saturated: int, hold: ThrottleHold,
                   k_th: float, omega_L: float, airspeed_error_mps: float,
                   g: float) -> tuple[float, bool]:
    """The flight-path command under speed priority (not in the text; PX4's TECS
    "underspeed"), and whether it limited it. With the throttle at a limit (ours, or the
    autopilot's hold in the direction we push) the total energy cannot follow; fly no
    steeper (climbing) / shallower (descending) than the flight path that holds the airspeed,
    V' = g (k_th delta_th - dgamma) = omega_L e_V (Eq 6.15), so that the missing energy comes
    out of the altitude, not the airspeed. Throttles are perturbations from trim:
    ``throttle_raw`` the outer loop's, ``throttle`` it clipped."""
    direction = hold.held if throttle_raw * hold.held > 0 else throttle_saturated
    if not direction:
        return dgamma, False
    available = throttle_applied if hold.held else throttle
    dgamma_speed = k_th * available - omega_L * airspeed_error_mps / g
    limited = min(dgamma, dgamma_speed) if direction > 0 else max(dgamma, dgamma_speed)
    return limited, limited != dgamma


@dataclass(frozen=True)
class FlightPathDebug:
    """The flight-path loop's sample (6.3.2): measured and commanded flight path (rad), the
    pitch command it gives (perturbation from trim, rad) and the saturations of both."""

    gamma: float
    gamma_cmd: float
    theta_cmd_pert: float
    gamma_saturated: int
    theta_saturated: int


@dataclass(frozen=True)
class SASDebug:
    """The pitch SAS's sample (6.2, Eq 6.4 + 6.8): its output split and the clipped elevator
    (perturbation from trim) with its saturation."""

    output: PitchSASOutput
    delta_e: float
    saturated: int


class AdaptiveEnergyController:
    """The chapter 6 controller; ``switches`` select the four cases of 6.4.

    One ``step`` is, in order: throttle-hold detection (``detect_throttle_hold``), the energy
    loop (``_energy``), the throttle clip and speed priority (``speed_priority``), the
    flight-path loop (``_flight_path``), the pitch SAS (``_pitch_sas``); the parts' debug
    records make ``internals()``. State between steps: the outer loop's saturations, the
    elevator's, and the last throttle command (``_outer_saturation``, ``_elevator_saturated``,
    ``_last_th``) besides the loops' own."""

    def __init__(self, model: AirframeModel, params: ControllerParams | None = None) -> None:
        self.model = model
        self.params = params or ControllerParams()
        p = self.params
        self.sas_design = design_pitch_sas(model, p.sas)
        self.fp_gains = design_flight_path_pi(self.sas_design, p.flight_path)
        self.outer_design = design_outer_loop(model, p.energy)
        lim = model.limits
        self.sas = PitchSAS(self.sas_design, p.sas, p.dt, model.airspeed_mps)
        self.flight_path = FlightPathPI(self.fp_gains, p.dt,
                                        lim.theta_cmd_min_rad - model.theta_rad,
                                        lim.theta_cmd_max_rad - model.theta_rad)
        self.energy = EnergyLoop(self.outer_design, p.energy, p.dt)
        self.shaper = CommandShaper.for_model(model, p.energy, p.dt)
        self._outer_saturation = np.zeros(2)
        self._elevator_saturated = False
        self._last_th = 0.0
        self._internals: dict[str, float | np.ndarray] = {}

    def step(self, inputs: LongitudinalInputs) -> LongitudinalOutputs:
        inputs.check()
        m, lim = self.model, self.model.limits
        V, alpha = inputs.airspeed_mps, inputs.alpha_rad
        x_body = np.array([V * math.cos(alpha) - m.u0, V * math.sin(alpha) - m.w0,
                           inputs.pitch_rad - m.theta_rad, inputs.pitch_rate_rps])
        x_sp = np.array([alpha - m.alpha_rad, x_body[2], x_body[3]])
        th_applied = inputs.throttle_applied - m.throttle_trim
        de_applied = inputs.elevator_applied - m.elevator_trim

        hold = detect_throttle_hold(th_applied, self._last_th, int(self._outer_saturation[0]),
                                    lim)
        energy = self._energy(inputs, np.array([hold.saturated, self._outer_saturation[1]]))
        u_out = energy.output.u
        delta_th, th_sat_now = clip_flagged(float(u_out[0]), lim.delta_th_min, lim.delta_th_max)
        dgamma, limited = speed_priority(
            float(u_out[1]), float(u_out[0]), delta_th, th_applied, th_sat_now, hold, m.k_th,
            self.outer_design.omega_L, energy.airspeed_cmd_shaped - V, m.g)
        path = self._flight_path(dgamma, inputs.climb_mps, V)
        self._outer_saturation = np.array(
            [th_sat_now, path.gamma_saturated if path.gamma_saturated
             else path.theta_saturated], dtype=float)
        sas = self._pitch_sas(x_body, x_sp, path.theta_cmd_pert, th_applied, de_applied)
        self._elevator_saturated = sas.saturated != 0
        self._last_th = delta_th
        self._internals = self._debug(energy, path, sas, th_sat_now, float(limited))
        return LongitudinalOutputs(m.throttle_trim + delta_th, m.elevator_trim + sas.delta_e,
                                   th_sat_now, sas.saturated, path.theta_saturated,
                                   path.gamma_saturated)

    def _energy(self, inputs: LongitudinalInputs, outer_saturation: np.ndarray) -> EnergyDebug:
        """The energy loop (6.3.1, Eq 6.14-6.19) on the shaped commands."""
        m = self.model
        V = inputs.airspeed_mps
        H_s, L_s = specific_energies(V, inputs.altitude_m, m.g)
        V_c, h_c = self.shaper.step(inputs.airspeed_cmd_mps, inputs.altitude_cmd_m, V,
                                    inputs.altitude_m)
        H_c, L_c = specific_energies(V_c, h_c, m.g)
        out = self.energy.step(self.energy.deviations(H_s, L_s),
                               self.energy.deviations(H_c, L_c),
                               self.params.switches.outer_adaptation, outer_saturation,
                               inputs.pitch_rate_rps)
        return EnergyDebug(H_s, L_s, H_c, L_c, V_c, h_c, out)

    def _flight_path(self, dgamma: float, climb_mps: float, airspeed_mps: float
                     ) -> FlightPathDebug:
        """The flight-path loop (6.3.2): the clipped flight-path command to a pitch command."""
        m, lim = self.model, self.model.limits
        dgamma, gamma_sat = clip_flagged(dgamma, -lim.gamma_cmd_max_rad - m.gamma_rad,
                                  lim.gamma_cmd_max_rad - m.gamma_rad)
        gamma_cmd = m.gamma_rad + dgamma
        gamma = math.asin(max(-1.0, min(1.0, climb_mps / airspeed_mps)))
        theta_cmd_pert = self.flight_path.step(gamma_cmd - gamma)
        return FlightPathDebug(gamma, gamma_cmd, theta_cmd_pert, gamma_sat,
                               self.flight_path.saturated)

    def _pitch_sas(self, x_body: np.ndarray, x_sp: np.ndarray, theta_cmd_pert: float,
                   th_applied: float, de_applied: float) -> SASDebug:
        """The pitch SAS (6.2), its adaptation frozen while the elevator is saturated (by
        our clipping last time, or as applied)."""
        lim = self.model.limits
        seen = (de_applied >= lim.delta_e_max - LIMIT_TOLERANCE
                or de_applied <= lim.delta_e_min + LIMIT_TOLERANCE)
        out = self.sas.step(x_body, x_sp, theta_cmd_pert, th_applied, de_applied,
                            self.params.switches.inner_adaptation,
                            self._elevator_saturated or seen)
        delta_e, e_sat = clip_flagged(out.delta_e, lim.delta_e_min, lim.delta_e_max)
        return SASDebug(out, delta_e, e_sat)

    def _debug(self, energy: EnergyDebug, path: FlightPathDebug, sas: SASDebug,
               throttle_saturated: int, speed_priority: float) -> dict[str, float | np.ndarray]:
        m, out = self.model, energy.output
        return {
            "H_s": energy.H_s, "L_s": energy.L_s, "H_s_cmd": energy.H_s_cmd,
            "L_s_cmd": energy.L_s_cmd, "airspeed_cmd_shaped": energy.airspeed_cmd_shaped,
            "altitude_cmd_shaped": energy.altitude_cmd_shaped,
            "H_s_ref": self.energy.x_des[0] + self.outer_design.H_0,
            "L_s_ref": self.energy.x_des[1] + self.outer_design.L_0,
            "e_out": self.energy.error, "z": self.energy.z.copy(),
            "gamma": path.gamma, "gamma_cmd": path.gamma_cmd,
            "theta_cmd": m.theta_rad + path.theta_cmd_pert,
            "theta_ref": m.theta_rad + self.sas.x_m[1],
            "e_inner": self.sas.error,
            "W_inner": self.sas.W_hat, "Theta_outer": self.energy.ocm.W_hat.ravel().copy(),
            "delta_th_nominal": float(out.u_nominal[0]),
            "delta_th_adaptive": float(out.u_adaptive[0]),
            "dgamma_nominal": float(out.u_nominal[1]),
            "dgamma_adaptive": float(out.u_adaptive[1]),
            "delta_e_nominal": sas.output.delta_e_nominal,
            "delta_e_adaptive": sas.output.delta_e_adaptive,
            "throttle_saturated": float(throttle_saturated),
            "elevator_saturated": float(sas.saturated),
            "theta_cmd_saturated": float(path.theta_saturated),
            "z_frozen": float(self.energy.z_frozen), "speed_priority": speed_priority,
        }

    def internals(self) -> dict[str, float | np.ndarray]:
        """Named internals of the last step (energies, commands, weights, input split)."""
        return dict(self._internals)

    def design_summary(self) -> dict[str, float | list]:
        """Gains and bandwidths as computed from the model (for reports)."""
        s, f, o = self.sas_design, self.fp_gains, self.outer_design
        return {
            "omega_sp_airframe": s.omega_sp_airframe, "omega_sp_d": s.omega_sp_d,
            "zeta_sp_d": s.zeta_sp_d, "K_sp": s.K_sp.tolist(), "k_r": s.k_r,
            "A_sp_d": s.A_sp_d.tolist(), "A_m_eigenvalues": [
                [float(v.real), float(v.imag)] for v in np.linalg.eigvals(s.A_m)],
            "P_2": float(s.P_2[0, 0]),
            "fp_K_p": f.K_p, "fp_K_i": f.K_i, "fp_slow_pole": f.slow_pole,
            "omega_gamma": f.omega_gamma, "omega_H": o.omega_H, "omega_L": o.omega_L,
            "k_th": self.model.k_th, "K_x_out": o.K_x.tolist(), "K_r_out": o.K_r.tolist(),
            "K_iz": o.K_iz.tolist(), "P_out": o.P_out.tolist(),
            "gamma_o": self.params.energy.gamma_o, "nu_o": self.params.energy.nu_o,
            **{f"outer_{k}": v for k, v in outer_adaptation_figures(
                o, self.params.energy.gamma_o, self.params.energy.nu_o).items()},
        }
