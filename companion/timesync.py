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

Free-running clocks (real time, a real aircraft): the offset is a constant; queuing only adds
latency, so the least-queued round trips, the fastest ``FASTEST_FRACTION`` of the last
``KEEP``, give it with the least asymmetry: their mean. Lockstep (``lockstep``): our clock is
the vehicle's as we last heard it (the newest frame's stamp) and the vehicle, held until we
answer, is ahead of it by that frame's downlink latency, which varies frame to frame: the
offset every send needs is that latency, and a mean link part needs its mean, so every round
trip of the last ``KEEP`` counts (the mean less the highest and lowest tenth). The vehicle's
clock stands still between frames there; a request is answered with the time of the frame it
was handled in, the frame the override sent with it goes into force in.

Fallback: until ``MIN_ROUND_TRIPS`` answers came (a vehicle that answers no TIMESYNC: older
firmware, or a router that drops it), ``offset_s`` is None and the caller keeps its own
(``companion.loop_delay``: the min-filtered receipt offset of ATTITUDE).
"""

from __future__ import annotations

from collections import deque

REQUEST_EVERY_S = 0.5
KEEP = 60
MIN_ROUND_TRIPS = 3
FASTEST_FRACTION = 0.25
OUTSTANDING = 8
"""Requests remembered while unanswered (the oldest is forgotten: lost on the way)."""


class ClockSync:
    """Requests out (``request_due``/``sent``), answers in (``answered``), ``offset_s`` out."""

    def __init__(self, lockstep: bool = False) -> None:
        self.lockstep = lockstep
        self.reset()

    def reset(self) -> None:
        """Forget every round trip (the vehicle restarted: a new clock)."""
        self._outstanding: deque[int] = deque(maxlen=OUTSTANDING)
        self._trips: deque[tuple[float, float]] = deque(maxlen=KEEP)  # (rtt, offset)
        self._next_request_s = -1.0
        self.offset_s: float | None = None
        self.answers = 0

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
        self._outstanding.append(ts1)
        return ts1

    def answered(self, tc1_ns: int, ts1_ns: int, t_rx: float) -> None:
        """A TIMESYNC answer (tc1 != 0) received at ``t_rx`` (our clock)."""
        if tc1_ns == 0 or ts1_ns not in self._outstanding:
            return
        self._outstanding.remove(ts1_ns)
        s = ts1_ns / 1e9
        if t_rx < s:
            return
        self._trips.append((t_rx - s, 0.5 * (s + t_rx) - tc1_ns / 1e9))
        self.answers += 1
        if len(self._trips) >= MIN_ROUND_TRIPS:
            self.offset_s = self._offset()

    def _offset(self) -> float:
        trips = sorted(self._trips)
        if self.lockstep:
            offsets = sorted(o for _, o in trips)
            cut = len(offsets) // 10
            offsets = offsets[cut:len(offsets) - cut]
        else:
            offsets = [o for _, o in trips[:max(1, int(len(trips) * FASTEST_FRACTION))]]
        return sum(offsets) / len(offsets)
