"""The shared learning-rate algebra: Sherman-Morrison solves and the information step that
IR-MRAC (Eq 3.4), CG-MRAC (Eq 5.13) and IR-CMRAC's indirect law (Eq 4.14) all take."""

import numpy as np
import pytest

from companion.control.learning_rate import (
    InformationData,
    InformationGains,
    explicit_information_step,
    gain_matrix,
    information_step,
    inverse_free_rate,
    rank_one_solve,
)
from companion.control.validation import NonFiniteError


def _spd(rng, s: int) -> np.ndarray:
    A = rng.normal(size=(s, s))
    return A @ A.T + 0.5 * np.eye(s)


def test_rank_one_solve_matches_a_dense_solve_per_column():
    rng = np.random.default_rng(3)
    G, v, Y = _spd(rng, 7), rng.normal(size=7), rng.normal(size=(7, 3))
    c = np.array([0.0, 2.5, 40.0])  # one weight per column, 0 allowed
    X = rank_one_solve(G, v, c, Y)
    for j in range(3):
        expected = np.linalg.solve(np.eye(7) + c[j] * G @ np.outer(v, v), Y[:, j])
        # exact algebra (Lemma 3.3); only rounding separates the two
        np.testing.assert_allclose(X[:, j], expected, rtol=1e-9, atol=1e-12)
    # a scalar G means G I; a vector right-hand side is one column
    x = rank_one_solve(3.0, v, 1.5, Y[:, 0])
    np.testing.assert_allclose(x, np.linalg.solve(np.eye(7) + 4.5 * np.outer(v, v), Y[:, 0]),
                               rtol=1e-9, atol=1e-12)


def test_rank_one_solve_applies_lemma_3_3_rate():
    rng = np.random.default_rng(4)
    G, v, R = _spd(rng, 5), rng.normal(size=5), rng.normal(size=(5, 2))
    np.testing.assert_allclose(rank_one_solve(G, v, 1.7, G @ R),
                               inverse_free_rate(G, v, 1.7) @ R, rtol=1e-9, atol=1e-12)


def _data(rng, s: int = 6, m: int = 2, phi_scale: float = 1.0):
    phi_f = phi_scale * rng.normal(size=s)
    Phi = 10.0 * _spd(rng, s)
    return dict(phi_f=phi_f, phi_f_rate=rng.normal(size=s), delta_f=rng.normal(size=m),
                Phi=Phi, M=rng.normal(size=(s, m)), gamma_m=20.0, gamma_1=1.0, gamma_2=40.0)


def _args(d: dict) -> tuple[InformationData, InformationGains]:
    return (InformationData(d["phi_f"], d["phi_f_rate"], d["delta_f"], d["Phi"], d["M"]),
            InformationGains(d["gamma_m"], d["gamma_1"], d["gamma_2"]))


def test_information_step_solves_its_implicit_equation():
    rng = np.random.default_rng(5)
    d = _data(rng)
    Gamma_inv = np.linalg.inv(_spd(rng, 6))
    W, F, dt = rng.normal(size=(6, 2)), rng.normal(size=(6, 2)), 0.01
    W_new = information_step(W, Gamma_inv, *_args(d), dt, forcing=F)
    f = d["phi_f"]
    ff = np.outer(f, f)
    G = Gamma_inv + d["gamma_m"] * ff
    S = d["gamma_1"] * ff + d["gamma_2"] * d["Phi"]
    b = (F + d["gamma_m"] * np.outer(d["phi_f_rate"], d["delta_f"] - W.T @ f)
         + d["gamma_1"] * np.outer(f, d["delta_f"]) + d["gamma_2"] * d["M"])
    # (G + dt S) W+ = G W + dt b, to rounding
    np.testing.assert_allclose((G + dt * S) @ W_new, G @ W + dt * b, rtol=1e-9, atol=1e-9)


def test_explicit_and_implicit_steps_agree_to_second_order_in_dt():
    rng = np.random.default_rng(6)
    d = _data(rng)
    d.update(Phi=0.1 * d["Phi"], gamma_2=1.0)  # rates of order one: dt = 1e-3 is small
    Gamma = _spd(rng, 6)
    W = rng.normal(size=(6, 2))
    gaps = []
    for dt in (1e-3, 1e-4):
        implicit = information_step(W, np.linalg.inv(Gamma), *_args(d), dt)
        explicit = explicit_information_step(W, Gamma, *_args(d), dt)
        gaps.append(np.abs(implicit - explicit).max())
    # both are first-order steps of the same ODE: they differ by O(dt^2), so a tenfold smaller
    # dt shrinks the gap about a hundredfold (50 leaves room for the O(dt^3) remainder)
    assert gaps[0] / gaps[1] > 50.0


def test_information_step_refuses_non_finite_data():
    rng = np.random.default_rng(7)
    d = _data(rng)
    d["Phi"] = d["Phi"] * np.nan
    with pytest.raises(NonFiniteError, match="information step"):
        information_step(np.zeros((6, 2)), np.eye(6), *_args(d), 0.01)


def test_gain_matrix_checks():
    np.testing.assert_array_equal(gain_matrix("Gamma", 2.0, 3), 2.0 * np.eye(3))
    with pytest.raises(ValueError, match="Gamma must be positive"):
        gain_matrix("Gamma", -1.0, 3)
    with pytest.raises(ValueError, match="Gamma_u must be a positive scalar or a 3 x 3"):
        gain_matrix("Gamma_u", np.eye(2), 3)
    with pytest.raises(ValueError, match="positive definite"):
        gain_matrix("Gamma", -np.eye(3), 3)
