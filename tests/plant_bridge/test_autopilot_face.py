"""The ArduPlane-like MAVLink face: protocol pieces, then a pymavlink client over real UDP.

The face runs in this process (driven frame by frame through ``Bridge.run(max_frames=...)`` with a
lockstep clock), the client is a pymavlink udpin connection on 127.0.0.1: real sockets, real
MAVLink bytes, real JSBSim c172p behind it.
"""

from __future__ import annotations

import hashlib
import math
import os
import socket

import pytest

os.environ["MAVLINK20"] = "1"
from pymavlink import mavutil  # noqa: E402

from plant_bridge.autopilot_face import AutopilotFace  # noqa: E402
from plant_bridge.bridge import Bridge  # noqa: E402
from plant_bridge.clock import LockstepClock  # noqa: E402
from plant_bridge.jsbsim_aircraft import JsbsimAircraft  # noqa: E402
from plant_bridge.mavlink_wire import check_endpoint  # noqa: E402
from plant_bridge.modes import MODE_FBWA, MODE_MANUAL  # noqa: E402
from plant_bridge.params import ParamTable  # noqa: E402
from plant_bridge.rc import (  # noqa: E402
    RcOverrides,
    RcRange,
    angle_to_pwm,
    pwm_to_angle,
    pwm_to_range,
    range_to_pwm,
)
from plant_bridge.signing import load_signing_key  # noqa: E402

M = mavutil.mavlink


def free_udp_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# ------------------------------------------------------------------ pure protocol pieces
def test_pwm_mapping_follows_ardupilot_norm_input():
    r = RcRange(1100, 1500, 1900, False)
    assert pwm_to_angle(1900, r) == 1.0 and pwm_to_angle(1100, r) == -1.0
    assert pwm_to_angle(1500, r) == 0.0 and pwm_to_angle(1700, r) == pytest.approx(0.5)
    assert pwm_to_angle(2100, r) == 1.0  # clipped like RC_Channel::norm_input
    rev = RcRange(1100, 1500, 1900, True)
    assert pwm_to_angle(1700, rev) == pytest.approx(-0.5)
    asym = RcRange(1000, 1400, 2000, False)  # (pwm-trim)/(max-trim) above, /(trim-min) below
    assert pwm_to_angle(1700, asym) == pytest.approx(0.5)
    assert pwm_to_angle(1200, asym) == pytest.approx(-0.5)
    thr = RcRange(1100, 1100, 1900, False)
    assert pwm_to_range(1500, thr) == pytest.approx(0.5) and pwm_to_range(1000, thr) == 0.0
    for v in (-1.0, -0.3, 0.0, 0.42, 1.0):  # servo output is the inverse (to 1 us)
        assert pwm_to_angle(angle_to_pwm(v, asym), asym) == pytest.approx(v, abs=2e-3)
        assert pwm_to_angle(angle_to_pwm(v, rev), rev) == pytest.approx(v, abs=2e-3)
    assert range_to_pwm(0.25, thr) == 1300


def test_override_semantics_zero_releases_max_leaves_and_expires():
    o = RcOverrides()
    o.apply([1800, 1200] + [UINT16 := 65535] * 6, t_s=0.0)
    assert o.active(1, 1.0, 3.0) == 1800 and o.active(2, 1.0, 3.0) == 1200
    assert o.active(3, 1.0, 3.0) is None  # never set
    o.apply([UINT16, 0] + [UINT16] * 6, t_s=1.0)  # ch1 unchanged (and not refreshed), ch2 released
    assert o.active(1, 2.9, 3.0) == 1800 and o.active(2, 1.5, 3.0) is None
    assert o.active(1, 3.0, 3.0) is None  # expired RC_OVERRIDE_TIME after it was last set
    assert o.active(1, 100.0, -1.0) == 1800  # negative RC_OVERRIDE_TIME: never expires
    assert o.active(1, 0.5, 0.0) is None  # zero: overrides disabled
    o.apply([0] * 8 + [1600] + [0] * 9, t_s=5.0)  # ch9+: 0 means "ignore", not "release"
    assert o.active(9, 5.1, 3.0) == 1600
    o.apply([0] * 8 + [65534] + [0] * 9, t_s=5.2)  # 65534 releases ch9+
    assert o.active(9, 5.3, 3.0) is None


