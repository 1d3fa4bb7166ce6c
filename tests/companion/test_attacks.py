"""Attacks on a flying companion from the vehicle's own address (a router, a glitch, a spoof):
real plant-bridge (JSBSim c172p, lockstep) and companion processes, judged on the plant's
truth log (issue 11 items 2, 3, 5, 6, 14)."""

import time

import pytest
from flight_harness import fly, vehicle_mav
from pymavlink.dialects.v20 import ardupilotmega as mavlink


def once_at(t_ms, make):
    """A relay hook injecting ``make(attitude)`` once, after the first ATTITUDE at or after
    vehicle time ``t_ms``."""
    done = []

    def hook(msg):
        if msg.get_type() == "ATTITUDE" and msg.time_boot_ms >= t_ms and not done:
            done.append(msg.time_boot_ms)
            return True, make(msg)
        return True, []
    return hook


def spoofed_attitude(rollspeed):
    mav = vehicle_mav()

    def make(att):
        return [mavlink.MAVLink_attitude_message(
            att.time_boot_ms + 10, att.roll, att.pitch, att.yaw, rollspeed, att.pitchspeed,
            att.yawspeed).pack(mav)]
    return make


@pytest.mark.parametrize("rollspeed,rule", [(10.0, "out of bounds"), (3.0, "p 3 rad/s")])
def test_one_outlier_never_reaches_the_law(tmp_path, rollspeed, rule):
    """One ATTITUDE with rollspeed 10 rad/s from the vehicle at 2 s: before the gate it drove
    IR-MRAC's adaptive aileron term to +-40 and the bank to 60 deg; now it is rejected (by
    the bounds; 3 rad/s by the change against the model's prediction), the last override
    held, and the true bank stays within 5 deg of the commanded 0."""
    f = fly(tmp_path, duration_s=8.0, hook=once_at(2000, spoofed_attitude(rollspeed)),
            companion_args=["--engage-now"])
    assert f.max_bank_deg() < 5.0
    assert f"rejected ATTITUDE {rule}" in f.text, f.text
    assert "DISENGAGED" not in f.text.replace("DISENGAGED: stop requested", "")


def test_a_stream_that_stops_is_stale_by_itself(tmp_path):
    """VFR_HUD stops at 3 s (a GCS set SR0_EXTRA2 = 0) while ATTITUDE flows: the companion
    hands back within stale_s (0.3 s) + a frame of vehicle time, naming the stream."""

    def hook(msg):
        return not (msg.get_type() == "VFR_HUD" and msg.time_boot_ms_hint >= 3000), []

    clock = {"t": 0}

    def hook_with_clock(msg):
        if msg.get_type() == "ATTITUDE":
            clock["t"] = msg.time_boot_ms
        msg.time_boot_ms_hint = clock["t"]
        return hook(msg)

    f = fly(tmp_path, duration_s=5.0, hook=hook_with_clock, companion_args=["--engage-now"])
    times = f.event_times("DISENGAGED: VFR_HUD stale")
    assert times and 3.0 <= times[0] <= 3.0 + 0.3 + 0.04, f.text


def test_one_forged_signed_frame_does_not_cut_the_link(tmp_path):
    """Signing on: one HEARTBEAT claiming 1/1 with a bad signature and today's timestamp
    made every later genuine frame a 'replay' (ATTITUDE stale for good). Only a valid
    signature may advance a stream's timestamp: the flight goes on, engaged."""
    key = tmp_path / "key.txt"
    key.write_text("correct horse battery staple\n")
    forged = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    forged.signing.secret_key = b"\x01" * 32
    forged.signing.sign_outgoing = True
    forged.signing.link_id = 0
    forged.signing.timestamp = int((time.time() - 1420070400) * 100000) + 10**8

    def make(att):
        return [forged.heartbeat_encode(1, 3, 129, 0, 4).pack(forged)]

    f = fly(tmp_path, duration_s=5.0, hook=once_at(2000, make),
            companion_args=["--engage-now", "--signing-key", str(key)],
            bridge_args=["--signing-key", str(key)])
    assert f.returncode == 0, f.text
    assert "DISENGAGED" not in f.text.replace("DISENGAGED: stop requested", ""), f.text
    assert f.counters["overrides_accepted"] > 200  # every frame of the 5 s flown, obeyed


