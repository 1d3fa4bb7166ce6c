"""A fixed-gain TECS baseline with the structure of PX4's TECS (and AP_TECS): the total
energy rate error drives the throttle through a PI with a feed-forward, the energy balance rate
error drives the pitch through a PI with a feed-forward; height and speed errors become rate
demands through time constants. Own code, after the published structure of PX4
``src/lib/tecs/TECS.cpp`` (_update_throttle_setpoint, _update_pitch_setpoint; weight 1).

Per unit mass (PX4's convention): SPE' = g h', SKE' = V V'; STE' = SPE' + SKE',
SEB' = SPE' - SKE'. Demands: h'_sp = (h_sp - h) / tau + h'_ff, V'_sp = (V_sp - V) / tau + V'_ff.

Tuned on the same nominal model as the adaptive controller (the design inputs, nothing else):
- tau = 1 / omega_H: the same outer bandwidth as Eq 6.17.
- throttle per unit STE rate = 1 / (g k_th V0) (Eq 6.15: STE' = g k_th V0 delta_th), used as
  feed-forward and to scale the damping and integral gains; pitch per unit SEB rate =
  1 / (2 g V0) (Eq 6.15: SEB' = -g L_s' = 2 g V0 dgamma at constant thrust).
- damping gain 0.5 and integrator gain omega_H / 2 (1/s) on both rate errors (the rate loops
  are algebraic on the nominal model, so these only correct model error and settle within the
  outer time constant).
- The pitch setpoint goes to the same pitch SAS as the adaptive controller (Eq 6.4, nominal,
  no adaptation), the throttle directly to the engine; commands through the same slew limits.
Anti-windup: each integrator is frozen while its output is clipped in the direction the error
pushes (PX4 clamps its integrators the same way).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..filters import FirstOrderLowPass
from .energy import CommandShaper
from .longitudinal import LongitudinalInputs, LongitudinalOutputs, clip_flagged
from .params import AirframeModel, ControllerParams
from .pitch_sas import PitchSAS, design_pitch_sas


@dataclass(frozen=True)
class FixedTECSDesign:
    tau_s: float
    throttle_per_ste_rate: float
    pitch_per_seb_rate: float
    damping: float
    integrator: float
    speed_rate_filter_rps: float
    params: ControllerParams


def design_fixed_tecs(model: AirframeModel, params: ControllerParams) -> FixedTECSDesign:
    """Gains from the nominal model (module docstring)."""
    V0, g = model.airspeed_mps, model.g
    return FixedTECSDesign(tau_s=1.0 / params.energy.omega_H,
                           throttle_per_ste_rate=1.0 / (g * model.k_th * V0),
                           pitch_per_seb_rate=1.0 / (2.0 * g * V0), damping=0.5,
                           integrator=0.5 * params.energy.omega_H,
                           speed_rate_filter_rps=5.0, params=params)


class FixedGainTECS:
    """PX4-style TECS with fixed gains over the nominal pitch SAS; same I/O as
    ``AdaptiveEnergyController``."""

    def __init__(self, model: AirframeModel, design: FixedTECSDesign) -> None:
        self.model = model
        self.design = design
        p = design.params
        self.sas = PitchSAS(design_pitch_sas(model, p.sas), p.sas, p.dt, model.airspeed_mps)
        self.shaper = CommandShaper.for_model(model, p.energy, p.dt)
        self.speed_filter = FirstOrderLowPass(design.speed_rate_filter_rps, p.dt, "foh")
        self.dt = p.dt
        self.i_thr = 0.0
        self.i_pitch = 0.0
        self._prev_cmd: tuple[float, float] | None = None
        self._sat = (0, 0)
        self._err = (0.0, 0.0)
        self._internals: dict[str, float | np.ndarray] = {}

    def step(self, inputs: LongitudinalInputs) -> LongitudinalOutputs:
        inputs.check()
        m, d, lim = self.model, self.design, self.model.limits
        g, V, h = m.g, inputs.airspeed_mps, inputs.altitude_m
        if self._prev_cmd is None:
            self.speed_filter.reset(np.array([V]))
        else:
            self.speed_filter.update(np.array([V]))
            # integrators over the last interval, frozen when pushing into a clipped output
            for name, sat, err in (("i_thr", self._sat[0], self._err[0]),
                                   ("i_pitch", self._sat[1], self._err[1])):
                if not (sat * err > 0):
                    setattr(self, name, getattr(self, name) + d.integrator * self.dt * err)
        V_dot = float(self.speed_filter.rate[0])
        V_c, h_c = self.shaper.step(inputs.airspeed_cmd_mps, inputs.altitude_cmd_m, V, h)
        prev = self._prev_cmd or (V_c, h_c)
        V_ff, h_ff = (V_c - prev[0]) / self.dt, (h_c - prev[1]) / self.dt
        self._prev_cmd = (V_c, h_c)
        h_rate_sp = (h_c - h) / d.tau_s + h_ff
        V_rate_sp = (V_c - V) / d.tau_s + V_ff
        ste_sp, seb_sp = g * h_rate_sp + V * V_rate_sp, g * h_rate_sp - V * V_rate_sp
        ste, seb = g * inputs.climb_mps + V * V_dot, g * inputs.climb_mps - V * V_dot
        e_ste, e_seb = ste_sp - ste, seb_sp - seb
        thr_raw = d.throttle_per_ste_rate * (ste_sp + d.damping * e_ste + self.i_thr)
        delta_th, th_sat = clip_flagged(thr_raw, lim.delta_th_min, lim.delta_th_max)
        pitch_raw = m.theta_rad + d.pitch_per_seb_rate * (seb_sp + d.damping * e_seb
                                                         + self.i_pitch)
        theta_cmd, pitch_sat = clip_flagged(pitch_raw, lim.theta_cmd_min_rad, lim.theta_cmd_max_rad)
        self._sat, self._err = (th_sat, pitch_sat), (e_ste, e_seb)

        alpha = inputs.alpha_rad
        x_body = np.array([V * math.cos(alpha) - m.u0, V * math.sin(alpha) - m.w0,
                           inputs.pitch_rad - m.theta_rad, inputs.pitch_rate_rps])
        x_sp = np.array([alpha - m.alpha_rad, x_body[2], x_body[3]])
        sas = self.sas.step(x_body, x_sp, theta_cmd - m.theta_rad,
                            inputs.throttle_applied - m.throttle_trim,
                            inputs.elevator_applied - m.elevator_trim, False, False)
        delta_e, e_sat = clip_flagged(sas.delta_e, lim.delta_e_min, lim.delta_e_max)
        self._internals = {
            "STE_rate_sp": ste_sp, "STE_rate": ste, "SEB_rate_sp": seb_sp, "SEB_rate": seb,
            "i_throttle": self.i_thr, "i_pitch": self.i_pitch, "theta_cmd": theta_cmd,
            "airspeed_cmd_shaped": V_c, "altitude_cmd_shaped": h_c,
            "delta_th_nominal": delta_th, "delta_th_adaptive": 0.0,
            "delta_e_nominal": sas.delta_e_nominal, "delta_e_adaptive": 0.0,
            "throttle_saturated": float(th_sat), "elevator_saturated": float(e_sat),
        }
        return LongitudinalOutputs(m.throttle_trim + delta_th, m.elevator_trim + delta_e,
                                   th_sat, e_sat, pitch_sat, 0)

    def internals(self) -> dict[str, float | np.ndarray]:
        return dict(self._internals)
