"""IR-CMRAC: information recovery for unknown control effectiveness (thesis chapter 4).

Plant ``x' = A x + B Lambda [u + w^T phi_w(x)] (+ E_r r)``, aggregated as Eq 4.3-4.4 with
``phi = [x; r; phi_w]``, control ``u = -W_hat^T phi`` (Eq 4.6). Two layers:

- indirect (Eq 4.14 / 4.16): ``Theta = [Lambda; W Lambda]`` from ``Y = Theta^T Phi_f``
  (Eq 4.9-4.10), ``Phi_f = [u_f; phi_f]``, with the information matrix
  ``Psi = int Phi_f Phi_f^T`` (the thesis's script-M) and ``M = int Phi_f Y^T``:
  ``(Gamma_Theta^-1 + gamma_y Phi_f Phi_f^T) Theta_hat' = gamma_y Phi_f' e_T^T
  + gamma_1 Phi_f e_T^T + gamma_2 (M - Psi Theta_hat)``, ``e_T = Y - Theta_hat^T Phi_f``;
- direct (Eq 4.21, with the N_W law of Eq 4.18):
  ``W_hat' = Gamma [-phi e^T P B + gamma_lambda phi_f e_Y^T + gamma_4 (N_W - W_hat)]``,
  ``Lambda_hat' = gamma_lambda Gamma_Lambda [e_Y v^T - gamma_3 (Lambda_hat - N_Lambda)]``,
  ``N_W' = Gamma_W (N_1 - N_W Lambda_hat^T) Lambda_hat``, with ``v = u_f + W_hat^T phi_f``,
  ``e_Y = Y - Lambda_hat v``, ``N_Lambda`` and ``N_1`` the first m and the other rows of
  Theta_hat (Remark 4.5, Eq 4.17).

Decisions where the text is defective or silent (INDEX.md):

1. gamma_y: the proof of Theorem 4.1 ends with ``(Gamma_Theta^-1 + Phi_f Phi_f^T)``; the line
   before it and Eq 4.14 have ``gamma_y Phi_f Phi_f^T``, which is what makes V of Eq 4.15
   (with its gamma_y/2 e^T e) decrease. Eq 4.14 (with gamma_y) is implemented.
2. Two different e_Y: Theorem 4.1 needs ``e_T = Y - Theta_hat^T Phi_f = Theta~^T Phi_f``;
   Theorem 4.2 needs the bilinear ``e_Y = Y - Lambda_hat (u_f + W_hat^T phi_f)`` (Eq 4.12,
   first line). Eq 4.11 equates them, which holds only if Theta_hat = [Lambda_hat;
   W_hat Lambda_hat]. The indirect law uses e_T (internals ``e_Theta``), the direct laws
   e_Y (internals ``e_Y``).
3. N_W sign: Eq 4.18 / 4.21 print ``N_W' = -Gamma_W Proj{N_W, (N_1 - N_W Lambda_hat^T)
   Lambda_hat}``. The gradient of J = ||N_1 - N_W Lambda_hat^T||^2 is
   ``-2 (N_1 - N_W Lambda_hat^T) Lambda_hat``, so the printed law is gradient *ascent*: its
   rate is ``+Gamma_W Lambda_hat^2 N_W`` plus forcing, which grows e-fold every
   1/(Gamma_W Lambda_hat^2) s (0.1 s at Gamma_W = 10, Lambda_hat = 1) and diverges within a
   second (measured on the roll of 4.3.1, Table 4.2 gains: |N_W| 2.24 at t0, 14 at 0.75 s,
   22 at 1 s; without projection the closed loop diverges at 7.7 s, with a bound N_W sits
   on it; tests/control/test_ir_cmrac.py). The proof of Lemma 4.2 needs descent
   (its Eq 4.20 has -tr[Lambda W~^T W~ Lambda^T]); descent is implemented. N_W's
   Lambda_hat is the direct estimate, as in Lemma 4.2's proof.
4. Projection with the learning rate inside: Eq 4.18 and 4.21 write ``-Gamma Proj{theta, y}``
   with y the *negative* of the update direction and Gamma outside. When the motion -Gamma y
   points outward, y points inward and Proj leaves it unchanged, so nothing stops the
   estimate leaving its set (Proj acts on the wrong half); and a non-scalar Gamma applied
   after Proj can turn a projected direction outward. Implemented:
   ``theta' = Proj{theta, rate}`` on the actual rate (``projected_step``), which keeps
   W_hat, N_W and Theta_hat in Omega_1 for any SPD gain (Lemma 2.2); for a scalar gain it
   is the printed law whenever Proj is inactive. Projection is optional (None: no bound);
   Table 4.2 gives no bounds. An initial estimate outside its bound is refused.
5. Lambda_hat positive: projection onto the box ``LambdaBox`` (lower > 0), diagonal.
6. Discretization (the stiffness of Eq 4.14). ``Psi`` grows without bound (linearly in time
   under excitation) and ``gamma_2 Psi Theta_hat`` with it: an explicit step is stable only
   while dt gamma_2 lambda_max(L^-1 Psi) < 2 (L = Gamma_Theta^-1 + gamma_y Phi_f Phi_f^T), so
   it diverges after a finite time however small dt is (the blow-up time grows as dt
   shrinks: numerical, not physical). Implemented: the terms linear in Theta_hat that are
   symmetric positive semi-definite (gamma_1 Phi_f Phi_f^T and gamma_2 Psi) implicitly,
   ``(L + dt gamma_1 Phi_f Phi_f^T + dt gamma_2 Psi) Theta+ = L Theta + dt (gamma_y Phi_f'
   e_T^T + gamma_1 Phi_f Y^T + gamma_2 M)``, one SPD (Cholesky) solve per step. For consistent
   data the implicit part maps the Theta error through (L + dt S)^-1 L with S >= 0, which
   does not amplify it in the L-norm whatever Psi is; the remaining explicit term
   gamma_y Phi_f' e_T^T does not grow with Psi. ``theta_step="explicit"`` (Euler with
   L^-1 by Lemma 4.1) is kept only to show the divergence (measured at 100 Hz: on exact
   synthetic data it blows up at 106 s, when lambda_max(Psi) = 214, i.e. dt gamma_2
   lambda_max = 2.1; in the roll closed loop at 45.7 s; the implicit step runs 600 s with
   Theta_hat at the truth). The direct laws likewise take
   their terms linear in their own estimate implicitly (a rank-one solve by Lemma 3.3 for
   W_hat, scalar for Lambda_hat, a shifted Gamma_W for N_W). Rates use the signals measured
   at the end of each interval (before u_k is computed); each estimate's step uses the
   others' values at the start of the step.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from .bases import Basis
from .cmrac_lambda import (
    LambdaAdaptiveLaw,
    LambdaBox,
    LambdaInternals,
    implicit_direct_W,
    implicit_lambda,
)
from .design import Design
from .gains import RangedGains, gain
from .learning_rate import (
    InformationData,
    InformationGains,
    explicit_information_step,
    gain_matrix,
    information_step,
)
from .projection import ProjectionBound, projected_step
from .validation import NonFiniteError, require_positive

ThetaStep = Literal["implicit", "explicit"]


class IndirectEstimator:
    """The secondary (indirect) law of Eq 4.14 / 4.16 for Y = Theta^T Phi_f.

    ``update(Phi_f, Phi_f_rate, Y, dt)`` accumulates Psi and M (rectangle rule, the same for
    both so that M - Psi Theta = 0 at the truth) and steps Theta_hat (see module docstring,
    decision 6, for the discretization).
    """

    def __init__(self, Theta0: np.ndarray, Gamma_Theta, gamma_y: float, gamma_1: float,
                 gamma_2: float, step: ThetaStep = "implicit",
                 bound: ProjectionBound | None = None) -> None:
        self.Theta_hat = np.array(Theta0, dtype=float)
        size = self.Theta_hat.shape[0]
        self.Gamma_Theta = gain_matrix("Gamma_Theta", Gamma_Theta, size)
        self.Gamma_Theta_inv = np.linalg.inv(self.Gamma_Theta)
        self.gamma_y = require_positive("gamma_y", gamma_y)
        self.gamma_1 = require_positive("gamma_1", gamma_1)
        self.gamma_2 = require_positive("gamma_2", gamma_2)
        if step not in ("implicit", "explicit"):
            raise ValueError(f"theta_step must be 'implicit' or 'explicit', got {step!r}")
        self.step = step
        self.bound = bound
        self.Psi = np.zeros((size, size))
        self.M = np.zeros_like(self.Theta_hat)
        self.e_Theta = np.zeros(self.Theta_hat.shape[1])

    def update(self, Phi_f: np.ndarray, Phi_f_rate: np.ndarray, Y: np.ndarray,
               dt: float) -> np.ndarray:
        PP = Phi_f[:, None] * Phi_f
        self.Psi += dt * PP
        self.M += dt * np.outer(Phi_f, Y)
        Theta = self.Theta_hat
        self.e_Theta = Y - Theta.T @ Phi_f
        # Eq 4.14 is Eq 3.4's information law with phi_f -> Phi_f, Delta_f -> Y, gamma_m ->
        # gamma_y and no e term: one shared step (learning_rate.information_step)
        data = InformationData(Phi_f, Phi_f_rate, Y, self.Psi, self.M)
        rates = InformationGains(self.gamma_y, self.gamma_1, self.gamma_2)
        if self.step == "implicit":
            Theta_new = information_step(Theta, self.Gamma_Theta_inv, data, rates, dt, ff=PP)
        else:  # Euler with L^-1 by Lemma 4.1
            Theta_new = explicit_information_step(Theta, self.Gamma_Theta, data, rates, dt)
        if self.bound is not None:  # Eq 4.16
            Theta_new = projected_step(Theta, (Theta_new - Theta) / dt, dt, self.bound)
        if not np.all(np.isfinite(Theta_new)):
            raise NonFiniteError(f"Theta_hat ({self.step} step) is no longer finite")
        self.Theta_hat = Theta_new
        return Theta_new


@dataclass(frozen=True)
class IRCMRACGains(RangedGains):
    """Eq 4.14 (Gamma_Theta, gamma_y, gamma_1, gamma_2) and 4.18 / 4.21 (Gamma, gamma_3,
    gamma_4, gamma_lambda, Gamma_Lambda, Gamma_W); filter corner omega_f (rad/s). Defaults:
    Table 4.2's IR-CMRAC column."""

    Gamma: float = gain(1.0, 0.0, 1e4, matrix=True)
    Gamma_Theta: float = gain(1.0, 0.0, 1e4, matrix=True)
    gamma_y: float = gain(1.0, 0.0, 1e4)
    gamma_1: float = gain(1.0, 0.0, 1e4)
    gamma_2: float = gain(1.0, 0.0, 1e4)
    gamma_3: float = gain(1.0, 0.0, 1e4)
    gamma_4: float = gain(1.0, 0.0, 1e4)
    gamma_lambda: float = gain(10.0, 0.0, 1e4)
    Gamma_Lambda: float = gain(1.0, 0.0, 1e4, matrix=True)
    Gamma_W: float = gain(10.0, 0.0, 1e4, matrix=True)
    omega_f: float = gain(1.0, 0.0, 1e3)


