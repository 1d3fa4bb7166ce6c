"""IR-CMRAC (chapter 4): the discrete indirect law over long runs, the N_W sign, projection,
the Lambda box, bad input."""

import numpy as np
import pytest

from companion.control.cmrac_lambda import ideal_weights
from companion.control.ir_cmrac import IRCMRAC, IndirectEstimator, IRCMRACGains
from companion.control.learning_rate import inverse_free_rate
from companion.control.projection import ProjectionBound
from companion.control.validation import NonFiniteError
from mission.examples.roll_lambda import (
    DT,
    TABLE_4_2_IR,
    PrintedAscentNW,
    RollBasis,
    roll_design,
    run_roll,
)
from plant_bridge.thesis_plants.roll import LAMBDA_LOSS, W_TRUE

THETA_TRUE = np.array([[0.5], [1.0], [-2.0], [0.3], [0.8]])


def synthetic_regressor(t: float) -> tuple[np.ndarray, np.ndarray]:
    """A sufficiently exciting Phi_f(t) (5 entries, amplitude ~2) and its derivative."""
    w = np.array([1.0, 0.7, 0.0, 2.3, 0.3])
    a = np.array([2.0, 1.5, 1.0, 1.0, 2.0])
    ph = np.array([0.0, 1.0, 0.0, 0.5, 2.0])
    Phi = a * np.cos(w * t + ph)
    Phi_rate = -a * w * np.sin(w * t + ph)
    return Phi, Phi_rate


def run_indirect(step: str, T: float) -> tuple[IndirectEstimator, float | None, float]:
    est = IndirectEstimator(np.zeros((5, 1)), 1.0, 1.0, 1.0, 1.0, step=step)
    biggest = 0.0
    for k in range(int(T / DT)):
        Phi, Phi_rate = synthetic_regressor(k * DT)
        try:
            est.update(Phi, Phi_rate, THETA_TRUE.T @ Phi, DT)
        except NonFiniteError:
            return est, k * DT, np.inf
        biggest = max(biggest, float(np.abs(est.Theta_hat).max()))
        if biggest > 1e6:
            return est, k * DT, biggest
    return est, None, biggest


def test_indirect_update_is_bounded_for_600_s_where_the_explicit_step_diverges():
    """Eq 4.14 at 100 Hz on exactly consistent data (Y = Theta^T Phi_f), Table 4.2 gains.
    Psi = int Phi_f Phi_f^T grows linearly (lambda_max ~ 2400 at 600 s); the explicit step
    is stable only while dt gamma_2 lambda_max(L^-1 Psi) < 2, so it must blow up once Psi
    is a few hundred; the implicit step (SPD solve) stays bounded and converges."""
    with np.errstate(over="ignore", invalid="ignore"):
        explicit, t_blowup, _ = run_indirect("explicit", 600.0)
    assert t_blowup is not None and t_blowup < 300.0
    assert np.linalg.eigvalsh(explicit.Psi)[-1] > 200.0   # the stiffness did it

    implicit, t_none, biggest = run_indirect("implicit", 600.0)
    assert t_none is None
    assert np.linalg.eigvalsh(implicit.Psi)[-1] > 1000.0  # far beyond explicit's limit
    # bounded by a small multiple of the truth (max 2.0) during the whole run ...
    assert biggest < 5.0
    # ... and at the truth at the end (exact data: only rounding remains)
    np.testing.assert_allclose(implicit.Theta_hat, THETA_TRUE, atol=1e-8)


def test_explicit_step_uses_lemma_4_1_inverse():
    rng = np.random.default_rng(0)
    Phi = rng.normal(size=5)
    L = np.eye(5) + 1.7 * np.outer(Phi, Phi)
    np.testing.assert_allclose(inverse_free_rate(np.eye(5), Phi, 1.7), np.linalg.inv(L),
                               rtol=1e-10, atol=1e-12)


def test_closed_loop_explicit_theta_step_diverges_implicit_does_not():
    """The whole law on the roll (Lambda = 0.2), no projection so nothing hides a blow-up:
    the explicit Theta step ends the run (measured: 45.7 s, Theta_hat first); the
    implicit one runs the same 60 s with Theta_hat near its truth (max |Theta| = 2)."""
    design, basis = roll_design(), RollBasis()
    explicit = run_roll(IRCMRAC(design, basis, TABLE_4_2_IR, DT, theta_step="explicit"),
                        60.0, substeps=1)
    assert explicit.diverged_at is not None and 20.0 < explicit.diverged_at < 60.0
    # it is Theta_hat that blew up (truth max |Theta| = 2); whether the law's check or the
    # plant's trips first depends on rounding in the last steps
    assert np.abs(explicit.internals["Theta_hat"]).max() > 100.0
    assert "Theta_hat (explicit step)" in explicit.reason or "plant" in explicit.reason

    implicit = run_roll(IRCMRAC(design, basis, TABLE_4_2_IR, DT), 60.0, substeps=1)
    assert implicit.diverged_at is None
    theta = implicit.internals["Theta_hat"]
    assert np.abs(theta).max() < 2.5
    assert implicit.internals["Lambda_hat"][-1, 0] == pytest.approx(LAMBDA_LOSS, rel=0.01)