def test_every_channels_override_at_once_is_each_channels():
    """``all_active`` (RC_CHANNELS' 18 values) is ``active`` channel by channel, 0 for none."""
    import random

    rng = random.Random(7)
    o = RcOverrides()
    for k in range(200):
        o.apply([rng.choice((0, 65535, 65534, 1000 + k)) for _ in range(18)], t_s=k * 0.1)
        for t_s in (k * 0.1, k * 0.1 + 0.3, k * 0.1 + 5.0):
            for timeout_s in (-1.0, 0.0, 0.25, 3.0):
                assert o.all_active(t_s, timeout_s) == [
                    o.active(ch, t_s, timeout_s) or 0 for ch in range(1, 19)]


def test_param_table_refuses_nan_inf_and_out_of_range():
    p = ParamTable()
    p.add("RC_OVERRIDE_TIME", 3.0, -1.0, 120.0)
    for bad in (float("nan"), float("inf"), -float("inf"), 121.0, -2.0):
        assert not p.set("RC_OVERRIDE_TIME", bad)
        assert p["RC_OVERRIDE_TIME"] == 3.0
    assert p.set("RC_OVERRIDE_TIME", 1.5) and p["RC_OVERRIDE_TIME"] == 1.5
    assert not p.set("NO_SUCH_PARAM", 1.0)


def test_signing_key_file_forms(tmp_path):
    raw = bytes(range(32))
    (tmp_path / "raw").write_bytes(raw)
    (tmp_path / "hex").write_text(raw.hex() + "\n")
    (tmp_path / "phrase").write_text("correct horse\n")
    assert load_signing_key(tmp_path / "raw") == raw
    assert load_signing_key(tmp_path / "hex") == raw
    assert load_signing_key(tmp_path / "phrase") == hashlib.sha256(b"correct horse").digest()
    phrase64 = "z" * 64  # 64 characters, not hex: a passphrase
    (tmp_path / "phrase64").write_text(phrase64)
    assert load_signing_key(tmp_path / "phrase64") == hashlib.sha256(phrase64.encode()).digest()
    with pytest.raises(ValueError, match="missing"):
        load_signing_key(tmp_path / "missing")
    (tmp_path / "blank").write_text(" \n")
    with pytest.raises(ValueError, match="is empty"):
        load_signing_key(tmp_path / "blank")


@pytest.mark.parametrize("spec", ["serial:/dev/ttyS0", "udpout:127.0.0.1", "tcp:host:99999",
                                  "udpin::14550", "14550"])
def test_bad_connection_strings_are_refused(spec):
    with pytest.raises(ValueError, match="connection"):
        check_endpoint(spec)


# ------------------------------------------------------------------ over UDP
class Harness:
    """Face + lockstep bridge in this process, a pymavlink client on 127.0.0.1."""

    def __init__(self, signing_key: bytes | None = None, client_sysid: int = 255) -> None:
        port = free_udp_port()
        self.client = mavutil.mavlink_connection(
            f"udpin:127.0.0.1:{port}", source_system=client_sysid, source_component=190,
            dialect="ardupilotmega")
        self.plant = JsbsimAircraft("c172p", airspeed_mps=50.0, altitude_m=1000.0)
        self.face = AutopilotFace(self.plant, [f"udpout:127.0.0.1:{port}"],
                                  signing_key=signing_key)
        self.bridge = Bridge(self.plant, self.face, LockstepClock(50.0, timeout_s=0.002))
        self.run(2)
        assert self.client.recv_match(type="HEARTBEAT", blocking=True, timeout=2) is not None

    def run(self, frames: int) -> None:
        self.bridge.run(max_frames=self.bridge.summary.frames + frames)

    def drain(self) -> None:
        while self.client.recv_msg() is not None:
            pass

    def expect(self, mtype: str, frames: int = 5, cond=lambda m: True):  # noqa: ANN001, ANN201
        for _ in range(frames):
            self.run(1)
            while (m := self.client.recv_msg()) is not None:
                if m.get_type() == mtype and cond(m):
                    return m
        raise AssertionError(f"no {mtype} within {frames} frames")

    def command(self, cmd: int, *params: float):  # noqa: ANN201
        p = list(params) + [0.0] * (7 - len(params))
        self.drain()
        self.client.mav.command_long_send(1, 1, cmd, 0, *p)
        return self.expect("COMMAND_ACK", cond=lambda m: m.command == cmd)

    def close(self) -> None:
        self.face.close()
        self.client.close()


@pytest.fixture
def h():
    harness = Harness()
    yield harness
    harness.close()


