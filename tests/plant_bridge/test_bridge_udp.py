"""``plant-bridge`` as a separate process, a pymavlink client over UDP on 127.0.0.1.

Real time where the rate is the point; lockstep (the client answers every frame) for the flight
checks, so they are fast and deterministic.
"""

from __future__ import annotations

import csv
import math
import os
import signal
import socket
import subprocess
import sys
import time

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

M = mavutil.mavlink
NOOP = [65535] * 8  # an override that changes (and refreshes) nothing: a lockstep answer only


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def spawn(*args: str) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-m", "plant_bridge.cli", *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def finish(proc: subprocess.Popen, sig: int = signal.SIGINT) -> tuple[int, str]:
    if proc.poll() is None:
        proc.send_signal(sig)
    try:
        _, err = proc.communicate(timeout=15)
    except subprocess.TimeoutExpired:
        proc.kill()
        _, err = proc.communicate()
        raise AssertionError(f"plant-bridge did not stop on signal {sig}: {err}") from None
    return proc.returncode, err


def client(port: int) -> mavutil.mavfile:
    return mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255,
                                      source_component=190, dialect="ardupilotmega")


def command(c: mavutil.mavfile, cmd: int, *params: float, timeout: float = 5.0):  # noqa: ANN201
    p = list(params) + [0.0] * (7 - len(params))
    c.mav.command_long_send(1, 1, cmd, 0, *p)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = c.recv_match(type="COMMAND_ACK", blocking=True, timeout=0.5)
        if m is not None and m.command == cmd:
            return m
    raise AssertionError(f"no COMMAND_ACK for {cmd}")


def param(c: mavutil.mavfile, name: str, value: float | None = None,
          timeout: float = 5.0) -> float:
    if value is None:
        c.mav.param_request_read_send(1, 1, name.encode(), -1)
    else:
        c.mav.param_set_send(1, 1, name.encode(), value, M.MAV_PARAM_TYPE_REAL32)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        m = c.recv_match(type="PARAM_VALUE", blocking=True, timeout=0.5)
        if m is not None and m.param_id == name:
            return m.param_value
    raise AssertionError(f"no PARAM_VALUE for {name}")


