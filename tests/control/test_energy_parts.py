"""The parts of the chapter 6 controller's step: throttle-hold detection and speed priority."""

import pytest

from companion.control.energy.longitudinal import (
    HOLD_TOLERANCE,
    LIMIT_TOLERANCE,
    ThrottleHold,
    detect_throttle_hold,
    speed_priority,
)
from companion.control.energy.params import Limits

LIMITS = Limits(delta_th_min=-0.5, delta_th_max=0.3)


@pytest.mark.parametrize("applied,last,own,expected", [
    (0.1, 0.1, 0, ThrottleHold(0, 0)),                          # as commanded
    (0.1 - 0.9 * HOLD_TOLERANCE, 0.1, 0, ThrottleHold(0, 0)),   # within the tolerance
    (0.1 - 1.1 * HOLD_TOLERANCE, 0.1, 0, ThrottleHold(1, 1)),   # the autopilot gave less
    (0.1 + 1.1 * HOLD_TOLERANCE, 0.1, 0, ThrottleHold(-1, -1)),  # ... more
    (0.3 - 0.5 * LIMIT_TOLERANCE, 0.3, 0, ThrottleHold(0, 1)),  # at the upper limit
    (-0.5, -0.5, 0, ThrottleHold(0, -1)),                        # at the lower limit
    (0.0, 0.0, 1, ThrottleHold(0, 1)),                           # our own clipping
])
def test_throttle_hold_detection(applied, last, own, expected):
    assert detect_throttle_hold(applied, last, own, LIMITS) == expected


def test_speed_priority_limits_the_climb_to_what_holds_the_airspeed():
    k_th, omega_L, g = 0.5, 0.3, 9.81
    free = ThrottleHold(0, 0)
    # throttle clipped at its upper limit (ours): climb no steeper than k_th dth - wL e_V / g
    dgamma, limited = speed_priority(0.2, 0.5, 0.3, 0.3, 1, free, k_th, omega_L, 2.0, g)
    assert limited and dgamma == pytest.approx(k_th * 0.3 - omega_L * 2.0 / g)
    # a descent command is left alone at the upper limit
    assert speed_priority(-0.2, 0.5, 0.3, 0.3, 1, free, k_th, omega_L, 2.0, g) == (-0.2, False)
    # throttle not at a limit: nothing changes
    assert speed_priority(0.2, 0.1, 0.1, 0.1, 0, free, k_th, omega_L, 2.0, g) == (0.2, False)
    # the autopilot holding the throttle below our push: the applied throttle is what counts
    held = ThrottleHold(1, 1)
    dgamma, limited = speed_priority(0.2, 0.25, 0.25, 0.05, 0, held, k_th, omega_L, 0.0, g)
    assert limited and dgamma == pytest.approx(k_th * 0.05)
