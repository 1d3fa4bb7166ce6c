"""RC inputs and servo outputs with ArduPilot's PWM scaling and override semantics.

PWM conventions (ArduPilot, RCn_REVERSED = 0): RC1 (roll) above trim = roll right, RC2 (pitch)
above trim = nose up (FBWA: ``nav_pitch_cd = norm_input * LIM_PITCH_MAX``), RC3 throttle
min..max = 0..1, RC4 (yaw) above trim = nose right. ``norm = (pwm - trim)/(max - trim)`` above
trim, ``(pwm - trim)/(trim - min)`` below, times -1 if reversed, clipped to [-1, 1]; throttle
``(pwm - min)/(max - min)``. These match the ``Controls`` signs one to one. SERVO_OUTPUT_RAW maps
the applied ``Controls`` back through SERVO1..4 (aileron, elevator, throttle, rudder) the same way.

RC_CHANNELS_OVERRIDE (``GCS_MAVLINK::handle_rc_channels_override``, ``RC_Channel::has_override``):
channels 1-8: 0 releases, 65535 leaves unchanged, any other value overrides; 9-18: 0 and 65535
ignored, 65534 releases. Each channel's override lapses RC_OVERRIDE_TIME seconds (sim time) after
it was last set; RC_OVERRIDE_TIME = 0 disables overrides, < 0 never expires.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

UINT16_MAX = 65535


@dataclass
class RcRange:
    """RCn_MIN/TRIM/MAX/REVERSED (or SERVOn_*) of one channel."""

    minimum: float = 1100.0
    trim: float = 1500.0
    maximum: float = 1900.0
    reversed: bool = False


def pwm_to_angle(pwm: float, r: RcRange) -> float:
    """ArduPilot ``RC_Channel::norm_input`` for an angle channel: [-1, 1], reversal applied."""
    sign = -1.0 if r.reversed else 1.0
    if pwm < r.trim:
        span = r.trim - r.minimum
        v = 0.0 if span <= 0 else sign * (pwm - r.trim) / span
    else:
        span = r.maximum - r.trim
        v = 0.0 if span <= 0 else sign * (pwm - r.trim) / span
    return max(-1.0, min(1.0, v))


def pwm_to_range(pwm: float, r: RcRange) -> float:
    """A range channel (throttle): ``(pwm - min) / (max - min)`` in [0, 1], reversal applied."""
    span = r.maximum - r.minimum
    if span <= 0:
        return 0.0
    v = (pwm - r.minimum) / span
    if r.reversed:
        v = 1.0 - v
    return max(0.0, min(1.0, v))


def angle_to_pwm(v: float, r: RcRange) -> int:
    """Inverse of ``pwm_to_angle`` (SRV_Channel output scaling)."""
    v = max(-1.0, min(1.0, -v if r.reversed else v))
    pwm = r.trim + v * ((r.maximum - r.trim) if v >= 0 else (r.trim - r.minimum))
    return int(round(pwm))


def range_to_pwm(v: float, r: RcRange) -> int:
    """Inverse of ``pwm_to_range``."""
    v = max(0.0, min(1.0, v))
    if r.reversed:
        v = 1.0 - v
    return int(round(r.minimum + v * (r.maximum - r.minimum)))


class RcOverrides:
    """RC_CHANNELS_OVERRIDE state with ArduPilot semantics, timed in sim seconds."""

    def __init__(self, n: int = 18) -> None:
        self.value = [0] * n
        self.time_s = [-math.inf] * n

    def apply(self, raw: Sequence[int], t_s: float) -> None:
        """Apply one message's chan1..18 values received at sim time ``t_s``."""
        for i, v in enumerate(raw[: len(self.value)]):
            if i < 8:
                if v == UINT16_MAX:
                    continue
                self.value[i] = v  # 0 releases
            else:
                if v in (0, UINT16_MAX):
                    continue
                self.value[i] = 0 if v == UINT16_MAX - 1 else v
            self.time_s[i] = t_s

    def all_active(self, t_s: float, timeout_s: float) -> list[int]:
        """The PWM override in force at ``t_s`` on every channel, 0 where none (``active``)."""
        if timeout_s == 0:
            return [0] * len(self.value)
        if timeout_s < 0:
            return list(self.value)
        return [v if t_s - t < timeout_s else 0 for v, t in zip(self.value, self.time_s,
                                                                 strict=True)]

    def active(self, ch: int, t_s: float, timeout_s: float) -> int | None:
        """PWM override of channel ``ch`` (1-based) in force at ``t_s``, or None."""
        i = ch - 1
        if not 0 <= i < len(self.value) or self.value[i] == 0:
            return None
        if timeout_s == 0:
            return None
        if timeout_s < 0 or t_s - self.time_s[i] < timeout_s:
            return self.value[i]
        return None
