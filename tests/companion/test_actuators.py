"""PWM mapping through the autopilot's RCn_/SERVOn_ parameters, limits and rate limits."""

import math

import pytest

from companion.actuators import ChannelMap, PwmRange, SurfaceLimit, SurfaceLimiter


def test_override_and_applied_round_trip_with_remapped_and_reversed_channels():
    params = {"RCMAP_ROLL": 2, "RCMAP_PITCH": 1, "RC2_REVERSED": 1, "RC3_TRIM": 1100,
              "SERVO1_FUNCTION": 19, "SERVO2_FUNCTION": 4, "SERVO3_FUNCTION": 70,
              "SERVO4_FUNCTION": 21, "SERVO2_REVERSED": 1, "SERVO3_TRIM": 1100}
    cmap = ChannelMap.from_params(params)
    ch = cmap.override_channels({"aileron": 0.5, "elevator": -0.25, "throttle": 0.75,
                                 "rudder": 0.0})
    # aileron on RC2, reversed: +0.5 -> below trim; elevator on RC1: -0.25 -> 1400
    assert ch[:4] == [1400, 1300, 1700, 1500]
    assert ch[4:] == [65535] * 4  # channels we do not fly are left alone
    assert cmap.override_channels(None) == [0] * 8  # release all
    # the servo report of those same commands maps back to them (SERVO1 is the elevator)
    applied = cmap.applied([1400, 1300, 1700, 1500, 0, 0, 0, 0])
    assert applied == pytest.approx({"aileron": 0.5, "elevator": -0.25, "throttle": 0.75,
                                     "rudder": 0.0})


def test_missing_servo_report_is_not_a_number():
    cmap = ChannelMap.from_params({})
    assert math.isnan(cmap.applied([1500, 1500, 0, 1500] + [0] * 12)["throttle"])


def test_bad_ranges_and_maps():
    with pytest.raises(ValueError, match="min <= trim <= max"):
        PwmRange(1500, 1000, 1900)
    with pytest.raises(ValueError, match="RCMAP_YAW"):
        ChannelMap.from_params({"RCMAP_YAW": 12})


def test_limiter_saturates_and_rate_limits():
    lim = SurfaceLimiter({"aileron": SurfaceLimit(-0.5, 0.5, rate_per_s=2.0)})
    out, limited = lim.apply({"aileron": 0.9}, 0.02)
    assert out["aileron"] == 0.5 and limited  # first command: saturation only
    out, limited = lim.apply({"aileron": -0.5}, 0.02)
    assert out["aileron"] == pytest.approx(0.46) and limited  # 2/s * 0.02 s
    with pytest.raises(ValueError):
        SurfaceLimit(1.0, -1.0)
    with pytest.raises(ValueError):
        SurfaceLimit(-1.0, 1.0, rate_per_s=-1.0)


def test_applied_is_worked_out_once_per_servo_report_and_read_only():
    params = {"SERVO1_FUNCTION": 19, "SERVO2_FUNCTION": 4, "SERVO2_REVERSED": 1}
    cmap = ChannelMap.from_params(params)
    reports = [[1500 + 7 * k, 1400 - k, 1100 + 3 * k, 1500, 0, 0, 0, 0] for k in range(40)]
    reports += [reports[3], [0] * 8, [0] * 8, reports[3]]
    for pwm in reports:
        fresh = ChannelMap.from_params(params).applied(pwm)
        first = cmap.applied(pwm)
        again = cmap.applied(list(pwm))  # a new list of the same PWM: the same answer object
        assert again is first
        assert dict(first) == pytest.approx(dict(fresh), nan_ok=True)
        assert list(first) == ["aileron", "elevator", "throttle", "rudder"]
    with pytest.raises(TypeError):
        first["aileron"] = 0.0  # shared by the frame's readers: not to be changed
    pwm = [1600, 1500, 1500, 1500, 0, 0, 0, 0]
    before = cmap.applied(pwm)["elevator"]
    pwm[0] = 1700  # the caller's list changed in place: not the answer of before
    assert cmap.applied(pwm)["elevator"] > before
