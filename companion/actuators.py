"""From normalized surface commands to RC override PWM, and from SERVO_OUTPUT_RAW back to the
input the autopilot actually applied.

Normalized commands are absolute (trim included): aileron, elevator, rudder in [-1, 1] with
ArduPilot's signs (positive rolls right, pitches nose up, yaws nose right), throttle in [0, 1].
PWM follows ArduPilot's channel scaling (``RC_Channel::norm_input`` and its inverse): above
trim ``(pwm - trim) / (max - trim)``, below ``(pwm - trim) / (trim - min)``, negated when
RCn_REVERSED; throttle ``(pwm - min) / (max - min)``. Overrides go to the channels RCMAP_*
names; the applied input is read from the servos whose SERVOn_FUNCTION is aileron (4),
elevator (19), throttle (70) and rudder (21), through SERVOn_MIN/TRIM/MAX/REVERSED.

This module and the fake vehicle's face each implement ArduPilot's scaling: the two sides of
the link share only bytes (docs/architecture.md), as the companion and a real ArduPlane do.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

import numpy as np

SURFACES = ("aileron", "elevator", "throttle", "rudder")
RCMAP = {"aileron": "RCMAP_ROLL", "elevator": "RCMAP_PITCH", "throttle": "RCMAP_THROTTLE",
         "rudder": "RCMAP_YAW"}
SERVO_FUNCTION = {"aileron": 4, "elevator": 19, "throttle": 70, "rudder": 21}
ARDUPILOT_DEFAULTS = {"RCMAP_ROLL": 1, "RCMAP_PITCH": 2, "RCMAP_THROTTLE": 3, "RCMAP_YAW": 4}


@dataclass(frozen=True)
class PwmRange:
    minimum: float
    trim: float
    maximum: float
    reversed: bool = False

    def __post_init__(self) -> None:
        if not self.minimum <= self.trim <= self.maximum or self.minimum >= self.maximum:
            raise ValueError(f"PWM range needs min <= trim <= max and min < max, got "
                             f"{self.minimum}/{self.trim}/{self.maximum}")

    def angle_to_pwm(self, v: float) -> int:
        v = max(-1.0, min(1.0, -v if self.reversed else v))
        span = (self.maximum - self.trim) if v >= 0 else (self.trim - self.minimum)
        return int(round(self.trim + v * span))

    def pwm_to_angle(self, pwm: float) -> float:
        span = (self.maximum - self.trim) if pwm >= self.trim else (self.trim - self.minimum)
        v = 0.0 if span <= 0 else (pwm - self.trim) / span
        return max(-1.0, min(1.0, -v if self.reversed else v))

    def range_to_pwm(self, v: float) -> int:
        v = max(0.0, min(1.0, v))
        return int(round(self.minimum + (1.0 - v if self.reversed else v)
                         * (self.maximum - self.minimum)))

    def pwm_to_range(self, pwm: float) -> float:
        v = (pwm - self.minimum) / (self.maximum - self.minimum)
        return max(0.0, min(1.0, 1.0 - v if self.reversed else v))


def _range(params: dict[str, float], prefix: str) -> PwmRange:
    trim_default = 1500.0
    return PwmRange(params.get(f"{prefix}_MIN", 1100.0), params.get(f"{prefix}_TRIM", trim_default),
                    params.get(f"{prefix}_MAX", 1900.0),
                    params.get(f"{prefix}_REVERSED", 0.0) >= 0.5)


def needed_params() -> list[str]:
    """Parameters the companion reads at connect to map its outputs (ArduPilot names)."""
    names = list(RCMAP.values())
    for n in range(1, 9):
        names += [f"RC{n}_MIN", f"RC{n}_TRIM", f"RC{n}_MAX", f"RC{n}_REVERSED"]
        names += [f"SERVO{n}_FUNCTION", f"SERVO{n}_MIN", f"SERVO{n}_TRIM", f"SERVO{n}_MAX",
                  f"SERVO{n}_REVERSED"]
    return names


@dataclass(frozen=True)
class ChannelMap:
    """Which RC channel and servo carry each surface, and their PWM ranges."""

    rc_channel: dict[str, int]
    rc_range: dict[str, PwmRange]
    servo_index: dict[str, int]
    servo_range: dict[str, PwmRange]
    _applied: list = field(default_factory=lambda: [None, None], init=False, repr=False,
                           compare=False)
    """The last servo PWM list ``applied`` was given and its answer."""

    @classmethod
    def from_params(cls, params: dict[str, float]) -> ChannelMap:
        """Build from the vehicle's parameters; ArduPlane defaults for those not read."""
        rc_channel, rc_range, servo_index, servo_range = {}, {}, {}, {}
        functions = {int(params.get(f"SERVO{n}_FUNCTION", 0)): n for n in range(8, 0, -1)}
        for i, surface in enumerate(SURFACES):
            ch = int(params.get(RCMAP[surface], ARDUPILOT_DEFAULTS[RCMAP[surface]]))
            if not 1 <= ch <= 8:
                raise ValueError(f"{RCMAP[surface]} = {ch}: the companion overrides channels 1-8")
            rc_channel[surface] = ch
            rc_range[surface] = _range(params, f"RC{ch}")
            n = functions.get(SERVO_FUNCTION[surface], i + 1)  # ArduPlane default order
            servo_index[surface] = n
            servo_range[surface] = _range(params, f"SERVO{n}")
        return cls(rc_channel, rc_range, servo_index, servo_range)

    def override_channels(self, command: dict[str, float] | None) -> list[int]:
        """PWM for RC_CHANNELS_OVERRIDE channels 1-8: our surfaces set, others left (65535);
        ``None`` releases every channel (0)."""
        if command is None:
            return [0] * 8
        channels = [65535] * 8
        for surface, value in command.items():
            r = self.rc_range[surface]
            pwm = r.range_to_pwm(value) if surface == "throttle" else r.angle_to_pwm(value)
            channels[self.rc_channel[surface] - 1] = pwm
        return channels

    def applied(self, servo_pwm: list[int]) -> Mapping[str, float]:
        """The normalized input the autopilot drove the servos with (SERVO_OUTPUT_RAW), read
        only: the same mapping again while the PWM is the same (a frame asks several times)."""
        memo = self._applied
        if memo[0] == servo_pwm:
            return memo[1]
        out = {}
        for surface in SURFACES:
            pwm = servo_pwm[self.servo_index[surface] - 1]
            r = self.servo_range[surface]
            if pwm <= 0:
                out[surface] = math.nan  # servo not reported: not a number to fly on
            elif surface == "throttle":
                out[surface] = r.pwm_to_range(pwm)
            else:
                out[surface] = r.pwm_to_angle(pwm)
        memo[0], memo[1] = list(servo_pwm), MappingProxyType(out)
        return memo[1]


