"""The building blocks every law uses: projection (Lemma 2.2), filters (Eq 2.12, 5.17),
bases (3.5.2) and design functions, including the errors a bad design must raise."""

import numpy as np
import pytest

from companion.control.bases import (
    ConcatBasis,
    FunctionBasis,
    RBFBasis,
    StateBasis,
    grid_centers,
    states_rbf_bias,
)
from companion.control.design import (
    Design,
    ccf_transform,
    check_matching,
    left_pinv,
    lqr,
    lyapunov_P,
    null_complement,
)
from companion.control.filters import CascadedLowPass, FilterBank, FirstOrderLowPass
from companion.control.nominal import NominalLaw
from companion.control.projection import ProjectionBound, proj, proj_columns, projected_step
from companion.control.validation import NonFiniteError

WING_ROCK_A = np.array([[0.0, 1.0], [0.0, 0.0]])
WING_ROCK_B = np.array([[0.0], [1.0]])


# --- projection -------------------------------------------------------------------------

def test_projection_returns_y_unchanged_inside_omega0():
    rng = np.random.default_rng(1)
    bound = ProjectionBound(theta_max=2.0, epsilon=0.5)
    for _ in range(500):
        theta = rng.normal(size=5)
        theta *= rng.uniform(0, 2.0) / np.linalg.norm(theta)  # ||theta|| <= v: f <= 0
        y = rng.normal(size=5) * 10
        np.testing.assert_array_equal(proj(theta, y, bound), y)


def test_projection_keeps_theta_in_omega1_along_random_updates():
    """Lemma 2.2: from theta0 in Omega_0, theta stays in Omega_1 (||theta|| <= v + eps).
    Random, often outward-pointing update directions, large and small steps."""
    rng = np.random.default_rng(2)
    bound = ProjectionBound(theta_max=1.0, epsilon=0.2)
    for trial in range(20):
        Theta = np.zeros((4, 2))
        dt = 10.0 ** rng.uniform(-3, -1)
        max_norm = 0.0
        for _ in range(2000):
            Y = rng.normal(size=(4, 2)) * 20 + 5.0 * Theta  # biased outward
            Theta = projected_step(Theta, Y, dt, bound)
            max_norm = max(max_norm, np.linalg.norm(Theta, axis=0).max())
        assert max_norm <= bound.outer_radius * (1 + 1e-12), (trial, max_norm)
        assert max_norm > bound.theta_max  # the updates did push past Omega_0


def test_projection_outward_component_vanishes_on_omega1_boundary():
    bound = ProjectionBound(theta_max=1.0, epsilon=0.5)
    theta = np.array([1.5, 0.0])  # f = 1: boundary of Omega_1
    y = np.array([3.0, 2.0])
    out = proj(theta, y, bound)
    assert out[0] == pytest.approx(0.0, abs=1e-12)  # no outward motion left
    assert out[1] == pytest.approx(2.0)  # tangential part kept


def test_projection_columns_and_bad_bounds():
    bound = ProjectionBound(1.0, 0.1)
    with pytest.raises(ValueError, match="shapes"):
        proj_columns(np.zeros((3, 2)), np.zeros((3, 1)), bound)
    with pytest.raises(ValueError, match="theta_max"):
        ProjectionBound(0.0, 0.1)
    with pytest.raises(ValueError, match="epsilon"):
        ProjectionBound(1.0, -1.0)


# --- filters ----------------------------------------------------------------------------

def test_foh_filter_is_exact_for_a_ramp():
    """y' = w (t - y), y(0) = 0 has y(t) = t - (1 - exp(-w t)) / w."""
    w, dt = 8.0, 0.01
    f = FirstOrderLowPass(w, dt, "foh")
    f.reset(np.array(0.0))
    for k in range(1, 201):
        f.update(np.array(k * dt))
    t = 2.0
    assert f.value == pytest.approx(t - (1 - np.exp(-w * t)) / w, rel=1e-12)
    assert f.rate == pytest.approx(w * (t - f.value), rel=1e-12)


def test_zoh_filter_is_exact_for_a_held_step():
    w, dt = 8.0, 0.01
    f = FirstOrderLowPass(w, dt, "zoh")
    f.reset(np.zeros(2))
    for _ in range(50):
        f.update(np.array([1.0, -2.0]))
    np.testing.assert_allclose(f.value, np.array([1.0, -2.0]) * (1 - np.exp(-w * 0.5)),
                               rtol=1e-12)


