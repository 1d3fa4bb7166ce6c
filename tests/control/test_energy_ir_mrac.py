"""IR-MRAC (chapter 3) selected as the inner adaptive element of the chapter 6 controller."""

import numpy as np

from mission.examples import tecs


def test_ir_mrac_inner_element_identifies_the_elevator_channel_uncertainty():
    # case (iv) with IR-MRAC inside, altitude step on the nonlinear UAV with Eq 6.20: the
    # step excites alpha, theta, q and IR-MRAC's weights reach Eq 6.20's beta_3 = 1.3 (alpha),
    # beta_2 = -1.2 (theta), beta_1 = 1.3 (q) within 10 %; the OCM element (Eq 6.8) only
    # guarantees tracking, not this.
    run = tecs.simulate("inner_outer_ir_mrac", "altitude", 35.0)
    assert not run.diverged
    W = np.asarray(run.internals["W_inner"][-1])  # [1, du/V0, dalpha, dtheta, q, dalpha^2]
    np.testing.assert_allclose(W[2:5], [1.3, -1.2, 1.3], rtol=0.1)
    a = run.arrays()
    assert abs(a["altitude"][-1] - tecs.airframe_model().altitude_m - tecs.ALTITUDE_STEP_M) < 0.3
