"""The companion's control step without any I/O: measurements and commands in, surface commands
and the laws' internals out. The MAVLink loop (``companion.loop``) and in-process harnesses
(design checks, campaigns) call the same ``FlightController.step``.

Lateral: ``companion.lateral.LateralLoop`` (beta, p, r, phi + integrators; aileron, rudder).
Longitudinal: the chapter 6 controller (``AdaptiveEnergyController``; throttle, elevator).
Both see the input the autopilot reports it applied (SERVO_OUTPUT_RAW: the servo command),
as offsets from trim for the lateral laws and absolute for the energy controller, and both
outputs go through the configured saturation and rate limits; the lateral integrators hold
while a lateral surface is limited (anti-windup).

Actuator delay. The report is the command before the actuators' transport delay; the filters
of the laws (Eq 2.12) need what the plant received. Aileron, rudder and elevator (the pitch
SAS's IR-MRAC filters it) are therefore delayed by the controller file's ``[actuators]
input_delay_s`` (``companion.input_delay``; 0 passes the report through bit for bit).
Decision: the throttle goes to the energy controller undelayed. It compares the applied
throttle with its own last command to notice an autopilot holding it (and then freezes its
outer adaptation and flies speed priority); a delayed throttle differs from that command by
more than the detection's tolerance whenever the throttle moves, and would be taken for a
hold. The throttle is slow (its use as a known input of the pitch SAS barely notices a delay
of tens of ms), so the consistent check wins; delaying it too needs that comparison made
against the command of ``input_delay_s`` ago, inside ``AdaptiveEnergyController``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .actuators import SurfaceLimiter
from .airdata import true_from_calibrated
from .control.energy.longitudinal import AdaptiveEnergyController, LongitudinalInputs
from .control.gains import RangedGains
from .control.nominal import NominalLaw
from .control.validation import NonFiniteError
from .controller_config import ControllerConfig
from .input_delay import InputDelayLine
from .lateral import LateralLoop


@dataclass(frozen=True)
class Measurement:
    """One telemetry sample (SI, radians) and the input applied over the last frame."""

    roll: float
    pitch: float
    p: float
    q: float
    r: float
    airspeed: float
    altitude: float
    climb: float
    alpha: float
    beta: float
    applied: dict[str, float]  # absolute normalized: aileron, elevator, rudder, throttle


@dataclass(frozen=True)
class Commands:
    bank_rad: float = 0.0
    sideslip_rad: float = 0.0
    airspeed_mps: float = 50.0
    altitude_m: float = 1000.0


class FlightController:
    """Lateral + longitudinal control step; build anew at each engagement."""

    def __init__(self, config: ControllerConfig, longitudinal: bool = True) -> None:
        self.config = config
        self.dt = 1.0 / config.rate_hz
        self.lateral = LateralLoop(config.lateral)
        self.longitudinal = (AdaptiveEnergyController(config.longitudinal.model,
                                                      config.longitudinal.params)
                             if longitudinal else None)
        s = config.surfaces
        self.limiter = SurfaceLimiter({"aileron": s.aileron, "elevator": s.elevator,
                                       "rudder": s.rudder, "throttle": s.throttle})
        self.applied_delay = InputDelayLine(config.actuators.input_delay_s, config.rate_hz)
        self._lateral_limited = False
        self.last: dict[str, float] = {}

    def step(self, m: Measurement, c: Commands) -> dict[str, float]:
        """Absolute normalized surface commands for this frame."""
        values = [m.roll, m.pitch, m.p, m.q, m.r, m.airspeed, m.altitude, m.climb, m.alpha,
                  m.beta, *m.applied.values(), c.bank_rad, c.sideslip_rad, c.airspeed_mps,
                  c.altitude_m]
        if not all(math.isfinite(v) for v in values):
            raise NonFiniteError("non-finite measurement, applied input or command")
        trim = self.config.trim
        x_p = np.array([m.beta, m.p, m.r, m.roll])
        received = self.applied_delay.push(np.array([
            m.applied["aileron"], m.applied["elevator"], m.applied["rudder"]]))
        applied_lat = np.array([received[0] - trim.aileron, received[2] - trim.rudder])
        u_lat = self.lateral.step(x_p, np.array([c.sideslip_rad, c.bank_rad]), applied_lat,
                                  hold_integrators=self._lateral_limited)
        command = {"aileron": trim.aileron + float(u_lat[0]),
                   "rudder": trim.rudder + float(u_lat[1])}
        if self.longitudinal is not None:
            # the energies want true airspeed; the autopilot and the ground speak calibrated
            try:
                v_true = true_from_calibrated(m.airspeed, m.altitude)
                v_true_cmd = true_from_calibrated(c.airspeed_mps, m.altitude)
            except ValueError as exc:  # telemetry no aircraft flies: the loop cannot use it
                raise NonFiniteError(f"air data out of range: {exc}") from None
            out = self.longitudinal.step(LongitudinalInputs(
                airspeed_mps=v_true, altitude_m=m.altitude, climb_mps=m.climb,
                pitch_rad=m.pitch, pitch_rate_rps=m.q, alpha_rad=m.alpha,
                throttle_applied=m.applied["throttle"], elevator_applied=float(received[1]),
                airspeed_cmd_mps=v_true_cmd, altitude_cmd_m=c.altitude_m))
            command["throttle"], command["elevator"] = out.throttle, out.elevator
        limited, _ = self.limiter.apply(command, self.dt)
        self._lateral_limited = any(abs(limited[s] - command[s]) > 1e-12
                                    for s in ("aileron", "rudder"))
        if not all(math.isfinite(v) for v in limited.values()):
            raise NonFiniteError(f"non-finite surface command {limited}")
        self.last = limited
        return limited

    def internals(self) -> dict[str, float | np.ndarray]:
        """Lateral internals prefixed ``lat.``, longitudinal ``lon.``."""
        out = {f"lat.{k}": v for k, v in self.lateral.internals().items()}
        if self.longitudinal is not None:
            out.update({f"lon.{k}": v for k, v in self.longitudinal.internals().items()})
        return out

    # --- delay-aware gains and the margin gate (companion.margin_gate): a minimal version of
    # --- the two methods the compiled-kernel rewrite provides; the lead keeps one at the merge

    def retune(self, gains: RangedGains) -> None:
        """Fly the same lateral law with ``gains`` from the next step, keeping every state
        (weights, reference model, filter values, the information integrals)."""
        lateral = self.config.lateral
        if lateral.law not in ("mrac", "cmrac", "ir_mrac"):
            raise ValueError(f"retune: the {lateral.law} law has no retunable gains")
        design = replace(lateral, gains=replace(lateral.gains, **{lateral.law: gains}))
        old, new = self.lateral.law, design.build_law()
        for name, value in vars(old).items():
            if name == "filters":
                for mine, theirs in zip(_filters(new), _filters(old), strict=True):
                    mine.value, mine._last_input = theirs.value, theirs._last_input
            elif name not in _GAIN_DERIVED:
                setattr(new, name, value)
        self.lateral.law = new

    def fall_back_to_nominal(self) -> None:
        """Fly the nominal law (Eq 2.4) from the next step, on the same reference model state
        and integrators."""
        old = self.lateral.law
        if isinstance(old, NominalLaw):
            return
        design = self.config.lateral
        new = NominalLaw(design.design(), design.dt)
        if design.law != "cg_mrac":  # its reference model lives in CCF coordinates
            new.reference.reset(old.reference.x_r)
            new._r_prev, new._e = old._r_prev, old._e
            new.initialized, new.t = old.initialized, old.t
        self.lateral.law = new


_GAIN_DERIVED = frozenset({"gains", "Gamma", "Gamma_inv", "gamma_c", "gamma_1", "gamma_2",
                           "gamma_m", "_rates"})
"""Attributes of the Gamma-driven laws that the gains make (the rest is state, carried)."""


def _filters(law) -> list:
    bank = law.filters
    return [f for f in (bank.x, bank.u, bank.r, bank.phi, bank.psi) if f is not None]
