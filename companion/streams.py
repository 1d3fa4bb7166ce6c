"""The streams the loops need: asked for at connect (``read_vehicle``, with the parameters
that map the outputs), and their rates as a contract (issue 12 item 1): the rate the design
needs for each, measured on the vehicle's clock.

A stream's rate is ``(N - 1 + lost) / (t_newest - t_oldest)`` over its ``N`` newest arrivals,
each stamped with the vehicle time in force when it came (``VehicleState.received_vehicle_ms``);
unknown (never below) until ``N + 1`` arrivals span some time. ``lost`` counts the arrivals
the link lost, not the vehicle: of the arrivals the span misses, as many as the vehicle's
MAVLink sequence numbers skipped (``LinkLoss``) from the arrival before the oldest to the
newest (a lost ATTITUDE stamps the next messages one frame early, so the loss may show one
arrival before the span), and at most ``MAX_LOSS_FRACTION`` of the span's expected arrivals.
The rule: a link losing up to a quarter of a span's datagrams reads as "rate fine" (1 % loss
re-asked every ~4 s before); a cut at the source (a router's or a GCS's stream
request: the vehicle sends less, its sequence numbers do not skip) reads as the rate it is at
its first late arrival (a cut to 4 Hz: 0.24 s after it). A stream that stops is not a rate
question but a staleness one (``companion.supervisor``). Below ``MIN_FRACTION`` of the design
rate, the loop asks for the stream again at once (SET_MESSAGE_INTERVAL), and for every other
stream it asked for with it (a router cuts them all at once); not back within
``RECOVER_S`` of vehicle time, it hands back naming the stream and its rate, and it does not
engage while a measured rate is below.
"""

from __future__ import annotations

import math
from collections import deque

from .actuators import needed_params
from .link import Link, LinkError, mavlink
from .param_read import read_params
from .timesync import REQUEST_EVERY_S

STREAMS = ("ATTITUDE", "VFR_HUD", "AOA_SSA", "GLOBAL_POSITION_INT", "SERVO_OUTPUT_RAW")
RC_CHANNELS_HZ = 10.0
N_ARRIVALS = 10
MIN_FRACTION = 0.9
RECOVER_S = 0.5
MAX_LOSS_FRACTION = 0.25
MAX_SEQ_SKIP = 64
"""A larger skip of the sequence numbers is a restart or a reorder, not a loss."""


def read_vehicle(link: Link, rate_hz: float,
                 timeout_s: float) -> tuple[dict[str, float], list[tuple[str, int]]]:
    """Read SYSID_MYGCS, RC_OVERRIDE_TIME and the output mapping (RCMAP_*, RCn_*, SERVOn_*),
    ask for every stream at ``rate_hz`` (RC_CHANNELS at 10 Hz); returns the parameters and
    the warnings to say (text, severity): a SYSID_MYGCS not ours means ArduPilot would
    ignore every override."""
    params = read_params(link, ["SYSID_MYGCS", "RC_OVERRIDE_TIME", *needed_params()],
                         timeout_s=timeout_s)
    warnings = []
    mygcs = params.get("SYSID_MYGCS")
    if mygcs is None:
        warnings.append(("vehicle did not report SYSID_MYGCS: overrides may be ignored",
                         mavlink.MAV_SEVERITY_WARNING))
    elif int(mygcs) != link.sysid:
        warnings.append((f"SYSID_MYGCS={int(mygcs)} but companion sysid={link.sysid}: "
                         "ArduPilot will ignore our overrides", mavlink.MAV_SEVERITY_CRITICAL))
    for name in STREAMS:
        link.set_message_interval(getattr(mavlink, f"MAVLINK_MSG_ID_{name}"), rate_hz)
    link.set_message_interval(mavlink.MAVLINK_MSG_ID_RC_CHANNELS, RC_CHANNELS_HZ)
    return params, warnings


def frame_bytes(name: str, signed: bool) -> int:
    """A MAVLink 2 frame of message ``name`` at its full payload: 10 header, 2 CRC, 13 of a
    signature."""
    msg_id = getattr(mavlink, f"MAVLINK_MSG_ID_{name}")
    return 12 + mavlink.mavlink_map[msg_id].unpacker.size + (13 if signed else 0)


def link_budget(rate_hz: float, signed: bool) -> tuple[float, float]:
    """Bytes/s (vehicle -> companion requested, companion -> vehicle sent): the streams at
    ``rate_hz`` with RC_CHANNELS and the heartbeat; one override a frame and our heartbeat
    (the laws' internals never go to the vehicle: ``Link.internal``); TIMESYNC requests and
    their answers (``companion.timesync``)."""
    sync = frame_bytes("TIMESYNC", signed) / REQUEST_EVERY_S
    down = sum(frame_bytes(n, signed) * rate_hz for n in STREAMS) \
        + frame_bytes("RC_CHANNELS", signed) * RC_CHANNELS_HZ + frame_bytes("HEARTBEAT", signed) \
        + sync
    up = frame_bytes("RC_CHANNELS_OVERRIDE", signed) * rate_hz + frame_bytes("HEARTBEAT", signed) \
        + sync
    return down, up


