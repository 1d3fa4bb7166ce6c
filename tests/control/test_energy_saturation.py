"""Limits, anti-windup and speed priority of the chapter 6 controller on the nonlinear UAV."""

import numpy as np
import pytest

from companion.control.energy import Limits
from companion.control.energy.energy import CommandShaper
from mission.examples import tecs

H0, V0 = 4572.0, 28.0


def climb_and_return(t: float) -> tuple[float, float]:
    return (0.0, 30.0) if 2.0 <= t < 25.0 else (0.0, 0.0)


def check_no_windup(run, t_return: float = 25.0) -> None:
    a = run.arrays()
    t, h = a["t"], a["altitude"] - H0
    assert not run.diverged
    # after the command returns to the trim altitude: no undershoot beyond 1 m (3 % of the
    # excursion; a wound-up integrator or weight would carry metres), settled within 0.5 m
    assert np.min(h[t > t_return]) > -1.0
    assert abs(h[-1]) < 0.5
    # speed priority: the missing energy came out of the climb, not the airspeed
    assert np.max(np.abs(a["airspeed"] - V0)) < 1.0


def test_unreachable_climb_saturates_throttle_without_windup(monkeypatch):
    # the controller's own throttle limit is +0.06 and the command shaper is allowed a climb
    # ramp about twice what that supplies (normally it caps at 80 %): unreachable
    monkeypatch.setattr(CommandShaper, "FEASIBLE_FRACTION", 2.0)
    lim = Limits(delta_th_min=-1.0, delta_th_max=0.06, delta_e_min=-0.5, delta_e_max=0.5)
    run = tecs.simulate("inner_outer", "altitude", 50.0, schedule=climb_and_return, limits=lim)
    a = run.arrays()
    sat = np.array(run.internals["throttle_saturated"])
    climbing = (a["t"] > 2.0) & (a["t"] < 25.0)
    assert np.mean(sat[climbing] > 0) > 0.5  # the limit was hit for most of the climb
    assert np.max(a["throttle"]) <= 0.06 + 1e-12
    check_no_windup(run)


@pytest.mark.parametrize("case", ["inner_outer", "nominal_clean"])
def test_autopilot_throttle_cap_is_seen_from_the_applied_throttle(case):
    # the plant receives at most +0.05 throttle whatever is commanded (an autopilot limit the
    # controller knows only from the applied value it is fed back)
    run = tecs.simulate(case, "altitude", 50.0, schedule=climb_and_return, throttle_cap=0.05)
    assert np.max(np.array(run.internals["speed_priority"])) == 1.0
    check_no_windup(run)
