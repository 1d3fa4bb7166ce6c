"""The adaptive element shared by the inner (Eq 6.8) and outer (6.19) loops: MRAC with
Nguyen's optimal control modification,

    W_hat' = -Gamma phi [e^T P - nu phi^T W_hat B^T P A_m^-1] B,   u_ad = -W_hat^T phi,

with e = x_m - x (the sign convention of the thesis's proofs, INDEX.md). The modification term
is a damping: the symmetric part of M = B^T P A_m^-1 B is negative definite (A_m Hurwitz), so
it pulls W_hat toward zero along phi phi^T.

Discretization: the gradient term by an explicit Euler step with the regressor and error at
the start of the interval; the damping term implicitly (backward Euler in W_hat), so that a
large Gamma nu ||phi||^2 cannot make the discrete update overshoot zero and oscillate: the
"high adaptation gains without high-frequency oscillations" of Remark 6.2 survives sampling.
The implicit step ``W+ - a phi^T W+ M = R`` (a = dt nu Gamma phi) has a rank-one left side,
so it is solved in closed form (Sherman-Morrison): with y = phi^T W+ (1 x m),
``y (I - kappa M) = phi^T R``, kappa = phi^T a, then ``W+ = R + a y M`` (an m x m solve, m
the element's inputs, instead of the (s m) x (s m) system of its vec form).

Anti-windup: ``freeze=True`` skips the update over that interval (used while the actuator
the element drives is saturated, so that an error the actuator cannot remove is not integrated
into the weights). A hard norm bound (``weight_bound``, columns put back on the ball) is the
last guard against drift from unmodelled dynamics; it is inactive in normal operation and is
reported as ``bound_active``.
"""

from __future__ import annotations

import math

import numpy as np

from ..learning_rate import gain_matrix
from ..validation import NonFiniteError, require_finite, require_positive


class OptimalControlModification:
    """Weights W_hat (s x m) of one adaptive element; the reference model lives with its loop."""

    def __init__(self, P: np.ndarray, A_m: np.ndarray, B: np.ndarray, Gamma, nu: float,
                 n_basis: int, dt: float, weight_bound: float) -> None:
        self.B = np.atleast_2d(require_finite("adaptive B", B))
        n, m = self.B.shape
        self.PB = np.asarray(P, float) @ self.B
        # M = B^T P A_m^-1 B (m x m)
        self.M = self.B.T @ np.asarray(P, float) @ np.linalg.solve(np.asarray(A_m, float), self.B)
        self.Gamma = gain_matrix("Gamma", Gamma, n_basis)
        self.nu = require_positive("nu", nu)
        self.dt = require_positive("dt", dt)
        self.bound = require_positive("weight_bound", weight_bound)
        self.W_hat = np.zeros((n_basis, m))
        self.bound_active = False
        self._eye_m = np.eye(m)
        self._single_input = m == 1
        self._M_scalar = float(self.M[0, 0])

    def control(self, phi: np.ndarray) -> np.ndarray:
        """u_ad = -W_hat^T phi (Eq 6.8)."""
        return -self.W_hat.T @ phi

    def update(self, phi: np.ndarray, e: np.ndarray, freeze: bool = False) -> None:
        """Advance W_hat over one sample with phi, e from the start of the interval."""
        if freeze:
            return
        G_phi = self.Gamma @ phi
        R = self.W_hat - self.dt * np.outer(G_phi, e @ self.PB)
        # implicit damping: W+ - a phi^T W+ M = R, closed form (module docstring)
        a = (self.dt * self.nu) * G_phi
        kappa = float(phi @ a)
        if self._single_input:  # the usual element: y and M are scalars
            M = self._M_scalar
            yM = (phi @ R) * (M / (1.0 - kappa * M))
            W = R + a[:, None] * yM[None, :]
        else:
            y = np.linalg.solve((self._eye_m - kappa * self.M).T, phi @ R)
            W = R + np.outer(a, y @ self.M)
        norms = np.sqrt(np.einsum("ij,ij->j", W, W))
        over = norms > self.bound
        self.bound_active = bool(over.any())
        if self.bound_active:
            W[:, over] *= self.bound / norms[over]
        if not math.isfinite(norms.sum()):
            raise NonFiniteError(f"adaptive weights are not finite: {W}")
        self.W_hat = W
