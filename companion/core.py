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
import os
from dataclasses import dataclass

import numpy as np

from .actuators import SurfaceLimiter
from .airdata import true_from_calibrated
from .control.energy.longitudinal import AdaptiveEnergyController, LongitudinalInputs
from .control.gains import RangedGains
from .control.validation import NonFiniteError
from .controller_config import ControllerConfig
from .input_delay import InputDelayLine
from .lateral import LateralLoop

CONTROL_ENV = "COMPANION_CONTROL"
"""A test aid: ``COMPANION_CONTROL=reference`` makes every controller built with the default
``compiled`` fly the numpy reference classes (a whole flight, ``mission fly`` included, flown
on the reference to compare with the compiled one); unset or ``compiled``: the kernels."""


def compiled_by_default() -> bool:
    """False when ``COMPANION_CONTROL`` asks for the reference (``CONTROL_ENV``)."""
    value = os.environ.get(CONTROL_ENV, "compiled")
    if value not in ("compiled", "reference"):
        raise ValueError(f"{CONTROL_ENV} must be 'compiled' or 'reference', got {value!r}")
    return value == "compiled"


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
    """Lateral + longitudinal control step; build anew at each engagement.

    ``compiled`` True: the laws, the energy controller and the limiter step on the compiled
    kernels of ``companion.control.kernels`` (one call per loop per frame), compiled or loaded
    from numba's on-disk cache and warmed here, with the constants of the reference classes
    built from the same file. False: the reference classes themselves (numpy). None (the
    default): True unless ``COMPANION_CONTROL=reference`` (``compiled_by_default``). The
    energy controller's IR-MRAC pitch element and an outer element on both channels have no
    kernel and fly the reference class in either case. Air data the energy controller cannot
    use (no true airspeed, measured or commanded) is a ``NonFiniteError`` on both paths."""

    def __init__(self, config: ControllerConfig, longitudinal: bool = True,
                 compiled: bool | None = None) -> None:
        if compiled is None:
            compiled = compiled_by_default()
        self.config = config
        self.dt = 1.0 / config.rate_hz
        self.lateral = LateralLoop(config.lateral, compiled=compiled)
        self.longitudinal = None
        self._compiled_energy = False
        if longitudinal:
            self.longitudinal = AdaptiveEnergyController(config.longitudinal.model,
                                                         config.longitudinal.params)
        if compiled:  # numba is imported (and the kernels loaded) by a compiled controller only
            from .control.kernels.energy import CompiledEnergy, supported
            from .control.kernels.limiter import CompiledLimiter
            if self.longitudinal is not None and supported(self.longitudinal):
                self.longitudinal = CompiledEnergy(self.longitudinal)
                self._compiled_energy = True
        s = config.surfaces
        surfaces = {"aileron": s.aileron, "rudder": s.rudder, "throttle": s.throttle,
                    "elevator": s.elevator}  # the order of a frame's command
        if not longitudinal:
            surfaces = {"aileron": s.aileron, "rudder": s.rudder}
        self._compiled_limiter = compiled
        self.limiter = (CompiledLimiter(surfaces, self.dt) if compiled
                        else SurfaceLimiter(surfaces))
        self.applied_delay = InputDelayLine(config.actuators.input_delay_s, config.rate_hz)
        self._lateral_limited = False
        self.last: dict[str, float] = {}

    def step(self, m: Measurement, c: Commands) -> dict[str, float]:
        """Absolute normalized surface commands for this frame."""
        a = m.applied
        ail, ele, rud, thr = a["aileron"], a["elevator"], a["rudder"], a["throttle"]
        # one sum on the hot path (finite only if every term is); the per-value test only
        # when it is not (an overflowing sum of finite numbers passes)
        if not math.isfinite(m.roll + m.pitch + m.p + m.q + m.r + m.airspeed + m.altitude
                             + m.climb + m.alpha + m.beta + sum(a.values()) + c.bank_rad
                             + c.sideslip_rad + c.airspeed_mps + c.altitude_m):
            values = [m.roll, m.pitch, m.p, m.q, m.r, m.airspeed, m.altitude, m.climb,
                      m.alpha, m.beta, *a.values(), c.bank_rad, c.sideslip_rad,
                      c.airspeed_mps, c.altitude_m]
            if not all(math.isfinite(v) for v in values):
                raise NonFiniteError("non-finite measurement, applied input or command")
        trim = self.config.trim
        r_ail, r_ele, r_rud = self.applied_delay.push(np.array([ail, ele, rud])).tolist()
        u0, u1 = self.lateral.step_values(m.beta, m.p, m.r, m.roll, c.sideslip_rad, c.bank_rad,
                                          r_ail - trim.aileron, r_rud - trim.rudder,
                                          self._lateral_limited)
        aileron, rudder = trim.aileron + u0, trim.rudder + u1
        throttle = elevator = 0.0
        if self.longitudinal is not None:
            # the energies want true airspeed; the autopilot and the ground speak calibrated
            try:
                v_true = true_from_calibrated(m.airspeed, m.altitude)
                v_true_cmd = true_from_calibrated(c.airspeed_mps, m.altitude)
            except ValueError as exc:  # telemetry no aircraft flies: the loop cannot use it
                raise NonFiniteError(f"air data out of range: {exc}") from None
            if not (v_true > 0.0 and v_true_cmd > 0.0):  # gamma = asin(climb / V)
                raise NonFiniteError(f"air data out of range: true airspeed {v_true} m/s, "
                                     f"commanded {v_true_cmd} m/s: both must be positive")
            if self._compiled_energy:
                throttle, elevator = self.longitudinal.step_values(
                    v_true, m.altitude, m.climb, m.pitch, m.q, m.alpha, thr, r_ele,
                    v_true_cmd, c.altitude_m)
            else:
                out = self.longitudinal.step(LongitudinalInputs(
                    airspeed_mps=v_true, altitude_m=m.altitude, climb_mps=m.climb,
                    pitch_rad=m.pitch, pitch_rate_rps=m.q, alpha_rad=m.alpha,
                    throttle_applied=thr, elevator_applied=r_ele,
                    airspeed_cmd_mps=v_true_cmd, altitude_cmd_m=c.altitude_m))
                throttle, elevator = out.throttle, out.elevator
        if self._compiled_limiter:
            status = self.limiter.apply_values(aileron, rudder, throttle, elevator)
            values = self.limiter.state[:self.limiter.count].tolist()
            limited = dict(zip(self.limiter.names, values, strict=True))
            self._lateral_limited = status == 1
        else:
            command = {"aileron": aileron, "rudder": rudder}
            if self.longitudinal is not None:
                command["throttle"], command["elevator"] = throttle, elevator
            limited, _ = self.limiter.apply(command, self.dt)
            self._lateral_limited = any(abs(limited[s] - command[s]) > 1e-12
                                        for s in ("aileron", "rudder"))
            status = 0 if all(math.isfinite(v) for v in limited.values()) else 2
        if status == 2:
            raise NonFiniteError(f"non-finite surface command {limited}")
        self.last = limited
        return limited

    def retune(self, gains: RangedGains) -> None:
        """Fly the lateral law's gains ``gains`` (its gains dataclass) from the next step, every
        state kept (``LateralLoop.retune``)."""
        self.lateral.retune(gains)

    def fall_back_to_nominal(self) -> None:
        """Fly the nominal lateral law from the next step, the adaptive contribution faded out
        over 1 s (``LateralLoop.fall_back_to_nominal``)."""
        self.lateral.fall_back_to_nominal()

    def resume_law(self) -> None:
        """Fly the file's lateral law again after ``fall_back_to_nominal``, started afresh
        (``LateralLoop.resume_law``)."""
        self.lateral.resume_law()

    def internals(self) -> dict[str, float | np.ndarray]:
        """Lateral internals prefixed ``lat.``, longitudinal ``lon.`` (compiled: arrays are
        views on the kernels' state, valid until the next step)."""
        out = self.lateral.internals("lat.")
        lon = self.longitudinal
        if self._compiled_energy:
            out.update(lon.internals("lon."))
        elif lon is not None:
            out.update({f"lon.{k}": v for k, v in lon.internals().items()})
        return out