def test_realtime_rate_params_arm_and_mode(tmp_path):
    port = free_udp_port()
    c = client(port)
    log = tmp_path / "truth.csv"
    proc = spawn("--aircraft", "c172p", "--out", f"udpout:127.0.0.1:{port}", "--clock",
                 "realtime", "--duration-s", "60", "--truth-log", str(log))
    try:
        hb = c.recv_match(type="HEARTBEAT", blocking=True, timeout=20)
        assert hb is not None and hb.type == M.MAV_TYPE_FIXED_WING
        ack = command(c, M.MAV_CMD_SET_MESSAGE_INTERVAL, M.MAVLINK_MSG_ID_ATTITUDE, 20000)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        c.recv_match(type="ATTITUDE", blocking=True, timeout=2)
        n, t0 = 0, time.monotonic()
        stamps = []
        while time.monotonic() - t0 < 3.0:
            m = c.recv_match(type="ATTITUDE", blocking=True, timeout=0.5)
            if m is not None:
                n += 1
                stamps.append(m.time_boot_ms)
        rate = n / (time.monotonic() - t0)
        print(f"ATTITUDE measured at {rate:.2f} Hz")
        assert 45.0 <= rate <= 55.0  # the brief's 50 +- 5 Hz, wall clock
        assert all(b - a == 20 for a, b in zip(stamps, stamps[1:], strict=False))  # every frame

        assert param(c, "RC_OVERRIDE_TIME") == 3.0
        assert param(c, "RC_OVERRIDE_TIME", 2.5) == 2.5
        assert param(c, "RC_OVERRIDE_TIME") == 2.5
        ack = command(c, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack.result == M.MAV_RESULT_ACCEPTED
        flag = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        assert command(c, M.MAV_CMD_DO_SET_MODE, flag, 5).result == M.MAV_RESULT_ACCEPTED
        end = time.monotonic() + 3
        while time.monotonic() < end:
            hb = c.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            if hb is not None and hb.custom_mode == 5:
                break
        assert hb.custom_mode == 5 and hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
    finally:
        code, err = finish(proc, signal.SIGTERM)
        c.close()
    assert code == 0, err
    rows = list(csv.DictReader(log.open()))
    assert len(rows) > 150 and rows[-1]["cmd_throttle"] != ""  # flushed, last row complete
    assert rows[-1]["mode"] == "5" and rows[-1]["armed"] == "1"


class LockstepCompanion:
    """Answers every frame (on ATTITUDE) with the override ``self.channels``; keeps the states."""

    def __init__(self, port: int) -> None:
        self.c = client(port)  # bound before the bridge starts, so nothing is lost
        self.channels = list(NOOP)
        self.frames: list[dict] = []
        self.latest: dict[str, object] = {}
        self.inbox: list[object] = []  # replies (PARAM_VALUE, COMMAND_ACK, ...) in order

    def start(self) -> None:
        """Wait for the bridge, ask for 50 Hz telemetry and answer frame 0."""
        hb = self.c.recv_match(type="HEARTBEAT", blocking=True, timeout=20)
        assert hb is not None
        for msgid in (M.MAVLINK_MSG_ID_ATTITUDE, M.MAVLINK_MSG_ID_VFR_HUD,
                      M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT):
            self.c.mav.command_long_send(1, 1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 0, msgid, 20000,
                                         0, 0, 0, 0, 0)
        self.c.mav.rc_channels_override_send(1, 1, *NOOP)

    def frame(self) -> dict:
        """Wait for the next frame's ATTITUDE, answer it, return what that frame showed."""
        while True:
            m = self.c.recv_match(blocking=True, timeout=5)
            assert m is not None, "the bridge stopped sending"
            self.latest[m.get_type()] = m
            if m.get_type() in ("PARAM_VALUE", "COMMAND_ACK", "STATUSTEXT"):
                self.inbox.append(m)
            if m.get_type() == "ATTITUDE":
                self.c.mav.rc_channels_override_send(1, 1, *self.channels)
                row = {"t": m.time_boot_ms / 1000.0, "roll": m.roll, "p": m.rollspeed,
                       "q": m.pitchspeed, "r": m.yawspeed, "pitch": m.pitch}
                for key, name, field in (("alt", "VFR_HUD", "alt"), ("v", "VFR_HUD", "airspeed"),
                                         ("servo1", "SERVO_OUTPUT_RAW", "servo1_raw")):
                    msg = self.latest.get(name)
                    row[key] = getattr(msg, field) if msg is not None else math.nan
                self.frames.append(row)
                return row

    def fly(self, seconds: float, **chan: int) -> list[dict]:
        for k, v in chan.items():
            self.channels[int(k[2:]) - 1] = v
        return [self.frame() for _ in range(int(round(seconds * 50)))]

    def close(self) -> None:
        self.c.close()


def lockstep_bridge(port: int, *extra: str) -> subprocess.Popen:
    return spawn("--aircraft", "c172p", "--out", f"udpout:127.0.0.1:{port}", "--clock",
                 "lockstep", "--lockstep-timeout-s", "2", "--armed", "--duration-s", "120",
                 *extra)


def test_manual_overrides_move_the_aircraft_and_the_stabilizer_takes_over():
    port = free_udp_port()
    comp = LockstepCompanion(port)
    proc = lockstep_bridge(port)
    try:
        comp.start()
        comp.fly(1.0)
        start_alt = comp.frames[-1]["alt"]
        # right aileron (RC1 above trim): roll rate positive within 0.5 s
        pulse = comp.fly(0.5, ch1=1700)
        assert max(f["p"] for f in pulse) > 0.05 and pulse[-1]["p"] > 0
        comp.fly(3.0, ch1=0)  # 0 releases: the stabilizer levels the wings again
        pulse = comp.fly(0.5, ch2=1700)  # RC2 above trim: nose up
        assert max(f["q"] for f in pulse) > 0.03 and pulse[-1]["q"] > 0
        comp.fly(3.0, ch2=0)
        pulse = comp.fly(0.5, ch4=1700)  # RC4 above trim: nose right
        assert max(f["r"] for f in pulse) > 0.02 and pulse[-1]["r"] > 0
        comp.fly(3.0, ch4=0)
        v0 = comp.frames[-1]["v"]
        comp.fly(3.0, ch3=1900)  # full throttle: faster
        v1 = comp.frames[-1]["v"]
        comp.fly(3.0, ch3=1100)  # idle: slower
        v2 = comp.frames[-1]["v"]
        assert v1 > v0 + 0.5 and v2 < v1 - 0.5
        comp.fly(1.0, ch3=0)
        # abandon the aircraft in a bank: full right aileron, then no more refreshes
        comp.fly(1.0, ch1=1900)
        assert comp.frames[-1]["roll"] > math.radians(15)
        t_last = comp.frames[-1]["t"]
        after = comp.fly(3.0 + 0.5 + 0.2, ch1=65535)  # answers only (65535 leaves it unchanged)
        # the override lapses RC_OVERRIDE_TIME (3 s) after it was last set, the stabilizer takes
        # the aileron back within 3.5 s: SERVO1 leaves full deflection (1900)
        took_over = [f["t"] for f in after if f["servo1"] < 1800]
        assert took_over and took_over[0] - t_last <= 3.5
        later = comp.fly(10.0)
        # ten seconds later: wings level (5 deg), above the start altitude minus 100 m
        assert abs(math.degrees(later[-1]["roll"])) < 5.0
        assert later[-1]["alt"] > start_alt - 100.0
    finally:
        comp.close()
        code, err = finish(proc)
    assert code == 0, err


def aileron_response(comp: LockstepCompanion) -> float:
    """Mean roll rate (rad/s, minus the one before) over a 0.5 s half-right-aileron pulse.

    The roll rate, not the bank change: the bank reached also carries what the stabilizer-held
    rudder and the trim aileron (which loses its effect too) add, the rate is the direct
    response to the surface."""
    before = comp.frames[-1]["p"]
    pulse = comp.fly(0.5, ch1=1700)
    comp.fly(4.0, ch1=0)
    return sum(f["p"] for f in pulse) / len(pulse) - before


def test_sim_ail_loss_set_over_mavlink_cuts_the_roll_response():
    port = free_udp_port()
    comp = LockstepCompanion(port)
    proc = lockstep_bridge(port)
    try:
        comp.start()
        comp.fly(1.0)
        healthy = aileron_response(comp)
        comp.c.mav.param_set_send(1, 1, b"SIM_AIL_LOSS", 0.8, M.MAV_PARAM_TYPE_REAL32)
        comp.fly(0.2)
        replies = [m for m in comp.inbox if m.get_type() == "PARAM_VALUE"]
        assert replies and replies[-1].param_id == "SIM_AIL_LOSS"
        assert replies[-1].param_value == pytest.approx(0.8)
        comp.fly(1.0)
        damaged = aileron_response(comp)
        ratio = damaged / healthy
        print(f"mean roll rate healthy {healthy:.3f}, 80% loss {damaged:.3f} rad/s: {ratio:.3f}")
        # 80 % loss of aileron effectiveness: about 20 % of the healthy response; +-0.07 for the
        # other axes (stabilizer-held elevator, rudder) and the small state differences
        assert healthy > 0.1 and 0.13 < ratio < 0.27
    finally:
        comp.close()
        code, err = finish(proc)
    assert code == 0, err


def test_lockstep_is_deterministic(tmp_path):
    logs = []
    for run in range(2):
        port = free_udp_port()
        log = tmp_path / f"truth{run}.csv"
        comp = LockstepCompanion(port)
        proc = lockstep_bridge(port, "--truth-log", str(log))
        try:
            comp.start()
            comp.fly(1.0)
            comp.fly(0.6, ch1=1800, ch2=1600)
            comp.fly(1.0, ch1=0, ch2=0)
        finally:
            comp.close()
            code, err = finish(proc)
        assert code == 0, err
        logs.append([r for r in csv.DictReader(log.open()) if float(r["t_s"]) <= 2.5])
    assert len(logs[0]) == 125 and logs[0] == logs[1]  # same inputs, same flight, bit for bit


@pytest.mark.parametrize("args,needle", [
    (["--out", "serial:/dev/null"], "connection"),
    (["--out", "udpout:127.0.0.1:14550", "--clock", "warp"], "--clock"),
    (["--out", "udpout:127.0.0.1:14550", "--rate-hz", "nan"], "finite"),
    (["--out", "udpout:127.0.0.1:14550", "--rate-hz", "200"], "sim-rate"),
    (["--out", "udpout:127.0.0.1:14550", "--aircraft", "no_such_plane"], "aircraft"),
    (["--out", "udpout:127.0.0.1:14550", "--signing-key", "/nonexistent/key"], "signing key"),
    (["--airspeed-mps", "50"], "--out"),
])
def test_user_errors_give_one_line_and_exit_2(args, needle):
    proc = subprocess.run([sys.executable, "-m", "plant_bridge.cli", *args], capture_output=True,
                          text=True, timeout=60)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_bad_scenario_file_is_one_line(tmp_path):
    bad = tmp_path / "faults.toml"
    bad.write_text('[[fault]]\nt_s = 1.0\nname = "SIM_NO_SUCH"\nvalue = 0.5\n')
    proc = subprocess.run([sys.executable, "-m", "plant_bridge.cli", "--out",
                           "udpout:127.0.0.1:14550", "--scenario", str(bad)],
                          capture_output=True, text=True, timeout=60)
    lines = proc.stderr.strip().splitlines()
    assert proc.returncode == 2 and len(lines) == 1 and "faults.toml" in lines[0], proc.stderr


def test_scenario_faults_reach_the_truth_log(tmp_path):
    scen = tmp_path / "faults.toml"
    scen.write_text('[[fault]]\nt_s = 1.0\nname = "SIM_AIL_LOSS"\nvalue = 0.5\n')
    log = tmp_path / "truth.csv"
    proc = subprocess.run([sys.executable, "-m", "plant_bridge.cli", "--out",
                           f"udpout:127.0.0.1:{free_udp_port()}", "--clock", "lockstep",
                           "--lockstep-timeout-s", "0.01", "--duration-s", "2", "--scenario",
                           str(scen), "--truth-log", str(log)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    rows = list(csv.DictReader(log.open()))
    assert len(rows) == 100  # 2 s at 50 Hz, one row per frame
    loss = {round(float(r["t_s"]), 2): float(r["SIM_AIL_LOSS"]) for r in rows}
    assert loss[0.98] == 0.0 and loss[1.02] == 0.5  # set at the frame starting at 1.0 s


def test_speedup_clock_runs_n_times_real_time():
    proc = subprocess.run([sys.executable, "-m", "plant_bridge.cli", "--out",
                           f"udpout:127.0.0.1:{free_udp_port()}", "--clock", "speedup=5",
                           "--duration-s", "10"], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    factor = float(proc.stderr.split("(x", 1)[1].split(")", 1)[0])
    assert 4.5 < factor < 5.2  # 10 s of sim in about 2 s of wall time


def test_udp_and_tcp_endpoints_at_once_replies_go_to_the_asker():
    udp_port = free_udp_port()
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        tcp_port = s.getsockname()[1]
    u = client(udp_port)
    proc = spawn("--out", f"udpout:127.0.0.1:{udp_port}", "--out", f"tcpin:127.0.0.1:{tcp_port}",
                 "--duration-s", "30")
    t = None
    try:
        assert u.recv_match(type="HEARTBEAT", blocking=True, timeout=20) is not None
        t = mavutil.mavlink_connection(f"tcp:127.0.0.1:{tcp_port}", source_system=255,
                                       source_component=191, dialect="ardupilotmega")
        assert t.recv_match(type="HEARTBEAT", blocking=True, timeout=5) is not None  # to all
        t.mav.param_request_read_send(1, 1, b"RCMAP_YAW", -1)
        m = t.recv_match(type="PARAM_VALUE", blocking=True, timeout=5)
        assert m is not None and m.param_id == "RCMAP_YAW" and m.param_value == 4
        time.sleep(0.3)
        assert all(x.get_type() != "PARAM_VALUE" for x in iter(u.recv_msg, None))  # asker only
    finally:
        code, err = finish(proc)
        u.close()
        if t is not None:
            t.close()
    assert code == 0, err


def test_same_flight_in_speedup_and_lockstep(tmp_path):
    rows = []
    for clock in ("speedup=20", "lockstep"):
        log = tmp_path / f"{clock.replace('=', '')}.csv"
        proc = subprocess.run([sys.executable, "-m", "plant_bridge.cli", "--out",
                               f"udpout:127.0.0.1:{free_udp_port()}", "--clock", clock,
                               "--lockstep-timeout-s", "0.01", "--armed", "--duration-s", "3",
                               "--truth-log", str(log)], capture_output=True, text=True,
                              timeout=60)
        assert proc.returncode == 0, proc.stderr
        rows.append(list(csv.DictReader(log.open())))
    # no companion, so the same (absent) inputs: the same 150 frames, bit for bit
    assert len(rows[0]) == 150 and rows[0] == rows[1]
