"""CMRAC with unknown control effectiveness (Eq 2.17-2.19) and the chapter-4 pieces it shares
with IR-CMRAC: the aggregated regressor, Y of Eq 4.9, the Lambda box, the implicit steps."""

import numpy as np
import pytest

from companion.control.cmrac_lambda import (
    CMRACLambda,
    CMRACLambdaGains,
    LambdaBox,
    ideal_weights,
    implicit_lambda,
)
from companion.control.validation import NonFiniteError
from mission.examples.roll_lambda import DT, RollBasis, roll_design
from plant_bridge.thesis_plants.roll import LAMBDA_LOSS, W_TRUE, make_roll_plant


def test_implicit_lambda_step_stays_between_estimate_and_data_for_huge_regressor():
    # dt g v^2 = 1e6: an explicit step would overshoot by a factor 1e6; the implicit one
    # lands between the old value and the least-squares value Y / v
    lam = implicit_lambda(np.array([1.0]), np.array([10.0]), np.array([2e3]),
                          np.array([1e4]), 0.0, np.array([1.0]), 0.01)
    assert 0.2 <= lam[0] <= 1.0
    assert lam[0] == pytest.approx(0.2, abs=1e-5)


def test_ideal_weights_of_the_roll():
    W = ideal_weights(roll_design(), LAMBDA_LOSS, W_TRUE)
    np.testing.assert_allclose(W.ravel(), [5.0, -10.0, 0.2, 1.0])  # [1/0.2, -2/0.2, w]


def test_Y_identity_is_exact_from_a_moving_start():
    """Y = Lambda (u_f + W^T phi_f) (Eq 4.9) from t0 even though the plant is not at rest at
    t0 (p0 = 0.8): the filters' zero-state responses make the identity exact (module
    docstring); with Eq 2.12's initial states it would be off by x'(t0) e^{-omega_f t}."""
    design, basis = roll_design(), RollBasis()
    law = CMRACLambda(design, basis, CMRACLambdaGains(), DT)
    plant = make_roll_plant(p0=0.8)
    Theta = np.concatenate([[LAMBDA_LOSS], LAMBDA_LOSS * ideal_weights(design, LAMBDA_LOSS,
                                                                       W_TRUE).ravel()])
    x = plant.x.copy()
    worst, scale = 0.0, 0.0
    for k in range(500):
        u = law.step(x, np.array([np.sin(0.7 * k * DT)]), plant.applied_mean)
        x = plant.step(u)
        f = law.filters
        worst = max(worst, abs(f.Y[0] - Theta @ f.Phi_f))
        scale = max(scale, abs(f.Y[0]))
    # the plant had u = 0 before t0: x'(t0) = -0.8 + 0.2 (0 + 0.2 + 0.64) = -0.63, the
    # inconsistency Eq 2.12's initial states would leave (measured: 0.63); what remains here
    # is the filters' sampling error (measured 8e-7)
    assert scale > 0.1
    assert worst < 1e-3 * scale


def test_gamma_c_zero_is_standard_mrac_on_the_aggregated_regressor():
    """With gamma_c = 0, Eq 2.19 is Eq 2.10: one step moves W_hat by -dt Gamma phi e^T P B
    and Lambda_hat does not move."""
    design, basis = roll_design(), RollBasis()
    law = CMRACLambda(design, basis, CMRACLambdaGains(gamma_c=0.0, Gamma=3.0), DT)
    law.step(np.array([0.1]), np.array([1.0]), np.zeros(1))
    W0 = law.W_hat.copy()
    x1 = np.array([0.12])
    law.step(x1, np.array([1.0]), np.array([1.5]))
    it = law.internals()
    phi = np.array([x1[0], 1.0, 1.0, x1[0] * abs(x1[0])])
    expected = W0 - DT * 3.0 * np.outer(phi, it["e"] @ design.P @ design.B)
    np.testing.assert_allclose(law.W_hat, expected, rtol=1e-12, atol=1e-15)
    assert law.Lambda_hat[0] == 1.0


def test_lambda_hat_stays_inside_its_box():
    """Projection onto [lower, upper]: with an upper bound below where CMRAC drifts (it
    climbs past 1.4 within 5 s on this run), Lambda_hat sits on the bound, never above."""
    design, basis = roll_design(), RollBasis()
    law = CMRACLambda(design, basis, CMRACLambdaGains(), DT, lambda_bounds=(0.05, 1.2))
    plant = make_roll_plant()
    x = plant.x.copy()
    seen = []
    for k in range(800):
        u = law.step(x, np.array([1.0 if k < 500 else -0.5]), plant.applied_mean)
        x = plant.step(u)
        seen.append(law.Lambda_hat[0])
    assert min(seen) >= 0.05 and max(seen) <= 1.2
    assert max(seen) == 1.2


@pytest.mark.parametrize("bounds", [(0.0, 1.0), (-0.5, 1.0), (1.0, 1.0), (2.0, 1.0),
                                    (0.1, float("inf")), (float("nan"), 1.0)])
def test_non_positive_or_inverted_lambda_bounds_raise(bounds):
    with pytest.raises(ValueError, match="Lambda_hat"):
        LambdaBox(*bounds)
    with pytest.raises(ValueError, match="Lambda_hat"):
        CMRACLambda(roll_design(), RollBasis(), CMRACLambdaGains(), DT, lambda_bounds=bounds)


def test_bad_configuration_raises_clearly():
    design, basis = roll_design(), RollBasis()
    with pytest.raises(ValueError, match="gamma_c"):
        CMRACLambdaGains(gamma_c=-1.0)
    with pytest.raises(ValueError, match="Lambda0"):
        CMRACLambda(design, basis, CMRACLambdaGains(), DT, Lambda0=20.0)
    with pytest.raises(ValueError, match="W0 must have shape"):
        CMRACLambda(design, basis, CMRACLambdaGains(), DT, W0=np.zeros(3))
    with pytest.raises(ValueError, match="Gamma_Lambda"):
        CMRACLambdaGains(Gamma_Lambda=-1.0)
    with pytest.raises(ValueError, match="Gamma"):
        CMRACLambda(design, basis, CMRACLambdaGains(Gamma=np.eye(3)), DT)
    with pytest.raises(ValueError, match="omega_f"):
        CMRACLambdaGains(omega_f=0.0)


def test_bad_signals_raise_clearly():
    law = CMRACLambda(roll_design(), RollBasis(), CMRACLambdaGains(), DT)
    with pytest.raises(NonFiniteError, match="state x"):
        law.step(np.array([np.nan]), np.array([1.0]), np.zeros(1))
    with pytest.raises(ValueError, match="shape"):
        law.step(np.array([0.0, 1.0]), np.array([1.0]), np.zeros(1))
    with pytest.raises(ValueError, match="shape"):
        law.step(np.array([0.0]), np.array([1.0, 2.0]), np.zeros(1))
    with pytest.raises(NonFiniteError, match="applied input"):
        law.step(np.array([0.0]), np.array([1.0]), np.array([np.inf]))
