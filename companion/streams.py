"""Stream rates as a contract (issue 12 item 1): the rate the design needs for each stream,
measured on the vehicle's clock.

A stream's rate is ``(N - 1) / (t_newest - t_oldest)`` over its ``N`` newest arrivals, each
stamped with the vehicle time in force when it came (``VehicleState.received_vehicle_ms``);
unknown (never below) until ``N`` arrivals span some time. A stream that stops is not a rate
question but a staleness one (``companion.supervisor``). Below ``MIN_FRACTION`` of the design
rate, the loop asks for the stream again at once (SET_MESSAGE_INTERVAL); not back within
``RECOVER_S`` of vehicle time, it hands back naming the stream and its rate, and it does not
engage while a measured rate is below.
"""

from __future__ import annotations

from collections import deque

N_ARRIVALS = 10
MIN_FRACTION = 0.9
RECOVER_S = 0.5


class StreamRates:
    """Arrival times per stream and the re-requests made for those below their rate."""

    def __init__(self, needed_hz: dict[str, float]) -> None:
        self.needed_hz = dict(needed_hz)
        self._arrivals = {name: deque(maxlen=N_ARRIVALS) for name in needed_hz}
        self.asked_at: dict[str, float] = {}  # stream -> vehicle time it was asked again

    def arrived(self, name: str, t_s: float) -> None:
        if name in self._arrivals:
            self._arrivals[name].append(t_s)

    def rate(self, name: str) -> float | None:
        """Measured rate in Hz, or None while unknown."""
        a = self._arrivals[name]
        if len(a) < N_ARRIVALS or a[-1] <= a[0]:
            return None
        return (len(a) - 1) / (a[-1] - a[0])

    def below(self) -> dict[str, float]:
        """Streams measured below ``MIN_FRACTION`` of their design rate, with their rate."""
        out = {}
        for name, hz in self.needed_hz.items():
            r = self.rate(name)
            if r is not None and r < MIN_FRACTION * hz:
                out[name] = r
        return out

    def check(self, t_s: float) -> tuple[list[str], str | None]:
        """At vehicle time ``t_s``: the streams to ask for again now, and the reason to hand
        back (a stream asked for more than ``RECOVER_S`` ago and still below), if any."""
        low = self.below()
        for name in list(self.asked_at):
            if name not in low:
                del self.asked_at[name]
        ask = [name for name in low if name not in self.asked_at]
        for name in ask:
            self.asked_at[name] = t_s
        for name, t_asked in self.asked_at.items():
            if t_s - t_asked > RECOVER_S:
                return ask, (f"{name} at {low[name]:.1f} Hz, below the design's "
                             f"{self.needed_hz[name]:.0f} Hz after asking again (another GCS "
                             "or a router setting stream rates?)")
        return ask, None

    def reset(self) -> None:
        """Forget every arrival (after a vehicle restart)."""
        for a in self._arrivals.values():
            a.clear()
        self.asked_at.clear()