def test_filter_bank_keeps_eq_2_13_consistent_on_a_linear_plant():
    """For x' = A x + B (u + d) with every signal filtered by the same exact filter,
    B^+ (x_f' - A x_f) - u_f equals the filtered d (here d = W^T x, so phi_f = x_f).

    Started away from equilibrium, Eq 2.12's initial conditions are inconsistent by -x'(0)
    and that inconsistency decays as exp(-omega_f t) (it obeys eps' = -omega_f eps)."""
    from plant_bridge.thesis_plants.sim import SampledPlant

    A = np.array([[0.0, 1.0], [-2.0, -0.5]])
    B = WING_ROCK_B
    W = np.array([0.7, -0.3])
    plant = SampledPlant(lambda t, x, u: A @ x + B[:, 0] * (u[0] + W @ x), np.array([1.0, 0]), 1)
    bank = FilterBank(8.0, 0.01)
    x = plant.x.copy()
    bank.reset(x, np.zeros(1), np.zeros(1), x)
    Bp = left_pinv(B)
    mismatch = []
    for k in range(500):
        u = np.array([np.sin(3 * k * 0.01)])
        x = plant.step(u)
        bank.update(x, plant.applied_mean, np.zeros(1), x)
        delta_f = Bp @ (bank.x.rate - A @ bank.x.value) - bank.u.value
        mismatch.append(abs(delta_f[0] - W @ bank.phi.value))
    x0 = np.array([1.0, 0.0])
    initial = abs(-(Bp @ A @ x0)[0] - W @ x0)  # |B^+ x'(0)| with u(0) = 0: 2 - 0.7
    # the initial inconsistency decays like exp(-8 t) (0.1 s: factor 0.45)
    assert mismatch[9] == pytest.approx(initial * np.exp(-8 * 0.1), rel=0.02)
    # after the transient, only the discretization error is left: O(dt^2) for the exact
    # FOH/ZOH filters on O(1) signals, a few 1e-5 (an O(dt) scheme would leave ~1e-2)
    assert max(mismatch[200:]) < 1e-4


def test_cascaded_filter_stage_two_filters_stage_one_rate():
    c = CascadedLowPass(2, 5.0, 0.001)
    c.reset(np.array([0.0]))
    for _ in range(4000):
        c.update(np.array([1.0]))
    # a step into stage 1 settles at 1; its rate (a decaying exponential) drives stage 2,
    # whose response to w e^{-wt} is w^2 t e^{-wt}: back to ~0 after 4 s
    assert c.values[0][0] == pytest.approx(1.0, abs=1e-6)
    assert abs(c.values[1][0]) < 1e-5


def test_filters_reject_bad_input():
    with pytest.raises(ValueError, match="cut-off"):
        FirstOrderLowPass(0.0, 0.01)
    with pytest.raises(ValueError, match="dt"):
        FirstOrderLowPass(1.0, -0.01)
    bank = FilterBank(8.0, 0.01)
    bank.reset(np.zeros(2), np.zeros(1), np.zeros(1), np.zeros(2))
    with pytest.raises(NonFiniteError, match="x"):
        bank.update(np.array([np.nan, 0.0]), np.zeros(1), np.zeros(1), np.zeros(2))


# --- bases ------------------------------------------------------------------------------

def test_rbf_grid_states_and_bias_as_in_3_5_2():
    centers = grid_centers([-2] * 4, [2] * 4, 2)
    assert centers.shape == (16, 4)
    basis = states_rbf_bias(6, centers, 1.0, select=[0, 1, 2, 3])
    assert basis.size == 6 + 1 + 16
    x = np.array([2.0, 2.0, -2.0, 2.0, 0.3, -0.1])
    phi = basis(x)
    np.testing.assert_array_equal(phi[:6], x)
    assert phi[6] == 1.0
    # the kernel centred exactly on x is 1; all kernels are in (0, 1]
    assert phi[7:].max() == pytest.approx(1.0)
    assert np.all(phi[7:] > 0)


def test_bases_reject_bad_configuration():
    with pytest.raises(ValueError, match="width"):
        RBFBasis(np.zeros((2, 2)), 0.0)
    with pytest.raises(ValueError, match="indices"):
        StateBasis(3, [5])
    with pytest.raises(ValueError, match="expects 2 inputs"):
        RBFBasis(np.zeros((3, 2)), 1.0)(np.zeros(3))
    with pytest.raises(ValueError):
        FunctionBasis([])
    assert ConcatBasis(StateBasis(2), FunctionBasis([lambda x: x[0] ** 3])).size == 3


# --- design -----------------------------------------------------------------------------

def test_wing_rock_design_satisfies_eq_2_3():
    d = Design(WING_ROCK_A, WING_ROCK_B, [[2.46, 2.22]], [[2.46]], np.eye(2))
    np.testing.assert_allclose(d.A_r.T @ d.P + d.P @ d.A_r, -np.eye(2), atol=1e-12)
    assert np.all(np.linalg.eigvalsh(d.P) > 0)
    np.testing.assert_allclose(d.B_r, [[0.0], [2.46]])


