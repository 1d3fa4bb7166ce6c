"""IR-MRAC (Eq 3.4): Lemma 3.3, the discrete update's Lyapunov identity, boundedness over a long
wing-rock run where explicit Euler blows up, and input checks."""

from __future__ import annotations

import numpy as np
import pytest

from companion.control.bases import FunctionBasis
from companion.control.design import Design
from companion.control.ir_mrac import IRMRAC, IRMRACGains, inverse_free_rate
from companion.control.validation import NonFiniteError
from plant_bridge.thesis_plants import wing_rock as wr


def _random_spd(rng: np.random.Generator, s: int) -> tuple[np.ndarray, np.ndarray]:
    """A random SPD Gamma with eigenvalues in [0.5, 20], and its exact inverse."""
    Qm, _ = np.linalg.qr(rng.normal(size=(s, s)))
    lam = rng.uniform(0.5, 20.0, size=s)
    return (Qm * lam) @ Qm.T, (Qm / lam) @ Qm.T


@pytest.mark.parametrize("s", [1, 5, 23])
def test_lemma_3_3_equals_explicit_inverse(s: int) -> None:
    rng = np.random.default_rng(s)
    for _ in range(20):
        Gamma, Gamma_inv = _random_spd(rng, s)
        phi_f = rng.normal(size=s) * rng.uniform(0.01, 10.0)
        gamma_m = rng.uniform(0.1, 100.0)
        L = inverse_free_rate(Gamma, phi_f, gamma_m)
        L_ref = np.linalg.inv(Gamma_inv + gamma_m * np.outer(phi_f, phi_f))
        # 1e-10 relative: both sides are a few roundoffs of cond(Gamma) <= 40 away from exact
        assert np.linalg.norm(L - L_ref) <= 1e-10 * np.linalg.norm(L_ref)
        assert np.linalg.eigvalsh(0.5 * (L + L.T)).min() > 0.0  # Lemma 3.3: L > 0


def _wing_rock_law(discretization: str) -> IRMRAC:
    design = Design(wr.A, wr.B, wr.K_X, wr.K_R, wr.Q)
    basis = FunctionBasis(wr.regressor_functions(), wr.BASIS_NAMES)
    return IRMRAC(design, basis, IRMRACGains(10.0, 1.0, 40.0, 20.0, wr.OMEGA_F), wr.DT,
                  discretization=discretization)


def _square_wave(t: float) -> np.ndarray:
    return np.array([1.0 if (t % 20.0) < 10.0 else -1.0])


def _run(law: IRMRAC, duration_s: float, weight_blowup: float = 1e3) -> dict:
    """Closed loop on the wing rock (no delay); stops at a blow-up of the weights or state."""
    # no delay: the input is constant over each sample, so one RK4 step per sample is accurate
    # to ~1e-9 on this smooth plant (and keeps a 600 s run short)
    plant = wr.make_plant(substeps=1)
    x, u_applied = plant.x.copy(), np.zeros(1)
    max_w, max_e, t = 0.0, 0.0, 0.0
    for k in range(int(round(duration_s / wr.DT))):
        t = k * wr.DT
        u = law.step(x, _square_wave(t), u_applied)
        max_w = max(max_w, float(np.abs(law.W_hat).max()))
        max_e = max(max_e, float(np.abs(law.reference.x_r - x).max()))
        if max_w > weight_blowup or np.abs(x).max() > 50.0:
            return {"blew_up_at": t, "max_w": max_w, "max_e": max_e}
        x = plant.step(u)
        u_applied = plant.applied_mean
    return {"blew_up_at": None, "max_w": max_w, "max_e": max_e, "t": t}


def test_explicit_euler_blows_up_implicit_stays_bounded_600s() -> None:
    explicit = _run(_wing_rock_law("explicit"), 60.0)
    # the literal Euler step of Eq 3.4: Phi grows, gamma_2 Phi gets stiff, blow-up in seconds
    assert explicit["blew_up_at"] is not None and explicit["blew_up_at"] < 30.0, explicit

    law = _wing_rock_law("implicit")
    implicit = _run(law, 600.0)
    assert implicit["blew_up_at"] is None, implicit
    W = wr.TRUE_WEIGHTS
    # bounded: no weight ever beyond 2x the largest true weight (transient included)
    assert implicit["max_w"] < 2.0 * np.abs(W).max()
    # and converged (Theorem 3.1): 1% of ||W|| leaves room for the O(dt^2) inconsistency of the
    # sampled filters, which Phi^-1 M carries into the estimate
    assert np.linalg.norm(law.W_hat[:, 0] - W) < 0.01 * np.linalg.norm(W)
    # the explicit step would now be far beyond its stability limit dt * lambda_max(L S) < 2
    L = law.learning_rate()
    S = law.gamma_1 * np.outer(law._phi_f, law._phi_f) + law.gamma_2 * law.Phi
    assert law.dt * np.abs(np.linalg.eigvals(L @ S)).max() > 20.0
    # the excitation and the rate, on request (not in the per-frame internals): Phi > 0 after
    # 600 s of the square wave (Assumption 3.1), and L = G^-1 has the eigenvalues of G's inverse
    diag = law.information_diagnostics()
    assert "Phi_min_eig" not in law.internals()
    assert diag["Phi_min_eig"] == pytest.approx(np.linalg.eigvalsh(law.Phi)[0], rel=1e-9)
    assert diag["Phi_min_eig"] > 0.0
    G = law.Gamma_inv + law.gamma_m * np.outer(law._phi_f, law._phi_f)
    np.testing.assert_allclose(diag["learning_rate_eig"], 1.0 / np.linalg.eigvalsh(G)[::-1],
                               rtol=1e-9)
    # tracking error bounded by the first transient's size (0.2 rad/s at most, measured ~0.1)
    assert implicit["max_e"] < 0.2


