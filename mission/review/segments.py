"""The flight cut into segments, as PX4 Flight Review and MAVExplorer shade them.

A new segment starts at every flight-mode change (HEARTBEAT custom_mode or DataFlash MODE, by
ArduPilot's mode names), arming change, companion engage or disengage (STATUSTEXT
"companion: ENGAGED" / "companion: DISENGAGED: <reason>"; without those texts, the runs of the
companion's ``engaged`` NAMED_VALUE_FLOAT) and fault injection announced by the plant
(STATUSTEXT "SIM fault NAME=VALUE"). Cutting at faults is a decision of this review: it puts the
before and after of a fault in two rows of the table, which is what an adaptive law is judged by.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

import numpy as np

from .logs import FlightLog

ENGAGED_TEXT = "companion: ENGAGED"
DISENGAGED_PREFIX = "companion: DISENGAGED"
FAULT_RE = re.compile(r"SIM fault (\w+)=([-+0-9.eE]+|nan|inf)")
ENGAGED_GAP_S = 0.5  # without STATUSTEXT: a pause this long in `engaged` ends an engagement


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


def engagement_changes(log: FlightLog) -> tuple[list[tuple[float, bool]], list[tuple[float, str]]]:
    """(t, engaged) at each change and (t, text) of the announcements."""
    texts = [(e.t_s, e.text) for e in log.events if e.kind == "text"
             and (e.text == ENGAGED_TEXT or e.text.startswith(DISENGAGED_PREFIX))]
    if texts:
        return [(t, text == ENGAGED_TEXT) for t, text in texts], texts
    flag = log.get("nv.engaged")
    if flag is None:
        return [], []
    changes: list[tuple[float, bool]] = []
    t = flag.t
    starts = np.flatnonzero(np.append(True, np.diff(t) > ENGAGED_GAP_S))
    for i, s in enumerate(starts):
        end = starts[i + 1] - 1 if i + 1 < len(starts) else t.size - 1
        changes += [(float(t[s]), True), (float(t[end]) + 1e-3, False)]
    return changes, [(tc, "engaged" if on else "disengaged") for tc, on in changes]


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
    engaged, _ = engagement_changes(log)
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
