"""Engage/disengage decisions from telemetry decoded by pymavlink (real frames, packed and
parsed), including NaN telemetry, stale sources, the pilot's act and switch."""

import math
import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.supervisor import SafetyLimits, Supervisor  # noqa: E402
from companion.telemetry import VehicleState  # noqa: E402

MAV = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)


def roundtrip(msg):
    """Pack with pymavlink and parse the bytes back, as the link would receive them."""
    parser = mavlink.MAVLink(None)
    return parser.decode(bytearray(msg.pack(MAV)))


def frames(roll=0.0, airspeed=50.0, armed=True, mode=0, aoa=2.0, rc5=2000, t_ms=1000):
    base = 128 | 1 if armed else 1
    return [
        roundtrip(mavlink.MAVLink_heartbeat_message(1, 3, base, mode, 4, 3)),
        roundtrip(mavlink.MAVLink_attitude_message(t_ms, roll, 0.05, 1.0, 0.0, 0.0, 0.0)),
        roundtrip(mavlink.MAVLink_vfr_hud_message(airspeed, airspeed, 0, 55, 1000.0, 0.0)),
        roundtrip(mavlink.MAVLink_aoa_ssa_message(1000, aoa, 0.5)),
        roundtrip(mavlink.MAVLink_servo_output_raw_message(1000, 0, *([1500] * 8))),
        roundtrip(mavlink.MAVLink_rc_channels_message(1000, 8, *([1500] * 4), rc5,
                                                      *([1500] * 13), 255)),
    ]


def fed(state, now, **kw):
    for m in frames(**kw):
        state.update(m, now)
    return state


def test_engages_when_armed_in_mode_and_fresh_and_disengages_on_stale():
    sup = Supervisor(SafetyLimits(), engage_now=True)
    state = fed(VehicleState(), 0.0)
    assert state.alpha == pytest.approx(math.radians(2.0))
    assert sup.update(state, 0.1) == "ENGAGED"
    assert sup.update(state, 0.25) is None
    event = sup.update(state, 0.45)  # nothing new for 0.45 s > 0.3 s
    assert event.startswith("DISENGAGED") and "stale" in event


def test_nan_telemetry_is_rejected_and_goes_stale():
    sup = Supervisor(SafetyLimits(), engage_now=True)
    state = fed(VehicleState(), 0.0)
    assert sup.update(state, 0.0) == "ENGAGED"
    bad = roundtrip(mavlink.MAVLink_attitude_message(1100, float("nan"), 0.0, 0.0, 0, 0, 0))
    assert state.update(bad, 0.2) is None
    assert state.roll == 0.0 and state.rejected == 1 and "roll" in state.last_rejection
    for m in frames()[2:]:
        state.update(m, 0.4)
    assert "ATTITUDE stale" in sup.update(state, 0.4)


@pytest.mark.parametrize("kw,reason", [
    (dict(roll=math.radians(70)), "bank"),
    (dict(airspeed=10.0), "airspeed"),
    (dict(mode=5), "mode"),
    (dict(armed=False), "disarmed"),
])
def test_envelope_mode_and_arming(kw, reason):
    sup = Supervisor(SafetyLimits(), engage_now=True)
    assert sup.update(fed(VehicleState(), 0.0), 0.0) == "ENGAGED"
    assert reason in sup.update(fed(VehicleState(), 0.1, **kw), 0.1)


def test_pilot_switch_and_no_reengage_until_toggled():
    sup = Supervisor(SafetyLimits(switch_channel=5))
    assert sup.update(fed(VehicleState(), 0.0, rc5=1000), 0.0) is None
    state = fed(VehicleState(), 0.1)
    assert sup.update(state, 0.1) == "ENGAGED"
    # a non-finite number in the loop disengages; conditions are fine again but the
    # companion waits for the pilot to toggle the switch
    assert "non-finite" in sup.update(state, 0.2, finite=False)
    assert sup.update(fed(state, 0.3), 0.3) is None
    assert sup.update(fed(state, 0.4, rc5=1000), 0.4) is None
    assert sup.update(fed(state, 0.5), 0.5) == "ENGAGED"
    assert sup.stop() == "DISENGAGED: stop requested"
    assert sup.update(fed(state, 0.6), 0.6) is None


def test_engages_only_on_a_pilots_act():
    """Armed in MANUAL when the companion starts: not engaged; FBWA then MANUAL: engaged."""
    sup = Supervisor(SafetyLimits())
    state = fed(VehicleState(), 0.0)
    assert sup.update(state, 0.0) is None and sup.waiting_for_pilot
    assert sup.update(fed(state, 0.1, mode=5), 0.1) is None
    assert sup.update(fed(state, 0.2), 0.2) == "ENGAGED"


def test_a_stream_is_stale_by_itself_on_the_vehicle_clock():
    """ATTITUDE flows (and is answered at once), VFR_HUD stopped: stale after stale_s of
    vehicle time, whatever our answers."""
    sup = Supervisor(SafetyLimits(), engage_now=True)
    state = fed(VehicleState(), 0.0, t_ms=1000)
    assert sup.update(state, 0.0) == "ENGAGED"
    for k in range(1, 20):
        for m in frames(t_ms=1000 + 20 * k):
            if m.get_type() != "VFR_HUD":
                state.update(m, 0.02 * k)
        event = sup.update(state, 0.02 * k, answered_at=0.02 * k)
        if event:
            break
    assert event.startswith("DISENGAGED: VFR_HUD stale") and 0.3 < 0.02 * k <= 0.34


def test_bad_limits_are_named():
    with pytest.raises(ValueError, match="stale_s"):
        SafetyLimits(stale_s=0)
    with pytest.raises(ValueError, match="max_airspeed_mps"):
        SafetyLimits(min_airspeed_mps=50, max_airspeed_mps=40)


def test_our_own_computing_time_is_not_counted_as_stale_telemetry():
    """In lockstep the vehicle waits for our answer: 0.5 s spent computing a frame must not
    make its telemetry look stale before it had 0.3 s to send the next frame."""
    sup = Supervisor(SafetyLimits(), engage_now=True)
    state = fed(VehicleState(), 0.0)
    assert sup.update(state, 0.0) == "ENGAGED"
    assert sup.update(state, 0.55, answered_at=0.5) is None  # 0.05 s since our answer
    assert "stale" in sup.update(state, 0.85, answered_at=0.5)  # 0.35 s since our answer


def test_a_lockstep_vehicle_slower_than_stale_s_is_not_a_dead_link():
    """Told the vehicle is a simulator in lockstep, a vehicle silent for 2 s (starved on a
    loaded machine) is not stale; silent for LOCKSTEP_SILENCE_S it is. Not told (a real
    link), 0.35 s of silence is."""
    from companion.supervisor import LOCKSTEP_SILENCE_S

    for lockstep, quiet_s, stale in ((True, 2.0, False), (True, LOCKSTEP_SILENCE_S + 0.1, True),
                                     (False, 0.35, True)):
        sup = Supervisor(SafetyLimits(), engage_now=True, lockstep=lockstep)
        state = fed(VehicleState(), 0.0)
        assert sup.update(state, 0.0, answered_at=0.0) == "ENGAGED"
        event = sup.update(state, quiet_s, answered_at=0.0)
        assert (event == "DISENGAGED: ATTITUDE stale" + f" ({quiet_s:.2f} s)") is stale, event
