"""Where a real-time frame's latency goes: the bench's real-time UDP flight with the
companion in this process and every stage of every frame stamped (wall and this thread's CPU
time): the ATTITUDE datagram's arrival (the kernel's stamp), its read, each message folded,
the control step, the gates, the override, the publication, the delay fit, the tlog's
writes, TIMESYNC requests, STATUSTEXTs and the garbage collector. The stamps are wrappers
around the companion's own methods (the loop itself is unchanged; the stamps cost a few
microseconds a call). ``python -m mission.bench.frame_stages [--duration-s S]`` prints, for
the frames sent and for the slow ones (over ``SLOW_MS`` from arrival), each segment's
median / p99 and what ran in the slow frames."""

from __future__ import annotations

import argparse
import dataclasses
import functools
import gc
import subprocess
import sys
import tempfile
import time
from collections import Counter
from collections.abc import Callable
from pathlib import Path

SLOW_MS = 2.0
"""A frame slower than this from its datagram's arrival to its override is slow (issue 13's
p99 target)."""


class Stamps:
    """(label, wall start, wall end, CPU start, CPU end, note) of every call wrapped."""

    def __init__(self) -> None:
        self.events: list[tuple] = []
        self._gc_start: list[tuple[float, float]] = []
        self._wrapped: list[tuple[object, str, object]] = []

    def wrap(self, obj: object, name: str, label: str | None = None,
             note: Callable[[tuple, object], object] | None = None) -> None:
        """Stamp every call of ``obj.name`` (``note(args, result)``: kept with the stamps)."""
        inner = getattr(obj, name)
        self._wrapped.append((obj, name, vars(obj).get(name)))
        events, wall, cpu = self.events, time.monotonic, time.thread_time

        @functools.wraps(inner)
        def stamped(*args, **kwargs):
            t0, c0 = wall(), cpu()
            result = inner(*args, **kwargs)
            events.append((label or name, t0, wall(), c0, cpu(),
                           None if note is None else note(args, result)))
            return result
        setattr(obj, name, stamped)

    def unwrap(self) -> None:
        """Every wrapped call as it was (a class's or a module's too)."""
        for obj, name, own in reversed(self._wrapped):
            if own is None:
                delattr(obj, name)
            else:
                setattr(obj, name, own)
        self._wrapped.clear()
        if self.gc_callback in gc.callbacks:
            gc.callbacks.remove(self.gc_callback)

    def gc_callback(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._gc_start.append((time.monotonic(), time.thread_time()))
        elif self._gc_start:
            t0, c0 = self._gc_start.pop()
            self.events.append(("gc", t0, time.monotonic(), c0, time.thread_time(),
                                info.get("generation")))


def instrument(companion, stamps: Stamps) -> None:
    """Stamp the companion's stages (module docstring)."""
    from companion import frame_gc
    from companion.core import FlightController

    link = companion.link
    stamps.wrap(companion, "_receive", note=lambda a, r: (
        a[0].get_type(), getattr(a[0], "t_arrival", None), getattr(a[0], "t_rx", None)))
    for name in ("_frame", "_publish", "_hold", "_check_only"):
        stamps.wrap(companion, name)
    for name in ("poll", "rc_override", "timesync", "statustext", "newer_frame_waiting",
                 "heartbeat_if_due"):
        stamps.wrap(link, name)
    stamps.wrap(link.conn, "select", "select")
    for obj, name in ((companion.intake, "attitude"), (companion.intake, "other"),
                      (companion.intake, "enforce_rates"), (companion.margin_gate, "update"),
                      (companion.supervisor, "update"), (companion.delay_meter, "frame"),
                      (companion.delay_meter, "message"), (companion.delay_meter.actuator,
                                                          "update")):
        stamps.wrap(obj, name, f"{type(obj).__name__}.{name}")
    stamps.wrap(FlightController, "step", "control step")
    stamps.wrap(frame_gc, "safe_point", "safe_point", note=lambda a, r: r)
    if link.tlog is not None:
        stamps.wrap(link.tlog, "_write_held", "tlog write")
    gc.callbacks.append(stamps.gc_callback)


def fly_stamped(duration_s: float | None = None, law: str = "ir_mrac") -> tuple:
    """The bench scenario flown in real time over UDP (plant-bridge in its own process, the
    companion here, stamped); (the stamps, the companion that flew)."""
    from companion.cli import build_parser, make_companion
    from mission.fly.flight import companion_args
    from mission.fly.udp import bridge_command, free_udp_port, stop_process
    from mission.scenario import DEFAULT_SCENARIO, load_scenario

    scn = load_scenario(DEFAULT_SCENARIO.parent / "bench.toml")
    if duration_s is not None:
        scn = dataclasses.replace(scn, duration_s=duration_s)
    port = free_udp_port()
    stamps = Stamps()
    with tempfile.TemporaryDirectory() as tmp:
        args = build_parser().parse_args(
            ["--connect", f"udpin:127.0.0.1:{port}",
             *companion_args(scn, law, Path(tmp) / "c.tlog", realtime=True)])
        companion = make_companion(args, say=lambda _: None)
        bridge = subprocess.Popen(bridge_command(scn, port, Path(tmp) / "truth.csv", True),
                                  stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL,
                                  stderr=subprocess.DEVNULL, start_new_session=True)
        try:
            companion.connect(30.0)
            instrument(companion, stamps)
            companion.run(scn.duration_s)
        finally:
            stamps.unwrap()
            companion.link.close()
            stop_process(bridge)
    return stamps, companion


def analyse(stamps: Stamps) -> list[dict]:
    """Per frame sent: its datagram's arrival, its read (``t_rx``), the frame's start, the
    override's send (start, end), and every call that ran between arrival and send."""
    ev = sorted(stamps.events, key=lambda e: e[1])
    frames = []
    pending = None  # the newest ATTITUDE being flown: (t_arrival, t_rx, frame start)
    for label, t0, t1, c0, c1, note in ev:
        if label == "_receive" and note[0] == "ATTITUDE" and note[1] is not None:
            pending = [note[1], note[2], None]
        elif label == "_frame" and pending is not None:
            pending[2] = t0
        elif label == "rc_override" and pending is not None and pending[2] is not None:
            arrival, read, start = pending
            frames.append({"arrival": arrival, "read": read, "frame": start, "send": t0,
                           "sent": t1, "send_cpu": c1 - c0})
            pending = None
    for f in frames:
        f["total_ms"] = (f["sent"] - f["arrival"]) * 1e3
        f["to_read_ms"] = (f["read"] - f["arrival"]) * 1e3
        f["to_frame_ms"] = (f["frame"] - f["read"]) * 1e3
        f["compute_ms"] = (f["send"] - f["frame"]) * 1e3
        f["send_ms"] = (f["sent"] - f["send"]) * 1e3
        f["ran"] = [e for e in ev if e[2] > f["arrival"] and e[1] < f["sent"]]
        f["at_arrival"] = [e[0] for e in f["ran"] if e[1] <= f["arrival"]]
    return frames


SEGMENTS = ("total_ms", "to_read_ms", "to_frame_ms", "compute_ms", "send_ms")
"""arrival -> override sent; arrival -> read (waking, reading, parsing); read -> the frame
(the messages before it folded); the frame -> the send (gates, step); the send itself."""


def _pct(values: list[float], q: float) -> float:
    v = sorted(values)
    return v[min(len(v) - 1, int(q * len(v)))] if v else float("nan")


def report(frames: list[dict]) -> str:
    """The segments' median / p99 over all frames and over the slow ones; what ran in them."""
    slow = [f for f in frames if f["total_ms"] > SLOW_MS]
    lines = [f"{len(frames)} frames sent, {len(slow)} over {SLOW_MS} ms from arrival "
             f"({100 * len(slow) / max(1, len(frames)):.1f} %); ms, median / p99 (slow: "
             "median / max)"]
    for key in SEGMENTS:
        lines.append(f"  {key:12s} all {_pct([f[key] for f in frames], 0.5):7.3f} / "
                     f"{_pct([f[key] for f in frames], 0.99):7.3f}   slow "
                     f"{_pct([f[key] for f in slow], 0.5):7.3f} / "
                     f"{max((f[key] for f in slow), default=float('nan')):7.3f}")
    if not slow:
        return "\n".join(lines)
    share = [f["send_cpu"] / max(1e-9, f["sent"] - f["send"]) for f in slow]
    lines.append(f"  slow frames' send: CPU / wall median {_pct(share, 0.5):.2f}")
    running: Counter = Counter(label for f in slow for label in set(f["at_arrival"]))
    lines.append("  running when a slow frame's datagram arrived (frames): " + ", ".join(
        f"{label} {n}" for label, n in running.most_common()))
    what: Counter = Counter()
    spent: Counter = Counter()
    for f in slow:
        for label, t0, t1, *_ in f["ran"]:
            spent[label] += (min(t1, f["sent"]) - max(t0, f["arrival"])) * 1e3
        what.update({e[0] for e in f["ran"]})
    lines.append("  ran within slow frames (frames, ms within their spans in all): " + ", ".join(
        f"{label} {n} / {spent[label]:.1f}" for label, n in what.most_common()))
    return "\n".join(lines)


def per_call(stamps: Stamps) -> str:
    """Each stamped call's count and wall / CPU time, median and p99 (us)."""
    by: dict[str, list[tuple[float, float]]] = {}
    for label, t0, t1, c0, c1, _ in stamps.events:
        by.setdefault(label, []).append(((t1 - t0) * 1e6, (c1 - c0) * 1e6))
    lines = ["calls: count, wall median / p99, CPU median / p99 (us)"]
    for label, calls in sorted(by.items(), key=lambda kv: -sum(w for w, _ in kv[1])):
        wall, cpu = [w for w, _ in calls], [c for _, c in calls]
        lines.append(f"  {label:32s} {len(calls):6d} {_pct(wall, 0.5):8.1f} / "
                     f"{_pct(wall, 0.99):8.1f}  {_pct(cpu, 0.5):8.1f} / {_pct(cpu, 0.99):8.1f}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m mission.bench.frame_stages",
                                description=__doc__)
    p.add_argument("--duration-s", type=float, default=None, help="vehicle seconds (30)")
    args = p.parse_args(argv)
    stamps, _ = fly_stamped(args.duration_s)
    print(report(analyse(stamps)))
    print(per_call(stamps))
    return 0


if __name__ == "__main__":
    sys.exit(main())