def test_heartbeat_is_arduplane(h):
    hb = h.expect("HEARTBEAT", frames=60)
    assert hb.type == M.MAV_TYPE_FIXED_WING and hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.custom_mode == MODE_MANUAL
    assert hb.base_mode & M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED  # ArduPlane boots disarmed
    assert hb.get_srcSystem() == 1 and hb.get_srcComponent() == M.MAV_COMP_ID_AUTOPILOT1
    assert h.client.mavlink20()


def test_param_list_read_and_set(h):
    h.drain()
    h.client.mav.param_request_list_send(1, 1)
    seen = {}
    for _ in range(40):
        h.run(1)
        while (m := h.client.recv_msg()) is not None:
            if m.get_type() == "PARAM_VALUE":
                seen[m.param_id] = m
    count = next(iter(seen.values())).param_count
    assert len(seen) == count  # every parameter once
    assert sorted(m.param_index for m in seen.values()) == list(range(count))
    assert all(m.param_type == M.MAV_PARAM_TYPE_REAL32 for m in seen.values())
    expected = {"SYSID_THISMAV": 1, "SYSID_MYGCS": 255, "RC_OVERRIDE_TIME": 3, "RCMAP_ROLL": 1,
                "RCMAP_PITCH": 2, "RCMAP_THROTTLE": 3, "RCMAP_YAW": 4, "RC1_MIN": 1100,
                "RC1_TRIM": 1500, "RC1_MAX": 1900, "RC1_REVERSED": 0, "RC3_TRIM": 1100,
                "RC8_MAX": 1900, "SR0_EXTRA1": 1, "SR0_PARAMS": 10, "SIM_AIL_LOSS": 0}
    for name, value in expected.items():
        assert seen[name].param_value == value, name
    for name in h.plant.faults():
        assert name in seen

    h.client.mav.param_request_read_send(1, 1, b"", seen["RC2_TRIM"].param_index)
    m = h.expect("PARAM_VALUE", cond=lambda m: m.param_id == "RC2_TRIM")
    assert m.param_index == seen["RC2_TRIM"].param_index and m.param_value == 1500

    h.client.mav.param_set_send(1, 1, b"SIM_AIL_LOSS", 0.25, M.MAV_PARAM_TYPE_REAL32)
    m = h.expect("PARAM_VALUE", cond=lambda m: m.param_id == "SIM_AIL_LOSS")
    assert m.param_value == 0.25 and m.param_index == 65535  # -1, as GCS::send_parameter_value
    assert h.plant.truth()["SIM_AIL_LOSS"] == 0.25  # reached the plant


@pytest.mark.parametrize("name,bad", [("SIM_AIL_LOSS", float("nan")), ("SIM_AIL_LOSS", 1.5),
                                      ("RC_OVERRIDE_TIME", float("inf")), ("RC1_MIN", -5.0),
                                      ("SYSID_MYGCS", 300.0)])
def test_nan_and_out_of_range_param_set_are_refused(h, name, bad):
    h.client.mav.param_request_read_send(1, 1, name.encode(), -1)
    before = h.expect("PARAM_VALUE", cond=lambda m: m.param_id == name).param_value
    h.client.mav.param_set_send(1, 1, name.encode(), bad, M.MAV_PARAM_TYPE_REAL32)
    m = h.expect("PARAM_VALUE", cond=lambda m: m.param_id == name)
    assert m.param_value == before  # answered with the unchanged value