def test_discrete_lyapunov_identity_holds_for_huge_phi() -> None:
    """The identity in IRMRAC's docstring, on synthetic data with Delta_f = W^T phi_f and
    M = Phi W exact, and Phi of 1e8: the step contracts ||W~||_G whatever Phi is."""
    rng = np.random.default_rng(3)
    law = _wing_rock_law("implicit")
    law.step(np.zeros(2), np.zeros(1), np.zeros(1))
    s, dt = 5, law.dt
    W = rng.normal(size=(s, 1))
    law.W_hat = rng.normal(size=(s, 1))
    law._phi = rng.normal(size=s)
    law._phi_f = rng.normal(size=s)
    law._phi_f_rate = rng.normal(size=s)
    law._e = rng.normal(size=2)
    law._delta_f = W.T @ law._phi_f
    R = rng.normal(size=(s, s))
    law.Phi = 1e8 * (R @ R.T + np.eye(s))
    law.M = law.Phi @ W
    Wt0 = W - law.W_hat
    delta_t0 = Wt0.T @ law._phi_f
    law._update_weights()
    Wt1 = W - law.W_hat
    G = law.Gamma_inv + law.gamma_m * np.outer(law._phi_f, law._phi_f)
    c = (np.outer(law._phi, law._e @ law.PB)
         - law.gamma_m * np.outer(law._phi_f_rate, delta_t0))
    lhs = 0.5 * np.trace(Wt1.T @ G @ Wt1) - 0.5 * np.trace(Wt0.T @ G @ Wt0)
    d = Wt1 - Wt0
    rhs = (dt * np.trace(Wt1.T @ c) - dt * law.gamma_1 * float(np.sum((law._phi_f @ Wt1) ** 2))
           - dt * law.gamma_2 * np.trace(Wt1.T @ law.Phi @ Wt1) - 0.5 * np.trace(d.T @ G @ d))
    # equal to roundoff (the Phi terms are ~1e8 times larger than the result)
    assert abs(lhs - rhs) <= 1e-6 * max(1.0, abs(lhs))
    # with e = 0 and phi_f' = 0 the homogeneous step contracts in the G norm
    law.W_hat = W - Wt0
    law._e = np.zeros(2)
    law._phi_f_rate = np.zeros(s)
    law._update_weights()
    Wt2 = W - law.W_hat
    assert np.trace(Wt2.T @ G @ Wt2) < np.trace(Wt0.T @ G @ Wt0)


def test_bad_inputs_raise() -> None:
    law = _wing_rock_law("implicit")
    with pytest.raises(NonFiniteError, match="state x"):
        law.step(np.array([np.nan, 0.0]), np.zeros(1), np.zeros(1))
    with pytest.raises(NonFiniteError, match="applied input"):
        law.step(np.zeros(2), np.zeros(1), np.array([np.inf]))
    with pytest.raises(ValueError, match="x must have shape"):
        law.step(np.zeros(3), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="r must have shape"):
        law.step(np.zeros(2), np.zeros(2), np.zeros(1))
    with pytest.raises(ValueError, match="u_applied must have shape"):
        law.step(np.zeros(2), np.zeros(1), np.zeros(2))
    design = Design(wr.A, wr.B, wr.K_X, wr.K_R, wr.Q)
    basis = FunctionBasis(wr.regressor_functions())
    with pytest.raises(ValueError, match="Gamma must be a positive scalar or a 5 x 5"):
        IRMRAC(design, basis, IRMRACGains(np.eye(4), 1.0, 40.0, 20.0, 8.0), 0.01)
    with pytest.raises(ValueError, match=r"gamma_2 must be a number in \(0, "):
        IRMRACGains(10.0, 1.0, -40.0, 20.0, 8.0)
    with pytest.raises(ValueError, match="W0 must have shape"):
        IRMRAC(design, basis, IRMRACGains(10.0, 1.0, 40.0, 20.0, 8.0), 0.01, W0=np.zeros(5))
    with pytest.raises(ValueError, match="discretization"):
        IRMRAC(design, basis, IRMRACGains(10.0, 1.0, 40.0, 20.0, 8.0), 0.01, discretization="rk4")
    with pytest.raises(ValueError, match="phi_f must have shape"):
        inverse_free_rate(np.eye(3), np.zeros(2), 1.0)
    with pytest.raises(NonFiniteError, match="phi_f"):
        inverse_free_rate(np.eye(2), np.array([np.nan, 1.0]), 1.0)
