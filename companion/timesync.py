"""The companion's clock against the vehicle's, from MAVLink TIMESYNC round trips (issue 12
item 2: the link part of the loop delay needs our sending times on the vehicle's clock).

A request is TIMESYNC(tc1 = 0, ts1 = our clock in ns), sent every ``REQUEST_EVERY_S`` of vehicle
time (2 Hz: 2 x 28 bytes/s each way, counted in the link budget, ``companion.streams``). ArduPilot
(``GCS_MAVLINK::handle_timesync``) and PX4 (``MavlinkTimesync``) both answer at once on the
link it came on with tc1 = their clock at the request's receipt (ArduPilot: ``micros64()``,
the clock of ATTITUDE.time_boot_ms; PX4: ``hrt_absolute_time()``), in ns, and ts1 echoed. An
answer whose ts1 we did not send (another ground station's, forwarded by a router) is ignored.

A round trip sent at s and answered at r (our clock) gives the offset sample
``o = (s + r) / 2 - tc1`` (our clock minus the vehicle's: vehicle time = ours - o) and
``rtt = r - s``. With one-way latencies u (up) and d (down) the sample is the true offset plus
``(d - u) / 2``: a symmetric link gives it unbiased; an asymmetric one leaves half the
difference, and a sending time mapped with it is then ``(u - d) / 2`` late, the link part that
much short (an uplink 10 ms slower than the downlink: 5 ms short).

Free-running clocks (real time, a real aircraft, ArduPilot SITL at ``--speedup N``, a lockstep
simulator flown by a companion not told so): the clocks need not run at one rate (a crystal
50-100 ppm off; SITL N times faster; a lockstep simulator as fast as we answer, and unevenly:
5-15x on this machine), so the vehicle's seconds per second of ours, ``rate``, is fitted:
the slope of the least-squares line through the midpoints ``((s + r) / 2, tc1)`` of the least
queued round trips, the fastest ``FASTEST_FRACTION`` of the last ``KEEP`` (at least
``MIN_ROUND_TRIPS``; ``KEEP`` requests are 30 s of vehicle time). A line through the whole
window would be off by seconds at its end on an uneven clock, so a time is mapped from the
newest vehicle frame we heard (``heard``: its stamp v_a, its receipt t_a):
``vehicle_s(t) = v_a + downlink + rate * (t - t_a)``, extrapolating over the frame's compute
time only (a rate 30 % off costs 0.3 ms of every ms there). ``downlink_s`` (vehicle s) is that
frame's latency on average: each round trip gives ``tc1 - v_a - rate * ((s + r) / 2 - t_a)``
for the frame heard when it was sent, the trimmed mean (less the highest and lowest tenth) of
the last ``KEEP``. A rate outside ``RATE_RANGE`` (0.1..100: SITL's speed-ups and slow-downs
with a factor 10 to spare either way; a real clock is within 1e-4 of 1) is no clock we can fly
on: ``refusal`` says so and ``vehicle_s`` gives None. On the lockstep simulator the vehicle is
held at v_a while we compute, its downlink 0; the round trips' midpoints lie a little after
t_a, so ``downlink_s`` reads ``-rate`` times that, and a send just after a request maps to v_a
within ``rate`` times the time between them (tested in closed loop:
``tests/companion/test_clock_rate_flight.py``).

Lockstep (``lockstep``): our clock is the vehicle's as we last heard it (the newest frame's
stamp), the rate 1 by construction, and the vehicle, held until we answer, is ahead of it by
that frame's downlink latency, which varies frame to frame: the offset every send needs is
that latency, and a mean link part needs its mean, so every round trip of the last ``KEEP``
counts (the mean of ``(s + r) / 2 - tc1`` less the highest and lowest tenth). The vehicle's clock
stands still between frames there; a request is answered with the time of the frame it was
handled in, the frame the override sent with it goes into force in.

Fallback: until ``MIN_ROUND_TRIPS`` answers came (a vehicle that answers no TIMESYNC: older
firmware, or a router that drops it), ``ready`` is false and the caller keeps its own
(``companion.loop_delay``: the receipts of ATTITUDE).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Iterable

REQUEST_EVERY_S = 0.5
KEEP = 60
MIN_ROUND_TRIPS = 3
FASTEST_FRACTION = 0.25
OUTSTANDING = 8
"""Requests remembered while unanswered (the oldest is forgotten: lost on the way)."""
RATE_RANGE = (0.1, 100.0)
"""The vehicle's clock rate against ours that is flown on (module docstring)."""


