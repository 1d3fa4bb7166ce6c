"""When the companion takes and hands back control (issue 11 items 4, 16, 17): only on a
pilot's act after it runs, only while the vehicle is seen obeying, and never after a stall on
stale frames. Real plant-bridge and companion processes; a ground station scripted through the
relay (as a GCS routed to the autopilot); judged on the plant's truth log and the vehicle's
counters."""

import signal
import time

from flight_harness import fly
from pymavlink.dialects.v20 import ardupilotmega as mavlink

GCS = mavlink.MAVLink(None, srcSystem=250, srcComponent=190)
REALTIME = ["--wait-for-companion-s", "0"]


def set_mode(relay, mode):
    relay.to_vehicle(GCS.command_long_encode(1, 1, mavlink.MAV_CMD_DO_SET_MODE, 0, 1, mode,
                                             0, 0, 0, 0, 0).pack(GCS))


def set_param(relay, name, value):
    relay.to_vehicle(GCS.param_set_encode(1, 1, name.encode(), value,
                                          mavlink.MAV_PARAM_TYPE_REAL32).pack(GCS))


def statustexts(relay):
    return [m.text for m in list(relay.from_companion) if m.get_type() == "STATUSTEXT"]


def wait_for(relay, needle, timeout_s=60.0):
    deadline = time.monotonic() + timeout_s
    while not any(needle in t for t in statustexts(relay)):
        assert time.monotonic() < deadline, f"no {needle!r}: {statustexts(relay)}"
        time.sleep(0.02)


def test_engages_only_on_the_pilots_act(tmp_path):
    """Armed in MANUAL before the companion starts: it waits, says so, and engages only
    after the pilot's FBWA -> MANUAL; not one override is obeyed before."""
    seen = {}

    def pilot(relay, companion):
        wait_for(relay, "waiting for the pilot")
        time.sleep(1.0)
        seen["flying_before"] = sum(
            1 for m in list(relay.from_companion) if m.get_type() == "RC_CHANNELS_OVERRIDE"
            and 0 < m.chan1_raw < 65535)
        set_mode(relay, 5)
        time.sleep(1.5)  # the mode is heard in the 1 Hz HEARTBEAT
        set_mode(relay, 0)

    f = fly(tmp_path, duration_s=7.0, clock="realtime", bridge_args=REALTIME, during=pilot)
    assert seen["flying_before"] == 0
    engaged = f.event_times("ENGAGED")
    waiting = f.event_times("waiting for the pilot")
    assert waiting and engaged and engaged[0] > waiting[0] + 2.4, f.text
    assert f.returncode == 0 and f.counters["overrides_accepted"] > 0


def test_never_engaged_exits_nonzero(tmp_path):
    f = fly(tmp_path, duration_s=3.0, clock="realtime", bridge_args=REALTIME)
    assert "ENGAGED" not in f.text.replace("DISENGAGED", "")
    assert f.returncode == 3 and "never flew" in f.text


def test_overrides_rejected_from_the_start_hand_back_within_half_a_second(tmp_path):
    """SYSID_MYGCS is not ours: the vehicle rejects every override. The companion says so at
    connect, hands back within 0.5 s of engaging naming the likely cause, exits nonzero."""

    def gcs(relay, companion):
        while relay.vehicle_addr is None:
            time.sleep(0.01)
        set_param(relay, "SYSID_MYGCS", 200.0)

    f = fly(tmp_path, duration_s=4.0, clock="realtime", bridge_args=REALTIME, during=gcs,
            companion_args=["--engage-now"])
    engaged = f.event_times("ENGAGED")
    handed = f.event_times("DISENGAGED: vehicle not taking our overrides")
    assert engaged and handed and handed[0] - engaged[0] <= 0.5 + 0.04, f.text
    assert "SYSID_MYGCS" in f.text[f.text.index("DISENGAGED: vehicle not"):]
    assert f.returncode == 3 and "never flew" in f.text
    assert f.counters["overrides_accepted"] == 0


def test_another_override_source_takes_over_and_the_companion_hands_back(tmp_path):
    """At 2 s a ground station (sysid 200) makes itself SYSID_MYGCS and overrides: the
    vehicle obeys it, not us; the companion hands back within 0.5 s (and a frame)."""
    changed = {}
    other = mavlink.MAVLink(None, srcSystem=200, srcComponent=190)

    def hook(msg):
        if msg.get_type() == "ATTITUDE" and msg.time_boot_ms >= 2000 and not changed:
            changed["t"] = msg.time_boot_ms / 1000.0
            set_param(relay_ref[0], "SYSID_MYGCS", 200.0)
            relay_ref[0].to_vehicle(other.rc_channels_override_encode(
                1, 1, 1500, 1500, 1500, 1500, 65535, 65535, 65535, 65535).pack(other))
        return True, []

    relay_ref = []
    # real time: a lockstep vehicle would stop at the first rejected answer (then the
    # companion hands back for stale telemetry, as it should, but that is not this check)
    f = fly(tmp_path, duration_s=4.0, hook=hook, companion_args=["--engage-now"],
            clock="realtime", bridge_args=REALTIME,
            during=lambda relay, companion: relay_ref.append(relay))
    handed = f.event_times("DISENGAGED: vehicle not taking our overrides")
    assert handed and changed["t"] < handed[0] <= changed["t"] + 0.5 + 0.06, f.text
    assert f.returncode == 0  # it flew until then
    assert f.max_bank_deg() < 30.0


def test_a_stall_never_flies_the_backlog(tmp_path):
    """The companion stopped (SIGSTOP) for 2 s in a real-time flight: on resuming it does not
    fly the frames queued meanwhile (the socket keeps about the first second of them); it
    hands back at the first, naming the stall (or, if the newest frames came in a later read,
    the jump of the vehicle's clock past the dropped ones)."""

    def stall(relay, companion):
        wait_for(relay, "ENGAGED")
        time.sleep(1.0)
        companion.send_signal(signal.SIGSTOP)
        time.sleep(2.0)
        n = len(relay.from_companion)
        companion.send_signal(signal.SIGCONT)
        time.sleep(1.0)
        after = list(relay.from_companion)[n:]
        stall.flying_after = [m for m in after if m.get_type() == "RC_CHANNELS_OVERRIDE"
                              and 0 < m.chan1_raw < 65535]

    f = fly(tmp_path, duration_s=6.0, clock="realtime", bridge_args=REALTIME, during=stall,
            companion_args=["--engage-now"])
    assert any(r in f.text for r in ("of frames missed (a stall)", "vehicle clock jumped",
                                     "no plausible frame for")), f.text
    assert stall.flying_after == []
    assert f.max_bank_deg() < 30.0
