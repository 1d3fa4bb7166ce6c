"""Link impairments of the fake vehicle: latency, jitter, loss and a UART's capacity, per direction,
and an emulated ground station contending for the stream rates.

Parameters (settable by PARAM_SET and as ``[[fault]]`` entries of a scenario), each applied to each
direction on its own (vehicle -> companion and companion -> vehicle, as on a full-duplex radio):

- ``SIM_LINK_LAT_MS``: mean one-way latency, ms; ``SIM_LINK_JIT_MS``: jitter, the latency drawn
  uniformly in mean +- jitter (never below 0); ``SIM_LINK_REORDER`` 1 lets a datagram overtake an
  earlier one, 0 (default) keeps their order.
- ``SIM_LINK_LOSS``: probability that a datagram is dropped (0..1).
- ``SIM_LINK_BAUD``: the UART's capacity, bits/s at 10 bits per byte (8N1); datagrams queue
  behind each other and are dropped when more than ``UART_BUFFER_BYTES`` wait; 0 = unlimited.
- ``SIM_GCS_STRMRATE`` (the issue's SIM_GCS_STREAMRATE, cut to MAVLink's 16-character
  parameter names): a ground station (as MAVProxy's default) that sends REQUEST_DATA_STREAM
  for all streams at this rate, Hz, on every link when set and every 15 s after; 0 = none.

Time is the vehicle's (sim) clock and datagrams are served at the frame boundary nearest their due
time (the vehicle acts and publishes only there), so real time and lockstep give the same flight.
Each datagram's draws (loss, jitter) are keyed, not taken in turn from one generator: a
counter-based hash (splitmix64) of the run's seed, the link and direction, the sim time the
datagram entered, its message id and its number among the datagrams of that id that entered at
that time (``KeyedDraws``; about 1.5 us a datagram). A datagram whose count or moment depends on
wall time (a frame re-sent while the vehicle holds, a parameter read retried on the companion's
wall clock) then changes no other datagram's draws; only by waiting in line before another (no
reordering, a UART's queue) can it delay the next ones, as on a real link. The companion's
HEARTBEAT (timed by its wall clock, of no use to the flight) bypasses the uplink impairments, so
that on a UART it cannot delay the frames' traffic. What is due at one frame boundary leaves as
one datagram per destination (``mavlink_wire.Link.flush``), so that the companion reads frames the
jitter bunched together, as it would from a byte-stream link, whatever the wall timing of its
reads: it answers the newest, the lockstep vehicle waits for that answer, and an impaired
lockstep flight repeats exactly.
"""

from __future__ import annotations

import hashlib
from collections import deque
from dataclasses import dataclass

from plant_bridge.aircraft import FaultSpec

LINK_PARAMS: dict[str, FaultSpec] = {s.name: s for s in (
    FaultSpec("SIM_LINK_LAT_MS", 0.0, 0.0, 5000.0, "mean one-way link latency, ms"),
    FaultSpec("SIM_LINK_JIT_MS", 0.0, 0.0, 5000.0, "link latency jitter (uniform +-), ms"),
    FaultSpec("SIM_LINK_LOSS", 0.0, 0.0, 1.0, "link datagram loss probability"),
    FaultSpec("SIM_LINK_BAUD", 0.0, 0.0, 1.0e7, "link UART capacity, bit/s (0 unlimited)"),
    FaultSpec("SIM_LINK_REORDER", 0.0, 0.0, 1.0, "1: jitter may reorder datagrams"),
    FaultSpec("SIM_GCS_STRMRATE", 0.0, 0.0, 50.0, "emulated GCS stream rate, Hz (0 none)"),
)}
UART_BUFFER_BYTES = 4096
"""Bytes a UART queues before it drops datagrams."""
GCS_REQUEST_PERIOD_S = 15.0
"""MAVProxy re-sends its REQUEST_DATA_STREAM every 15 s."""