def test_design_errors_name_the_problem():
    with pytest.raises(ValueError, match="Hurwitz"):
        Design(WING_ROCK_A, WING_ROCK_B, [[-1.0, 2.0]], [[1.0]], np.eye(2))
    with pytest.raises(ValueError, match="K_x must have 2 columns"):
        Design(WING_ROCK_A, WING_ROCK_B, [[1.0, 2.0, 3.0]], [[1.0]], np.eye(2))
    with pytest.raises(ValueError, match="B must have 2 rows"):
        Design(WING_ROCK_A, np.ones((3, 1)), [[1.0, 2.0]], [[1.0]], np.eye(2))
    with pytest.raises(ValueError, match="positive definite"):
        Design(WING_ROCK_A, WING_ROCK_B, [[2.0, 2.0]], [[1.0]], -np.eye(2))
    with pytest.raises(ValueError, match="not finite"):
        Design(WING_ROCK_A, WING_ROCK_B, [[np.nan, 2.0]], [[1.0]], np.eye(2))
    # a reference model the plant cannot match (A_r differs from A in the unactuated row)
    A_r = np.array([[-1.0, 1.0], [-2.0, -3.0]])
    with pytest.raises(ValueError, match="matching condition"):
        Design.from_reference(WING_ROCK_A, WING_ROCK_B, A_r, [[0.0], [2.0]], np.eye(2))
    with pytest.raises(ValueError, match="matching condition"):
        check_matching(WING_ROCK_A, WING_ROCK_B, A_r, [[0.0], [2.0]], [[2.0, 3.0]], [[2.0]])


def test_lqr_and_lyapunov_and_pseudo_inverses():
    K = lqr(WING_ROCK_A, WING_ROCK_B, np.eye(2), np.eye(1))
    assert np.max(np.linalg.eigvals(WING_ROCK_A - WING_ROCK_B @ K).real) < 0
    np.testing.assert_allclose(K, [[1.0, np.sqrt(3.0)]], atol=1e-9)  # known closed form
    with pytest.raises(ValueError, match="Hurwitz"):
        lyapunov_P(WING_ROCK_A, np.eye(2))
    B = np.array([[1.0, 0.0], [2.0, 1.0], [0.0, 3.0]])
    np.testing.assert_allclose(left_pinv(B) @ B, np.eye(2), atol=1e-12)
    D = null_complement(B)
    assert D.shape == (3, 1)
    np.testing.assert_allclose(B.T @ D, 0, atol=1e-12)
    with pytest.raises(ValueError, match="full column rank"):
        left_pinv(np.array([[1.0, 2.0], [2.0, 4.0]]))


def test_ccf_transform_on_the_f4_lateral_model():
    """7.3.1: T A T^-1 is a chain of integrators per input, T B = B_0 of Eq 7.28."""
    A = np.array([[-1.47, 0.0, -1.0, 0.075], [-18.85, -7.52, 2.89, 0.0],
                  [15.15, 0.56, -7.61, 0.0], [0.0, 1.0, 0.0, 0.0]])
    B = np.array([[0.0, -0.15], [8.48, -0.96], [-0.18, 3.94], [0.0, 0.0]])
    T = ccf_transform(A, B)
    A0 = T @ A @ np.linalg.inv(T)
    np.testing.assert_allclose(T @ B, [[0, 0], [1, 0], [0, 0], [0, 1]], atol=1e-9)
    np.testing.assert_allclose(A0[[0, 2]], [[0, 1, 0, 0], [0, 0, 0, 1]], atol=1e-9)
    with pytest.raises(ValueError, match="controllable"):
        ccf_transform(np.eye(2), np.array([[1.0], [1.0]]))


def test_nominal_law_rejects_non_finite_and_wrong_shapes():
    d = Design(WING_ROCK_A, WING_ROCK_B, [[2.46, 2.22]], [[2.46]], np.eye(2))
    law = NominalLaw(d, 0.01)
    with pytest.raises(NonFiniteError, match="state"):
        law.step(np.array([np.nan, 0.0]), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="shape"):
        law.step(np.zeros(3), np.zeros(1), np.zeros(1))
    u = law.step(np.array([0.1, 0.0]), np.array([1.0]), np.zeros(1))
    assert u[0] == pytest.approx(-2.46 * 0.1 + 2.46)


def test_rbf_scale_normalizes_states_of_different_units():
    basis = RBFBasis(np.array([[1.0, 1.0]]), 0.5, scale=[0.1, 2.0])
    assert basis(np.array([0.1, 2.0]))[0] == pytest.approx(1.0)  # on the centre once scaled
    with pytest.raises(ValueError, match="scale"):
        RBFBasis(np.zeros((1, 2)), 1.0, scale=[1.0, 0.0])