@dataclass(frozen=True, eq=False)
class IRCMRACInternals(LambdaInternals):
    """CMRAC's, and Theta_hat (Eq 4.14), N_W (Eq 4.18), N_Lambda and e_Theta = Y -
    Theta_hat^T Phi_f (decision 2)."""

    Theta_hat: np.ndarray
    N_W: np.ndarray
    N_Lambda: np.ndarray
    e_Theta: np.ndarray


class IRCMRAC(LambdaAdaptiveLaw):
    """IR-CMRAC (Eq 4.6, 4.14/4.16, 4.18, 4.21). Defaults: Table 4.2's IR-CMRAC column.

    ``basis`` is phi_w (the known structure of the uncertainty); the law builds the
    aggregated phi = [x; r; phi_w] of Eq 4.4 and Phi = [u; phi] of Eq 4.10 itself.
    W_hat starts at the nominal law ([K_x^T; -K_r^T; 0]), Lambda_hat at I (or ``Lambda0``),
    N_W at W_hat and Theta_hat at [Lambda_hat; W_hat Lambda_hat].
    """

    name = "ir_cmrac"

    def __init__(self, design: Design, basis: Basis, gains: IRCMRACGains, dt: float, *,
                 lambda_bounds: LambdaBox | Sequence[float] = (0.01, 10.0),
                 W_bound: ProjectionBound | None = None,
                 N_W_bound: ProjectionBound | None = None,
                 Theta_bound: ProjectionBound | None = None,
                 theta_step: ThetaStep = "implicit",
                 Lambda0=None, W0: np.ndarray | None = None) -> None:
        super().__init__(design, basis, dt, gains.omega_f, gains.Gamma_Lambda, lambda_bounds,
                         Lambda0, W0)
        g = self.gains = gains
        s = self.regressor.size
        self.Gamma = gain_matrix("Gamma", g.Gamma, s)
        self.Gamma_inv = np.linalg.inv(self.Gamma)
        self.gamma_3, self.gamma_4, self.gamma_lambda = g.gamma_3, g.gamma_4, g.gamma_lambda
        self.Gamma_W = gain_matrix("Gamma_W", g.Gamma_W, s)
        self.W_bound, self.N_W_bound = W_bound, N_W_bound
        # (Gamma^-1 + dt gamma_4 I)^-1 for the implicit W_hat step; eigen-split Gamma_W^-1
        self._Gamma_shifted = np.linalg.inv(self.Gamma_inv + self.dt * self.gamma_4 * np.eye(s))
        d, self._V_W = np.linalg.eigh(self.Gamma_W)
        self._d_W_inv = 1.0 / d
        self.N_W = self.W_hat.copy()
        Theta0 = np.vstack([np.diag(self.Lambda_hat), self.W_hat * self.Lambda_hat])
        for label, value, bound in (("W_hat", self.W_hat, W_bound),
                                    ("N_W = W_hat", self.N_W, N_W_bound),
                                    ("Theta_hat = [Lambda_hat; W_hat Lambda_hat]", Theta0,
                                     Theta_bound)):
            if bound is not None and np.linalg.norm(value, axis=0).max() > bound.outer_radius:
                raise ValueError(f"initial {label} (column norm "
                                 f"{np.linalg.norm(value, axis=0).max():.3g}) lies outside "
                                 f"its projection bound (radius {bound.outer_radius:.3g})")
        self.indirect = IndirectEstimator(Theta0, g.Gamma_Theta, g.gamma_y, g.gamma_1,
                                          g.gamma_2, theta_step, Theta_bound)

    @property
    def Theta_hat(self) -> np.ndarray:
        return self.indirect.Theta_hat

    @property
    def N_Lambda(self) -> np.ndarray:
        """H_Lambda(Theta_hat): the indirect estimate of Lambda's diagonal (Remark 4.5)."""
        return np.diag(self.indirect.Theta_hat[: self.m]).copy()

    @property
    def N_1(self) -> np.ndarray:
        """H_W(Theta_hat): the indirect estimate of W Lambda^T (Eq 4.17)."""
        return self.indirect.Theta_hat[self.m:]

    def _update(self) -> None:
        f = self.filters
        N_Lambda, N_1 = self.N_Lambda, self.N_1.copy()   # Theta_hat at the step's start
        try:
            self.indirect.update(f.Phi_f, f.Phi_f_rate, f.Y, self.dt)
        except NonFiniteError as err:
            raise NonFiniteError(f"{self.name}: {err} at t={self.t:.2f} s") from None
        W_new = self._W_step()
        lam_new = self._lambda_step(N_Lambda)
        self.N_W = self._n_w_step(N_1)
        self.W_hat, self.Lambda_hat = W_new, lam_new
        if not np.all(np.isfinite(self.N_W)):
            raise NonFiniteError(f"{self.name}: N_W diverged at t={self.t:.2f} s")

    def _W_step(self) -> np.ndarray:
        """Eq 4.21 first line (descent form, Gamma inside Proj: decision 4)."""
        dt, gl, lam, f = self.dt, self.gamma_lambda, self.Lambda_hat, self.filters
        forcing = (-np.outer(f.phi, self._e @ self.PB)
                   + gl * np.outer(f.phi_f, f.Y - lam * f.u_f) + self.gamma_4 * self.N_W)
        W_new = implicit_direct_W(self.W_hat, self._Gamma_shifted, self.Gamma_inv, forcing,
                                  f.phi_f, gl * lam, dt)
        if self.W_bound is not None:
            W_new = projected_step(self.W_hat, (W_new - self.W_hat) / dt, dt, self.W_bound)
        return W_new

    def _lambda_step(self, N_Lambda: np.ndarray) -> np.ndarray:
        """Eq 4.21 second line, diagonal, then the positive box (decision 5)."""
        lam = implicit_lambda(self.Lambda_hat, self.gamma_lambda * self.Gamma_Lambda,
                              self.filters.Y, self._v, self.gamma_3, N_Lambda, self.dt)
        return self.box.clip(lam)

    def _n_w_step(self, N_1: np.ndarray) -> np.ndarray:
        """Eq 4.18 as gradient descent (decision 3), implicit in N_W column by column:
        (Gamma_W^-1 + dt lam_j^2 I) N+_j = Gamma_W^-1 N_j + dt lam_j N_1,j."""
        dt, lam, V = self.dt, self.Lambda_hat, self._V_W
        N_new = np.empty_like(self.N_W)
        for j in range(self.m):
            rhs = self._d_W_inv * (V.T @ self.N_W[:, j]) + dt * lam[j] * (V.T @ N_1[:, j])
            N_new[:, j] = V @ (rhs / (self._d_W_inv + dt * lam[j] ** 2))
        if self.N_W_bound is not None:
            N_new = projected_step(self.N_W, (N_new - self.N_W) / dt, dt, self.N_W_bound)
        return N_new

    def internals(self) -> IRCMRACInternals:
        return IRCMRACInternals(**self._lambda_internals(),
                                Theta_hat=self.indirect.Theta_hat.copy(), N_W=self.N_W.copy(),
                                N_Lambda=self.N_Lambda, e_Theta=self.indirect.e_Theta.copy())

    def information_diagnostics(self) -> dict[str, float]:
        """On request (an eigen-decomposition of the information matrix, too costly for every
        control frame): lambda_min(Psi), Assumption 4.1's excitation (Remark 4.2's beta)."""
        return {"information_min_eig": float(np.linalg.eigvalsh(self.indirect.Psi)[0])}
