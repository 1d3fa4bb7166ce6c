"""The learning-rate algebra the adaptive laws share.

- ``gain_matrix``: a learning rate (Gamma, Gamma_u, Gamma_Theta, ...) as an SPD matrix.
- ``inverse_free_rate``: Lemma 3.3 (and Lemma 4.1), (Gamma^-1 + c v v^T)^-1 without an inverse.
- ``rank_one_solve``: the same Sherman-Morrison identity applied to a right-hand side, column by
  column with a per-column weight (the implicit rank-one steps of CMRAC, Eq 2.19, 4.21, 5.14,
  7.21), without forming the matrix.
- ``information_step`` / ``explicit_information_step``: one sample of the information-recovery
  law ``(Gamma^-1 + gamma_m f f^T) W' = F + (gamma_m f' + gamma_1 f) D~^T + gamma_2 (M - Phi W)``,
  ``D~ = D - W^T f``: Eq 3.4 (W_hat, f = phi_f, D = Delta_f, F = -phi e^T P B), Eq 5.13 (the
  same with e = x_m - x) and Eq 4.14 (Theta_hat, f = Phi_f, D = Y, F = 0, gamma_m = gamma_y).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dposv

from .validation import NonFiniteError, require_finite, require_positive, require_spd


def gain_matrix(name: str, G, size: int) -> np.ndarray:
    """A learning rate as a size x size SPD matrix (a positive scalar means G I)."""
    if np.isscalar(G) or np.ndim(G) == 0:
        return np.eye(size) * require_positive(name, G)
    M = np.atleast_2d(np.asarray(G, dtype=float))
    if M.shape != (size, size):
        raise ValueError(f"{name} must be a positive scalar or a {size} x {size} SPD matrix, "
                         f"got shape {M.shape}")
    return require_spd(name, M)


def inverse_free_rate(Gamma: np.ndarray, phi_f: np.ndarray, gamma_m: float) -> np.ndarray:
    """Lemma 3.3 / Lemma 4.1: (Gamma^-1 + gamma_m phi_f phi_f^T)^-1
    = Gamma - gamma_m / (1 + gamma_m phi_f^T Gamma phi_f) Gamma phi_f phi_f^T Gamma."""
    Gamma = require_spd("Gamma", Gamma)
    phi_f = require_finite("phi_f", phi_f)
    if phi_f.shape != (Gamma.shape[0],):
        raise ValueError(f"phi_f must have shape ({Gamma.shape[0]},), got {phi_f.shape}")
    return lemma_3_3(Gamma, phi_f, require_positive("gamma_m", gamma_m))


def lemma_3_3(Gamma: np.ndarray, v: np.ndarray, c: float) -> np.ndarray:
    """``inverse_free_rate`` without the argument checks (the laws' hot path); c >= 0."""
    g_v = Gamma @ v
    return Gamma - np.outer(g_v, g_v) * (c / (1.0 + c * float(v @ g_v)))


def rank_one_solve(G, v: np.ndarray, c, Y: np.ndarray) -> np.ndarray:
    """X with ``(I + c_j G v v^T) X_j = Y_j`` for every column j (Sherman-Morrison):
    X_j = Y_j - G v c_j (v^T Y_j) / (1 + c_j v^T G v).

    ``G``: an SPD matrix or a positive scalar (G I); ``c``: a scalar or one weight >= 0 per
    column. Equivalently X_j = (G^-1 + c_j v v^T)^-1 G^-1 Y_j: with ``Y = G R`` this applies
    Lemma 3.3's rate to R without forming it."""
    g_v = G * v if np.isscalar(G) else G @ v
    c = np.asarray(c, dtype=float)
    coef = c * (v @ Y) / (1.0 + c * float(v @ g_v))
    return Y - np.outer(g_v, coef) if Y.ndim == 2 else Y - g_v * coef


class InformationData(NamedTuple):
    """What one information step reads: f (phi_f), its rate f', the target D (Delta_f, or Y),
    Phi = int f f^T and M = int f D^T (Eq 3.2, 4.14)."""

    phi_f: np.ndarray
    phi_f_rate: np.ndarray
    delta_f: np.ndarray
    Phi: np.ndarray
    M: np.ndarray


class InformationGains(NamedTuple):
    """gamma_m (the learning rate's f f^T; gamma_y in Eq 4.14), gamma_1 (D~), gamma_2 (M~)."""

    gamma_m: float
    gamma_1: float
    gamma_2: float


def _information_rhs(phi_f_rate, delta_f_tilde, forcing, gamma_m):
    rhs = gamma_m * phi_f_rate[:, None] * delta_f_tilde[None, :]
    return rhs if forcing is None else rhs + forcing


def information_step(W: np.ndarray, Gamma_inv: np.ndarray, data: InformationData,
                     gains: InformationGains, dt: float, forcing: np.ndarray | None = None,
                     ff: np.ndarray | None = None) -> np.ndarray:
    """One sample of the information-recovery law (module docstring), linearly implicit.

    With G = Gamma^-1 + gamma_m f f^T and the part linear in W that is symmetric >= 0,
    S = gamma_1 f f^T + gamma_2 Phi, the law is ``G W' = b - S W`` with
    ``b = F + gamma_m f' D~^T + gamma_1 f D^T + gamma_2 M`` (D~ at the step's start). S is
    applied to the new weights (backward Euler in the stiff part)::

        (G + dt S) W+ = G W + dt b        (one SPD Cholesky solve, all columns at once)

    so that the homogeneous map W~ -> (G + dt S)^-1 G W~ contracts in the G norm for any dt
    however large Phi grows (the reason, and the discrete Lyapunov identity, are in
    ``ir_mrac.IRMRAC``). ``ff``: f f^T if the caller has it. Raises NonFiniteError unless the
    solve gives finite weights (non-finite data)."""
    phi_f, phi_f_rate, delta_f, Phi, M = data
    gamma_m, gamma_1, gamma_2 = gains
    ff = phi_f[:, None] * phi_f[None, :] if ff is None else ff
    G = Gamma_inv + gamma_m * ff
    lhs = G + (dt * gamma_1) * ff + (dt * gamma_2) * Phi
    b = (_information_rhs(phi_f_rate, delta_f - W.T @ phi_f, forcing, gamma_m)
         + gamma_1 * phi_f[:, None] * delta_f[None, :] + gamma_2 * M)
    _, W_new, info = dposv(lhs, G @ W + dt * b)
    if info != 0 or not np.all(np.isfinite(W_new)):
        raise NonFiniteError(f"information step: no finite solution (LAPACK dposv info={info}):"
                             f" non-finite Phi, M or phi_f?")
    return W_new


def explicit_information_step(W: np.ndarray, Gamma: np.ndarray, data: InformationData,
                              gains: InformationGains, dt: float,
                              forcing: np.ndarray | None = None) -> np.ndarray:
    """The literal Euler step of the same law with Lemma 3.3's rate,
    W+ = W + dt L (F + gamma_m f' D~^T + gamma_1 f D~^T + gamma_2 (M - Phi W)). Unstable once
    dt gamma_2 lambda_max(L Phi) exceeds 2: kept as the reference the tests compare against."""
    phi_f, phi_f_rate, delta_f, Phi, M = data
    gamma_m, gamma_1, gamma_2 = gains
    delta_f_tilde = delta_f - W.T @ phi_f
    rate = (_information_rhs(phi_f_rate, delta_f_tilde, forcing, gamma_m)
            + gamma_1 * phi_f[:, None] * delta_f_tilde[None, :] + gamma_2 * (M - Phi @ W))
    return W + dt * lemma_3_3(Gamma, phi_f, gamma_m) @ rate
