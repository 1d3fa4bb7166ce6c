"""The truth log written in blocks: the bytes ``csv.writer`` writes, and every row in the file
however the run ends (its end, a crash, a signal)."""

from __future__ import annotations

import csv
import io
import math
import os
import random
import signal
import subprocess
import sys
import time

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from plant_bridge.autopilot_face import AutopilotFace  # noqa: E402
from plant_bridge.bridge import Bridge  # noqa: E402
from plant_bridge.clock import RealTimeClock  # noqa: E402
from plant_bridge.jsbsim_aircraft import JsbsimAircraft  # noqa: E402
from plant_bridge.truth_log import TruthLog  # noqa: E402


def _complete(rows: list[dict[str, str]], frames: int) -> None:
    """``frames`` rows, frames 1..frames in order, every column filled."""
    assert len(rows) == frames
    assert [int(r["frame"]) for r in rows] == list(range(1, frames + 1))
    assert all(v not in ("", None) for r in rows for v in r.values())


def test_rows_are_the_bytes_csv_writer_writes(tmp_path):
    """Floats of every kind and ints, a segment repeated object for object (its text reused)
    and one equal but not the same objects (0 then 0.0: its text must change)."""
    rng = random.Random(1)
    kinds = (0.0, -0.0, math.nan, math.inf, -math.inf, 1e-310, 2.0 ** 70, 1 / 3, 12, -7, 2 ** 80)
    columns = [f"c{i}" for i in range(9)]
    fixed = [rng.choice(kinds) for _ in range(3)]
    rows = []
    for k in range(200):
        head = (k, round(rng.uniform(-1e3, 1e3), 6), rng.choice(kinds))
        middle = fixed if k % 50 else [rng.choice(kinds) for _ in range(3)]
        if k == 120:
            middle = [0, 0, 0]
        elif k == 121:
            middle = [0.0, 0.0, 0.0]
        rows.append((head, middle, (rng.randint(-5, 5), rng.uniform(-1, 1), int(k == 199))))
    log = TruthLog(tmp_path / "truth.csv")
    expected = io.StringIO(newline="")
    writer = csv.writer(expected)
    writer.writerow(columns)
    for i, segments in enumerate(rows):
        log.write(columns, *segments)
        writer.writerow([v for seg in segments for v in seg])
        if i == 77:
            log.flush()
    log.close()
    log.close()  # idempotent
    assert (tmp_path / "truth.csv").read_bytes() == expected.getvalue().encode()


def _bridge(tmp_path, **aircraft) -> tuple[Bridge, AutopilotFace]:
    plant = JsbsimAircraft("c172p", **aircraft)
    face = AutopilotFace(plant, ["udpout:127.0.0.1:9"])  # the discard port: nobody listens
    return Bridge(plant, face, RealTimeClock(50.0, speedup=1e6), duration_s=200.0,
                  truth_log=TruthLog(tmp_path / "truth.csv")), face


def test_every_row_is_in_the_file_after_a_normal_end(tmp_path):
    bridge, face = _bridge(tmp_path)
    try:
        summary = bridge.run(max_frames=123)  # not a whole second: rows since the last flush
    finally:
        face.close()
    _complete(list(csv.DictReader((tmp_path / "truth.csv").open())), summary.frames)
    assert summary.frames == 123


def test_every_row_is_in_the_file_after_a_crash(tmp_path):
    """Disarmed at 60 m the c172p glides into the ground: the run ends on the crash's row."""
    bridge, face = _bridge(tmp_path, altitude_m=60.0)
    try:
        summary = bridge.run()
    finally:
        face.close()
    rows = list(csv.DictReader((tmp_path / "truth.csv").open()))
    _complete(rows, summary.frames)
    assert summary.crash is not None and rows[-1]["crashed"] == "1"
    assert summary.frames % 50  # ended between two flushes


def test_every_row_is_in_the_file_after_a_signal(tmp_path, udp_port):
    """SIGTERM to a running plant-bridge: it stops at a frame boundary and its summary's frame
    count is the file's row count."""
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{udp_port}", source_system=255,
                                     dialect="ardupilotmega")
    truth = tmp_path / "truth.csv"
    proc = subprocess.Popen(
        [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{udp_port}",
         "--clock", "speedup=3", "--duration-s", "600", "--truth-log", str(truth)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        assert gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=60) is not None
        time.sleep(1.3)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.communicate()
        gcs.close()
    assert proc.returncode == 0, err
    frames = int(err.split(" frames,")[0].rsplit(" ", 1)[-1])
    _complete(list(csv.DictReader(truth.open())), frames)
    assert frames > 50
