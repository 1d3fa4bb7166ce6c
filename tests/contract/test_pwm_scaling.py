"""Contract: PWM scaling, the companion's (``companion.actuators.PwmRange``: overrides out,
SERVO_OUTPUT_RAW in) against the fake vehicle's (``plant_bridge.rc``: overrides in,
SERVO_OUTPUT_RAW out), both ArduPilot's ``RC_Channel::norm_input`` and its inverse. Each side
keeps its own copy on purpose."""

from __future__ import annotations

import numpy as np
import pytest

from companion.actuators import PwmRange
from plant_bridge.rc import RcRange, angle_to_pwm, pwm_to_angle, pwm_to_range, range_to_pwm

RANGES = [(1100, 1500, 1900), (1000, 1500, 2000), (1000, 1400, 2000), (982, 1519, 2006),
          (1100, 1100, 1900), (1100, 1900, 1900)]
PWMS = range(800, 2201)
COMMANDS = np.linspace(-1.2, 1.2, 481)


@pytest.mark.parametrize("reversed_", [False, True])
@pytest.mark.parametrize("lo, trim, hi", RANGES)
def test_both_sides_read_a_pwm_alike(lo, trim, hi, reversed_):
    c, v = PwmRange(lo, trim, hi, reversed_), RcRange(lo, trim, hi, reversed_)
    for pwm in PWMS:
        assert c.pwm_to_angle(pwm) == pwm_to_angle(pwm, v), pwm
        assert c.pwm_to_range(pwm) == pwm_to_range(pwm, v), pwm


@pytest.mark.parametrize("reversed_", [False, True])
@pytest.mark.parametrize("lo, trim, hi", RANGES)
def test_both_sides_write_a_pwm_alike(lo, trim, hi, reversed_):
    c, v = PwmRange(lo, trim, hi, reversed_), RcRange(lo, trim, hi, reversed_)
    for u in COMMANDS:
        assert c.angle_to_pwm(u) == angle_to_pwm(u, v), u
        assert c.range_to_pwm(u) == range_to_pwm(u, v), u


@pytest.mark.parametrize("reversed_", [False, True])
def test_a_command_survives_the_wire(reversed_):
    """Companion command -> override PWM -> vehicle input, and vehicle output -> SERVO PWM ->
    companion's applied input: equal to the PWM quantum (1 us of a 400 us half range)."""
    c, v = PwmRange(1100, 1500, 1900, reversed_), RcRange(1100, 1500, 1900, reversed_)
    for u in np.linspace(-1.0, 1.0, 201):
        assert pwm_to_angle(c.angle_to_pwm(u), v) == pytest.approx(u, abs=0.5 / 400)
        assert c.pwm_to_angle(angle_to_pwm(u, v)) == pytest.approx(u, abs=0.5 / 400)
    for u in np.linspace(0.0, 1.0, 101):
        assert pwm_to_range(c.range_to_pwm(u), v) == pytest.approx(u, abs=0.5 / 800)
