"""The fake vehicle as a SITL user meets it: --home, a start on the ground, a crash that ends the
flight, --defaults FILE.parm, the mission protocol, SYS_STATUS as MAVProxy reads it, --version and
--help. Real JSBSim, real processes and sockets on 127.0.0.1; MAVProxy where a user would use it.
"""

from __future__ import annotations

import csv
import math
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

os.environ["MAVLINK20"] = "1"
from conftest import free_udp_port  # noqa: E402
from pymavlink import mavutil  # noqa: E402

from plant_bridge.cli import build_parser, main, make_bridge  # noqa: E402
from plant_bridge.ground_contact import CRASH_SINK_MPS  # noqa: E402
from plant_bridge.jsbsim_aircraft import JsbsimAircraft  # noqa: E402
from plant_bridge.param_file import load_parm, read_parm  # noqa: E402
from plant_bridge.params import ParamTable  # noqa: E402

M = mavutil.mavlink
CMAC = (-35.363261, 149.165230, 584.0, 353.0)  # ArduPilot SITL's default home


def _bridge(*args: str, timeout_s: float = 60.0) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "plant_bridge.cli", *args], capture_output=True,
                          text=True, timeout=timeout_s)


def _truth(path: Path) -> list[dict[str, str]]:
    with path.open(newline="") as fh:
        return list(csv.DictReader(fh))


# ------------------------------------------------------------------ home and the ground start
def test_ground_start_rests_on_the_gear_at_home():
    a = JsbsimAircraft("c172p", lat_deg=CMAC[0], lon_deg=CMAC[1], ground_elevation_m=CMAC[2],
                       heading_deg=CMAC[3], on_ground=True)
    a.step(240)  # 2 s at 120 Hz, throttle 0
    s = a.state()
    assert s.on_ground
    assert 0.0 < s.alt_agl_m < 3.0  # the CG over the wheels
    assert s.alt_msl_m == pytest.approx(CMAC[2] + s.alt_agl_m, abs=0.01)  # geodetic vs AGL
    assert math.hypot(s.v_north_mps, s.v_east_mps) < 0.05 and s.airspeed_mps < 0.5
    assert (s.lat_deg, s.lon_deg) == pytest.approx(CMAC[:2], abs=1e-6)
    assert math.degrees(s.yaw_rad) % 360 == pytest.approx(CMAC[3], abs=0.1)


def test_home_and_ground_start_on_the_wire(tmp_path):
    """HOME_POSITION and GLOBAL_POSITION_INT as SITL: home at the ground, relative altitude ~0."""
    args = build_parser(require_out=False).parse_args(
        ["--home", ",".join(map(str, CMAC)), "--start", "ground", "--clock", "lockstep",
         "--lockstep-timeout-s", "0.002"])
    port = free_udp_port()
    client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                        dialect="ardupilotmega")
    bridge = make_bridge(args, [f"udpout:127.0.0.1:{port}"])
    try:
        bridge.run(max_frames=60)
        assert client.recv_match(type="HEARTBEAT", blocking=True, timeout=2) is not None
        for msgid in (M.MAVLINK_MSG_ID_HOME_POSITION, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT):
            client.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, msgid, 0, 0, 0, 0,
                                         0, 0)
        bridge.run(max_frames=62)
        home = client.recv_match(type="HOME_POSITION", blocking=True, timeout=2)
        pos = client.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=2)
    finally:
        bridge.face.close()
        client.close()
    assert (home.latitude, home.longitude) == (round(CMAC[0] * 1e7), round(CMAC[1] * 1e7))
    assert home.altitude == pytest.approx(CMAC[2] * 1000, abs=10)  # mm; geodetic vs AGL
    assert 0 < pos.relative_alt < 3000  # mm: the CG over the ground
    assert pos.hdg == pytest.approx(CMAC[3] * 100, abs=100)  # cdeg


@pytest.mark.parametrize("argv, reason", [
    (["--home", "1,2,3"], "LAT,LON,ALT,HDG"),
    (["--home", "91,0,0,0"], "latitude"),
    (["--home", "0,0,nan,0"], "finite"),
])
def test_malformed_home_is_one_line(argv, reason, capsys):
    with pytest.raises(SystemExit) as e:
        main(["--out", f"udpout:127.0.0.1:{free_udp_port()}", *argv])
    assert e.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("plant-bridge: error:") and reason in err[0]


