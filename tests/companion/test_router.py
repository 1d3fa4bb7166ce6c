"""The companion behind MAVProxy as the router, with MAVProxy's defaults, as a user wires it
(issue 12): MAVProxy asks the vehicle for every stream at 4 Hz when it finds it and again every
15 s, which cuts the companion's 50 Hz; the companion asks again at once and keeps flying.
Real processes (plant-bridge with JSBSim, MAVProxy 1.8.75, companion) over loopback UDP, real
time; judged on the plant's truth log and the companion's tlog."""

import math
import socket

import numpy as np
import pytest
from flight_harness import WINGS_LEVEL
from router_flight import fly_through_mavproxy

from companion.link import Link, mavlink
from companion.streams import N_ARRIVALS, RECOVER_S, StreamRates
from companion.supervisor import SafetyLimits
from mission.fly.tlog import tlog_messages

# 36 s, the wings-level start of flight_harness then +-30 deg: MAVProxy's stream requests at
# ~0, ~13 and ~28 s of the vehicle's clock, the last two while banking; the aileron fault at 24 s
SCENARIO = WINGS_LEVEL.format(duration=36.0) + """
[metrics]
fault_t_s = 24.0
airspeed_step = [0.0, 1.0]
altitude_step = [1.0, 2.0]
[[command]]
t_s = 6.0
bank_deg = 30.0
[[command]]
t_s = 16.0
bank_deg = -30.0
[[command]]
t_s = 28.0
bank_deg = 0.0
[[fault]]
t_s = 24.0
name = "SIM_AIL_LOSS"
value = 0.6
"""


def _router_cut(rates: StreamRates, cut_s: float, names: tuple[str, ...]) -> float:
    """Every stream at 50 Hz until ``cut_s``, then 4 Hz (a router's stream request), the
    clock stream first; returns the time of its first arrival after the cut."""
    t = 0.0
    while t <= cut_s:
        for name in names:
            rates.arrived(name, t)
        t = round(t + 0.02, 6)
    t_cut = round(cut_s + 0.24, 6)
    rates.arrived(names[0], t_cut)
    return t_cut


def test_a_cut_seen_on_one_stream_asks_again_for_every_stream():
    """The clock stream shows the cut first: every stream is asked for again then, not each
    at its own next arrival (SERVO_OUTPUT_RAW's would come after its staleness limit)."""
    names = ("ATTITUDE", "VFR_HUD", "SERVO_OUTPUT_RAW")
    rates = StreamRates(dict.fromkeys(names, 50.0))
    t = _router_cut(rates, 1.0, names)
    assert rates.below() == {"ATTITUDE": pytest.approx((N_ARRIVALS - 1) / (0.16 + 0.24))}
    assert rates.check(t) == (list(names), None)
    # the others show the cut at their next arrival: asked again themselves, not all again
    for name in names[1:]:
        rates.arrived(name, t)
    assert rates.check(t + 0.02) == (["VFR_HUD", "SERVO_OUTPUT_RAW"], None)
    assert rates.check(t + 0.04) == ([], None)


def test_a_cut_that_stays_hands_back_and_a_later_one_asks_for_all_again():
    names = ("ATTITUDE", "SERVO_OUTPUT_RAW")
    rates = StreamRates(dict.fromkeys(names, 50.0))
    t = _router_cut(rates, 1.0, names)
    assert rates.check(t)[0] == list(names)
    ask, failure = rates.check(t + RECOVER_S + 0.01)
    assert ask == [] and failure.startswith("ATTITUDE at 22.5 Hz, below the design's 50 Hz")
    # back at rate, then cut again: within RECOVER_S of asking for all, only the stream cut is
    # asked for; later, every stream again
    t2 = t
    for expected in (["ATTITUDE"], list(names)):
        for _ in range(N_ARRIVALS):
            t2 = round(t2 + 0.02, 6)
            for name in names:
                rates.arrived(name, t2)
        assert rates.check(t2) == ([], None)
        t2 = round(t2 + 0.24, 6)
        rates.arrived("ATTITUDE", t2)
        assert rates.check(t2) == (expected, None)


def test_the_cut_is_said_once_and_every_stream_goes_out_again(udp_port):
    """On the wire (a real Link over loopback UDP): one SET_MESSAGE_INTERVAL per stream at its
    rate, the measured ones first and those only asked for (RC_CHANNELS) too; one line to say;
    the others' own detections re-ask without a line."""
    names = ("ATTITUDE", "VFR_HUD", "SERVO_OUTPUT_RAW")
    rates = StreamRates(dict.fromkeys(names, 50.0), {"RC_CHANNELS": 10.0})
    t = _router_cut(rates, 1.0, names)
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as vehicle:
        vehicle.bind(("127.0.0.1", udp_port))
        vehicle.settimeout(2.0)
        link = Link(f"udpout:127.0.0.1:{udp_port}")
        try:
            said, failure = rates.enforce(link, t, engaged=True)
            for name in names[1:]:
                rates.arrived(name, t)
            again = rates.enforce(link, t + 0.02, engaged=True)
        finally:
            link.close()
        parser = mavlink.MAVLink(None)
        sent = [parser.parse_char(vehicle.recv(512)) for _ in range(len(names) + 3)]
    assert said == ["ATTITUDE at 22.5 Hz: asked again for 50 Hz, and every other stream at "
                    "its rate"] and failure is None
    assert again == ([], None)
    expected = [(n, 20000.0) for n in names] + [("RC_CHANNELS", 100000.0)] + [
        (n, 20000.0) for n in names[1:]]
    assert [(m.command, m.param1, m.param2) for m in sent] == [
        (mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, getattr(mavlink, f"MAVLINK_MSG_ID_{n}"), us)
        for n, us in expected]


@pytest.mark.slow
def test_flies_through_mavproxy_with_its_defaults(tmp_path, mavproxy):
    scn = tmp_path / "scenario.toml"
    scn.write_text(SCENARIO)
    f = fly_through_mavproxy(mavproxy, scn, tmp_path / "flight")
    # MAVProxy did cut the streams: ATTITUDE stopped at 50 Hz for a while, and the companion
    # asked for it again
    t = f.record.t_s
    assert np.max(np.diff(t[t > 5.0])) > 0.1, "MAVProxy never cut the streams"
    assert "ATTITUDE at" in f.text and "asked again" in f.text, f.text
    res = f.results
    assert res["disengagements"] == [], f.text
    assert res["engaged_fraction"] >= 0.95, f.text
    assert f.max_bank_deg() < math.degrees(SafetyLimits().max_bank_rad)
    assert f.max_bank_deg() < 36.0  # the commanded 30 deg, no excursion
    assert res["bank_rms_before_deg"] <= 1.0 and res["bank_rms_after_deg"] <= 1.5, res
    assert "Traceback" not in f.text
    # the streams asked for beside the contract's are back at their rates too (vehicle time
    # 30..35 s: after the cut at ~28 s)
    seen = {"RC_CHANNELS": 0, "GLOBAL_POSITION_INT": 0}
    for _, m in tlog_messages(tmp_path / "flight" / "companion.tlog", wanted=None):
        if m.get_type() in seen and 30000 <= m.time_boot_ms < 35000:
            seen[m.get_type()] += 1
    assert seen["RC_CHANNELS"] >= 0.9 * 10 * 5 and seen["GLOBAL_POSITION_INT"] >= 0.9 * 50 * 5
