"""Frame clocks of the fake vehicle: real time, real time x N, and lockstep.

The sim always advances in whole control frames (``1/rate_hz`` of sim time, several plant
integration steps each); inputs are applied at frame boundaries only. The clock decides only
*when, in wall time,* the next frame starts, so the same inputs give the same flight in every
mode:

- ``RealTimeClock(rate_hz, speedup=1)``: frame ``k`` starts at wall time ``t0 + k / (rate_hz *
  speedup)``; while waiting the link is serviced. A frame that starts more than one period late
  is counted in ``overruns`` (a missed frame); after a long stall the schedule is re-anchored
  instead of bursting to catch up.
- ``LockstepClock(rate_hz, timeout_s)``: the next frame starts as soon as the companion has
  answered the last published frame (an accepted RC_CHANNELS_OVERRIDE after it), or after
  ``timeout_s`` of wall time. After ``absent_after`` timeouts in a row the companion is deemed
  absent and the sim free-runs (no waiting) until an answer arrives again, so a missing
  companion never hangs it nor slows it to one frame per timeout.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Protocol

Poll = Callable[[float], None]
"""Service the link for up to ``timeout_s`` seconds of wall time (returns early on traffic)."""
Answered = Callable[[], bool]
"""True when the companion has answered the last published frame."""


class FrameClock(Protocol):
    """When the next frame starts, in wall time."""

    rate_hz: float

    def start(self) -> None:
        """Anchor the schedule at the first frame."""

    def wait_frame(self, poll: Poll, answered: Answered) -> None:
        """Block (servicing the link) until the next frame may start."""


class RealTimeClock:
    """Frames paced by the wall clock, ``speedup`` times faster than real time."""

    def __init__(self, rate_hz: float, speedup: float = 1.0, *, reanchor_after: int = 10) -> None:
        if not (rate_hz > 0 and speedup > 0):
            raise ValueError(f"rate_hz and speedup must be > 0, got {rate_hz}, {speedup}")
        self.rate_hz = float(rate_hz)
        self.speedup = float(speedup)
        self.period_s = 1.0 / (self.rate_hz * self.speedup)
        self.reanchor_after = reanchor_after
        self.overruns = 0
        self.frames = 0
        self._t0 = 0.0
        self._k = 0

    def start(self) -> None:
        self._t0 = time.monotonic()
        self._k = 0

    def wait_frame(self, poll: Poll, answered: Answered) -> None:
        self._k += 1
        self.frames += 1
        deadline = self._t0 + self._k * self.period_s
        now = time.monotonic()
        if now > deadline + self.period_s:
            self.overruns += 1
            if now > deadline + self.reanchor_after * self.period_s:
                self._t0 = now - self._k * self.period_s
                deadline = now
        poll(0.0)
        while True:
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                return
            poll(remaining)


class LockstepClock:
    """Frames paced by the companion's answers, with a timeout."""

    def __init__(self, rate_hz: float, timeout_s: float = 0.25, *, absent_after: int = 3) -> None:
        if not (rate_hz > 0 and timeout_s > 0):
            raise ValueError(f"rate_hz and timeout_s must be > 0, got {rate_hz}, {timeout_s}")
        self.rate_hz = float(rate_hz)
        self.timeout_s = float(timeout_s)
        self.absent_after = absent_after
        self.timeouts = 0
        self.frames = 0
        self.overruns = 0
        self._missed_in_row = 0

    @property
    def companion_present(self) -> bool:
        return self._missed_in_row < self.absent_after

    def start(self) -> None:
        self._missed_in_row = 0

    def wait_frame(self, poll: Poll, answered: Answered) -> None:
        self.frames += 1
        poll(0.0)
        if answered():
            self._missed_in_row = 0
            return
        if not self.companion_present:
            return
        deadline = time.monotonic() + self.timeout_s
        while not answered():
            remaining = deadline - time.monotonic()
            if remaining <= 0.0:
                self.timeouts += 1
                self._missed_in_row += 1
                return
            poll(min(remaining, 0.05))
        self._missed_in_row = 0


def parse_clock(spec: str, rate_hz: float, *, lockstep_timeout_s: float = 0.25) -> FrameClock:
    """``realtime``, ``lockstep`` or ``speedup=N`` -> a clock; ValueError names what is wrong."""
    spec = spec.strip().lower()
    if spec == "realtime":
        return RealTimeClock(rate_hz)
    if spec == "lockstep":
        return LockstepClock(rate_hz, lockstep_timeout_s)
    if spec.startswith("speedup="):
        try:
            factor = float(spec.split("=", 1)[1])
        except ValueError:
            factor = float("nan")
        if not (factor > 0 and factor < 1e6):
            raise ValueError(f"--clock speedup=N needs a number N > 0, got {spec!r}")
        return RealTimeClock(rate_hz, factor)
    raise ValueError(f"--clock must be realtime, lockstep or speedup=N, got {spec!r}")
