"""CMRAC (Eq 2.14-2.16): the filtered uncertainty of Eq 2.13 (with and without E_r), tracking
and Delta_f~ -> 0 on the wing rock (Remark 2.5), the implicit step, input checks."""

from __future__ import annotations

import numpy as np
import pytest

from companion.control.bases import FunctionBasis, StateBasis
from companion.control.cmrac import CMRAC, CMRACGains
from companion.control.design import Design
from companion.control.validation import NonFiniteError
from plant_bridge.thesis_plants import wing_rock as wr
from plant_bridge.thesis_plants.sim import SampledPlant


def _wing_rock_cmrac(discretization: str = "implicit") -> CMRAC:
    design = Design(wr.A, wr.B, wr.K_X, wr.K_R, wr.Q)
    basis = FunctionBasis(wr.regressor_functions(), wr.BASIS_NAMES)
    return CMRAC(design, basis, CMRACGains(10.0, 1.0, wr.OMEGA_F), wr.DT,
                 discretization=discretization)


def _sines(t: float) -> np.ndarray:
    return np.array([1.0 * np.sin(0.5 * t) + 0.5 * np.sin(1.3 * t)])


def _closed_loop(law, plant, reference, duration_s: float) -> list[dict]:
    x, u_applied, log = plant.x.copy(), np.zeros(law.m), []
    for k in range(int(round(duration_s / law.dt))):
        t = k * law.dt
        u = law.step(x, reference(t), u_applied)
        log.append({"t": t, "x": x, **law.internals()})
        x = plant.step(u)
        u_applied = plant.applied_mean
    return log


def test_wing_rock_tracks_and_filtered_error_vanishes() -> None:
    law = _wing_rock_cmrac()
    log = _closed_loop(law, wr.make_plant(substeps=2), _sines, 60.0)
    W = wr.TRUE_WEIGHTS
    # Eq 2.13 from the sampled filters: Delta_f = W^T phi_f up to the O(dt^2) filter
    # discretization (measured ~1e-4 against a signal of ~0.5)
    err = max(abs(float(rec["Delta_f"][0] - W @ rec["phi_f"])) for rec in log)
    assert err < 2e-3
    last = [rec for rec in log if rec["t"] >= 50.0]
    # Remark 2.5: e -> 0 and Delta_f~ -> 0; over the last 10 s both are small against the
    # 1.5 rad command and the ~1 size of Delta_f (measured max: e 0.02, Delta_f~ 0.05)
    assert max(np.linalg.norm(rec["e"]) for rec in last) < 0.05
    assert max(abs(float(rec["Delta_f_tilde"][0])) for rec in last) < 0.1


def test_implicit_and_explicit_agree_when_not_stiff() -> None:
    """Wing rock regressors keep dt gamma_c phi_f^T Gamma phi_f ~ 0.1: both steps are the same
    law, within the O(dt) difference of the two discretizations."""
    logs = {d: _closed_loop(_wing_rock_cmrac(d), wr.make_plant(substeps=2), _sines, 20.0)
            for d in ("implicit", "explicit")}
    W_i, W_e = logs["implicit"][-1]["W_hat"], logs["explicit"][-1]["W_hat"]
    assert np.linalg.norm(W_i - W_e) < 0.05 * np.linalg.norm(W_i)


def test_implicit_step_contracts_with_huge_regressor() -> None:
    """A regressor of 1e3 makes the explicit step's gain dt gamma_c Gamma ||phi_f||^2 = 1e5:
    explicit Euler multiplies W~ by ~1e5 per step, the implicit one contracts it."""
    design = Design(wr.A, wr.B, wr.K_X, wr.K_R, wr.Q)
    basis = FunctionBasis([lambda x: 1e3])
    out = {}
    for d in ("implicit", "explicit"):
        law = CMRAC(design, basis, CMRACGains(10.0, 1.0, 8.0), 0.01, discretization=d)
        law.step(np.zeros(2), np.zeros(1), np.zeros(1))
        law._delta_f = np.array([0.5e3])  # Delta_f = W^T phi_f with W = 0.5
        for _ in range(3):
            law._update_weights()
        out[d] = abs(float(law.W_hat[0, 0]) - 0.5)
    assert out["implicit"] < 0.5 and out["explicit"] > 1e6


def test_filtered_uncertainty_with_command_entering_the_plant() -> None:
    """A design with E_r: x1' = x2 - r, x2' = u + Delta + 0.7 r, Delta = 0.8 x1 - 0.5 x2.
    The command enters the matched channel too (B^+ E_r = 0.7, not 0 as for 3.5.4's pure
    integrator rows), so Delta_f is right only with Eq 2.13's E_r r_f term."""
    A = np.array([[0.0, 1.0], [0.0, 0.0]])
    B = np.array([[0.0], [1.0]])
    E_r = np.array([[-1.0], [0.7]])
    design = Design(A, B, np.array([[4.0, 3.0]]), np.array([[0.0]]), np.eye(2), E_r=E_r)
    W = np.array([0.8, -0.5])

    def r_of(t: float) -> np.ndarray:  # smooth, so the FOH r-filter is exact to O(dt^2)
        return np.array([0.5 * np.sin(0.7 * t)])

    def f(t, x, u):
        return A @ x + B[:, 0] * (u[0] + W @ x) + E_r[:, 0] * r_of(t)[0]

    law = CMRAC(design, StateBasis(2), CMRACGains(5.0, 1.0, 8.0), 0.01)
    log = _closed_loop(law, SampledPlant(f, np.zeros(2), 1, 0.01, 4), r_of, 20.0)
    err = max(abs(float(rec["Delta_f"][0] - W @ rec["phi_f"])) for rec in log)
    # without the E_r r_f term the error would be ~ 0.7 |r_f| = 0.35; with it, O(dt^2)
    assert err < 5e-3
    assert max(np.linalg.norm(rec["e"]) for rec in log[-200:]) < 0.05


def test_bad_inputs_raise() -> None:
    law = _wing_rock_cmrac()
    with pytest.raises(NonFiniteError, match="state x"):
        law.step(np.array([0.0, np.inf]), np.zeros(1), np.zeros(1))
    with pytest.raises(ValueError, match="u_applied must have shape"):
        law.step(np.zeros(2), np.zeros(1), np.zeros(3))
    design = Design(wr.A, wr.B, wr.K_X, wr.K_R, wr.Q)
    basis = FunctionBasis(wr.regressor_functions())
    with pytest.raises(ValueError, match=r"gamma_c must be a number in \(0, "):
        CMRACGains(10.0, 0.0, 8.0)
    with pytest.raises(ValueError, match=r"omega_f must be a number in \(0, "):
        CMRACGains(10.0, 1.0, -8.0)
    with pytest.raises(ValueError, match=r"Gamma must be a number in \(0, "):
        CMRACGains(-1.0, 1.0, 8.0)
    with pytest.raises(ValueError, match="W0 must have shape"):
        CMRAC(design, basis, CMRACGains(10.0, 1.0, 8.0), 0.01, W0=np.zeros((5, 2)))
