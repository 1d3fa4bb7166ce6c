"""Command governor-based MRAC for matched and unmatched uncertainty (chapter 5).

Plant (Eq 5.2): x' = A x + B [u + W^T phi(x)] + D [W_u^T psi(x) + eps], B^T D = 0.

- Auxiliary reference model (Eq 5.4):
  x_m' = A_r x_m + B_r (r + z) + D W_u_hat^T psi(x) - k_lambda e,   e = x_m - x.
- Control (Eq 5.6): u = -K_x x + K_r r - W_hat^T phi(x) + K_r z.
- Filtered uncertainties (Eq 5.11, 5.12, filters of Eq 2.12 with the psi channel):
  Delta_f = B^+ (x_f' - A x_f) - u_f,   Delta_uf = D^+ (x_f' - A x_f).
- Matched law (Eq 5.13 = Eq 3.4 with e = x_m - x), with Phi = int phi_f phi_f^T and
  M~ = int phi_f Delta_f^T - Phi W_hat (Eq 3.2).
- Unmatched law (Eq 5.14) inside the projection operator (Eq 2.21).
- z from a command governor (5.5, ``command_governor``), which sees e_m = x_r - x_m.

Discretization and decisions:

- The ideal reference model is exact for r held over a sample. The auxiliary model is exact
  for r + z held (they are, as the control is) and for Delta_u_hat and x varying linearly
  between samples (first-order hold), so that the k_lambda e term (k_lambda dt = 0.25 at
  100 Hz in 5.6.2) does not lag the plant by half a sample.
- The weights step once per sample with the signals at the start of the interval. The terms
  gamma_1 phi_f phi_f^T W_hat + gamma_2 Phi W_hat of Eq 5.13 and mu_1 psi_f psi_f^T W_u_hat of
  Eq 5.14 are taken implicitly (backward Euler): explicitly integrated they are stiff once Phi
  has grown (INDEX.md: Eq 3.4 diverges explicitly on the wing rock). The step solves
  (Gamma^-1 + gamma_m phi_f phi_f^T + dt S) dW = dt R(W_hat), which keeps the continuous-time
  fixed points and is stable however large Phi grows. For the unmatched law the matrix is
  Gamma_u^-1 + (mu_m + dt mu_1) psi_f psi_f^T, inverted in closed form by Lemma 3.3.
- Proj in Eq 5.14 is applied to the step direction dW_u / dt (``projected_step``, columns).
- The thesis leaves the projection bound of W_u_hat to the user (Remark 5.1): a required gain.
- The design's E_r must be zero: 5.7 needs B_r = B K_r so that K_r z moves the plant as B_r z
  moves x_m.
- The initial filter states follow Eq 2.12 (each at its input). With x0 = 0 and a bias in
  phi this leaves Delta_f(t0) = 0 while W^T phi_f(t0) = W_bias (x_f' = 0 at t0 but x' != 0);
  the inconsistency decays as exp(-omega_f t) and its trace in M fades as Phi grows.

Chapter 7 (B = B0 Lambda, Eq 7.21, ``cg_mrac_lateral.LateralCGMRAC``) has its own filters
and update laws and shares the rest through ``GovernedReferenceLaw``: the ideal and auxiliary
reference models and the governor interface (``command_governor.BlockGovernor`` for Eq 7.30).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.linalg as sla

from .bases import Basis
from .command_governor import CommandGovernor
from .design import Design, left_pinv, null_complement
from .filters import FilterBank
from .law import Internals, Law, ReferenceModel
from .learning_rate import (
    InformationData,
    InformationGains,
    gain_matrix,
    information_step,
    rank_one_solve,
)
from .projection import ProjectionBound, projected_step
from .validation import require_finite, require_positive


@dataclass(frozen=True)
class CGMRACGains:
    """The tunables of Eq 5.4, 5.13, 5.14 and 2.12 (names as in the thesis).

    Gamma, Gamma_u: learning rates (scalar or SPD matrix); gamma_m, gamma_1, gamma_2: Eq 5.13;
    mu_m, mu_1: Eq 5.14; omega_f: cut-off of the filters of Eq 2.12; k_lambda: Eq 5.4;
    W_u_bound: projection bound of the unmatched weights (columns).
    """

    Gamma: float | np.ndarray
    Gamma_u: float | np.ndarray
    gamma_m: float
    gamma_1: float
    gamma_2: float
    mu_m: float
    mu_1: float
    omega_f: float
    k_lambda: float
    W_u_bound: ProjectionBound

    def __post_init__(self) -> None:
        for name in ("gamma_m", "gamma_1", "gamma_2", "mu_m", "mu_1", "omega_f", "k_lambda"):
            require_positive(name, getattr(self, name))
        if not isinstance(self.W_u_bound, ProjectionBound):
            raise TypeError("W_u_bound must be a ProjectionBound(theta_max, epsilon)")


class AuxiliaryReferenceModel:
    """Eq 5.4 discretized exactly: r + z held over a sample, [Delta_u_hat; x] linear in it.

    x_m' = (A_r - k_lambda I) x_m + B_r (r + z) + [D, k_lambda I] [Delta_u_hat; x].
    """

    def __init__(self, A_r: np.ndarray, B_r: np.ndarray, D: np.ndarray, k_lambda: float,
                 dt: float) -> None:
        n, q = B_r.shape
        mu = D.shape[1]
        F = A_r - k_lambda * np.eye(n)
        G_v = np.hstack([D, k_lambda * np.eye(n)])
        p = G_v.shape[1]
        size = n + q + 2 * p
        Mc = np.zeros((size, size))
        Mc[:n, :n] = F
        Mc[:n, n:n + q] = B_r
        Mc[:n, n + q:n + q + p] = G_v
        Mc[n + q:n + q + p, n + q + p:] = np.eye(p) / dt
        E = sla.expm(Mc * dt)
        self.Ad = E[:n, :n]
        self.Bd = E[:n, n:n + q]
        self.G0 = E[:n, n + q:n + q + p]  # int e^{F(h-s)} G_v ds
        self.G1 = E[:n, n + q + p:]  # int e^{F(h-s)} G_v s/h ds
        self.n, self.mu = n, mu
        self.x_m = np.zeros(n)

    def reset(self, x_m0: np.ndarray) -> None:
        self.x_m = np.array(x_m0, dtype=float)

    def advance(self, rz: np.ndarray, v0: np.ndarray, v1: np.ndarray) -> np.ndarray:
        """One sample: r + z held, v = [Delta_u_hat; x] from v0 (start) to v1 (end)."""
        self.x_m = self.Ad @ self.x_m + self.Bd @ rz + self.G0 @ v0 + self.G1 @ (v1 - v0)
        return self.x_m


class GovernedReferenceLaw(Law):
    """What chapters 5 and 7 share: the ideal reference model (Eq 5.3 / 7.7), the auxiliary
    one (Eq 5.4 / 7.13) and the governor's z, with e = x_m - x and e_m = x_r - x_m.

    A subclass keeps ``_delta_u_hat`` (D Delta_u's estimate at the latest sample) current and
    calls ``_reset_references`` at t0 and ``_advance_references`` once the interval's
    estimates and filters are done: the auxiliary model sees r + z held and
    [Delta_u_hat; x] linear over the interval (its start stored by the previous call)."""

    def _init_references(self, design: Design, D: np.ndarray, governor: CommandGovernor,
                         k_lambda: float, dt: float) -> None:
        self.governor = governor
        self.reference = ReferenceModel(design.A_r, design.B_r, dt)
        self.auxiliary = AuxiliaryReferenceModel(design.A_r, design.B_r, D, k_lambda, dt)
        self.z = np.zeros(design.q)
        self._r_prev = np.zeros(design.q)
        self._v_prev = np.zeros(D.shape[1] + design.n)  # [Delta_u_hat; x] at the last sample
        self._e = np.zeros(design.n)
        self._e_m = np.zeros(design.n)

    def _reset_references(self, x: np.ndarray, r: np.ndarray) -> None:
        self.reference.reset(x)
        self.auxiliary.reset(x)
        self.governor.reset(self._delta_u_hat)
        self._r_prev = r
        self._v_prev = np.concatenate([self._delta_u_hat, x])
        self._e = np.zeros(self.n)
        self._e_m = np.zeros(self.n)

    def _advance_references(self, x: np.ndarray, r: np.ndarray) -> None:
        v1 = np.concatenate([self._delta_u_hat, x])
        self.auxiliary.advance(self._r_prev + self.z, self._v_prev, v1)
        self.reference.advance(self._r_prev)
        self.governor.update(self._delta_u_hat)
        self._r_prev = r
        self._v_prev = v1
        self._e = self.auxiliary.x_m - x
        self._e_m = self.reference.x_r - self.auxiliary.x_m

    def _governor_command(self) -> np.ndarray:
        """z from the governor (5.5) with the current e_m, e and Delta_u_hat."""
        self.z = self.governor.command(self._e_m, self._e, self._delta_u_hat)
        return self.z


@dataclass(frozen=True, eq=False)
class CGMRACInternals(Internals):
    """W_hat, W_u_hat (Eq 5.13, 5.14); x_r (Eq 5.7), x_m (Eq 5.9), e = x_m - x, e_m = x_r -
    x_m; z (the governor's command, Eq 5.17) and its zeta, q_tilde; Delta_hat = W_hat^T phi,
    Delta_u_hat = W_u_hat^T psi; Delta_f, Delta_uf and Delta_uf_hat (the filtered matched and
    unmatched terms and the latter's estimate)."""

    W_hat: np.ndarray
    W_u_hat: np.ndarray
    x_r: np.ndarray
    x_m: np.ndarray
    e: np.ndarray
    e_m: np.ndarray
    z: np.ndarray
    Delta_hat: np.ndarray
    Delta_u_hat: np.ndarray
    Delta_f: np.ndarray
    Delta_uf: np.ndarray
    Delta_uf_hat: np.ndarray
    zeta: np.ndarray
    q_tilde: np.ndarray


class CGMRAC(GovernedReferenceLaw):
    """CG-MRAC of chapter 5 (Theorem 5.1 with the governor of 5.5).

    ``basis`` is phi (known structure of the matched uncertainty), ``unmatched_basis`` psi
    (RBF + bias, Assumption 5.1b), ``governor`` a command governor (``SecondOrderGovernor``,
    ``ThirdOrderGovernor``, ``BlockGovernor``) built from the same A_r, B_r and D (checked).
    ``D`` defaults to ``null_complement(B)``; a given D must satisfy B^T D = 0 and have full
    column rank. ``u_applied`` feeds the u filter of Eq 2.12 (the input the plant received).
    """

    name = "cg_mrac"

    def __init__(self, design: Design, basis: Basis, unmatched_basis: Basis,
                 governor: CommandGovernor, gains: CGMRACGains, dt: float, *,
                 D: np.ndarray | None = None, W0: np.ndarray | None = None,
                 W_u0: np.ndarray | None = None) -> None:
        super().__init__(design.n, design.m, design.q, dt)
        if np.any(design.E_r != 0.0):
            raise ValueError("CG-MRAC needs B_r = B K_r (Eq 5.7): the design's E_r must be 0")
        n, m = design.n, design.m
        D = null_complement(design.B) if D is None else require_finite("D", D)
        D = D.reshape(-1, 1) if D.ndim == 1 else D
        if D.ndim != 2 or D.shape[0] != n:
            raise ValueError(f"D must have {n} rows, got shape {D.shape}")
        scale = max(1.0, float(np.abs(design.B).max()), float(np.abs(D).max()))
        if np.abs(design.B.T @ D).max() > 1e-9 * scale**2:
            raise ValueError(f"D must satisfy B^T D = 0 (5.1): max|B^T D| = "
                             f"{np.abs(design.B.T @ D).max():.3g}")
        self.design, self.basis, self.unmatched_basis, self.gains = design, basis, \
            unmatched_basis, gains
        self.D = D
        self.mu = D.shape[1]
        self.D_pinv = left_pinv(D)
        self.B_pinv = design.B_pinv
        if governor.n != n:
            raise ValueError(f"governor is for {governor.n} states, the design has {n}")
        if not governor.matches(design.A_r, design.B_r, D):
            raise ValueError("governor was built for a different A_r, B_r or D than the law's")
        if not np.isclose(governor.k_lambda, gains.k_lambda):
            raise ValueError(f"governor k_lambda {governor.k_lambda} != law k_lambda "
                             f"{gains.k_lambda}")
        if abs(governor.dt - dt) > 1e-12:
            raise ValueError(f"governor dt {governor.dt} != law dt {dt}")
        self._init_references(design, D, governor, gains.k_lambda, dt)
        s, su = basis.size, unmatched_basis.size
        self.Gamma_inv = np.linalg.inv(gain_matrix("Gamma", gains.Gamma, s))
        self.Gamma_u = gain_matrix("Gamma_u", gains.Gamma_u, su)
        self.PB = design.P @ design.B
        self.PD = design.P @ D
        self.filters = FilterBank(gains.omega_f, dt, with_psi=True)
        self.W_hat = np.zeros((s, m)) if W0 is None else self._weights("W0", W0, (s, m))
        self.W_u_hat = (np.zeros((su, self.mu)) if W_u0 is None
                        else self._weights("W_u0", W_u0, (su, self.mu)))
        self.Phi = np.zeros((s, s))
        self.M = np.zeros((s, m))
        self._phi = np.zeros(s)
        self._psi = np.zeros(su)
        self._delta_u_hat = np.zeros(self.mu)
        self._delta_f = np.zeros(m)
        self._delta_uf = np.zeros(self.mu)

    @staticmethod
    def _weights(name: str, W, shape) -> np.ndarray:
        W = np.array(require_finite(name, W), dtype=float)
        if W.shape != shape:
            raise ValueError(f"{name} must have shape {shape}, got {W.shape}")
        return W

    # --- signals -----------------------------------------------------------------------------

    def _filtered_uncertainties(self) -> None:
        """Eq 5.11 and 5.12 from the filters at the current sample."""
        xf = self.filters.x.value
        resid = self.filters.x.rate - self.design.A @ xf
        self._delta_f = self.B_pinv @ resid - self.filters.u.value
        self._delta_uf = self.D_pinv @ resid

    def _sample(self, x: np.ndarray) -> None:
        self._phi = require_finite("phi(x)", self.basis(x))
        self._psi = require_finite("psi(x)", self.unmatched_basis(x))
        self._delta_u_hat = self.W_u_hat.T @ self._psi

    # --- Law interface -----------------------------------------------------------------------

    def _initialize(self, x, r, u0) -> None:
        self._sample(x)
        self.filters.reset(x, u0, r, self._phi, self._psi)
        self._filtered_uncertainties()
        self._reset_references(x, r)

    def _advance(self, x, r, u_applied) -> None:
        self._update_matched()
        self._update_unmatched()
        self._sample(x)
        self.filters.update(x, u_applied, r, self._phi, self._psi)
        self._filtered_uncertainties()
        self._advance_references(x, r)

    def _update_matched(self) -> None:
        """Eq 5.13 over one sample (gamma_1, gamma_2 terms implicit), then Phi and M.

        Eq 5.13 is Eq 3.4 with e = x_m - x: the same step as IR-MRAC
        (``learning_rate.information_step``)."""
        g = self.gains
        phi_f, dphi_f = self.filters.phi.value, self.filters.phi.rate
        ff = phi_f[:, None] * phi_f[None, :]
        forcing = -self._phi[:, None] * (self._e @ self.PB)[None, :]
        self.W_hat = information_step(
            self.W_hat, self.Gamma_inv,
            InformationData(phi_f, dphi_f, self._delta_f, self.Phi, self.M),
            InformationGains(g.gamma_m, g.gamma_1, g.gamma_2), self.dt, forcing=forcing, ff=ff)
        self.Phi += self.dt * ff
        self.M += self.dt * phi_f[:, None] * self._delta_f[None, :]

    def _update_unmatched(self) -> None:
        """Eq 5.14 over one sample (mu_1 term implicit, Lemma 3.3 inverse), projected:
        (Gamma_u^-1 + (mu_m + dt mu_1) psi_f psi_f^T) dW_u = dt R(W_u)."""
        g = self.gains
        psi_f, dpsi_f = self.filters.psi.value, self.filters.psi.rate
        du_tilde = self._delta_uf - self.W_u_hat.T @ psi_f
        R = ((g.mu_m * dpsi_f + g.mu_1 * psi_f)[:, None] * du_tilde[None, :]
             - self._psi[:, None] * (self._e @ self.PD)[None, :])
        rate = rank_one_solve(self.Gamma_u, psi_f, g.mu_m + self.dt * g.mu_1, self.Gamma_u @ R)
        self.W_u_hat = projected_step(self.W_u_hat, rate, self.dt, g.W_u_bound)

    def _control(self, x, r) -> np.ndarray:
        z = self._governor_command()
        return self.design.nominal(x, r) - self.W_hat.T @ self._phi + self.design.K_r @ z

    def internals(self) -> CGMRACInternals:
        gov = self.governor.internals()
        return CGMRACInternals(
            W_hat=self.W_hat.copy(), W_u_hat=self.W_u_hat.copy(),
            x_r=self.reference.x_r.copy(), x_m=self.auxiliary.x_m.copy(), e=self._e.copy(),
            e_m=self._e_m.copy(), z=self.z.copy(), Delta_hat=self.W_hat.T @ self._phi,
            Delta_u_hat=self._delta_u_hat.copy(), Delta_f=self._delta_f.copy(),
            Delta_uf=self._delta_uf.copy(), Delta_uf_hat=self.W_u_hat.T @ self.filters.psi.value,
            zeta=np.array(gov["zeta"]), q_tilde=np.array(gov["q_tilde"]))