def test_arm_mode_and_acks(h):
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1).result == M.MAV_RESULT_ACCEPTED  # again
    hb = h.expect("HEARTBEAT", frames=60)
    assert hb.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED and hb.system_status == M.MAV_STATE_ACTIVE
    flag = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert h.command(M.MAV_CMD_DO_SET_MODE, flag, MODE_FBWA).result == M.MAV_RESULT_ACCEPTED
    hb = h.expect("HEARTBEAT", frames=60)
    assert hb.custom_mode == MODE_FBWA and hb.base_mode & M.MAV_MODE_FLAG_STABILIZE_ENABLED
    # a mode ArduPlane has but the fake vehicle does not fly: refused as a failed set_mode
    assert h.command(M.MAV_CMD_DO_SET_MODE, flag, 10).result == M.MAV_RESULT_FAILED
    assert h.command(M.MAV_CMD_DO_SET_MODE, 0, MODE_MANUAL).result == M.MAV_RESULT_UNSUPPORTED
    h.drain()
    h.client.mav.set_mode_send(1, flag, MODE_MANUAL)  # acked with command = 11 (SET_MODE's id)
    ack = h.expect("COMMAND_ACK", cond=lambda m: m.command == M.MAVLINK_MSG_ID_SET_MODE)
    assert ack.result == M.MAV_RESULT_ACCEPTED and h.face.mode == MODE_MANUAL
    # disarming in flight needs the force magic, as AP_Arming_Plane
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0).result == M.MAV_RESULT_FAILED
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 21196).result == M.MAV_RESULT_ACCEPTED
    assert h.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 2).result == M.MAV_RESULT_UNSUPPORTED
    assert h.command(M.MAV_CMD_NAV_TAKEOFF).result == M.MAV_RESULT_UNSUPPORTED
    h.drain()  # COMMAND_INT is handled like COMMAND_LONG
    h.client.mav.command_int_send(1, 1, 0, M.MAV_CMD_DO_SET_MODE, 0, 0, flag, MODE_FBWA, 0, 0,
                                  0, 0, 0)
    ack = h.expect("COMMAND_ACK", cond=lambda m: m.command == M.MAV_CMD_DO_SET_MODE)
    assert ack.result == M.MAV_RESULT_ACCEPTED and h.face.mode == MODE_FBWA


def test_message_interval_request_message_and_data_stream(h):
    att = M.MAVLINK_MSG_ID_ATTITUDE
    assert h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, att, 20000).result == M.MAV_RESULT_ACCEPTED
    h.drain()
    h.run(50)  # one second of sim time at 50 Hz
    n = sum(1 for _ in iter(h.client.recv_msg, None) if _.get_type() == "ATTITUDE")
    assert 49 <= n <= 51  # one per frame (+-1 for the frame boundaries)
    assert h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, att, -1).result == M.MAV_RESULT_ACCEPTED
    h.drain()
    h.run(100)
    assert not any(m.get_type() == "ATTITUDE" for m in iter(h.client.recv_msg, None))
    assert h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, 99999, 1000).result == M.MAV_RESULT_DENIED
    # REQUEST_DATA_STREAM sets the SR group rate: EXTRA2 (VFR_HUD) at 10 Hz
    h.client.mav.request_data_stream_send(1, 1, M.MAV_DATA_STREAM_EXTRA2, 10, 1)
    h.run(2)
    h.drain()
    h.run(100)
    n = sum(1 for _ in iter(h.client.recv_msg, None) if _.get_type() == "VFR_HUD")
    assert 19 <= n <= 21 and h.face.params["SR0_EXTRA2"] == 10
    ack = h.command(M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    assert ack.result == M.MAV_RESULT_ACCEPTED
    h.client.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0,
                                   M.MAVLINK_MSG_ID_HOME_POSITION, 0, 0, 0, 0, 0, 0)
    home = h.expect("HOME_POSITION")
    assert home.latitude == pytest.approx(-35.363261e7, abs=2)
    assert h.command(M.MAV_CMD_REQUEST_MESSAGE, 424242).result == M.MAV_RESULT_FAILED


def test_manual_override_drives_servo_output_and_wrong_sysid_is_ignored(h):
    att = M.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW
    assert h.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, att, 20000).result == M.MAV_RESULT_ACCEPTED
    intruder = mavutil.mavlink.MAVLink(None, srcSystem=42, srcComponent=190)
    pkt = intruder.rc_channels_override_encode(1, 1, 1900, 1100, 1900, 1900, *([65535] * 4))
    h.client.write(pkt.pack(intruder))
    h.run(3)
    assert h.face.counters.overrides_wrong_sysid == 1 and h.face.overridden("ROLL") is None
    h.client.mav.rc_channels_override_send(1, 1, 1900, 1300, 1500, 1700, *([65535] * 4))
    h.run(2)
    h.drain()
    s = h.expect("SERVO_OUTPUT_RAW")
    # MANUAL: RC1 1900 -> aileron +1 -> SERVO1 1900; RC2 1300 -> -0.5 -> 1300; RC3 1500 on a
    # 1100..1900 throttle -> 0 while disarmed (ArduPlane cuts the motor); RC4 1700 -> 1700
    assert (s.servo1_raw, s.servo2_raw, s.servo3_raw, s.servo4_raw) == (1900, 1300, 1100, 1700)
    rc = h.expect("RC_CHANNELS", frames=60)
    assert (rc.chan1_raw, rc.chan2_raw, rc.chan4_raw) == (1900, 1300, 1700)


