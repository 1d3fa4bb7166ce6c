"""Information-recovery MRAC (IR-MRAC, Eq 3.2-3.4) with the inverse-free rate of Lemma 3.3.

W_hat' = L(t) [ -phi e^T P B + gamma_m phi_f' Delta_f~^T + gamma_1 phi_f Delta_f~^T
                + gamma_2 M~ ],                                                    (Eq 3.4)
L(t) = (Gamma^-1 + gamma_m phi_f phi_f^T)^-1,  Delta_f~ = Delta_f - W_hat^T phi_f,
Phi = int phi_f phi_f^T,  M = int phi_f Delta_f^T,  M~ = M - Phi W_hat           (Eq 3.2)

Decisions on the text (INDEX.md): the learning rate has gamma_m, not Remark 3.4's gamma_m^-1;
Eq 3.15c drops terms, Eq 3.4 is the law; e = x_r - x and W~ = W - W_hat.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dposv

from .bases import Basis
from .cmrac import (
    Discretization,
    check_discretization,
    filtered_uncertainty,
    learning_rate_matrix,
)
from .design import Design
from .filters import FilterBank
from .law import Internals, Law, ReferenceModel
from .projection import ProjectionBound, projected_step
from .validation import require_finite, require_positive, require_spd


def inverse_free_rate(Gamma: np.ndarray, phi_f: np.ndarray, gamma_m: float) -> np.ndarray:
    """Lemma 3.3: (Gamma^-1 + gamma_m phi_f phi_f^T)^-1
    = Gamma - gamma_m / (1 + gamma_m phi_f^T Gamma phi_f) Gamma phi_f phi_f^T Gamma."""
    Gamma = require_spd("Gamma", Gamma)
    phi_f = require_finite("phi_f", phi_f)
    if phi_f.shape != (Gamma.shape[0],):
        raise ValueError(f"phi_f must have shape ({Gamma.shape[0]},), got {phi_f.shape}")
    return _lemma_3_3(Gamma, phi_f, require_positive("gamma_m", gamma_m))


def _lemma_3_3(Gamma: np.ndarray, phi_f: np.ndarray, gamma_m: float) -> np.ndarray:
    g_phi = Gamma @ phi_f
    return Gamma - np.outer(g_phi, g_phi) * (gamma_m / (1.0 + gamma_m * float(phi_f @ g_phi)))


class IRMRAC(Law):
    """IR-MRAC, Eq 3.4, with the filters of Eq 2.12 fed the input actually applied.

    Discretization (``discretization="implicit"``, the default). Written with
    G = Gamma^-1 + gamma_m phi_f phi_f^T, Eq 3.4 is ``G W' = b - S W`` with the part linear in
    W_hat ``S = gamma_1 phi_f phi_f^T + gamma_2 Phi`` (symmetric, >= 0) and
    ``b = -phi e^T PB + gamma_m phi_f' Delta_f~^T + gamma_1 phi_f Delta_f^T + gamma_2 M``.
    One step, with the data (e, phi, phi_f, phi_f', Delta_f, Phi, M) of the previous sample,
    as StandardMRAC (so the laws have the same latency), and S applied to the new weights
    (linearly implicit, backward Euler in the stiff part)::

        (G + dt S) W+ = G W + dt b        (SPD s x s solve, the m columns at once)

    Why: Phi = int phi_f phi_f^T grows without bound under excitation, so the stiff part of
    an explicit step has gain dt lambda_max(L S) >= dt gamma_2 lambda_max(Phi) / lambda_max(G),
    and explicit Euler (W+ = W + dt L (b - S W)) is unstable once that exceeds 2: on the wing
    rock at Table 3.1's gains after a few seconds, however small the true delay
    (tests/control/test_ir_mrac.py shows it). The step above keeps the continuous-time
    Lyapunov argument (Eq 3.5-3.6) for any dt and any Phi. With Delta_f = W^T phi_f and
    M = Phi W it reads, in W~ = W - W_hat,
    ``(G + dt S) W~+ = G W~ + dt (phi e^T PB - gamma_m phi_f' Delta_f~^T)``, so that with
    ||W~||_G^2 = tr(W~^T G W~) (the weight part of Eq 3.5: tr(W~^T Gamma^-1 W~) +
    gamma_m ||Delta_f~||^2)::

        1/2 ||W~+||_G^2 - 1/2 ||W~||_G^2 = dt tr(W~+^T (phi e^T PB - gamma_m phi_f' Delta_f~^T))
            - dt gamma_1 ||phi_f^T W~+||^2 - dt gamma_2 tr(W~+^T Phi W~+) - 1/2 ||W~+ - W~||_G^2

    term by term the counterpart of Eq 3.6: the first term is what cancels, in the proof,
    against the e dynamics (phi e^T PB) and against the change of G between samples (gamma_m
    phi_f' Delta_f~^T vs the G' term), exactly in continuous time and to O(dt^2) per step
    here; the next two are Eq 3.6's dissipation -gamma_1 ||Delta_f~||^2 - gamma_2 tr(W~^T Phi
    W~), taken at the new weights; the last is numerical dissipation. So the homogeneous map
    W~ -> (G + dt S)^-1 G W~ is a contraction in the G norm for any dt however large Phi grows
    (tests/control/test_ir_mrac.py checks the identity with Phi ~ 1e8), and once Phi > 0
    (sufficient excitation, Assumption 3.1) and large, the step tends to the least-squares
    estimate W+ -> Phi^-1 M, the fixed point Eq 3.4's gamma_2 term drives to.
    ``discretization="explicit"`` is the literal Euler step of Eq 3.4 with Lemma 3.3's
    inverse-free rate, kept as the reference the tests compare against (Lemma 3.3 is the
    cheaper route there: a rank-one update, no solve; the implicit step needs the s x s
    Cholesky solve because Phi is full rank). Phi and M are integrated with the trapezoidal
    rule between samples.

    Optional ``projection``: the step's rate (W+ - W)/dt goes through Proj column by column
    (Eq 2.21), kept inside Omega_1 (``projected_step``).
    """

    name = "ir_mrac"

    def __init__(self, design: Design, basis: Basis, Gamma, gamma_1: float, gamma_2: float,
                 gamma_m: float, omega_f: float, dt: float, W0: np.ndarray | None = None,
                 projection: ProjectionBound | None = None,
                 discretization: Discretization = "implicit") -> None:
        super().__init__(design.n, design.m, design.q, dt)
        self.design = design
        self.basis = basis
        s = basis.size
        self.Gamma = learning_rate_matrix(Gamma, s)
        self.Gamma_inv = np.linalg.inv(self.Gamma)
        self.Gamma_inv = 0.5 * (self.Gamma_inv + self.Gamma_inv.T)
        self.gamma_1 = require_positive("gamma_1", gamma_1)
        self.gamma_2 = require_positive("gamma_2", gamma_2)
        self.gamma_m = require_positive("gamma_m", gamma_m)
        self.filters = FilterBank(omega_f, dt)
        self.projection = projection
        self.discretization = check_discretization(discretization)
        self.PB = design.P @ design.B
        self.B_pinv = design.B_pinv
        self.reference = ReferenceModel(design.A_r, design.B_r, dt)
        self.W_hat = np.zeros((s, design.m)) if W0 is None else np.array(W0, dtype=float)
        if self.W_hat.shape != (s, design.m):
            raise ValueError(f"W0 must have shape {(s, design.m)}, got {self.W_hat.shape}")
        self.Phi = np.zeros((s, s))
        self.M = np.zeros((s, design.m))
        self._r_prev = np.zeros(design.q)
        self._phi = np.zeros(s)
        self._phi_f = np.zeros(s)
        self._phi_f_rate = np.zeros(s)
        self._ff = np.zeros((s, s))  # phi_f phi_f^T at the latest sample
        self._e = np.zeros(design.n)
        self._delta_f = np.zeros(design.m)

    def _initialize(self, x, r, u0) -> None:
        self.reference.reset(x)
        self._r_prev = r
        self._phi = self.basis(x)
        self.filters.reset(x, u0, r, self._phi)
        self._e = np.zeros(self.n)
        self._read_filters()
        self.Phi[:] = 0.0
        self.M[:] = 0.0

    def _read_filters(self) -> None:
        self._phi_f = self.filters.phi.value.copy()
        self._phi_f_rate = self.filters.phi.rate.copy()
        self._ff = self._phi_f[:, None] * self._phi_f[None, :]
        self._delta_f = filtered_uncertainty(self.design, self.filters, self.B_pinv)

    def _update_weights(self) -> None:
        dt, W = self.dt, self.W_hat
        phi_f, phi_f_rate = self._phi_f, self._phi_f_rate
        delta_f_tilde = self._delta_f - W.T @ phi_f
        common = (-self._phi[:, None] * (self._e @ self.PB)[None, :]
                  + self.gamma_m * phi_f_rate[:, None] * delta_f_tilde[None, :])
        if self.discretization == "explicit":
            L = _lemma_3_3(self.Gamma, phi_f, self.gamma_m)
            M_tilde = self.M - self.Phi @ W
            W_new = W + dt * L @ (common + self.gamma_1 * phi_f[:, None] * delta_f_tilde[None, :]
                                  + self.gamma_2 * M_tilde)
        else:
            G = self.Gamma_inv + self.gamma_m * self._ff
            lhs = G + (dt * self.gamma_1) * self._ff + (dt * self.gamma_2) * self.Phi
            b = (common + self.gamma_1 * phi_f[:, None] * self._delta_f[None, :]
                 + self.gamma_2 * self.M)
            # SPD (Gamma^-1 > 0, the rest >= 0): one Cholesky solve (LAPACK dposv)
            _, W_new, info = dposv(lhs, G @ W + dt * b)
            if info != 0:
                raise np.linalg.LinAlgError(f"IR-MRAC step matrix not positive definite "
                                            f"(dposv info={info}): Phi or phi_f non-finite?")
        if self.projection is not None:
            W_new = projected_step(W, (W_new - W) / dt, dt, self.projection)
        self.W_hat = W_new

    def _advance(self, x, r, u_applied) -> None:
        self._update_weights()
        self.reference.advance(self._r_prev)
        self._r_prev = r
        self._phi = self.basis(x)
        self.filters.update(x, u_applied, r, self._phi)
        self._e = self.reference.x_r - x
        phi_f_prev, delta_f_prev, ff_prev = self._phi_f, self._delta_f, self._ff
        self._read_filters()
        # Eq 3.2 integrals, trapezoidal rule over the interval just ended
        half = 0.5 * self.dt
        self.Phi += half * (ff_prev + self._ff)
        self.M += half * (phi_f_prev[:, None] * delta_f_prev[None, :]
                          + self._phi_f[:, None] * self._delta_f[None, :])

    def _control(self, x, r) -> np.ndarray:
        return self.design.nominal(x, r) - self.W_hat.T @ self._phi

    def learning_rate(self) -> np.ndarray:
        """The current L = (Gamma^-1 + gamma_m phi_f phi_f^T)^-1 (Lemma 3.3)."""
        return _lemma_3_3(self.Gamma, self._phi_f, self.gamma_m)

    def internals(self) -> Internals:
        delta_f_hat = self.W_hat.T @ self._phi_f
        phi_eig = np.linalg.eigvalsh(self.Phi)
        return {"W_hat": self.W_hat.copy(), "e": self._e.copy(),
                "x_r": self.reference.x_r.copy(),
                "Delta_f": self._delta_f.copy(), "Delta_f_hat": delta_f_hat,
                "Delta_f_tilde": self._delta_f - delta_f_hat,
                "Delta_hat": self.W_hat.T @ self._phi,
                "phi_f": self._phi_f.copy(),
                "Phi_trace": float(np.trace(self.Phi)), "Phi_min_eig": float(phi_eig[0]),
                "M_tilde_norm": float(np.linalg.norm(self.M - self.Phi @ self.W_hat)),
                "learning_rate_eig": np.linalg.eigvalsh(self.learning_rate())}