def test_a_clock_jump_is_one_rejected_sample(tmp_path):
    """One ATTITUDE with time_boot_ms 0xFFFFFF00 made a --duration-s companion exit at once:
    now it is rejected, and the companion flies to the end of its duration."""
    mav = vehicle_mav()

    def make(att):
        return [mavlink.MAVLink_attitude_message(0xFFFFFF00, att.roll, att.pitch, att.yaw,
                                                 att.rollspeed, att.pitchspeed,
                                                 att.yawspeed).pack(mav)]

    f = fly(tmp_path, duration_s=5.0, hook=once_at(2000, make), companion_args=["--engage-now"])
    assert "rejected ATTITUDE clock jump" in f.text
    assert f.returncode == 0
    stop = f.event_times("DISENGAGED: stop requested")
    assert stop and stop[0] >= 4.8, f.text  # flew to its duration (4.9 s), not to the jump
    assert f.max_bank_deg() < 5.0


def test_refused_commands_are_said_at_most_once_a_second(tmp_path):
    """10,000 out-of-limit SET_ATTITUDE_TARGET (bank 80 deg) in a flight: refused, one
    STATUSTEXT a second at most, with the count."""
    gcs = mavlink.MAVLink(None, srcSystem=250, srcComponent=190)
    q = [0.7071, 0.7071, 0.0, 0.0]  # 90 deg bank
    burst = [mavlink.MAVLink_set_attitude_target_message(0, 255, 191, 0, q, 0, 0, 0, 0.5)
             .pack(gcs) for _ in range(100)]
    sent = []

    def hook(msg):
        if msg.get_type() == "ATTITUDE" and 1000 <= msg.time_boot_ms < 3000:
            sent.append(len(burst))
            return True, burst
        return True, []

    f = fly(tmp_path, duration_s=4.0, hook=hook, companion_args=["--engage-now"])
    refused = [line for line in f.text.splitlines() if "refused bank 90" in line]
    assert sum(sent) == 10000
    assert 1 <= len(refused) <= 30, refused  # the flight took at most 30 s of wall time
    assert "since the last notice" in "".join(refused[1:]) or len(refused) == 1


def test_a_stream_rate_cut_by_another_gcs_is_asked_for_again(tmp_path):
    """At 2 s a ground station sets ATTITUDE to 4 Hz (as MAVProxy's stream requests do): the
    companion measures the rate on the vehicle clock, asks for 50 Hz again at once and flies
    on, the bank within the envelope."""
    gcs = mavlink.MAVLink(None, srcSystem=250, srcComponent=190)
    cut = mavlink.MAVLink_command_long_message(
        1, 1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 0, mavlink.MAVLINK_MSG_ID_ATTITUDE,
        250000, 0, 0, 0, 0, 0).pack(gcs)
    relay_ref, done = [], []

    def hook(msg):
        if msg.get_type() == "ATTITUDE" and msg.time_boot_ms >= 2000 and not done:
            done.append(msg.time_boot_ms)
            relay_ref[0].to_vehicle(cut)
        return True, []

    f = fly(tmp_path, duration_s=5.0, hook=hook, clock="realtime",
            bridge_args=["--wait-for-companion-s", "0"], companion_args=["--engage-now"],
            during=lambda relay, companion: relay_ref.append(relay))
    from pymavlink import mavutil

    log = mavutil.mavlink_connection(str(tmp_path / "c.tlog"), dialect="ardupilotmega")
    times = []
    while (m := log.recv_match(type="ATTITUDE")) is not None:
        times.append(m.time_boot_ms)
    assert sum(3000 <= t < 4000 for t in times) >= 45  # back at 50 Hz within the second
    assert done and "ATTITUDE at" in f.text and "asked again for 50 Hz" in f.text, f.text
    assert "DISENGAGED" not in f.text.replace("DISENGAGED: stop requested", ""), f.text
    assert f.max_bank_deg() < 30.0