def test_printed_n_w_law_is_gradient_ascent_and_diverges_within_a_second():
    """Eq 4.18 / 4.21 as printed (leading minus): N_W grows e-fold every
    1/(Gamma_W Lambda_hat^2) s. Measured: |N_W| 2.24 at t0, 22 at 1 s, and the closed loop
    diverges at 7.7 s. The descent law (implemented) stays near W over the same time."""
    design, basis = roll_design(), RollBasis()
    W_true = ideal_weights(design, LAMBDA_LOSS, W_TRUE)
    printed = run_roll(PrintedAscentNW(design, basis, TABLE_4_2_IR, DT), 1.0, substeps=1)
    nw = np.linalg.norm(printed.internals["N_W"][:, :, 0], axis=1)
    assert nw[-1] > 5.0 * nw[0]
    assert nw[-1] > 1.5 * np.linalg.norm(W_true)   # overshoots the truth, not converging

    descent = run_roll(IRCMRAC(design, basis, TABLE_4_2_IR, DT), 3.0, substeps=1)
    nw_d = np.linalg.norm(descent.internals["N_W"][:, :, 0], axis=1)
    assert nw_d.max() < 1.2 * np.linalg.norm(W_true)


def test_projection_keeps_weights_in_their_ball():
    """A W bound below |W| = 11.2 (active): every column of W_hat and N_W stays in
    Omega_1 (radius theta_max + epsilon) at every step, Theta_hat likewise."""
    design, basis = roll_design(), RollBasis()
    bound = ProjectionBound(6.0, 1.0)
    tbound = ProjectionBound(2.3, 0.2)   # Theta0 norm 2.45, truth 2.25
    law = IRCMRAC(design, basis, TABLE_4_2_IR, DT, W_bound=bound, N_W_bound=bound,
                  Theta_bound=tbound)
    tr = run_roll(law, 20.0, substeps=1)
    assert tr.diverged_at is None
    for name, b in (("W_hat", bound), ("N_W", bound), ("Theta_hat", tbound)):
        norms = np.linalg.norm(tr.internals[name][:, :, 0], axis=1)
        assert norms.max() <= b.outer_radius + 1e-9, name
        assert norms.max() > b.theta_max, f"{name}: bound never active, test proves nothing"


def test_lambda_hat_lower_bound_holds():
    """Lambda_hat is projected onto [lower, upper]: with lower = 0.3 above the true 0.2,
    Lambda_hat ends on the bound and never goes below it."""
    design, basis = roll_design(), RollBasis()
    tr = run_roll(IRCMRAC(design, basis, TABLE_4_2_IR, DT, lambda_bounds=(0.3, 5.0)),
                  20.0, substeps=1)
    lam = tr.internals["Lambda_hat"][:, 0]
    assert lam.min() >= 0.3
    assert lam[-1] == pytest.approx(0.3)


def test_information_diagnostics_on_request():
    """lambda_min of the information matrix Psi is reported on request, not every frame."""
    design, basis = roll_design(), RollBasis()
    law = IRCMRAC(design, basis, TABLE_4_2_IR, DT)
    run_roll(law, 5.0, substeps=1)
    assert "information_min_eig" not in law.internals()
    got = law.information_diagnostics()["information_min_eig"]
    assert got == pytest.approx(np.linalg.eigvalsh(law.indirect.Psi)[0], rel=1e-9, abs=1e-15)


def test_bad_input_raises_clearly():
    design, basis = roll_design(), RollBasis()
    with pytest.raises(ValueError, match="Lambda_hat lower bound"):
        IRCMRAC(design, basis, IRCMRACGains(), DT, lambda_bounds=(0.0, 2.0))
    with pytest.raises(ValueError, match="Lambda_hat upper bound"):
        IRCMRAC(design, basis, IRCMRACGains(), DT, lambda_bounds=(0.1, -2.0))
    with pytest.raises(ValueError, match="theta_step"):
        IRCMRAC(design, basis, IRCMRACGains(), DT, theta_step="rk4")
    with pytest.raises(ValueError, match="gamma_2"):
        IRCMRACGains(gamma_2=0.0)
    with pytest.raises(ValueError, match="Gamma_W"):
        IRCMRAC(design, basis, IRCMRACGains(Gamma_W=np.eye(2)), DT)
    with pytest.raises(ValueError, match="initial Theta_hat"):
        IRCMRAC(design, basis, IRCMRACGains(), DT, Theta_bound=ProjectionBound(1.0, 0.1))
    law = IRCMRAC(design, basis, IRCMRACGains(), DT)
    with pytest.raises(NonFiniteError, match="state x"):
        law.step(np.array([np.inf]), np.array([1.0]), np.zeros(1))
    with pytest.raises(ValueError, match="shape"):
        law.step(np.array([[0.0]]), np.array([1.0]), np.zeros(1))
    with pytest.raises(ValueError, match="shape"):
        law.step(np.array([0.0]), np.array([1.0]), np.zeros(2))
