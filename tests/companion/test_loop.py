"""The companion process against a scripted vehicle over loopback UDP (separate processes):
it engages, answers every frame, refuses out-of-limit ground commands, warns on a wrong
SYSID_MYGCS, and a NaN in the telemetry never reaches a surface."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from companion.control.energy.params import AirframeModel, ControllerParams
from companion.controller_config import ControllerConfig, LongitudinalDesign, save_controller
from companion.lateral import LateralDesign, lqr_gain
from mission.fly import tlog_messages
from plant_bridge.thesis_plants.uav_longitudinal import PRINTED_A, PRINTED_B

PEER = Path(__file__).with_name("vehicle_peer.py")
# the F-4 lateral model of 3.5.3 and the UAV longitudinal model of 6.4: any consistent
# design will do, the point is the loop's behaviour
A_P = np.array([[-1.47, 0.0, -1.0, 0.075], [-18.85, -7.52, 2.89, 0.0],
                [15.15, 0.56, -7.61, 0.0], [0.0, 1.0, 0.0, 0.0]])
B_P = np.array([[0.0, -0.15], [8.48, -0.96], [-0.18, 3.94], [0.0, 0.0]])
A_LON, B_LON = PRINTED_A, PRINTED_B


@pytest.fixture(scope="module")
def controller(tmp_path_factory) -> Path:
    lat = LateralDesign(A_P, B_P, lqr_gain(A_P, B_P, [1, 1, 1, 1, 1, 1], [1, 1]), np.eye(6),
                        0.02, law="ir_mrac")
    lon = AirframeModel(A_LON, B_LON, ("u", "theta", "w", "q", "h"), 50.0, 0.06, 0.06,
                        1000.0, 100.0, 500.0, throttle_trim=0.6)
    path = tmp_path_factory.mktemp("ctl") / "test.toml"
    save_controller(ControllerConfig("test", lat, LongitudinalDesign(
        lon, ControllerParams(dt=0.02))), path)
    return path


def fly(controller, port, mygcs, nan_from, tmp_path, seconds=3.0):
    out = tmp_path / "peer.json"
    comp = subprocess.Popen([sys.executable, "-m", "companion.cli", "--connect",
                             f"udpin:127.0.0.1:{port}", "--controller", str(controller),
                             "--tlog", str(tmp_path / "c.tlog"), "--duration-s",
                             str(seconds - 0.5), "--engage-now"],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    try:
        peer = subprocess.run([sys.executable, str(PEER), str(port), str(mygcs), str(seconds),
                               str(nan_from), str(out)], timeout=60)
        assert peer.returncode == 0
        stdout, stderr = comp.communicate(timeout=30)
    finally:
        if comp.poll() is None:  # never left running by a failed test
            comp.kill()
            comp.communicate()
    return json.loads(out.read_text()), stdout + stderr


def test_engages_acks_limits_and_nan_never_reaches_a_surface(controller, udp_port, tmp_path):
    rec, text = fly(controller, udp_port, 255, nan_from=3.5, tmp_path=tmp_path, seconds=5.0)
    assert "ENGAGED" in text
    flying = [o for o in rec["overrides"] if any(0 < c < 65535 for c in o[2:6])]
    assert flying, "no override while engaged"
    # frames are answered as they come (50 Hz, real time). That every frame is answered is
    # shown in lockstep (tests/mission/test_fly.py: identical repeated flights); here, in
    # real time on a shared 2-core machine, a starved process may miss frames, so only a
    # steady stream is asked: overrides at least every 0.25 s while engaged
    times = np.unique([o[1] for o in flying])
    assert len(times) >= 10
    assert np.max(np.diff(times)) <= 0.25
    # ground commands: 30 m/s is inside the [commands] limits (25..70), 500 m/s is not
    assert [178, 0] in rec["acks"] and [178, 2] in rec["acks"]  # ACCEPTED, DENIED
    # NaN roll from 3.5 s: the gate rejects it, the last override is held and after three in
    # a row the companion hands back, within the staleness limit (0.3 s, plus a frame) at
    # the latest, and releases every channel; no override after that carries a surface.
    # Timed on the companion's own clock (its tlog): the peer's frame clock lags when the
    # shared machine starves it, which is not the companion's doing
    log = [(t, m) for t, m in tlog_messages(tmp_path / "c.tlog", wanted=(30, 70))]
    first_nan = min(t for t, m in log if m.get_type() == "ATTITUDE" and math.isnan(m.roll))
    sent = [(t, [getattr(m, f"chan{i}_raw") for i in range(1, 9)]) for t, m in log
            if m.get_type() == "RC_CHANNELS_OVERRIDE"]
    last_flying = max(t for t, ch in sent if any(0 < c < 65535 for c in ch[:4]))
    assert last_flying <= first_nan + 0.3 + 0.04
    releases = [ch for t, ch in sent if t > last_flying]
    assert releases and all(ch == [0] * 8 for ch in releases)
    assert max(o[1] for o in flying) >= 3.5 - 0.1  # it flew up to the NaN
    assert "3 implausible samples in a row" in text


def test_wrong_sysid_mygcs_is_said_clearly(controller, udp_port, tmp_path):
    rec, text = fly(controller, udp_port, 200, nan_from=99.0, tmp_path=tmp_path, seconds=2.0)
    assert "SYSID_MYGCS=200 but companion sysid=255" in text


@pytest.mark.parametrize("args,needle", [
    (["--connect", "udp:nowhere"], "bad connection string"),
    (["--controller", "no_such_design"], "shipped designs"),
])
def test_user_errors_are_one_line(args, needle):
    proc = subprocess.run([sys.executable, "-m", "companion.cli", *args], capture_output=True,
                          text=True, timeout=60)
    assert proc.returncode == 2
    assert needle in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
