"""Command governors of 5.5: the CCF checks, and that the z of Eq 5.19 / 5.20 makes zeta obey
the printed triangular dynamics (with the perturbations derived in command_governor.py)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from companion.control.command_governor import (
    BlockGovernor,
    GovernorBlock,
    SecondOrderGovernor,
    ThirdOrderGovernor,
    ccf_coefficients,
    governor_for,
)
from companion.control.validation import NonFiniteError

K_LAMBDA = 15.0
GAMMA_F = 10.0

# 5.6.1 and 5.6.2 reference models, D as printed; plus a D with d_2 != 0 for the general case
A2 = np.array([[0.0, 1.0], [-4.0, -5.6]])
B2 = np.array([[0.0], [4.0]])
D2 = np.array([[1.0], [0.0]])
A3 = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [-10.2, -15.2, -6.6]])
B3 = np.array([[0.0], [0.0], [10.2]])
D3 = np.array([[0.7], [-1.3], [0.0]])


def _governor(order: int, d=None):
    if order == 2:
        return SecondOrderGovernor.from_reference(A2, B2, D2 if d is None else d, (10.0, 7.0),
                                                  GAMMA_F, K_LAMBDA, 0.01)
    return ThirdOrderGovernor.from_reference(A3, B3, D3 if d is None else d, (2.0, 5.0, 10.0),
                                             GAMMA_F, K_LAMBDA, 0.01)


def _matrices(order: int):
    return (A2, B2, D2) if order == 2 else (A3, B3, D3)


def _cascade_rates(delta_u: float, values) -> list[float]:
    """Eq 5.17: v1' = G_f (Delta_u - v1), v_i' = G_f (v_{i-1}' - v_i)."""
    rates, inp = [], delta_u
    for v in values:
        rate = GAMMA_F * (inp - v)
        rates.append(rate)
        inp = rate
    return rates


def _em_rate(order, gov, e_m, e, du, z):
    """Eq 5.8: e_m' = A_r e_m - B_r z - D Delta_u_hat + k_lambda e."""
    A, B, D = _matrices(order)
    return A @ e_m - B[:, 0] * z - D[:, 0] * du + K_LAMBDA * e


@pytest.mark.parametrize("order", [2, 3])
def test_zeta_rate_equals_printed_triangular_form_at_random_points(order):
    """zeta is linear in (e_m, Delta_uf,i); its exact rate along Eq 5.8 and 5.17 under the
    governor's z must be T zeta + [q~; 0] (T: 5.19 / 5.21 compact form). Tolerance 1e-8
    relative: the check is algebraic (a central difference of a linear map is exact up to
    rounding)."""
    gov = _governor(order)
    rng = np.random.default_rng(order)
    for _ in range(50):
        e_m, e = rng.normal(size=order), rng.normal(size=order)
        du = rng.normal()
        values = list(rng.normal(size=order - 1))
        rates = _cascade_rates(du, values)
        sig = gov.signals(e_m, e, du, values, rates)
        em_dot = _em_rate(order, gov, e_m, e, du, sig.z)
        # zeta does not depend on e, Delta_u or the rates: the same values do for them
        h = 1e-3
        plus = gov.signals(e_m + h * em_dot, e, du,
                           [v + h * r for v, r in zip(values, rates, strict=True)], rates)
        minus = gov.signals(e_m - h * em_dot, e, du,
                            [v - h * r for v, r in zip(values, rates, strict=True)], rates)
        zeta_dot = (plus.zeta - minus.zeta) / (2 * h)
        printed = gov.triangular() @ sig.zeta + np.concatenate([sig.q_tilde, [0.0]])
        np.testing.assert_allclose(zeta_dot, printed, rtol=1e-8, atol=1e-8 * np.abs(
            printed).max())


def _closed_loop(order, gov, t_end=4.0):
    """Continuous-time e_m (Eq 5.8) and cascade (5.17) under the governor's z, driven by smooth
    Delta_u_hat(t) and e(t), with the printed triangular zeta system integrated alongside from
    the same initial zeta (driven by the q~ of the trajectory)."""

    def du_of(t):
        return 0.6 * np.sin(1.3 * t) + 0.25 * np.cos(3.1 * t) + 0.1

    def e_of(t):
        return 0.05 * np.sin(np.arange(1, order + 1) * 0.9 * t + 0.3)

    def unpack(y):
        return y[:order], list(y[order:2 * order - 1]), y[2 * order - 1:]

    def rhs(t, y):
        e_m, values, zeta_p = unpack(y)
        du, e = du_of(t), e_of(t)
        rates = _cascade_rates(du, values)
        sig = gov.signals(e_m, e, du, values, rates)
        em_dot = _em_rate(order, gov, e_m, e, du, sig.z)
        zeta_p_dot = gov.triangular() @ zeta_p + np.concatenate([sig.q_tilde, [0.0]])
        return np.concatenate([em_dot, rates, zeta_p_dot])

    e_m0 = np.array([0.3, -0.2, 0.1][:order])
    values0 = [du_of(0.0)] + [0.0] * (order - 2)  # Eq 5.17 initial conditions
    zeta0 = gov.signals(e_m0, e_of(0.0), du_of(0.0), values0,
                        _cascade_rates(du_of(0.0), values0)).zeta
    y0 = np.concatenate([e_m0, values0, zeta0])
    t_eval = np.linspace(0.0, t_end, 81)
    sol = solve_ivp(rhs, (0.0, t_end), y0, t_eval=t_eval, rtol=1e-11, atol=1e-12)
    assert sol.success
    zeta_gov, zeta_printed = [], []
    for k, t in enumerate(sol.t):
        e_m, values, zeta_p = unpack(sol.y[:, k])
        du = du_of(t)
        zeta_gov.append(gov.signals(e_m, e_of(t), du, values, _cascade_rates(du, values)).zeta)
        zeta_printed.append(zeta_p)
    return np.array(zeta_gov), np.array(zeta_printed)


@pytest.mark.parametrize("order", [2, 3])
def test_simulated_zeta_follows_printed_dynamics(order):
    """Simulated with z of Eq 5.19 / 5.20, zeta stays on the trajectory of the printed
    triangular system (5.19 compact form, 5.21) to 1e-7 (integration tolerance 1e-11)."""
    zeta_gov, zeta_printed = _closed_loop(order, _governor(order))
    assert np.abs(zeta_gov).max() > 0.05  # the perturbations do move zeta
    np.testing.assert_allclose(zeta_gov, zeta_printed, atol=1e-7)


def test_printed_second_order_perturbation_sign_is_a_defect():
    """Read literally, 5.19's compact form [d_1; 0] q~_1 with 5.5.1's
    q~_1 = Delta_u - Delta_uf,1 - k_lambda e_1 / d_1 is the negative of the true perturbation:
    check that this reading does not match the simulation (the documented decision)."""
    gov = _governor(2)
    rng = np.random.default_rng(7)
    e_m, e = rng.normal(size=2), rng.normal(size=2)
    du, values = 0.8, [0.1]
    sig = gov.signals(e_m, e, du, values, _cascade_rates(du, values))
    d1 = gov.coeffs.d[0]
    q551 = du - values[0] - K_LAMBDA / d1 * e[0]
    em1_dot = _em_rate(2, gov, e_m, e, du, sig.z)[0]
    assert em1_dot == pytest.approx(-10.0 * e_m[0] + sig.zeta[1] + sig.q_tilde[0], rel=1e-12)
    assert em1_dot == pytest.approx(-10.0 * e_m[0] + sig.zeta[1] - d1 * q551, rel=1e-12)
    assert abs(em1_dot - (-10.0 * e_m[0] + sig.zeta[1] + d1 * q551)) > 0.1


def test_zeta_decays_at_the_governor_rates_without_perturbation():
    """With Delta_u_hat = 0 and e = 0, q~ = 0 and zeta' = T zeta: E_1 decays as
    exp(-Gamma_1 t) exactly (to 1e-6 relative, integration tolerance)."""
    gov = _governor(2)

    def rhs(t, y):
        sig = gov.signals(y[:2], np.zeros(2), 0.0, [y[2]], [-GAMMA_F * y[2]])
        return np.concatenate([_em_rate(2, gov, y[:2], np.zeros(2), 0.0, sig.z),
                               [-GAMMA_F * y[2]]])

    y0 = np.array([0.5, -0.4, 0.0])
    sol = solve_ivp(rhs, (0.0, 0.5), y0, rtol=1e-11, atol=1e-13)
    E1_0 = gov.signals(y0[:2], np.zeros(2), 0.0, [0.0], [0.0]).zeta[1]
    E1_T = gov.signals(sol.y[:2, -1], np.zeros(2), 0.0, [0.0], [0.0]).zeta[1]
    assert E1_T == pytest.approx(E1_0 * np.exp(-7.0 * 0.5), rel=1e-6)


def test_discrete_cascade_matches_eq_5_17():
    """The governor's cascade starts as Eq 5.17 says (stage 1 at Delta_u_hat(t0), stage 2 at 0)
    and follows a constant input: stage 1 -> input, stage 2 -> 0 (within 1e-6 after 3 s)."""
    gov = _governor(3)
    gov.reset(0.4)
    assert [float(v[0]) for v in gov.cascade.values] == [0.4, 0.0]
    for _ in range(300):
        gov.update(1.0)
    v1, v2 = (float(v[0]) for v in gov.cascade.values)
    assert v1 == pytest.approx(1.0, abs=1e-6)
    assert v2 == pytest.approx(0.0, abs=1e-6)


def test_ccf_coefficients_read_the_example_models():
    c = ccf_coefficients(A3, B3, np.array([1.0, 0.0, 0.0]))
    np.testing.assert_allclose(c.a, [10.2, 15.2, 6.6])
    assert c.b_r == 10.2
    np.testing.assert_allclose(c.d, [1.0, 0.0])  # d_2 = 0 allowed (5.6.2)
    assert isinstance(governor_for(A2, B2, D2, (1, 1), 10, 15, 0.01), SecondOrderGovernor)
    assert isinstance(governor_for(A3, B3, D3, (1, 1, 1), 10, 15, 0.01), ThirdOrderGovernor)


@pytest.mark.parametrize(("A", "B", "D", "match"), [
    (np.array([[0.5, 1.0], [-4.0, -5.6]]), B2, D2, r"A_r\[0,0\]"),
    (np.array([[0.0, 2.0], [-4.0, -5.6]]), B2, D2, r"A_r\[0,1\]"),
    (np.array([[0.0, 1.0], [4.0, -5.6]]), B2, D2, "not Hurwitz"),
    (A2, np.array([[1.0], [4.0]]), D2, r"B_r\[0\]"),
    (A2, np.array([[0.0], [0.0]]), D2, "b_r must be nonzero"),
    (A2, np.array([[0.0, 0.0], [4.0, 1.0]]), D2, "B_r must be 2x1"),
    (A2, B2, np.array([[1.0], [0.3]]), "D's last entry"),
    (A2, B2, np.eye(2), "D must be 2x1"),
    (A3, B2, D2, "B_r must be 3x1"),
    (np.zeros((2, 3)), B2, D2, "square"),
])
def test_ccf_form_violations_raise(A, B, D, match):
    with pytest.raises(ValueError, match=match):
        ccf_coefficients(A, B, D)


def test_wrong_order_gains_and_values_raise():
    with pytest.raises(ValueError, match="order 2"):
        SecondOrderGovernor.from_reference(A3, B3, D3, (1, 1), 10, 15, 0.01)
    with pytest.raises(ValueError, match="needs 3 gains"):
        ThirdOrderGovernor.from_reference(A3, B3, D3, (1, 1), 10, 15, 0.01)
    with pytest.raises(ValueError, match="Gamma_1"):
        SecondOrderGovernor.from_reference(A2, B2, D2, (1, -1), 10, 15, 0.01)
    with pytest.raises(ValueError, match="Gamma_f"):
        SecondOrderGovernor.from_reference(A2, B2, D2, (1, 1), 0.0, 15, 0.01)
    with pytest.raises(ValueError, match="2 and 3 states"):
        governor_for(np.diag([-1.0, -2.0, -3.0, -4.0]), np.ones((4, 1)), np.ones((4, 1)),
                     (1, 1), 10, 15, 0.01)
    with pytest.raises(NonFiniteError, match="A_r"):
        ccf_coefficients(np.array([[0.0, 1.0], [np.nan, -1.0]]), B2, D2)
    gov = _governor(2)
    with pytest.raises(NonFiniteError, match="e_m"):
        gov.command(np.array([np.inf, 0.0]), np.zeros(2), 0.0)
    with pytest.raises(ValueError, match="shape"):
        gov.command(np.zeros(3), np.zeros(2), 0.0)
    with pytest.raises(NonFiniteError, match="Delta_u_hat"):
        gov.update(float("nan"))


# --- BlockGovernor: the decoupled structure of Eq 7.29-7.30 ---------------------------------

W1, W2, XI = 2.0, 1.5, 0.9
A_R4 = np.array([[0, 1, 0, 0], [-W1**2, -2 * XI * W1, 0, 0],
                 [0, 0, 0, 1], [0, 0, -W2**2, -2 * XI * W2]], dtype=float)
B_R4 = np.array([[0, 0], [W1**2, 0], [0, 0], [0, W2**2]], dtype=float)
D_04 = np.array([[0, 1], [0, 0], [1, 0], [0, 0]], dtype=float)  # 7.3.1: Delta_u2 -> block 1
BLOCKS = [GovernorBlock((0, 1), 0, 1), GovernorBlock((2, 3), 1, 0)]


def test_block_governor_is_two_second_order_governors_on_eq_7_30():
    """z_1 (states 1-2, Delta_u2) and z_2 (states 3-4, Delta_u1) equal the second-order
    governors of the subsystems of Eq 7.30, to rounding."""
    block = BlockGovernor(A_R4, B_R4, D_04, BLOCKS, [(10, 7), (4, 6)], GAMMA_F, K_LAMBDA, 0.01)
    sub1 = SecondOrderGovernor.from_reference(A_R4[:2, :2], B_R4[:2, 0], D_04[:2, 1], (10, 7),
                                              GAMMA_F, K_LAMBDA, 0.01)
    sub2 = SecondOrderGovernor.from_reference(A_R4[2:, 2:], B_R4[2:, 1], D_04[2:, 0], (4, 6),
                                              GAMMA_F, K_LAMBDA, 0.01)
    rng = np.random.default_rng(11)
    du0 = np.array([0.2, -0.1])
    block.reset(du0)
    sub1.reset(du0[1])
    sub2.reset(du0[0])
    for _ in range(30):
        du = rng.normal(size=2)
        block.update(du)
        sub1.update(du[1])
        sub2.update(du[0])
        e_m, e = rng.normal(size=4), rng.normal(size=4)
        z = block.command(e_m, e, du)
        assert z[0] == pytest.approx(sub1.command(e_m[:2], e[:2], du[1])[0], rel=1e-12)
        assert z[1] == pytest.approx(sub2.command(e_m[2:], e[2:], du[0])[0], rel=1e-12)
    assert block.internals()["zeta"].shape == (4,)
    assert block.matches(A_R4, B_R4, D_04)


@pytest.mark.parametrize(("A", "B", "D", "blocks", "match"), [
    (A_R4 + np.eye(4)[[1]].T @ np.eye(4)[[2]] * 0.5, B_R4, D_04, BLOCKS, "couples"),
    (A_R4, B_R4 + np.eye(4)[:, [1]] @ np.eye(2)[[1]], D_04, BLOCKS, "B_r enters"),
    (A_R4, B_R4, D_04 + np.eye(4)[:, [0]] @ np.eye(2)[[0]], BLOCKS, "D enters"),
    (A_R4, B_R4, D_04, [GovernorBlock((0, 1), 0, 1), GovernorBlock((1, 2), 1, 0)],
     "partition"),
    (A_R4, B_R4, D_04, [GovernorBlock((0, 1), 0, 1), GovernorBlock((2, 3), 0, 0)],
     "commands"),
    (A_R4, B_R4, D_04, [GovernorBlock((0, 1), 0, 5), GovernorBlock((2, 3), 1, 0)],
     "no column 5"),
])
def test_block_governor_rejects_coupled_or_mismatched_blocks(A, B, D, blocks, match):
    with pytest.raises(ValueError, match=match):
        BlockGovernor(A, B, D, blocks, [(1, 1), (1, 1)], GAMMA_F, K_LAMBDA, 0.01)