class ClockSync:
    """Frames heard (``heard``), requests out (``request_due``/``sent``), answers in
    (``answered``), ``vehicle_s`` out."""

    def __init__(self, lockstep: bool = False) -> None:
        self.lockstep = lockstep
        self.reset()

    def reset(self) -> None:
        """Forget every round trip (the vehicle restarted: a new clock)."""
        # requests unanswered: (ts1, the frame heard when it was sent)
        self._outstanding: deque[tuple[int, tuple[float, float] | None]] = \
            deque(maxlen=OUTSTANDING)
        # (rtt, mid, tc1, the frame heard at the send): s of ours but tc1
        self._trips: deque[tuple[float, float, float, tuple[float, float] | None]] = \
            deque(maxlen=KEEP)
        self._next_request_s = -1.0
        self._offset: float | None = None  # lockstep: our clock minus the vehicle's
        self._heard: tuple[float, float] | None = None  # (t_a ours, v_a vehicle)
        self.rate = 1.0
        """The vehicle's seconds per second of ours (1 in lockstep and until fitted)."""
        self.downlink_s: float | None = None
        """Free-running: the newest frame's mean latency, vehicle s (module docstring)."""
        self.refusal: str | None = None
        """Why the round trips give no usable clock (a rate outside ``RATE_RANGE``), or None."""
        self.answers = 0

    @property
    def ready(self) -> bool:
        """The clocks are aligned by round trips (enough answers, a rate in ``RATE_RANGE``)."""
        if self.lockstep:
            return self._offset is not None
        return self.downlink_s is not None and self._heard is not None and self.refusal is None

    def heard(self, v_s: float, t_rx: float) -> None:
        """A vehicle frame stamped ``v_s`` (vehicle s) came in at ``t_rx`` (ours)."""
        self._heard = (t_rx, v_s)

    def vehicle_s(self, t: float) -> float | None:
        """Our clock's ``t`` on the vehicle's clock (None unless ``ready``)."""
        if not self.ready:
            return None
        if self.lockstep:
            return t - self._offset
        t_a, v_a = self._heard
        return v_a + self.downlink_s + self.rate * (t - t_a)

    def request_due(self, vehicle_s: float) -> bool:
        """Whether a request is due at this frame's vehicle time (every ``REQUEST_EVERY_S``)."""
        if vehicle_s < self._next_request_s - 2 * REQUEST_EVERY_S:
            self._next_request_s = -1.0  # the vehicle's clock went back
        if vehicle_s < self._next_request_s:
            return False
        self._next_request_s = vehicle_s + REQUEST_EVERY_S
        return True

    def sent(self, t_s: float) -> int:
        """A request leaves at ``t_s`` (our clock); its ts1 (ns)."""
        ts1 = int(round(t_s * 1e9))
        self._outstanding.append((ts1, self._heard))
        return ts1

    def answered(self, tc1_ns: int, ts1_ns: int, t_rx: float) -> None:
        """A TIMESYNC answer (tc1 != 0) received at ``t_rx`` (our clock)."""
        request = next((r for r in self._outstanding if r[0] == ts1_ns), None)
        if tc1_ns == 0 or request is None:
            return
        self._outstanding.remove(request)
        s = ts1_ns / 1e9
        if t_rx < s:
            return
        self._trips.append((t_rx - s, 0.5 * (s + t_rx), tc1_ns / 1e9, request[1]))
        self.answers += 1
        if len(self._trips) >= MIN_ROUND_TRIPS:
            if self.lockstep:
                self._offset = trimmed_mean([mid - v for _, mid, v, _ in self._trips])
            else:
                self._fit()

    def _fit(self) -> None:
        """The rate and the newest frame's latency (module docstring)."""
        trips = sorted(self._trips, key=lambda trip: trip[0])
        fastest = trips[:max(MIN_ROUND_TRIPS, int(len(trips) * FASTEST_FRACTION))]
        n = len(fastest)
        t0 = sum(trip[1] for trip in fastest) / n
        v0 = sum(trip[2] for trip in fastest) / n
        stt = sum((trip[1] - t0) ** 2 for trip in fastest)
        if stt <= 0.0:
            return  # every midpoint at one time: no line yet
        rate = sum((mid - t0) * (v - v0) for _, mid, v, _ in fastest) / stt
        lo, hi = RATE_RANGE
        self.refusal = None if lo <= rate <= hi else (
            f"the vehicle's clock runs {rate:.3g}x ours, outside {lo:g}..{hi:g}x: "
            "no loop delay can be measured")
        self.rate = rate
        latencies = [v - heard[1] - rate * (mid - heard[0])
                     for _, mid, v, heard in self._trips if heard is not None]
        if latencies:
            self.downlink_s = trimmed_mean(latencies)


def trimmed_mean(values: Iterable[float]) -> float:
    """The mean less the highest and lowest tenth."""
    ordered = sorted(values)
    cut = len(ordered) // 10
    central = ordered[cut:len(ordered) - cut]
    return sum(central) / len(central)
