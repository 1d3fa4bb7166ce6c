"""The companion's per-frame I/O, timed without the control step and without waiting: a
recorded flight's vehicle datagrams replayed frame by frame into the companion's ``Link`` over
the in-memory pipe (with its tlog), and per frame what the loop does on the link: the poll
that receives and decodes the frame's telemetry, the look for a newer frame, the override sent,
the internals published (a real IR-MRAC controller's, on the shipped c172p design).

Run as a script (``python -m mission.bench.companion_io [TLOG]``) it prints the figures; any
tlog of this project's flights serves as the recording (the default: a short lockstep flight
flown first into a temporary folder)."""

from __future__ import annotations

import gc
import statistics
import sys
import tempfile
import time
from pathlib import Path

VEHICLE_SYSID = 1
WARMUP_FRAMES = 200


def vehicle_frames(tlog: Path) -> list[list[bytes]]:
    """The vehicle's frames of a tlog as the datagrams it sent, one list per ATTITUDE (the
    first list: what came before the first ATTITUDE after the vehicle's first heartbeat, that
    heartbeat among it: a link counts nothing before it has heard one)."""
    from mission.fly.tlog import tlog_frames

    data = tlog.read_bytes()
    frames: list[list[bytes]] = [[]]
    heard = False
    for j, end, msgid in tlog_frames(data):
        src = data[j + 5] if data[j] == 0xFD else data[j + 3]
        if src != VEHICLE_SYSID:
            continue
        if msgid == 30 and frames[-1] and heard:
            frames.append([])
        heard = heard or msgid == 0
        frames[-1].append(bytes(data[j:end]))
    return frames


def companion_io_us(tlog: Path, frames: int = 3000) -> dict[str, float]:
    """Microseconds per frame (median, mean, p99) of the companion's link work on ``frames``
    replayed frames after ``WARMUP_FRAMES``, the parts' means, the tlog's bytes per frame, the
    garbage collections during the timed frames and the objects they left tracked by the
    collector (what the frames allocated and kept)."""
    from companion.link import Link
    from companion.publish import publish
    from mission.pipe import pipe_pair

    from .control import _controller

    recorded = vehicle_frames(tlog)
    if len(recorded) < WARMUP_FRAMES + 2:
        raise ValueError(f"{tlog}: {len(recorded)} frames, fewer than {WARMUP_FRAMES + 2}")
    fc, measurement, commands = _controller("ir_mrac", compiled=True)
    for _ in range(10):  # internals after a few steps near trim
        fc.step(measurement, commands)
    vehicle, end = pipe_pair("io")
    pauses: list[float] = []
    started: list[float] = []

    def gc_watch(phase: str, info: dict) -> None:
        if phase == "start":
            started.append(time.perf_counter())
        elif started:
            pauses.append(time.perf_counter() - started.pop())

    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "io.tlog"
        link = Link("pipe", sysid=255, compid=191, tlog_path=out, conn=end)
        for datagram in recorded[0]:
            vehicle.write(datagram)
        link.poll(0.0)
        if link.target_system == 0:
            raise ValueError(f"{tlog}: no vehicle heartbeat before the first ATTITUDE")
        override = [1500, 1500, 1200, 1500, 0, 0, 0, 0]
        total, rx, tx, pub = [], [], [], []
        clock = time.perf_counter
        n = min(frames + WARMUP_FRAMES, len(recorded) - 1)
        for k in range(1, n + 1):
            if k == WARMUP_FRAMES + 1:
                gc.collect()
                tracked = len(gc.get_objects())
                gc.callbacks.append(gc_watch)
            for datagram in recorded[k]:
                vehicle.write(datagram)
            internals = fc.internals()
            t0 = clock()
            link.heartbeat_if_due()
            msgs = link.poll(0.0)
            t_ms = next((m.time_boot_ms for m in msgs if m.get_type() == "ATTITUDE"), 0)
            t1 = clock()
            link.newer_frame_waiting(t_ms)
            link.rc_override(override)
            t2 = clock()
            publish(link, t_ms, internals, commands, 1000.0)
            t3 = clock()
            if k > WARMUP_FRAMES:
                total.append(t3 - t0)
                rx.append(t1 - t0)
                tx.append(t2 - t1)
                pub.append(t3 - t2)
        gc.callbacks.remove(gc_watch)
        gc.collect()
        tracked = len(gc.get_objects()) - tracked
        link.close()
        size = out.stat().st_size / n
    total.sort()
    timed = len(total)
    return {"frames": timed, "median_us": total[timed // 2] * 1e6,
            "mean_us": statistics.fmean(total) * 1e6,
            "p99_us": total[min(timed - 1, int(0.99 * timed))] * 1e6,
            "receive_us": statistics.fmean(rx) * 1e6, "override_us": statistics.fmean(tx) * 1e6,
            "publish_us": statistics.fmean(pub) * 1e6, "tlog_bytes_per_frame": size,
            "gc_runs": len(pauses), "gc_pause_max_us": max(pauses, default=0.0) * 1e6,
            "tracked_objects_kept": tracked}


def main(argv: list[str]) -> int:
    """The figures of ``TLOG`` (else of a short flight flown now); a bad file: one line."""
    from mission.fly import FlyError, fly
    from mission.scenario import DEFAULT_SCENARIO

    try:
        if argv:
            print(companion_io_us(Path(argv[0])))
            return 0
        with tempfile.TemporaryDirectory() as tmp:
            fly(DEFAULT_SCENARIO.parent / "short.toml", "ir_mrac", Path(tmp), echo=False,
                transport="pipe")
            print(companion_io_us(Path(tmp) / "companion.tlog"))
        return 0
    except (OSError, ValueError, FlyError) as exc:
        print(f"companion_io: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
