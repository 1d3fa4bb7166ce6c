"""``mission bench``'s shape on tiny settings (a 3 s flight, a 2-case campaign, 50 control
steps): every figure present, a number, and ``--json``'s last line exactly the keys. No timing
is asserted: the figures are wall time on a shared machine."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

from mission.bench import KEYS
from mission.scenario import DEFAULT_SCENARIO

ISSUE_KEYS = ("jsbsim_alone_x", "lockstep_pipe_x", "lockstep_udp_x", "control_step_us_median",
              "control_step_us_p99", "latency_ms_p50", "latency_ms_p99",
              "campaign_x_per_worker", "campaign_scaling")
"""The keys issue 13 item 5 names."""


def tiny_scenario(folder: Path) -> Path:
    """``short.toml`` cut to 3 s (the fault at 2 s)."""
    text = (DEFAULT_SCENARIO.parent / "short.toml").read_text()
    for old, new in (("duration_s = 8.0", "duration_s = 3.0"), ("fault_t_s = 4.0",
                     "fault_t_s = 2.0"), ("[0.0, 8.0]", "[0.0, 3.0]"), ("t_s = 4.0", "t_s = 2.0"),
                     ('file = "c172p.toml"', f'file = "{DEFAULT_SCENARIO.parents[2]}/companion/'
                                             'designs/c172p.toml"')):
        assert old in text, old
        text = text.replace(old, new)
    path = folder / "tiny.toml"
    path.write_text(text)
    return path


def mission(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "mission.cli", *args], capture_output=True,
                          text=True, timeout=300, cwd=cwd)


def test_bench_prints_every_figure_and_json_last(tmp_path: Path) -> None:
    assert KEYS == ISSUE_KEYS
    proc = mission("bench", "--json", "--scenario", str(tiny_scenario(tmp_path)),
                   "--campaign-cases", "2", "--control-steps", "50", "--cpu", "0", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    lines = proc.stdout.strip().splitlines()
    figures = json.loads(lines[-1])
    assert tuple(figures) == ISSUE_KEYS
    assert all(isinstance(v, int | float) and math.isfinite(v) and v > 0
               for v in figures.values()), figures
    table = dict(line.split() for line in lines[:-2])
    assert tuple(table) == ISSUE_KEYS
    assert all(float(table[k]) == figures[k] for k in ISSUE_KEYS)
    # the latency from the datagrams' arrival on its own line between (Linux gives the stamp)
    assert lines[-2].startswith("latency from the datagram's arrival (kernel stamp): p50 "), \
        lines[-2]
    # each part said what it flew, on stderr (the campaign: 2 cases, none failed)
    assert proc.stderr.count("mission bench: ") == 6, proc.stderr
    assert "campaign of 2 cases" in proc.stderr and "failed cases 0 / 0" in proc.stderr
    assert " over pipe in lockstep" in proc.stderr
    assert " over udp in real time (companion --cpu 0)" in proc.stderr


def test_bench_without_json_and_a_bad_setting_is_one_line(tmp_path: Path) -> None:
    proc = mission("bench", "--campaign-cases", "1", cwd=tmp_path)
    assert proc.returncode == 2
    err = proc.stderr.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("mission bench: error:"), err
    assert "--campaign-cases" in err[0]


def _vehicle_tlog(path: Path, frames: int, heartbeat_after: int = 0) -> Path:
    """A tlog of a fixed-wing vehicle's heartbeat and ``frames`` 50 Hz frames (the heartbeat
    after the first ``heartbeat_after`` frames' messages, as a flight's tlog can have it)."""
    import os
    import struct

    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    records = []
    for k in range(frames):
        if k == heartbeat_after:
            records.append(mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING,
                                                mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 1, 0, 4))
        t = 20 * k
        records += [mav.servo_output_raw_encode(t * 1000, 0, *[1500] * 8),
                    mav.attitude_encode(t, 0.01 * k, 0.05, 0.0, 0.01, 0.0, 0.0),
                    mav.aoa_ssa_encode(t * 1000, 3.0, 0.1),
                    mav.vfr_hud_encode(50.0, 50.0, 0, 40, 1000.0, 0.0)]
    out = bytearray()
    for i, msg in enumerate(records):
        mav.seq = i % 256
        out += struct.pack(">Q", 1_700_000_000_000_000 + i) + msg.pack(mav)
    path.write_bytes(bytes(out))
    return path


def test_companion_io_replays_a_flight_and_keeps_nothing(tmp_path: Path) -> None:
    from mission.bench.companion_io import WARMUP_FRAMES, companion_io_us, main

    figures = companion_io_us(_vehicle_tlog(tmp_path / "v.tlog", WARMUP_FRAMES + 60), 50)
    assert figures["frames"] == 50
    assert 0 < figures["median_us"] and 0 < figures["publish_us"] < figures["median_us"] * 50
    # per frame: 4 vehicle messages, the override and some 26 internals, all logged
    assert 1000 < figures["tlog_bytes_per_frame"] < 2000
    assert figures["tracked_objects_kept"] <= 0  # the frames keep nothing (the warm-up may free)
    assert main([str(tmp_path / "missing.tlog")]) == 2


def test_companion_io_replays_a_flight_whose_first_attitude_came_before_the_heartbeat(
        tmp_path: Path) -> None:
    from mission.bench.companion_io import WARMUP_FRAMES, companion_io_us

    tlog = _vehicle_tlog(tmp_path / "v.tlog", WARMUP_FRAMES + 60, heartbeat_after=2)
    assert companion_io_us(tlog, 20)["frames"] == 20


def test_frame_stages_stamps_every_frame_sent_from_its_arrival() -> None:
    """A 2 s real-time flight, stamped: every override sent has its datagram's arrival, its
    read, its frame and its send in that order, the segments adding up to the whole."""
    from companion import frame_gc
    from companion.core import FlightController
    from mission.bench.frame_stages import SEGMENTS, analyse, fly_stamped, per_call, report

    step, safe_point = FlightController.step, frame_gc.safe_point
    stamps, companion = fly_stamped(2.0)
    assert (FlightController.step, frame_gc.safe_point) == (step, safe_point)  # unwrapped
    frames = analyse(stamps)
    assert len(frames) >= 0.8 * len(companion.latency_us) > 0
    for f in frames:
        assert f["arrival"] <= f["read"] <= f["frame"] <= f["send"] <= f["sent"]
        assert abs(f["total_ms"] - sum(f[k] for k in SEGMENTS[1:])) < 1e-9
    assert report(frames).startswith(f"{len(frames)} frames sent")
    assert "control step" in per_call(stamps)
