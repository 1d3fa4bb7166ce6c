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
from dataclasses import asdict, dataclass

import numpy as np

from ..validation import NonFiniteError
from .energy import (
    CommandShaper,
    EnergyLoop,
    design_outer_loop,
    outer_adaptation_figures,
    specific_energies,
)
from .flight_path import FlightPathPI, design_flight_path_pi
from .params import AirframeModel, ControllerParams
from .pitch_sas import PitchSAS, design_pitch_sas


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
        for name, value in asdict(self).items():
            if not math.isfinite(value):
                raise NonFiniteError(f"longitudinal input {name} is not finite: {value}")
        if self.airspeed_mps <= 0.0:
            raise ValueError(f"airspeed_mps must be positive, got {self.airspeed_mps}")
        if self.airspeed_cmd_mps <= 0.0:
            raise ValueError(f"airspeed_cmd_mps must be positive, got {self.airspeed_cmd_mps}")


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


def _clip(value: float, lo: float, hi: float) -> tuple[float, int]:
    if value > hi:
        return hi, 1
    if value < lo:
        return lo, -1
    return value, 0


class AdaptiveEnergyController:
    """The chapter 6 controller; ``switches`` select the four cases of 6.4."""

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
        m, lim, sw = self.model, self.model.limits, self.params.switches
        V, alpha = inputs.airspeed_mps, inputs.alpha_rad
        x_body = np.array([V * math.cos(alpha) - m.u0, V * math.sin(alpha) - m.w0,
                           inputs.pitch_rad - m.theta_rad, inputs.pitch_rate_rps])
        x_sp = np.array([alpha - m.alpha_rad, x_body[2], x_body[3]])
        th_applied = inputs.throttle_applied - m.throttle_trim
        de_applied = inputs.elevator_applied - m.elevator_trim

        # saturation seen at the plant over the last interval, or by our own clipping
        th_sat = int(self._outer_saturation[0])
        held_by_autopilot = 0
        if th_applied < self._last_th - 1e-3:
            held_by_autopilot = 1  # the autopilot gave less throttle than commanded
        elif th_applied > self._last_th + 1e-3:
            held_by_autopilot = -1
        if th_applied >= lim.delta_th_max - 1e-9 or held_by_autopilot > 0:
            th_sat = 1
        elif th_applied <= lim.delta_th_min + 1e-9 or held_by_autopilot < 0:
            th_sat = -1
        outer_sat = np.array([th_sat, self._outer_saturation[1]])

        H_s, L_s = specific_energies(V, inputs.altitude_m, m.g)
        V_c, h_c = self.shaper.step(inputs.airspeed_cmd_mps, inputs.altitude_cmd_m, V,
                                    inputs.altitude_m)
        H_c, L_c = specific_energies(V_c, h_c, m.g)
        x_out = self.energy.deviations(H_s, L_s)
        r_out = self.energy.deviations(H_c, L_c)
        out = self.energy.step(x_out, r_out, sw.outer_adaptation, outer_sat,
                               inputs.pitch_rate_rps)
        u_out = out.u
        delta_th, th_sat_now = _clip(float(u_out[0]), lim.delta_th_min, lim.delta_th_max)
        dgamma_raw = float(u_out[1])
        # speed priority: with the throttle at a limit (ours or the autopilot's) the total
        # energy cannot follow; fly no steeper (climbing) / shallower (descending) than the
        # flight path that holds the airspeed: V' = g (k_th delta_th - dgamma) = omega_L e_V
        # (Eq 6.15), so that the missing energy comes out of the altitude, not the airspeed
        sat_dir = held_by_autopilot if float(u_out[0]) * held_by_autopilot > 0 else th_sat_now
        speed_priority = 0.0
        if sat_dir:
            available = th_applied if held_by_autopilot else delta_th
            dgamma_speed = m.k_th * available - self.outer_design.omega_L * (V_c - V) / m.g
            limited = min(dgamma_raw, dgamma_speed) if sat_dir > 0 else \
                max(dgamma_raw, dgamma_speed)
            speed_priority = float(limited != dgamma_raw)
            dgamma_raw = limited
        dgamma, gamma_sat = _clip(dgamma_raw, -lim.gamma_cmd_max_rad - m.gamma_rad,
                                  lim.gamma_cmd_max_rad - m.gamma_rad)
        gamma_cmd = m.gamma_rad + dgamma
        gamma = math.asin(max(-1.0, min(1.0, inputs.climb_mps / V)))
        theta_cmd_pert = self.flight_path.step(gamma_cmd - gamma)
        theta_sat = self.flight_path.saturated
        self._outer_saturation = np.array(
            [th_sat_now, gamma_sat if gamma_sat else theta_sat], dtype=float)

        elev_sat_seen = de_applied >= lim.delta_e_max - 1e-9 or de_applied <= lim.delta_e_min + 1e-9
        sas_out = self.sas.step(x_body, x_sp, theta_cmd_pert, th_applied, de_applied,
                                sw.inner_adaptation, self._elevator_saturated or elev_sat_seen)
        delta_e, e_sat = _clip(sas_out.delta_e, lim.delta_e_min, lim.delta_e_max)
        self._elevator_saturated = e_sat != 0
        self._last_th = delta_th

        self._internals = {
            "H_s": H_s, "L_s": L_s, "H_s_cmd": H_c, "L_s_cmd": L_c,
            "airspeed_cmd_shaped": V_c, "altitude_cmd_shaped": h_c,
            "H_s_ref": self.energy.x_des[0] + self.outer_design.H_0,
            "L_s_ref": self.energy.x_des[1] + self.outer_design.L_0,
            "e_out": self.energy.error, "z": self.energy.z.copy(),
            "gamma": gamma, "gamma_cmd": gamma_cmd,
            "theta_cmd": m.theta_rad + theta_cmd_pert,
            "theta_ref": m.theta_rad + self.sas.x_m[1],
            "e_inner": self.sas.error,
            "W_inner": self.sas.W_hat, "Theta_outer": self.energy.ocm.W_hat.ravel().copy(),
            "delta_th_nominal": float(out.u_nominal[0]),
            "delta_th_adaptive": float(out.u_adaptive[0]),
            "dgamma_nominal": float(out.u_nominal[1]),
            "dgamma_adaptive": float(out.u_adaptive[1]),
            "delta_e_nominal": sas_out.delta_e_nominal,
            "delta_e_adaptive": sas_out.delta_e_adaptive,
            "throttle_saturated": float(th_sat_now), "elevator_saturated": float(e_sat),
            "theta_cmd_saturated": float(theta_sat), "z_frozen": float(self.energy.z_frozen),
            "speed_priority": speed_priority,
        }
        return LongitudinalOutputs(m.throttle_trim + delta_th, m.elevator_trim + delta_e,
                                   th_sat_now, e_sat, theta_sat, gamma_sat)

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