@dataclass
class Impairment:
    """The settings both directions of every link share."""

    latency_s: float = 0.0
    jitter_s: float = 0.0
    loss: float = 0.0
    baud: float = 0.0
    reorder: bool = False

    @property
    def active(self) -> bool:
        return bool(self.latency_s or self.jitter_s or self.loss or self.baud)

    def set(self, name: str, value: float) -> None:
        """Apply parameter ``name`` (one of ``LINK_PARAMS`` but SIM_GCS_STRMRATE)."""
        if name == "SIM_LINK_LAT_MS":
            self.latency_s = value / 1000.0
        elif name == "SIM_LINK_JIT_MS":
            self.jitter_s = value / 1000.0
        elif name == "SIM_LINK_LOSS":
            self.loss = value
        elif name == "SIM_LINK_BAUD":
            self.baud = value
        elif name == "SIM_LINK_REORDER":
            self.reorder = value >= 0.5
        else:
            raise ValueError(f"{name} is not a link impairment")


_MASK64 = (1 << 64) - 1
_GOLDEN64 = 0x9E3779B97F4A7C15
_UNIT = 2.0 ** -53


def _mix64(x: int) -> int:
    """splitmix64's finalizer: a 64-bit integer to a well-mixed 64-bit integer."""
    x = ((x ^ (x >> 30)) * 0xBF58476D1CE4E5B9) & _MASK64
    x = ((x ^ (x >> 27)) * 0x94D049BB133111EB) & _MASK64
    return x ^ (x >> 31)


class KeyedDraws:
    """Two uniforms in [0, 1) per datagram, a function of (``seed``, the sim time it entered,
    its message id, its number among those of that id that entered at that time) only; the
    datagrams enter in the order of sim time (the vehicle's clock only goes on)."""

    def __init__(self, seed: str) -> None:
        self._base = int.from_bytes(hashlib.blake2b(seed.encode(), digest_size=8).digest(),
                                    "little")
        self._t_us: int | None = None
        self._at_t = 0  # the key's hash so far: seed and time
        self._count: dict[int, int] = {}

    def draw(self, t_s: float, msgid: int) -> tuple[float, float]:
        """(u_loss, u_jitter) of the next datagram of ``msgid`` entering at sim time ``t_s``."""
        t_us = round(t_s * 1e6)
        if t_us != self._t_us:
            self._t_us, self._count = t_us, {}
            self._at_t = _mix64((self._base + t_us * _GOLDEN64) & _MASK64)
        n = self._count.get(msgid, 0)
        self._count[msgid] = n + 1
        h = _mix64(self._at_t ^ ((msgid << 32 | n) * _GOLDEN64 & _MASK64))
        return (h >> 11) * _UNIT, (_mix64(h ^ _GOLDEN64) >> 11) * _UNIT


class ImpairedDirection:
    """One direction of one link: what enters at sim time t leaves at its due time, or never."""

    def __init__(self, settings: Impairment, seed: str) -> None:
        self.settings = settings
        self.draws = KeyedDraws(seed)
        self._queue: deque[tuple[float, int, object]] = deque()
        self._uart_free_s = 0.0
        self._last_due_s = 0.0
        self._n = 0
        self.lost = 0
        self.overflowed = 0

    def submit(self, t_s: float, size: int, msgid: int, item: object) -> None:
        """``item``, a message ``msgid`` of ``size`` bytes, enters at sim time ``t_s`` (dropped,
        or queued)."""
        s = self.settings
        u_loss, u_jitter = self.draws.draw(t_s, msgid)
        if u_loss < s.loss:
            self.lost += 1
            return
        start = t_s
        if s.baud > 0:
            start = max(t_s, self._uart_free_s)
            if (start - t_s) * s.baud / 10.0 > UART_BUFFER_BYTES:
                self.overflowed += 1
                return
            self._uart_free_s = start + size * 10.0 / s.baud
            start = self._uart_free_s
        due = start + max(0.0, s.latency_s + s.jitter_s * (2.0 * u_jitter - 1.0))
        if not s.reorder:
            due = max(due, self._last_due_s)
        self._last_due_s = max(self._last_due_s, due)
        self._n += 1
        if s.reorder and self._queue and due < self._queue[-1][0]:
            items = sorted([*self._queue, (due, self._n, item)], key=lambda e: (e[0], e[1]))
            self._queue = deque(items)
        else:
            self._queue.append((due, self._n, item))

    def due(self, t_s: float) -> list[object]:
        """Every item due by ``t_s``, in order of due time."""
        out = []
        while self._queue and self._queue[0][0] <= t_s:
            out.append(self._queue.popleft()[2])
        return out
