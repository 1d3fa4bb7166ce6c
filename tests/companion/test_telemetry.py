"""The vehicle's state folds every source's fields in, and keeps a non-finite one out."""

import math
import os
import random

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v10 import ardupilotmega as mavlink1  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.telemetry import VehicleState, servo_pwm  # noqa: E402


def _messages(rng: random.Random):
    u = rng.uniform
    return [
        mavlink.MAVLink_attitude_message(rng.randint(1, 10**6), u(-3, 3), u(-1.5, 1.5),
                                         u(-3, 3), u(-4, 4), u(-4, 4), u(-4, 4)),
        mavlink.MAVLink_vfr_hud_message(u(0, 80), u(0, 80), 90, rng.randint(0, 100),
                                        u(0, 3000), u(-10, 10)),
        mavlink.MAVLink_global_position_int_message(1, 0, 0, rng.randint(0, 10**6),
                                                    rng.randint(0, 10**6), 0, 0,
                                                    rng.randint(-500, 500), 0),
        mavlink.MAVLink_aoa_ssa_message(1, u(-20, 20), u(-20, 20)),
        mavlink.MAVLink_servo_output_raw_message(1, 0, *[rng.randint(0, 2000)
                                                         for _ in range(16)]),
        mavlink.MAVLink_rc_channels_message(1, 18, *[rng.randint(0, 2000) for _ in range(18)],
                                            255),
        mavlink.MAVLink_heartbeat_message(1, 3, rng.choice([0, 128, 217]), 7, 4, 3),
    ]


def test_each_source_is_folded_in():
    rng = random.Random(3)
    s = VehicleState()
    for k in range(50):
        att, hud, gpi, aoa, servo, rc, hb = msgs = _messages(rng)
        for m in msgs[:2] if k % 2 else msgs:
            assert s.update(m, float(k)) == m.get_type()
        assert (s.roll, s.pitch, s.yaw, s.p, s.q, s.r) == (
            att.roll, att.pitch, att.yaw, att.rollspeed, att.pitchspeed, att.yawspeed)
        assert s.vehicle_time_ms == att.time_boot_ms and s.airspeed == hud.airspeed
        if k % 2:
            assert (s.alt_msl, s.climb, s.throttle_pct) == (hud.alt, hud.climb, hud.throttle)
            continue
        assert (s.alt_msl, s.alt_rel, s.climb) == (gpi.alt / 1000, gpi.relative_alt / 1000,
                                                   -gpi.vz / 100)
        assert (s.alpha, s.beta) == (math.radians(aoa.AOA), math.radians(aoa.SSA))
        assert s.servo_pwm == [getattr(servo, f"servo{i}_raw") for i in range(1, 17)]
        assert s.rc_pwm == [getattr(rc, f"chan{i}_raw") for i in range(1, 19)]
        assert (s.armed, s.custom_mode) == (bool(hb.base_mode & 128), 7)
        assert s.received_vehicle_ms["AOA_SSA"] == att.time_boot_ms
    assert s.update(mavlink.MAVLink_system_time_message(1, 2), 0.0) is None
    assert s.rejected == 0


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_a_non_finite_field_is_kept_out_and_named(bad):
    rng = random.Random(4)
    for k, msg in enumerate(_messages(rng)[:4]):
        for name in {0: ("roll", "yawspeed"), 1: ("airspeed", "climb"), 3: ("AOA", "SSA")
                     }.get(k, ()):
            s = VehicleState()
            setattr(msg, name, bad)
            assert s.update(msg, 1.0) is None
            assert s.rejected == 1 and s.last_rejection == f"{msg.get_type()}.{name} = {bad}"
            assert msg.get_type() not in s.received
            setattr(msg, name, 0.5)


def test_finite_values_whose_sum_overflows_are_folded_in():
    s = VehicleState()
    m = mavlink.MAVLink_attitude_message(5, 0.1, 0.1, 1e308, 1e308, 0.0, -1e308)
    assert s.update(m, 0.0) == "ATTITUDE" and s.yaw == 1e308 and s.rejected == 0
    m = mavlink.MAVLink_attitude_message(6, 0.1, 0.1, math.inf, -math.inf, 0.0, 0.0)
    assert s.update(m, 0.0) is None and s.last_rejection == "ATTITUDE.yaw = inf"


def test_servo_pwm_of_a_mavlink1_message_has_no_extensions():
    m = mavlink1.MAVLink_servo_output_raw_message(1, 0, *range(1000, 1008))
    assert servo_pwm(m) == list(range(1000, 1008)) + [0] * 8
    m.servo3_raw = None
    assert servo_pwm(m)[2] == 0