@pytest.mark.parametrize("argv, reason", [
    (["--home", "-35,149,584,10", "--heading-deg", "20"], "contradicts"),
    (["--home", "-35,149,1200,10"], "not above the ground"),
])
def test_inconsistent_home_is_one_line(argv, reason, capsys):
    assert main(["--out", f"udpout:127.0.0.1:{free_udp_port()}", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("plant-bridge: error:") and reason in err[0]


def test_version_and_help_show_every_default(capsys):
    with pytest.raises(SystemExit) as e:
        main(["--version"])
    assert e.value.code == 0
    out = capsys.readouterr().out.split()
    assert out[0] == "plant-bridge" and out[1][0].isdigit()
    parser = build_parser()
    for action in parser._actions:
        if action.dest not in ("help", "version"):
            assert action.help and "default" in action.help, action.dest


# ------------------------------------------------------------------ ground contact
def test_a_glide_into_the_ground_is_a_crash_that_ends_the_flight(tmp_path):
    """Disarmed at 60 m: the glide sinks at ~5-6 m/s; the contact is announced, marked, final."""
    port = free_udp_port()
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                     dialect="ardupilotmega")
    truth = tmp_path / "truth.csv"
    try:
        p = subprocess.Popen(
            [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{port}",
             "--altitude-m", "60", "--clock", "speedup=20", "--duration-s", "200",
             "--truth-log", str(truth)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
        texts = []
        deadline = time.monotonic() + 60
        while p.poll() is None and time.monotonic() < deadline:
            m = gcs.recv_match(type="STATUSTEXT", blocking=True, timeout=0.5)
            if m is not None:
                texts.append((m.severity, m.text))
        out, err = p.communicate(timeout=30)
        while (m := gcs.recv_match(type="STATUSTEXT", blocking=False)) is not None:
            texts.append((m.severity, m.text))
    finally:
        gcs.close()
    assert p.returncode == 1, err
    crashed = [t for sev, t in texts if t.startswith("Crashed") and sev == M.MAV_SEVERITY_CRITICAL]
    assert crashed, texts
    speed = float(crashed[0].split()[2])
    sink = float(crashed[0].split()[5])
    assert 20.0 < speed < 60.0 and sink > CRASH_SINK_MPS
    rows = _truth(truth)
    assert rows[-1]["crashed"] == "1" and all(r["crashed"] == "0" for r in rows[:-1])
    assert float(rows[-1]["t_s"]) < 60.0  # ended at the crash, not at --duration-s
    assert "touchdown at" in err and "Crashed" in err


# ------------------------------------------------------------------ --defaults FILE.parm
def _table() -> ParamTable:
    t = ParamTable()
    t.add("SYSID_MYGCS", 255, 1, 255)
    t.add("SIM_AIL_LOSS", 0, 0, 1)
    return t


def test_parm_file_sets_parameters(tmp_path):
    f = tmp_path / "my.parm"
    f.write_text("# MAVProxy param save\nSYSID_MYGCS      254\n\nSIM_AIL_LOSS,0.25  # half\n")
    t = _table()
    assert load_parm(f, t) == 2
    assert t["SYSID_MYGCS"] == 254 and t["SIM_AIL_LOSS"] == 0.25


@pytest.mark.parametrize("text, line, what", [
    ("SYSID_MYGCS 254\nSYSID_MYGCS\n", 2, "expected NAME VALUE"),
    ("SYSID_MYGCS abc\n", 1, "not a number"),
    ("SYSID_MYGCS inf\n", 1, "not finite"),
    ("# c\nNO_SUCH 1\n", 2, "not a parameter"),
    ("SIM_AIL_LOSS 2\n", 1, "outside 0..1"),
])
def test_bad_parm_lines_name_file_and_line(tmp_path, text, line, what):
    f = tmp_path / "bad.parm"
    f.write_text(text)
    with pytest.raises(ValueError, match=what) as e:
        load_parm(f, _table())
    assert str(e.value).startswith(f"{f}:{line}: ")


def test_defaults_on_the_command_line(tmp_path, capsys):
    f = tmp_path / "plane.parm"
    f.write_text("SYSID_MYGCS 250\nSIM_ACT_DELAY 0.04\n")
    args = build_parser().parse_args(["--out", "udpout:127.0.0.1:9", "--defaults", str(f)])
    bridge = make_bridge(args, args.out)
    try:
        assert bridge.face.params["SYSID_MYGCS"] == 250
        assert bridge.plant.truth()["SIM_ACT_DELAY"] == pytest.approx(0.04)
    finally:
        bridge.face.close()
    f.write_text("SYSID_MYGCS 999\n")
    assert main(["--out", "udpout:127.0.0.1:9", "--defaults", str(f)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert err == [f"plant-bridge: error: {f}:1: SYSID_MYGCS = 999 is outside 1..255"]
    assert read_parm(f) == [(1, "SYSID_MYGCS", 999.0)]


# ------------------------------------------------------------------ the mission protocol
@pytest.fixture
def vehicle():
    args = build_parser(require_out=False).parse_args(["--clock", "lockstep",
                                                       "--lockstep-timeout-s", "0.002"])
    port = free_udp_port()
    client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                        source_component=190, dialect="ardupilotmega")
    bridge = make_bridge(args, [f"udpout:127.0.0.1:{port}"])
    bridge.run(max_frames=2)
    assert client.recv_match(type="HEARTBEAT", blocking=True, timeout=2) is not None

    def answer(mtype: str, frames: int = 5):  # noqa: ANN202
        for _ in range(frames):
            bridge.run(max_frames=bridge.summary.frames + 1)
            while (m := client.recv_msg()) is not None:
                if m.get_type() == mtype:
                    return m
        raise AssertionError(f"no {mtype}")

    yield client, answer
    bridge.face.close()
    client.close()


@pytest.mark.parametrize("mission_type", [M.MAV_MISSION_TYPE_MISSION, M.MAV_MISSION_TYPE_FENCE,
                                          M.MAV_MISSION_TYPE_RALLY])
def test_mission_list_is_empty(vehicle, mission_type):
    client, answer = vehicle
    client.mav.mission_request_list_send(1, 1, mission_type)
    m = answer("MISSION_COUNT")
    assert m.count == 0 and m.mission_type == mission_type
    assert (m.target_system, m.target_component) == (255, 190)


def test_mission_uploads_are_answered(vehicle):
    client, answer = vehicle
    client.mav.mission_count_send(1, 1, 3, M.MAV_MISSION_TYPE_MISSION)
    assert answer("MISSION_ACK").type == M.MAV_MISSION_NO_SPACE  # refused: no storage
    client.mav.mission_count_send(1, 1, 0, M.MAV_MISSION_TYPE_MISSION)
    assert answer("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    client.mav.mission_clear_all_send(1, 1, M.MAV_MISSION_TYPE_MISSION)
    assert answer("MISSION_ACK").type == M.MAV_MISSION_ACCEPTED
    client.mav.mission_request_int_send(1, 1, 0, M.MAV_MISSION_TYPE_MISSION)
    assert answer("MISSION_ACK").type == M.MAV_MISSION_INVALID_SEQUENCE


def test_sys_status_reports_a_healthy_absent_fence(vehicle):
    client, answer = vehicle
    m = answer("SYS_STATUS", frames=60)
    fence = M.MAV_SYS_STATUS_GEOFENCE
    assert not m.onboard_control_sensors_present & fence
    assert not m.onboard_control_sensors_enabled & fence
    assert m.onboard_control_sensors_health & fence  # AC_Fence: not failed


# ------------------------------------------------------------------ MAVProxy as a user runs it
def test_mavproxy_wp_list_answers_and_no_false_fence_breach(tmp_path, mavproxy):
    """MAVProxy 1.8.75 as a user starts it: ``wp list`` is answered, and its fence module, which
    reads SYS_STATUS, does not announce a breach (it did on the first SYS_STATUS before)."""
    port = free_udp_port()
    mp = subprocess.Popen([mavproxy, "--master", f"udpin:127.0.0.1:{port}",
                           "--state-basedir", str(tmp_path), "--no-state"], cwd=tmp_path,
                          stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    lines: list[str] = []
    reader = threading.Thread(target=lambda: lines.extend(iter(mp.stdout.readline, "")),
                              daemon=True)
    reader.start()

    def wait_for(text: str, timeout_s: float) -> bool:
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if any(text in line for line in lines):
                return True
            time.sleep(0.1)
        return False

    bridge = None
    try:
        time.sleep(2.0)  # MAVProxy binds its port while it loads its modules
        bridge = subprocess.Popen(
            [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{port}",
             "--clock", "speedup=4", "--duration-s", "120"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        assert wait_for("Detected vehicle", 30), "".join(lines)
        time.sleep(2.0)  # 8 s of sim: SYS_STATUS at 1 Hz reaches the fence module
        mp.stdin.write("wp list\n")
        mp.stdin.flush()
        assert wait_for("Requesting 0 waypoints", 30), "".join(lines)
    finally:
        if bridge is not None:
            bridge.terminate()
            bridge.wait(timeout=20)
        if mp.poll() is None:
            mp.stdin.write("exit\n")
            mp.stdin.close()
            try:
                mp.wait(timeout=20)
            except subprocess.TimeoutExpired:
                mp.kill()
                mp.wait()
        reader.join(timeout=5)
    assert not any("fence breach" in line for line in lines), "".join(lines)