def test_messages_the_vehicle_does_not_act_on_are_counted_not_decoded(h):
    codec = mavutil.mavlink.MAVLink(None, srcSystem=255, srcComponent=191)
    named = codec.named_value_float_encode(0, b"lat_phi_r", 0.5).pack(codec)
    override = codec.rc_channels_override_encode(1, 1, 1700, *([65535] * 7)).pack(codec)
    before = dict(h.face.counters.as_dict())
    h.client.write(named)
    h.client.write(named + named)  # two whole frames in one datagram: ignored together
    h.client.write(named + override)  # a handled message inside: the parser takes the lot
    h.client.write(named[:-4])  # a cut frame: the parser sees (and counts) it
    h.run(2)
    c = h.face.counters
    assert c.ignored - before["ignored"] == 2
    assert c.messages - before["messages"] == 2  # the NAMED_VALUE_FLOAT and the override
    assert c.truncated - before["truncated"] == 1
    assert h.face.overridden("ROLL") == 1700


def test_signing_rejects_unsigned_wrong_key_and_replay():
    key = hashlib.sha256(b"fake vehicle key").digest()
    h = Harness(signing_key=key)
    try:
        ctrl = dict(target_system=1, target_component=1)
        h.client.mav.rc_channels_override_send(*ctrl.values(), 1900, *([65535] * 7))  # unsigned
        h.run(3)
        assert h.face.overridden("ROLL") is None and h.face.counters.unsigned_rejected >= 1
        bad = mavutil.mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        bad.signing.secret_key = hashlib.sha256(b"wrong").digest()
        bad.signing.sign_outgoing = True
        bad.signing.timestamp = 10**12
        h.client.write(bad.rc_channels_override_encode(1, 1, 1900, *([65535] * 7)).pack(bad))
        h.run(3)
        assert h.face.overridden("ROLL") is None and h.face.counters.bad_signature == 1
        h.client.setup_signing(key, sign_outgoing=True)
        good = h.client.mav.rc_channels_override_encode(1, 1, 1800, *([65535] * 7))
        frame = good.pack(h.client.mav)
        h.client.write(frame)
        h.run(3)
        assert h.face.overridden("ROLL") == 1800  # the signed one is obeyed
        h.client.mav.rc_channels_override_send(1, 1, 0, *([65535] * 7))  # release, signed
        h.run(3)
        assert h.face.overridden("ROLL") is None
        h.client.write(frame)  # the same signed frame again: a replay
        h.run(3)
        assert h.face.overridden("ROLL") is None and h.face.counters.replayed == 1
        # and the face's own frames are signed with the key
        hb = h.expect("HEARTBEAT", frames=60)
        assert hb._signed
    finally:
        h.close()


def test_face_refuses_unknown_start_mode_and_no_endpoint():
    plant = JsbsimAircraft("c172p")
    with pytest.raises(ValueError, match="mode"):
        AutopilotFace(plant, ["udpout:127.0.0.1:9"], start_mode=10)
    with pytest.raises(ValueError, match="endpoint"):
        AutopilotFace(plant, [])
    assert math.isfinite(plant.state().alt_msl_m)


# ------------------------------------------------------------------ clocks
def test_lockstep_clock_waits_for_answers_then_free_runs_without_companion():
    import time

    from plant_bridge.clock import parse_clock

    clock = LockstepClock(50.0, timeout_s=0.05, absent_after=3)
    clock.start()
    t0 = time.monotonic()
    for _ in range(3):  # no answer: each frame waits the full timeout
        clock.wait_frame(lambda t: time.sleep(min(t, 0.01)), lambda: False)
    waited = time.monotonic() - t0
    t1 = time.monotonic()
    for _ in range(100):  # companion deemed absent: no more waiting
        clock.wait_frame(lambda t: None, lambda: False)
    free = time.monotonic() - t1
    assert clock.timeouts == 3 and waited >= 0.15 and free < 0.05
    clock.wait_frame(lambda t: None, lambda: True)  # an answer: present again
    assert clock.companion_present
    assert parse_clock("speedup=4", 50.0).period_s == pytest.approx(1 / 200)
    for bad in ("speedup=0", "speedup=x", "fast"):
        with pytest.raises(ValueError, match="clock"):
            parse_clock(bad, 50.0)
