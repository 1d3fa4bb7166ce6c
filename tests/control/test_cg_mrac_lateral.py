"""Chapter 7's lateral CG-MRAC: the CCF design of 7.3.1/7.4.1, the decoupled governors of
Eq 7.30, the law on a plant of the exact form of Eq 7.10 (unknown Lambda, matched and
unmatched uncertainty), and the errors a user can cause."""

import numpy as np
import pytest

from companion.control.bases import BiasBasis, FunctionBasis, StateBasis
from companion.control.cg_mrac_lateral import (
    GainsCh7,
    LateralCGMRAC,
    MappedBasis,
    decoupled_governors,
    lateral_ccf_design,
)
from companion.control.design import Design
from companion.control.law import ReferenceModel
from companion.control.nominal import NominalLaw
from companion.control.projection import ProjectionBound
from companion.control.validation import NonFiniteError
from plant_bridge.thesis_plants.lateral_lpv import NOMINAL_A_P0, NOMINAL_B_P0, PRINTED_T
from plant_bridge.thesis_plants.sim import SampledPlant

# 7.4.1 as printed (K_x's two rows were run together by the extraction)
PRINTED_A0_FREE_ROWS = np.array([[-3.61, -0.38, -0.92, -5.39], [0.32, 3.24, 1.26, -10.62]])
PRINTED_K_X = np.array([[-1.05, 2.37, -0.92, -5.39], [0.32, 3.24, 3.82, -7.87]])


def _ccf():
    return lateral_ccf_design(NOMINAL_A_P0, NOMINAL_B_P0, (1.6, 1.6), (0.86, 0.86), np.eye(4))


def _gains(**kw):
    base = dict(Gamma_m=10.0, Gamma_u=1.0, Gamma_Lambda=1.0, gamma_1=10.0, mu_1=10.0,
                omega_f=5.0, k_lambda=10.0, W_m_bound=ProjectionBound(10.0, 1.0),
                W_u_bound=ProjectionBound(1.0, 0.1), Lambda_bound=ProjectionBound(0.8, 0.1))
    base.update(kw)
    return GainsCh7(**base)


def test_ccf_design_reproduces_the_printed_T_A0_and_Kx():
    ccf = _ccf()
    # printed to 4 decimals: 3e-4 allows the last digit plus the rounding of 7.4.1's A_p0
    assert np.abs(ccf.T - PRINTED_T).max() < 3e-4
    assert np.allclose(ccf.T @ NOMINAL_B_P0, ccf.B_0, atol=1e-9)
    # A_0 and K_x printed to 2 decimals: 0.015 is a rounding of 0.005 plus T's
    assert np.abs(ccf.A_0[[1, 3]] - PRINTED_A0_FREE_ROWS).max() < 0.015
    assert np.abs(ccf.design.K_x - PRINTED_K_X).max() < 0.015
    assert np.allclose(ccf.design.K_r, 2.56 * np.eye(2))
    assert np.allclose(ccf.B_0.T @ ccf.D_0, 0.0)


def test_decoupled_governors_pair_each_chain_with_its_unmatched_channel():
    ccf = _ccf()
    governor = decoupled_governors(ccf.design.A_r, ccf.design.B_r, ccf.D_0, (5.0, 15.0), 10.0,
                                   10.0, 0.01)
    # Eq 7.30: subsystem 1 (x1, x2) is driven by Delta_u2, subsystem 2 (x3, x4) by Delta_u1
    assert [(b.states, b.command, b.channel) for b in governor.blocks] == [((0, 1), 0, 1),
                                                                           ((2, 3), 1, 0)]


def test_decoupled_governors_refuse_a_coupled_reference_model():
    ccf = _ccf()
    A_r = ccf.design.A_r.copy()
    A_r[1, 2] = 0.3
    with pytest.raises(ValueError, match="block diagonal"):
        decoupled_governors(A_r, ccf.design.B_r, ccf.D_0, (5.0, 15.0), 10.0, 10.0, 0.01)
    D = ccf.D_0.copy()
    D[:, 1] = D[:, 0]
    with pytest.raises(ValueError, match="exactly one D column|every unmatched"):
        decoupled_governors(ccf.design.A_r, ccf.design.B_r, D, (5.0, 15.0), 10.0, 10.0, 0.01)