@dataclass(frozen=True)
class SurfaceLimit:
    """Absolute normalized limits and a rate limit (normalized units per second; 0: none)."""

    minimum: float
    maximum: float
    rate_per_s: float = 0.0

    def __post_init__(self) -> None:
        if not (self.minimum < self.maximum) or not self.rate_per_s >= 0:
            raise ValueError(f"surface limit needs min < max and rate >= 0, got {self}")


class SurfaceLimiter:
    """Saturation and rate limit per surface; remembers what it last commanded."""

    def __init__(self, limits: dict[str, SurfaceLimit]) -> None:
        self.limits = limits
        self.last: dict[str, float] = {}

    def reset(self, values: dict[str, float]) -> None:
        self.last = dict(values)

    def apply(self, command: dict[str, float], dt: float) -> tuple[dict[str, float], bool]:
        """Limited command, and whether any surface was limited (for anti-windup)."""
        out, limited = {}, False
        for surface, value in command.items():
            lim = self.limits[surface]
            v = float(np.clip(value, lim.minimum, lim.maximum))
            if surface in self.last and lim.rate_per_s > 0:
                step = lim.rate_per_s * dt
                v = float(np.clip(v, self.last[surface] - step, self.last[surface] + step))
            limited |= abs(v - value) > 1e-12
            out[surface] = v
        self.last = dict(out)
        return out, limited
