"""Segments out of the design's bounds (docs/architecture.md, "One frame": every stream at the
rate the design needs, the loop within its frame, surfaces not pinned at a stop).

- rate: a segment whose slowest ATTITUDE rate (over any RATE_WINDOW_S) is below RATE_SHARE of
  the design rate (``companion.controller_config``'s default ``rate_hz``, 50 Hz), in a log with
  a companion (it may engage at any time; a plain autopilot log at 10 Hz is no fault);
- latency: an engaged segment whose loop latency p99 (``loop_us``) exceeds one design frame;
- saturation: any segment with a surface at a stop more than SATURATION_PCT of its time.
"""

from __future__ import annotations

from companion.controller_config import ControllerConfig

from .analysis import RATE_WINDOW_S

RATE_HZ = float(ControllerConfig.rate_hz)
"""The design frame rate (the controller files' default ``rate_hz``)."""
RATE_SHARE = 0.8
SATURATION_PCT = 10.0


def segment_flags(metrics: list[dict], companion: bool) -> list[str]:
    """One line per out-of-bounds segment metric, naming the segment and the bound
    (``companion``: the log holds a companion's per-frame output)."""
    out = []
    for m in metrics:
        head = f"segment {m['index']} ({m['label']}, {m['t0_s']:.1f}-{m['t1_s']:.1f} s)"
        f = m["frames"]
        rate = f.get("min_rate_hz")
        if companion and rate is not None and rate < RATE_SHARE * RATE_HZ:
            out.append(f"{head}: telemetry at {rate:.1f} Hz (slowest {RATE_WINDOW_S:g} s), "
                       f"below {RATE_SHARE:.0%} of the design's {RATE_HZ:g} Hz")
        p99 = f.get("loop_us", {}).get("p99")
        if m["engaged"] and p99 is not None and p99 > 1e6 / RATE_HZ:
            out.append(f"{head}: loop latency p99 {p99 / 1e3:.1f} ms, above the design "
                       f"frame of {1e3 / RATE_HZ:g} ms")
        for name, s in m["surfaces"].items():
            pct = s.get("saturated_pct")
            if pct is not None and pct > SATURATION_PCT:
                out.append(f"{head}: {name} saturated {pct:.0f}% of the time (bound "
                           f"{SATURATION_PCT:g}%)")
    return out
