"""The flight cut into segments, as PX4 Flight Review and MAVExplorer shade them.

A new segment starts at every flight-mode change (HEARTBEAT custom_mode or DataFlash MODE, by
ArduPilot's mode names), arming change, companion engage or disengage and fault injection
announced by the plant (STATUSTEXT "SIM fault NAME=VALUE"). Cutting at faults is a decision of
this review: it puts the before and after of a fault in two rows of the table, which is what an
adaptive law is judged by.

Engagement has two sources of truth: the companion's per-frame ``engaged`` NAMED_VALUE_FLOAT
(what it did, frame by frame) and its STATUSTEXT "companion: ENGAGED" / "companion: DISENGAGED:
<reason>" (what it announced; a text can be lost on a link). Segments follow the flag where the
log has it, the texts otherwise, and every stretch where the two disagree is reported.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from .flightlog import FlightLog

ENGAGED_TEXT = "companion: ENGAGED"
DISENGAGED_PREFIX = "companion: DISENGAGED"
FAULT_RE = re.compile(r"SIM fault (\w+)=([-+0-9.eE]+|nan|inf)")
ENGAGED_GAP_S = 0.5  # a pause this long in the published `engaged` ends an engagement
DISAGREE_MIN_S = 0.2  # shorter differences between sources are the frame a text lands in


@dataclass
class Segment:
    index: int
    t0: float
    t1: float
    mode: str
    armed: bool | None
    engaged: bool
    faults: dict[str, float] = field(default_factory=dict)
    start_reason: str = "log start"

    @property
    def duration_s(self) -> float:
        return self.t1 - self.t0

    @property
    def label(self) -> str:
        parts = [self.mode, "engaged" if self.engaged else "autopilot"]
        if self.armed is False:
            parts.append("disarmed")
        parts += [f"{k}={v:g}" for k, v in self.faults.items()]
        return ", ".join(parts)

    def mask(self, t: np.ndarray) -> np.ndarray:
        return (t >= self.t0) & (t < self.t1)


def _state_at(changes: list[tuple[float, object]], t: float, default: object) -> object:
    value = default
    for tc, v in changes:
        if tc <= t + 1e-9:
            value = v
        else:
            break
    return value


def _flag_intervals(log: FlightLog) -> list[tuple[float, float]] | None:
    """Runs of the companion's per-frame ``engaged`` > 0.5; a pause of ENGAGED_GAP_S in its
    publication ends a run (it publishes only while running). None without the flag."""
    flag = log.get("nv.engaged")
    if flag is None:
        return None
    t, on = flag.t, flag.v > 0.5
    frames = log.frame_t

    def after(x: float) -> float:
        """The frame after an engaged one: where that engagement ends."""
        i = int(np.searchsorted(frames, x, side="right"))
        return float(frames[i]) if i < frames.size else x + 1e-3

    out: list[tuple[float, float]] = []
    start = None
    for i in range(t.size):
        if on[i] and start is None:
            start = float(t[i])
        gap = i + 1 < t.size and t[i + 1] - t[i] > ENGAGED_GAP_S
        if start is not None and (not on[i] or gap or i + 1 == t.size):
            out.append((start, float(t[i]) if not on[i] else after(float(t[i]))))
            start = None
    return out


def _text_intervals(log: FlightLog) -> list[tuple[float, float]] | None:
    """ENGAGED .. DISENGAGED announcements (STATUSTEXT); None without any."""
    texts = [(e.t_s, e.text == ENGAGED_TEXT) for e in log.events if e.kind == "text"
             and (e.text == ENGAGED_TEXT or e.text.startswith(DISENGAGED_PREFIX))]
    if not texts:
        return None
    out: list[tuple[float, float]] = []
    start = None
    for t, on in texts:
        if on and start is None:
            start = t
        elif not on and start is not None:
            out.append((start, t))
            start = None
    if start is not None:
        out.append((start, log.t_end + 1e-3))
    return out


def engagement_sources(log: FlightLog) -> dict[str, list[tuple[float, float]]]:
    """Engaged intervals by each source of truth the log holds: "flag" (the per-frame
    ``engaged``) and "text" (STATUSTEXT)."""
    out = {}
    for name, intervals in (("flag", _flag_intervals(log)), ("text", _text_intervals(log))):
        if intervals is not None:
            out[name] = intervals
    return out


def _covered(intervals: list[tuple[float, float]], t: np.ndarray) -> np.ndarray:
    on = np.zeros(t.shape, bool)
    for t0, t1 in intervals:
        on |= (t >= t0) & (t < t1)
    return on


def disagreements(log: FlightLog, min_s: float = DISAGREE_MIN_S) -> list[dict]:
    """Where the engagement sources disagree for at least ``min_s`` (on the frames)."""
    src = engagement_sources(log)
    if len(src) < 2:
        return []
    t = log.frame_t
    flag, text = _covered(src["flag"], t), _covered(src["text"], t)
    diff = flag != text
    out = []
    i = 0
    while i < t.size:
        if not diff[i]:
            i += 1
            continue
        j = i
        while j + 1 < t.size and diff[j + 1] and flag[j + 1] == flag[i]:
            j += 1
        t0, t1 = float(t[i]), float(t[j + 1]) if j + 1 < t.size else float(t[j])
        if t1 - t0 >= min_s:
            says = ("STATUSTEXT says engaged, the per-frame engaged flag says not" if text[i]
                    else "the per-frame engaged flag says engaged, STATUSTEXT says not")
            out.append({"t0_s": round(t0, 3), "t1_s": round(t1, 3), "text": says})
        i = j + 1
    return out


def engagement_changes(log: FlightLog) -> list[tuple[float, bool]]:
    """(t, engaged) at each change: the per-frame flag where the log has it (what the
    companion did), else the STATUSTEXT announcements."""
    src = engagement_sources(log)
    intervals = src.get("flag", src.get("text", []))
    changes: list[tuple[float, bool]] = []
    for t0, t1 in intervals:
        changes += [(t0, True), (t1, False)]
    return changes


def fault_changes(log: FlightLog) -> list[tuple[float, str, float]]:
    out = []
    for e in log.events:
        m = FAULT_RE.search(e.text) if e.kind == "text" else None
        if m:
            out.append((e.t_s, m.group(1), float(m.group(2))))
    return out


def segment_flight(log: FlightLog) -> list[Segment]:
    """Segments covering [first frame, last frame], in time order."""
    t_start, t_end = log.t_start, log.t_end
    engaged = engagement_changes(log)
    faults = fault_changes(log)
    cuts: dict[float, str] = {}
    for t, name in log.modes[1:]:
        cuts.setdefault(round(t, 6), f"mode {name}")
    for t, a in log.armed[1:]:
        cuts.setdefault(round(t, 6), "armed" if a else "disarmed")
    for t, on in engaged:
        cuts.setdefault(round(t, 6), "engaged" if on else "disengaged")
    for t, name, value in faults:
        cuts.setdefault(round(t, 6), f"{name}={value:g}")
    edges = [t_start] + sorted(t for t in cuts if t_start < t < t_end) + [t_end]
    segments: list[Segment] = []
    for t0, t1 in zip(edges[:-1], edges[1:], strict=True):
        if t1 - t0 <= 1e-6:
            continue
        mid = t0 + 1e-6
        mode = _state_at(log.modes, mid, log.modes[0][1] if log.modes else "unknown")
        armed = _state_at(log.armed, mid, log.armed[0][1] if log.armed else None)
        on = bool(_state_at(engaged, mid, False))
        in_force = {n: v for t, n, v in faults if t <= mid}
        segments.append(Segment(len(segments), t0, t1, str(mode), armed, on,
                                {k: v for k, v in in_force.items() if v != 0.0},
                                cuts.get(round(t0, 6), "log start")))
    return segments