def test_bad_gains_and_designs_raise():
    with pytest.raises(ValueError, match="gamma_1"):
        _gains(gamma_1=-1.0)
    with pytest.raises(ValueError, match="Lambda_bound"):
        _gains(Lambda_bound=ProjectionBound(1.0, 0.5))
    with pytest.raises(TypeError, match="W_u_bound"):
        _gains(W_u_bound=1.0)
    assert _gains().gamma_L == 10.0 and _gains(gamma_lambda=2.0).gamma_L == 2.0
    ccf = _ccf()
    b = StateBasis(4)
    with pytest.raises(ValueError, match="D must be"):
        LateralCGMRAC(ccf.design, np.ones((4, 1)), b, b, b, _gains(), 0.01)
    d = ccf.design
    with_er = Design(d.A, d.B, d.K_x, d.K_r, d.Q, E_r=np.ones((4, 2)))
    with pytest.raises(ValueError, match="E_r"):
        LateralCGMRAC(with_er, ccf.D_0, b, b, b, _gains(), 0.01)
    with pytest.raises(ValueError, match="4x4"):
        lateral_ccf_design(np.eye(3), np.ones((3, 2)), (1.6, 1.6), (0.86, 0.86), np.eye(4))


# --- the law on a plant of exactly the form of Eq 7.10 --------------------------------------

LAMBDA = np.array([0.7, 1.3])
W_DELTA = np.array([[0.3, -0.2], [-0.4, 0.5]])  # delta = W^T [sin(30 x1), sin(20 x3)]
DELTA_U = np.array([0.004, -0.006])  # constant unmatched: enters x3' and x1'


def _delta_features(x):
    return np.array([np.sin(30.0 * x[0]), np.sin(20.0 * x[2])])


def _plant(ccf):
    A_0, B_0, D_0 = ccf.A_0, ccf.B_0, ccf.D_0

    def f(t, x, u):
        return A_0 @ x + B_0 @ (LAMBDA * (u + W_DELTA.T @ _delta_features(x))) + D_0 @ DELTA_U

    return SampledPlant(f, np.zeros(4), 2, dt=0.01, substeps=2)


def _fly(law, ccf, t_final=20.0):
    dt = 0.01
    plant = _plant(ccf)
    ref = ReferenceModel(ccf.design.A_r, ccf.design.B_r, dt)
    ref.reset(np.zeros(4))
    u_applied = np.zeros(2)
    errs = []
    for k in range(int(t_final / dt)):
        t = k * dt
        r = np.array([0.0, 0.02 * np.sign(np.sin(2 * np.pi * t / 10.0) + 1e-9)])
        x = plant.x.copy()
        u = law.step(x, r, u_applied)
        errs.append(x[[0, 2]] - ref.x_r[[0, 2]])
        ref.advance(r)
        plant.step(u)
        u_applied = plant.applied_mean
    return np.array(errs)


def test_cg_mrac_follows_the_ideal_reference_despite_lambda_and_unmatched_terms():
    ccf = _ccf()
    delta_basis = FunctionBasis([lambda x: _delta_features(x)[0],
                                 lambda x: _delta_features(x)[1]])
    law = LateralCGMRAC(ccf.design, ccf.D_0, delta_basis, BiasBasis(), BiasBasis(), _gains(),
                        0.01)
    err_cg = _fly(law, ccf)
    err_nom = _fly(NominalLaw(ccf.design, 0.01), ccf)
    late = slice(1000, None)  # after 10 s
    rms_cg = np.sqrt(np.mean(err_cg[late] ** 2, axis=0))
    rms_nom = np.sqrt(np.mean(err_nom[late] ** 2, axis=0))
    # the nominal law is thrown off by Lambda, delta and Delta_u (RMS errors of order 1 in x1
    # and x3, measured 0.9 and 1.3); CG-MRAC must keep x1, x3 on the ideal reference within
    # 10 % of the 0.02 command amplitude (measured 6e-4: 3 %)
    assert np.all(rms_nom > 0.1)
    assert np.all(rms_cg < 2e-3)
    info = law.internals()
    # W_u_hat on the bias unit converges to the constant unmatched term (to 5 %)
    assert np.allclose(info["W_u_hat"][0], DELTA_U, rtol=0.05)
    assert np.all(info["Lambda_hat"] > 0.0)
    assert np.all(np.isfinite(info["W_m_hat"]))


def test_mapped_basis_evaluates_on_the_physical_states():
    ccf = _ccf()
    basis = MappedBasis(StateBasis(4), ccf.T_inv)
    xp = np.array([0.1, -0.2, 0.3, 0.05])
    assert np.allclose(basis(ccf.T @ xp), xp)


def test_non_finite_state_raises():
    ccf = _ccf()
    b = BiasBasis()
    law = LateralCGMRAC(ccf.design, ccf.D_0, b, b, b, _gains(), 0.01)
    law.step(np.zeros(4), np.zeros(2), np.zeros(2))
    with pytest.raises(NonFiniteError):
        law.step(np.array([0.0, np.nan, 0.0, 0.0]), np.zeros(2), np.zeros(2))