def check_budget(down: float, up: float, baud: int | None) -> str:
    """The budget line to say; LinkError if either direction does not fit ``baud`` (8N1: a
    byte is 10 bits on the wire)."""
    text = f"link budget: {down:,.0f} B/s requested from the vehicle, {up:,.0f} B/s sent"
    if baud is None:
        return text
    capacity = baud / 10.0
    if max(down, up) > capacity:
        raise LinkError(f"{text}: a {baud} baud UART carries {capacity:,.0f} B/s each way: "
                        "it does not fit (lower the controller's rate_hz or use a faster link)")
    return f"{text}, of {capacity:,.0f} B/s each way at {baud} baud"


class LinkLoss:
    """Datagrams of the vehicle the link lost, from its MAVLink sequence numbers (one counter
    for every message it sends on this link): ``lost`` is the running total of skipped
    numbers; a skip beyond ``MAX_SEQ_SKIP`` (a restart, a reorder) counts none."""

    def __init__(self) -> None:
        self.lost = 0
        self._last: int | None = None

    def seen(self, seq: int) -> None:
        if self._last is not None:
            skipped = (seq - self._last - 1) % 256
            if skipped <= MAX_SEQ_SKIP:
                self.lost += skipped
        self._last = seq


class StreamRates:
    """Arrival times per stream and the re-requests made for those below their rate;
    ``also_hz``: streams not measured but asked for again with the others at a cut (the ones
    ``read_vehicle`` asked for beside the contract's)."""

    def __init__(self, needed_hz: dict[str, float],
                 also_hz: dict[str, float] | None = None) -> None:
        self.needed_hz = dict(needed_hz)
        self.asked_hz = {**self.needed_hz, **(also_hz or {})}
        self._arrivals: dict[str, deque[tuple[float, int]]] = {
            name: deque(maxlen=N_ARRIVALS + 1) for name in needed_hz}
        self.asked_at: dict[str, float] = {}  # stream -> vehicle time it was asked again
        self._asked_all_at = -math.inf

    def arrived(self, name: str, t_s: float, lost: int = 0) -> None:
        """``name`` arrived at vehicle time ``t_s``; ``lost``: ``LinkLoss.lost`` then."""
        if name in self._arrivals:
            self._arrivals[name].append((t_s, lost))

    def rate(self, name: str) -> float | None:
        """Measured rate in Hz (the link's losses credited, see the module), or None while
        unknown."""
        a = self._arrivals[name]
        if len(a) <= N_ARRIVALS or a[-1][0] <= a[1][0]:
            return None
        span = a[-1][0] - a[1][0]
        expected = round(span * self.needed_hz[name])
        missed = max(0, expected - (N_ARRIVALS - 1))
        credited = min(missed, a[-1][1] - a[0][1], int(MAX_LOSS_FRACTION * expected))
        return (N_ARRIVALS - 1 + credited) / span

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
        back (a stream asked for more than ``RECOVER_S`` ago and still below), if any.

        A stream newly below is asked for again, and with it every stream of ``asked_hz`` (at
        most once per ``RECOVER_S``): a router's or another GCS's stream request (MAVProxy's
        REQUEST_DATA_STREAM for all streams) cuts them all at once, and the others would show
        it only at their next arrival, which may come after their staleness limit."""
        low = self.below()
        for name in list(self.asked_at):
            if name not in low:
                del self.asked_at[name]
        ask = [name for name in low if name not in self.asked_at]
        for name in ask:
            self.asked_at[name] = t_s
        if ask and t_s - self._asked_all_at > RECOVER_S:
            self._asked_all_at = t_s
            ask = list(self.asked_hz)
        for name, t_asked in self.asked_at.items():
            if t_s - t_asked > RECOVER_S:
                return ask, (f"{name} at {low[name]:.1f} Hz, below the design's "
                             f"{self.needed_hz[name]:.0f} Hz after asking again (another GCS "
                             "or a router setting stream rates?)")
        return ask, None

    def enforce(self, link: Link, t_s: float, engaged: bool) -> tuple[list[str], str | None]:
        """Ask again at once for each stream below its rate (and the others with it, see
        ``check``: said once, for the stream that showed the cut); returns what to say and the
        reason not to fly (engaged: not back within ``RECOVER_S``; not engaged: any measured
        rate below)."""
        ask, failure = self.check(t_s)
        low = self.below()
        for name in ask:
            link.set_message_interval(getattr(mavlink, f"MAVLINK_MSG_ID_{name}"),
                                      self.asked_hz[name])
        said = []
        if ask and len(ask) == len(self.asked_hz):  # a new cut (the others, asked with it)
            fresh = [name for name in ask if self.asked_at.get(name) == t_s]
            hz = "/".join(sorted({f"{self.needed_hz[name]:.0f}" for name in fresh}))
            text = ", ".join(f"{name} at {low[name]:.1f} Hz" for name in fresh)
            said.append(f"{text}: asked again for {hz} Hz"
                        + (", and every other stream at its rate" if len(ask) > len(fresh)
                           else ""))
        if failure or engaged:
            return said, failure
        return said, next((f"{n} at {r:.1f} Hz, below the design's {self.needed_hz[n]:.0f} Hz"
                           for n, r in low.items()), None)

    def reset(self) -> None:
        """Forget every arrival (after a vehicle restart)."""
        for a in self._arrivals.values():
            a.clear()
        self.asked_at.clear()
        self._asked_all_at = -math.inf
