"""CGMRAC (Eq 5.4, 5.6, 5.11-5.14): filtered uncertainties, the exact auxiliary reference model,
the implicit information-recovery step, projection of the unmatched weights, bad input."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from companion.control.bases import BiasBasis, ConcatBasis, FunctionBasis, RBFBasis
from companion.control.cg_mrac import CGMRAC, AuxiliaryReferenceModel, CGMRACGains
from companion.control.command_governor import governor_for
from companion.control.design import Design, null_complement
from companion.control.filters import FirstOrderLowPass
from companion.control.projection import ProjectionBound
from companion.control.validation import NonFiniteError
from mission.examples.cg_second_order import CGExample, second_order_example, square_command


def _closed_loop(example: CGExample, seconds: float, each=None) -> CGMRAC:
    """Run CG-MRAC on the example plant; ``each(law, plant_x)`` is called after every step."""
    law = example.make_law("cg_mrac")
    plant = example.system.plant(dt=example.dt)
    r_at = square_command(example)
    x, u_applied = plant.x.copy(), np.zeros(1)
    for k in range(int(round(seconds / example.dt))):
        u = law.step(x, np.array([r_at(k)]), u_applied)
        if each is not None:
            each(law, x)
        x = plant.step(u)
        u_applied = plant.applied_mean
    return law


def test_filtered_uncertainties_match_eq_5_11_and_5_12():
    """Delta_f = B^+ (x_f' - A x_f) - u_f equals W^T phi_f and Delta_uf = D^+ (x_f' - A x_f)
    equals the filtered true Delta_u, once the initial filter inconsistency (x_f' = 0 at t0
    while x' != 0, INDEX.md) has decayed as exp(-omega_f t): after 1 s to 2e-3 (measured
    5e-4; the rest is the O(dt^2) mismatch of sampled filters on a continuous plant)."""
    example = second_order_example()
    truth = FirstOrderLowPass(example.gains.omega_f, example.dt, "foh")
    errors = []

    def check(law, x):
        du = example.system.unmatched(x)
        if law.t == 0.0:
            truth.reset(du)
        else:
            truth.update(du)
        errors.append((law.t,
                       np.abs(law._delta_f - example.system.W.T @ law.filters.phi.value).max(),
                       np.abs(law._delta_uf - truth.value).max()))

    _closed_loop(example, 6.0, check)
    errors = np.array(errors)
    late = errors[:, 0] >= 1.0
    assert errors[0, 1] == pytest.approx(1.23)  # the bias term at t0: x_f' = 0 there
    assert errors[late, 1].max() < 2e-3
    assert errors[late, 2].max() < 2e-3


def test_auxiliary_reference_model_is_exact_for_held_and_linear_inputs():
    """Eq 5.4 with r + z held and [Delta_u_hat; x] linear over a sample, against an ODE
    solver at 1e-12 tolerance: equal to 1e-9."""
    example = second_order_example()
    d = example.design
    k_l, dt = 15.0, 0.05
    model = AuxiliaryReferenceModel(d.A_r, d.B_r, example.system.D, k_l, dt)
    x_m0 = np.array([0.3, -0.1])
    model.reset(x_m0)
    rz, v0, v1 = np.array([0.7]), np.array([0.2, 1.0, -0.5]), np.array([-0.4, 0.6, 0.3])

    def rhs(t, y):
        v = v0 + (t / dt) * (v1 - v0)
        return (d.A_r @ y + d.B_r @ rz + example.system.D @ v[:1]
                - k_l * (y - v[1:]))

    sol = solve_ivp(rhs, (0.0, dt), x_m0, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(model.advance(rz, v0, v1), sol.y[:, -1], atol=1e-9)


def test_information_recovery_step_stays_stable_where_explicit_euler_would_not():
    """gamma_1 = gamma_2 = 100 on 5.6.1: after 15 s the explicit step of the gamma_1, gamma_2
    terms of Eq 5.13 would amplify (spectral radius of I - dt G S above 1), the implicit step
    used here contracts, and the loop stays bounded (max |x| < 1.1, as with the thesis gains)."""
    base = second_order_example()
    example = dataclasses.replace(
        base, gains=dataclasses.replace(base.gains, gamma_1=100.0, gamma_2=100.0))
    peak = [0.0]
    law = _closed_loop(example, 15.0, lambda law, x: peak.__setitem__(
        0, max(peak[0], np.abs(x).max())))
    g = example.gains
    phi_f = law.filters.phi.value
    G_inv = law.Gamma_inv + g.gamma_m * np.outer(phi_f, phi_f)
    S = g.gamma_1 * np.outer(phi_f, phi_f) + g.gamma_2 * law.Phi
    explicit = np.eye(S.shape[0]) - example.dt * np.linalg.solve(G_inv, S)
    implicit = np.linalg.solve(G_inv + example.dt * S, G_inv)
    assert np.abs(np.linalg.eigvals(explicit)).max() > 1.0
    assert np.abs(np.linalg.eigvals(implicit)).max() < 1.0
    assert peak[0] < 1.1
    assert np.all(np.isfinite(law.W_hat))


def test_projection_keeps_unmatched_weights_in_their_ball():
    """With ||W_u_hat|| <= 0.1 (epsilon 0.02) the weights never leave the ball of radius 0.12
    (Lemma 2.2 / projected_step), and the bound is reached (the loop wants more)."""
    base = second_order_example()
    bound = ProjectionBound(0.1, 0.02)
    example = dataclasses.replace(base, gains=dataclasses.replace(base.gains, W_u_bound=bound))
    norms = []
    _closed_loop(example, 8.0, lambda law, x: norms.append(np.linalg.norm(law.W_u_hat)))
    assert max(norms) <= bound.outer_radius + 1e-12
    assert max(norms) > 0.99 * bound.theta_max


def _parts():
    example = second_order_example()
    gov = governor_for(example.design.A_r, example.design.B_r, example.system.D, (10, 10),
                       10.0, example.gains.k_lambda, example.dt)
    return example, gov


def test_internals_report_every_signal():
    example, _ = _parts()
    law = _closed_loop(example, 0.5)
    info = law.internals()
    for name in ("W_hat", "W_u_hat", "x_r", "x_m", "e", "e_m", "z", "Delta_hat",
                 "Delta_u_hat", "Delta_f", "Delta_uf", "Delta_uf_hat", "zeta", "q_tilde"):
        assert name in info and np.all(np.isfinite(info[name])), name
    x_last = law._v_prev[law.mu:]  # [Delta_u_hat; x] at the last sample
    np.testing.assert_allclose(info["e"], info["x_m"] - x_last)


def test_bad_configuration_raises():
    example, gov = _parts()
    d, g = example.design, example.gains
    with pytest.raises(ValueError, match="B\\^T D = 0"):
        CGMRAC(d, example.phi, example.psi, gov, g, example.dt, D=np.array([[1.0], [1.0]]))
    with pytest.raises(ValueError, match="2 rows"):
        CGMRAC(d, example.phi, example.psi, gov, g, example.dt, D=np.ones((3, 1)))
    with pytest.raises(ValueError, match="E_r must be 0"):
        d_er = Design(d.A, d.B, d.K_x, d.K_r, np.eye(2), E_r=np.array([[1.0], [0.0]]))
        CGMRAC(d_er, example.phi, example.psi, gov, g, example.dt, D=example.system.D)
    other = governor_for(np.array([[0.0, 1.0], [-9.0, -6.0]]), d.B_r, example.system.D,
                         (10, 10), 10.0, g.k_lambda, example.dt)
    with pytest.raises(ValueError, match="different A_r"):
        CGMRAC(d, example.phi, example.psi, other, g, example.dt, D=example.system.D)
    wrong_kl = governor_for(d.A_r, d.B_r, example.system.D, (10, 10), 10.0, 3.0, example.dt)
    with pytest.raises(ValueError, match="k_lambda"):
        CGMRAC(d, example.phi, example.psi, wrong_kl, g, example.dt, D=example.system.D)
    with pytest.raises(ValueError, match="W0 must have shape"):
        CGMRAC(d, example.phi, example.psi, gov, g, example.dt, D=example.system.D,
               W0=np.zeros((3, 1)))
    with pytest.raises(ValueError, match="Gamma_u must be a positive scalar or a 24 x 24"):
        CGMRAC(d, example.phi, example.psi, gov, dataclasses.replace(g, Gamma_u=np.eye(3)),
               example.dt, D=example.system.D)
    with pytest.raises(ValueError, match="mu_1"):
        dataclasses.replace(g, mu_1=-1.0)
    with pytest.raises(ValueError, match="governor is for 3 states"):
        gov3 = governor_for(np.array([[0, 1, 0], [0, 0, 1], [-1, -3, -3.0]]),
                            np.array([0, 0, 1.0]), np.array([1.0, 0, 0]), (1, 1, 1), 10.0,
                            g.k_lambda, example.dt)
        CGMRAC(d, example.phi, example.psi, gov3, g, example.dt, D=example.system.D)
    with pytest.raises(ValueError, match="RBF basis expects 3 inputs"):
        law = CGMRAC(d, example.phi, _three_state_rbf(), gov, g, example.dt,
                     D=example.system.D)
        law.step(np.zeros(2), np.zeros(1), np.zeros(1))


def _three_state_rbf():
    return ConcatBasis(BiasBasis(), RBFBasis(np.zeros((2, 3)), 0.5))


def test_bad_samples_raise_clearly():
    example, gov = _parts()
    law = CGMRAC(example.design, example.phi, example.psi, gov, example.gains, example.dt,
                 D=example.system.D)
    with pytest.raises(NonFiniteError, match="state x"):
        law.step(np.array([np.nan, 0.0]), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="x must have shape"):
        law.step(np.zeros(3), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="r must have shape"):
        law.step(np.zeros(2), np.zeros(2), np.zeros(1))
    with pytest.raises(NonFiniteError, match="applied input"):
        law.step(np.zeros(2), np.zeros(1), np.array([np.inf]))
    law.step(np.zeros(2), np.zeros(1), np.zeros(1))
    blowup = FunctionBasis([lambda x: 1.0, lambda x: 0.0, lambda x: 0.0,
                            lambda x: np.inf * x[0]])
    bad = CGMRAC(example.design, blowup, example.psi,
                 governor_for(example.design.A_r, example.design.B_r, example.system.D,
                              (10, 10), 10.0, example.gains.k_lambda, example.dt),
                 example.gains, example.dt, D=example.system.D, W0=np.ones((4, 1)))
    with pytest.raises(NonFiniteError, match="phi"):
        bad.step(np.array([1.0, 0.0]), np.zeros(1), np.zeros(1))


def test_default_D_is_the_null_complement_of_B():
    """Without a D the law uses null_complement(B) (5.1 allows any D with B^T D = 0); the
    governor must then be built for that D."""
    example = second_order_example()
    d = example.design
    D = null_complement(d.B)
    gov = governor_for(d.A_r, d.B_r, D, (10, 10), 10.0, example.gains.k_lambda, example.dt)
    law = CGMRAC(d, example.phi, example.psi, gov, example.gains, example.dt)
    np.testing.assert_allclose(d.B.T @ law.D, 0.0, atol=1e-12)
    assert law.D.shape == (2, 1)
    with pytest.raises(TypeError, match="ProjectionBound"):
        CGMRACGains(Gamma=1.0, Gamma_u=1.0, gamma_m=1, gamma_1=1, gamma_2=1, mu_m=1, mu_1=1,
                    omega_f=10, k_lambda=15, W_u_bound=20.0)


def test_block_governor_extends_cg_mrac_to_a_two_input_ccf_plant():
    """The structure of 7.3 (4 states in two CCF chains, 2 inputs, D_0 crossing the unmatched
    channels as in 7.3.1, reference model of Eq 7.29) with a matched and an unmatched
    uncertainty of our choosing: the nominal law diverges (measured at 10.1 s) and CG-MRAC
    with two decoupled second-order governors (Eq 7.30) stays bounded (measured max |x| 1.57,
    bound 2) with x1, x3 on x_r1, x_r3 (measured max error 0.19 at the unfiltered command
    steps, bound 0.3)."""
    from companion.control.command_governor import BlockGovernor, GovernorBlock
    from companion.control.nominal import NominalLaw
    from plant_bridge.thesis_plants.sim import SampledPlant

    A0 = np.array([[0, 1, 0, 0], [1, -0.5, 0.3, 0.2], [0, 0, 0, 1], [0.4, 0.1, -1, -0.8]])
    B0 = np.array([[0, 0], [1, 0], [0, 0], [0, 1.0]])
    D0 = np.array([[0, 1], [0, 0], [1, 0], [0, 0.0]])
    w1, w2, xi = 2.0, 1.5, 0.9
    A_r = np.array([[0, 1, 0, 0], [-w1**2, -2 * xi * w1, 0, 0],
                    [0, 0, 0, 1], [0, 0, -w2**2, -2 * xi * w2]])
    B_r = np.array([[0, 0], [w1**2, 0], [0, 0], [0, w2**2]])
    design = Design.from_reference(A0, B0, A_r, B_r, np.eye(4))
    W = np.array([[0.5, -0.3], [0.8, 0.2], [-0.4, 0.6]])

    def structure(x):
        return np.array([1.0, x[0] * abs(x[1]), np.sin(x[2])])

    def plant_f(t, x, u):
        du = np.array([-0.4 * x[2] ** 2 + 0.2 * np.sin(x[3]), -0.5 * x[0] ** 2 + 0.3 * x[1]])
        return A0 @ x + B0 @ (u + W.T @ structure(x)) + D0 @ du

    phi = FunctionBasis([lambda x: 1.0, lambda x: x[0] * abs(x[1]), lambda x: np.sin(x[2])])
    t_c = np.linspace(-3, 3, 13)
    psi = ConcatBasis(BiasBasis(), RBFBasis(np.outer(t_c, np.ones(4)), 0.6))
    dt, k_l = 0.01, 10.0
    gov = BlockGovernor(design.A_r, design.B_r, D0, [GovernorBlock((0, 1), 0, 1),
                                                     GovernorBlock((2, 3), 1, 0)],
                        [(5, 5), (5, 5)], 10.0, k_l, dt)
    gains = CGMRACGains(Gamma=1.0, Gamma_u=1.0, gamma_m=1, gamma_1=1, gamma_2=1, mu_m=1,
                        mu_1=1, omega_f=10, k_lambda=k_l, W_u_bound=ProjectionBound(20, 1))
    outcome = {}
    for name in ("nominal", "cg_mrac"):
        law = (CGMRAC(design, phi, psi, gov, gains, dt, D=D0) if name == "cg_mrac"
               else NominalLaw(design, dt))
        plant = SampledPlant(plant_f, np.zeros(4), 2, dt)
        x, u_applied, peak, err = np.zeros(4), np.zeros(2), 0.0, 0.0
        for k in range(1200):
            t = k * dt
            r = np.array([1.0 if t % 10 < 5 else -1.0, 0.5 if t % 8 < 4 else -0.5])
            u = law.step(x, r, u_applied)
            x_r = law.internals()["x_r"]
            err = max(err, abs(x[0] - x_r[0]), abs(x[2] - x_r[2]))
            try:
                x = plant.step(u)
            except FloatingPointError:
                peak = np.inf
                break
            u_applied = plant.applied_mean
            peak = max(peak, np.abs(x).max())
            if peak > 100:
                break
        outcome[name] = (peak, err)
    assert outcome["nominal"][0] > 100
    assert outcome["cg_mrac"][0] < 2.0
    assert outcome["cg_mrac"][1] < 0.3


def test_unmatched_step_is_the_implicit_solve_of_eq_5_14():
    """The closed-form (Lemma 3.3) inverse of the unmatched step equals solving
    (Gamma_u^-1 + mu_m psi_f psi_f^T + dt mu_1 psi_f psi_f^T) dW = dt R directly (1e-10)."""
    example = second_order_example()
    law = _closed_loop(example, 3.0)
    g = example.gains
    psi_f, dpsi_f = law.filters.psi.value, law.filters.psi.rate
    du_tilde = law._delta_uf - law.W_u_hat.T @ psi_f
    R = (g.mu_m * np.outer(dpsi_f, du_tilde) + g.mu_1 * np.outer(psi_f, du_tilde)
         - np.outer(law._psi, law._e @ law.PD))
    lhs = (np.linalg.inv(law.Gamma_u) + (g.mu_m + example.dt * g.mu_1)
           * np.outer(psi_f, psi_f))
    expected = law.W_u_hat + example.dt * np.linalg.solve(lhs, R)
    assert np.linalg.norm(expected) < 0.9 * g.W_u_bound.theta_max  # projection inactive
    law._update_unmatched()
    np.testing.assert_allclose(law.W_u_hat, expected, atol=1e-10)
