"""6.4 claims, short versions of ``mission reproduce --only tecs`` (same simulation code):
steps at t = 10 s (after the initial adaptation transient), 30 s runs on the nonlinear UAV."""

import numpy as np
import pytest

from mission.examples import tecs

T = 30.0
V0, H0 = 28.0, 4572.0


@pytest.fixture(scope="module")
def runs():
    two = ("airspeed", "altitude")
    cases = {"nominal_clean": two, "inner_only": two,
             "inner_outer": ("airspeed", "altitude", "both"), "fixed_tecs": two}
    return {c: {s: tecs.simulate(c, s, T) for s in steps} for c, steps in cases.items()}


def _after(run):
    a = run.arrays()
    k = a["t"] >= tecs.STEP_TIME_S
    return {n: v[k] for n, v in a.items() if v.shape[:1] == a["t"].shape}


def alt_excursion(run):
    return float(np.max(np.abs(_after(run)["altitude"] - H0)))


def airspeed_excursion(run):
    return float(np.max(np.abs(_after(run)["airspeed"] - V0)))


def test_nominal_loops_diverge_with_the_eq_6_20_uncertainty():
    run = tecs.simulate("nominal_uncertain", "airspeed", 5.0)
    assert run.diverged and run.diverged_at_s < 5.0


def test_no_case_diverges_except_the_nominal_with_uncertainty(runs):
    assert not any(r.diverged for steps in runs.values() for r in steps.values())


def test_inner_adaptation_restores_the_altitude_response(runs):
    # altitude-step response of (iii) within 0.3 m (3 % of the step) of the nominal (i)
    h3 = runs["inner_only"]["altitude"].arrays()["altitude"]
    h1 = runs["nominal_clean"]["altitude"].arrays()["altitude"]
    assert np.max(np.abs(h3 - h1)) < 0.3


def test_inner_adaptation_alone_leaves_airspeed_tracking_degraded(runs):
    # the throttle-channel part of Eq 6.20 (0.12 du) is outside the elevator's reach: the
    # airspeed step overshoots by more than 0.5 m/s (25 % of the step); nominal (i) < 0.1
    over3 = np.max(runs["inner_only"]["airspeed"].arrays()["airspeed"] - V0) \
        - tecs.AIRSPEED_STEP_MPS
    over1 = np.max(runs["nominal_clean"]["airspeed"].arrays()["airspeed"] - V0) \
        - tecs.AIRSPEED_STEP_MPS
    assert over3 > 0.5 and over1 < 0.1


def test_inner_and_outer_adaptation_track_both(runs):
    a = runs["inner_outer"]["both"].arrays()
    # within 0.1 m/s and 0.3 m of the commands at the end (13 s after the ramps end)
    assert abs(a["airspeed"][-1] - V0 - tecs.AIRSPEED_STEP_MPS) < 0.1
    assert abs(a["altitude"][-1] - H0 - tecs.ALTITUDE_STEP_M) < 0.3
    # and the airspeed step no longer overshoots (< 0.1 m/s, as the nominal clean loops)
    over = np.max(runs["inner_outer"]["airspeed"].arrays()["airspeed"] - V0) \
        - tecs.AIRSPEED_STEP_MPS
    assert over < 0.1


def test_coupling_adaptive_versus_nominal_and_fixed_tecs(runs):
    alt4, alt1, alt_f = (alt_excursion(runs[c]["airspeed"])
                         for c in ("inner_outer", "nominal_clean", "fixed_tecs"))
    spd4, spd1, spd_f = (airspeed_excursion(runs[c]["altitude"])
                         for c in ("inner_outer", "nominal_clean", "fixed_tecs"))
    # altitude excursion in the airspeed step: (iv) no worse than (i) (10 % + 1 cm for the
    # residual adaptation), and smaller than the fixed-gain TECS
    assert alt4 <= 1.1 * alt1 + 0.01
    assert alt4 < alt_f
    # airspeed excursion in the altitude step: (iv) no worse than (i) (no tolerance: measured
    # 0.020 against 0.050 m/s), and smaller than the fixed-gain TECS
    assert spd4 <= spd1
    assert spd4 < spd_f


def late_throttle_travel(run):
    """Summed |throttle increments| after the climb (t > 20 s): ~0 once settled."""
    a = run.arrays()
    return float(np.sum(np.abs(np.diff(a["throttle"][a["t"] > 20.0]))))


def test_outer_element_does_not_oscillate_in_the_altitude_step(runs):
    # the element's OCM corner (EnergyParams' rule, ~10 omega_H) damps its integral action:
    # after the climb the throttle travels less than 0.2 in all (measured 0.002 with the
    # defaults, 2.1 with the earlier corner of 0.003 rad/s, whose ~3 rad/s throttle/airspeed
    # oscillation was the coupling of case (iv))
    assert late_throttle_travel(runs["inner_outer"]["altitude"]) < 0.2


def test_outer_element_tolerates_a_hidden_thrust_lag():
    # a 0.1 s first-order thrust lag the controller does not see: no limit cycle (throttle
    # travel after the climb < 0.2, measured 0.001; a corner near omega_H, gamma_o 0.3 /
    # nu_o 0.02, limit-cycled here at ~80) and the coupling stays below 0.1 m/s (measured 0.056)
    run = tecs.simulate("inner_outer", "altitude", T, thrust_lag_s=0.1)
    assert not run.diverged
    assert late_throttle_travel(run) < 0.2
    assert airspeed_excursion(run) < 0.1
