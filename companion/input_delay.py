"""The companion's record of the applied input, delayed by the actuator transport delay.

The laws' filters (Eq 2.12) and the adaptive update need the input the plant actually received
over the last interval (``companion.control.law``). On a MAVLink link the companion learns it
from SERVO_OUTPUT_RAW, the servo *command*, before any actuator transport delay tau: fed that,
the filtered uncertainty Delta_f (Eq 2.14) is inconsistent with x_f by B (u_f(t) - u_f(t-tau))
and IR-MRAC, which trusts Delta_f most, loses the delay margin Table 3.1 credits it with
(INDEX.md: measured on the wing rock; on the c172p it becomes the least delay-tolerant law).
``InputDelayLine`` turns the reported commands back into what the plant saw, for a configured
tau (``[actuators] input_delay_s`` of the controller file) or, with "auto", for the tau the
loop identifies in flight (``companion.actuator_delay``, handed on by ``set_delay``).

Decision (fractional delays). Reported sample R_k (frame k) is the command held over
[t_{k-1}, t_k). Delayed by tau = (n + f) dt (n whole frames, 0 <= f < 1), the plant's input over
that interval is R_{k-n} for a fraction (1 - f) of it and R_{k-n-1} for the fraction f, so its
mean (what ``Law.step`` asks for) is ``(1 - f) R_{k-n} + f R_{k-n-1}``. For a whole number of
frames this is exactly the sample from n frames ago; for any other tau it is the exact interval
mean, where rounding to whole frames would be off by up to dt / 2 (0.05 s at 50 Hz is 2.5
frames: rounding gives 0.04 s). Fractions within 1e-9 of a whole frame count as whole, so that
tau = n dt returns the stored sample itself (bit for bit). Before enough history exists the
oldest sample stands in (at engagement: the input applied then, i.e. trim).

Measured (c172p on JSBSim, in process, ``mission.margin``'s flight and criterion, own bisection
to 6.25 ms; SIM_ACT_DELAY the plant's delay, ``input_delay_s`` set to it): IR-MRAC's delay
margin 0.044 s uncompensated, 0.150 s compensated (lockstep MAVLink flights: 0.16 s holds,
0.175 s does not); CMRAC 0.056 -> 0.100 s; MRAC 0.0875 s and the nominal law 0.144 s either
way (neither reads the applied input: Eq 2.10 has no filters). Rounding to whole frames
instead: 0.04 s of compensation against a 0.05 s delay leaves IR-MRAC at 2.7 deg bank RMS
before the default flight's fault, against 0.72 deg with 0.05 s.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

MAX_DELAY_S = 0.5
"""Largest delay the controller file accepts (well past every law's measured margin)."""
AUTO = "auto"
"""``[actuators] input_delay_s = "auto"``: the delay follows the loop's estimate."""
AUTO_PRIOR_S = 0.0
"""The delay an "auto" line applies until the estimate is ready: today's fixed default."""


def check_delay(delay_s: float | str, name: str = "input delay") -> float | str:
    """``delay_s`` if it is "auto" or a number of seconds in 0..MAX_DELAY_S, else ValueError
    (one line naming ``name``)."""
    if delay_s == AUTO:
        return AUTO
    if isinstance(delay_s, bool) or not isinstance(delay_s, int | float) or not (
            math.isfinite(delay_s) and 0.0 <= delay_s <= MAX_DELAY_S):
        raise ValueError(f'{name} must be "{AUTO}" or a number of seconds in 0..{MAX_DELAY_S}, '
                         f"got {delay_s!r}")
    return float(delay_s)


class InputDelayLine:
    """Vectors in, the same vectors ``delay_s`` later out (interval means, module docstring).

    ``delay_s = "auto"`` starts at ``AUTO_PRIOR_S`` and follows ``set_delay`` (the loop's
    estimate): its history reaches ``MAX_DELAY_S`` back, so that after a change the output is
    at once the interval mean at the new delay, from the samples recorded (no restart)."""

    def __init__(self, delay_s: float | str, rate_hz: float) -> None:
        delay_s = check_delay(delay_s)
        if not (math.isfinite(rate_hz) and rate_hz > 0.0):
            raise ValueError(f"rate_hz must be positive and finite, got {rate_hz}")
        self.rate_hz = rate_hz
        self.auto = delay_s == AUTO
        self._set(AUTO_PRIOR_S if self.auto else delay_s)
        reach = MAX_DELAY_S if self.auto else self.delay_s
        frames = math.floor(reach * rate_hz + 1e-9)
        self._history: deque[np.ndarray] = deque(maxlen=frames + 2)

    def _set(self, delay_s: float) -> None:
        frames = delay_s * self.rate_hz
        whole = round(frames)
        if abs(frames - whole) < 1e-9:
            self.frames, self.fraction = int(whole), 0.0
        else:
            self.frames, self.fraction = int(math.floor(frames)), frames - math.floor(frames)
        self.delay_s = delay_s

    def set_delay(self, delay_s: float) -> None:
        """Follow a new delay (an "auto" line only: a configured number is not overridden)."""
        if not self.auto:
            raise ValueError("the input delay is fixed by the controller file")
        self._set(float(check_delay(delay_s)))

    def push(self, sample: np.ndarray) -> np.ndarray:
        """Record this frame's reported input; the input the plant received over the frame."""
        self._history.append(np.asarray(sample, dtype=float))
        h = self._history
        newest = len(h) - 1
        recent = h[max(newest - self.frames, 0)]
        if not self.fraction:
            return recent
        older = h[max(newest - self.frames - 1, 0)]
        return (1.0 - self.fraction) * recent + self.fraction * older
