"""Thesis 4.3 claims, short versions of what ``mission reproduce`` runs (roll_lambda,
roll_integrator): same code, same gains (Table 4.2), shorter horizons."""

import numpy as np
import pytest

from companion.control.cmrac_lambda import ideal_weights
from mission.examples.roll_integrator import integrator_design, run_integrator
from mission.examples.roll_lambda import (
    RollBasis,
    control_activity,
    estimate_figures,
    make_law,
    rms,
    roll_design,
    run_roll,
    tracking_figures,
)
from plant_bridge.thesis_plants.roll import (
    LAMBDA_LOSS,
    W_TRUE,
    RollWithIntegrator,
    make_roll_plant,
)


@pytest.fixture(scope="module")
def roll_runs():
    design, basis = roll_design(), RollBasis()
    W_true = ideal_weights(design, LAMBDA_LOSS, W_TRUE)
    runs = {n: run_roll(make_law(n, design, basis), 40.0) for n in ("cmrac", "ir_cmrac")}
    return runs, W_true


def test_ir_cmrac_identifies_lambda_and_the_weights(roll_runs):
    """4.3.1: IR-CMRAC's Lambda_hat within 5 % of 0.2 and its weights converge (measured at
    40 s: Lambda_hat 0.2004, |W~| 0.028 of |W| = 11.2; within 5 % from 15.6 s on)."""
    runs, W_true = roll_runs
    fig = estimate_figures(runs["ir_cmrac"], W_true, LAMBDA_LOSS)
    assert fig["lambda_hat_final"] == pytest.approx(LAMBDA_LOSS, rel=0.05)
    assert fig["lambda_within_5pct_from_s"] is not None
    assert fig["lambda_within_5pct_from_s"] < 30.0
    assert fig["weight_error_relative_final"] < 0.01
    # and the tracking error over the last 8 s is small against a 1 rad/s command
    assert tracking_figures(runs["ir_cmrac"])["tracking_rms_last20pct"] < 0.01


def test_cmrac_lambda_hat_moves_the_wrong_way_and_freezes(roll_runs):
    """4.3.1: with CMRAC (Eq 2.19) e_Y goes to ~0 but Lambda_hat does not identify Lambda.

    What really happens here: Lambda_hat starts at 1 and climbs (1.44 at 5 s, 2.14 at 40 s,
    2.52 at 400 s), away from 0.2, with e_Y small. The reason: u = -W_hat^T phi, so the
    regressor of the Lambda_hat law, v = u_f + W_hat^T phi_f, is only the commutator of the
    filter with the time-varying W_hat; it vanishes as W_hat settles, and Lambda_hat stops
    wherever the transients left it. The weights stay far from W as well."""
    runs, W_true = roll_runs
    tr = runs["cmrac"]
    fig = estimate_figures(tr, W_true, LAMBDA_LOSS)
    lam = tr.internals["Lambda_hat"][:, 0]
    assert fig["lambda_hat_final"] > 1.5                  # wrong direction: truth is 0.2
    # never moved toward 0.2 by more than 1 % of the gap (measured min 0.999999 at start)
    assert fig["lambda_hat_min"] > 1.0 - 0.01 * (1.0 - LAMBDA_LOSS)
    assert fig["e_Y_rms_after_10s"] < 0.1 * fig["Y_rms_after_10s"]   # e_Y near zero
    # freezing: the last 10 s move Lambda_hat far less than the first 10 s did
    k10 = int(10.0 / (tr.t[1] - tr.t[0]))
    assert abs(lam[-1] - lam[-k10]) < 0.2 * abs(lam[k10] - lam[0])
    # the mechanism: its regressor is small next to the input itself after the transient
    # (measured: RMS 0.18 against 3.45 for u, 10-40 s), and e_Y multiplies it
    v = tr.internals["Lambda_regressor"][k10:, 0]
    assert rms(v) < 0.1 * rms(tr.u[k10:, 0])
    assert fig["weight_error_relative_final"] > 0.4


def test_roll_with_integrator_ir_cmrac_converges_cmrac_does_not():
    """4.3.2: IR-CMRAC identifies Lambda and W and tracks; CMRAC's e_Y ~ 0 for t >= 10 s
    while its weights stay far from W (measured at 40 s: IR-CMRAC Lambda_hat 0.2000,
    |W~|/|W| < 1e-3; CMRAC |W~|/|W| 0.65)."""
    W_true = ideal_weights(integrator_design(), LAMBDA_LOSS, W_TRUE)
    ir = run_integrator("ir_cmrac", 40.0)
    cm = run_integrator("cmrac", 40.0)
    f_ir = estimate_figures(ir, W_true, LAMBDA_LOSS)
    f_cm = estimate_figures(cm, W_true, LAMBDA_LOSS)
    assert f_ir["lambda_hat_final"] == pytest.approx(LAMBDA_LOSS, rel=0.05)
    assert f_ir["weight_error_relative_final"] < 0.02
    assert f_cm["weight_error_relative_final"] > 0.4
    assert f_cm["e_Y_rms_after_10s"] < 0.1 * f_cm["Y_rms_after_10s"]
    # "ideal command following": over the last 8 s IR-CMRAC's tracking error is a small
    # fraction of CMRAC's (measured ratio ~0.02)
    assert (tracking_figures(ir)["tracking_rms_last20pct"]
            < 0.2 * tracking_figures(cm)["tracking_rms_last20pct"])


def test_roll_with_integrator_high_gain_mrac_oscillates():
    """Fig 4.7: raising standard MRAC's Gamma from 10 to 1000 puts high-frequency content in
    u (measured over 20 s: mean |du/dt| 3.5 times larger). Unlike the thesis's text, the
    tracking error does get smaller here (it is not asserted either way)."""
    low = run_integrator("std_mrac_gamma10", 20.0)
    high = run_integrator("std_mrac_gamma1000", 20.0)
    assert low.diverged_at is None and high.diverged_at is None
    assert control_activity(high) > 2.0 * control_activity(low)
    # the oscillation is high-frequency: sign changes of du are far more frequent
    flips = [np.mean(np.diff(np.sign(np.diff(tr.u[:, 0]))) != 0) for tr in (low, high)]
    assert flips[1] > 2.0 * flips[0]


def test_roll_plants_refuse_bad_parameters():
    with pytest.raises(ValueError, match="effectiveness Lambda must be positive"):
        make_roll_plant(Lambda=0.0)
    with pytest.raises(ValueError, match="effectiveness Lambda must be positive"):
        RollWithIntegrator(Lambda=-0.2)
    with pytest.raises(ValueError, match="weights w"):
        make_roll_plant(w=[0.2])
    plant = RollWithIntegrator()
    with pytest.raises(ValueError, match="command r is not finite"):
        plant.step(np.zeros(1), float("nan"))


def test_roll_plant_matches_eq_4_23_at_an_equilibrium():
    """p' = L_p p + L_delta Lambda (u + 0.2 + p|p|) = 0 at p = 0.5 for u = p / Lambda - 0.2 - p|p|:
    the plant holds that equilibrium (to rounding) for 1 s."""
    p = 0.5
    u = np.array([p / LAMBDA_LOSS - 0.2 - p * abs(p)])
    plant = make_roll_plant(p0=p)
    for _ in range(100):
        x = plant.step(u)
    assert x[0] == pytest.approx(p, abs=1e-9)
