"""CG-MRAC for the lateral dynamics without gain scheduling (chapter 7, Eq 7.1-7.30).

Plant (Eq 7.1-7.2, 7.10) in the CCF coordinates x = T x_p of 7.3.1 (Eq 7.28), A(x,t) and
B = B_0 Lambda unknown, A_0 and B_0 known::

    x' = A_0 x + B_0 u_n + B_0 Lambda [u_ad + Delta_m(x,t)] + D_0 Delta_u(x,t)       (7.10)
    Delta_m = delta(x) + (I - Lambda^-1) u_n + Lambda^-1 B_0^+ dA x,  Delta_u = D_0^+ dA x (7.9)

- Control (7.5, 7.6): u_n = -K_x x + K_r (r + z), u_ad = -W_m_hat^T phi_m,
  phi_m = [phi_delta(x); u_n; phi_theta(x)] (Assumption 7.1: W_m^T = [W_delta^T, I - Lambda^-1,
  theta^T]).
- Ideal reference model x_r' = A_r x_r + B_r r (7.7), A_r = A_0 - B_0 K_x, B_r = B_0 K_r.
- Auxiliary reference model (7.13), e = x_m - x, e_m = x_r - x_m (7.14, 7.15)::

    x_m' = A_r x_m + B_r (r + z) + D_0 W_u_hat^T phi_u(x) - k_lambda e

  (``cg_mrac.AuxiliaryReferenceModel``, discretized exactly).
- Filters (7.16-7.18), all y' = omega_f (v - y): x_f, phi_m,f, phi_u,f, u_n,f, u_ad,f, and
  (7.17, 7.19, 7.20, 7.22)::

    Y = B_0^+ (x_f' - A_0 x_f) - u_n,f,            Delta_u,f = D_0^+ (x_f' - A_0 x_f)
    Y_hat = Lambda_hat [u_ad,f + W_m_hat^T phi_m,f], e_Y = Y - Y_hat,
    Delta~_u,f = Delta_u,f - W_u_hat^T phi_u,f

- Adaptive laws (7.21)::

    W_m'    = Gamma_m Proj{W_m_hat, -phi_m e^T P B_0 + gamma_1 phi_m,f e_Y^T}
    W_u'    = Gamma_u Proj{W_u_hat, -phi_u e^T P D_0 + mu_1 phi_u,f Delta~_u,f^T}
    Lambda' = gamma_lambda Gamma_Lambda Proj{Lambda_hat, e_Y (u_ad,f + W_m_hat^T phi_m,f)^T}

- z = [z_1 .. z_m] from decoupled second-order governors (Eq 7.30, 5.5.1): with A_r, B_r in
  the block CCF of Eq 7.29 the auxiliary tracking error splits into one integrator chain per
  input, driven by the one unmatched channel whose D_0 column enters the chain's first state
  (``decoupled_governors``).

Decisions where the text is defective or silent:

- Eq 7.21 writes gamma_1 in front of the Lambda law, where the rest of the thesis has its own
  gain gamma_lambda for the e_Y direction: a separate ``gamma_lambda`` is kept, defaulting to
  gamma_1 so that 7.4.1's numbers (gamma_1 = 10) are what runs unless told otherwise.
- Eq 7.17 subtracts u_n, Eq 7.16 u_n,f: the filtered u_n,f is the consistent one (the
  identity holds for the filtered signals only) and is used.
- The filters see the input actually applied (``companion.control.law``): u_ad,f filters
  the commanded u_ad (held) and u_n,f filters u_applied - u_ad, so any saturation or delay
  is attributed to the nominal part and Y stays exact; the u_n entries of phi_m,f are this u_n,f.
- B in "P B" of 7.21 is the unknown B_0 Lambda: B_0 is used (Lambda is positive diagonal,
  the law's sign is unchanged); "D" is D_0.
- Lambda is diagonal (7.2): the Lambda law keeps the diagonal of the m x m rate. Lambda_hat
  starts at I (7.4.1 starts "all the estimated signals" at zero, which would mean no control
  effectiveness; Lambda = I is the design's premise) and is projected onto a ball around I
  (``GainsCh7.Lambda_bound``), which keeps every entry positive.
- Discretization: one step per sample with the data of the previous sample (as the other laws).
  The terms of W_m' and W_u' that are linear in the weight being updated, gamma_1 Lambda_hat
  phi_m,f phi_m,f^T W_m (through e_Y) and mu_1 phi_u,f phi_u,f^T W_u (through Delta~_u,f), are
  taken implicitly (backward Euler, rank-one Sherman-Morrison for scalar learning rates):
  at 7.4.1's gains dt Gamma_m gamma_1 |phi_m,f|^2 is about 9 near the trim (81 kernels), and
  explicit Euler is unstable once that exceeds 2. The Lambda law is explicit. Proj is applied
  to the step's rate (``projected_step``); with scalar Gamma, Gamma Proj{.} = Proj{Gamma .}.
- The projection bounds are not given in the text: required gains.
- An observation on 7.21: with W_m_hat constant, u_ad,f = -W_m_hat^T phi_m,f exactly, so the
  regressor of the Lambda law (u_ad,f + W_m_hat^T phi_m,f) is only the filter lag of the
  weight changes: Lambda_hat moves little (measured: within 1 % of I when the true Lambda is
  diag(0.7, 1.3)), and the effect of Lambda is absorbed by W_m (its u_n entries and the
  regressors correlated with u_n) instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bases import Basis
from .cg_mrac import GovernedReferenceLaw
from .command_governor import BlockGovernor, GovernorBlock
from .design import Design, ccf_transform, left_pinv
from .filters import FirstOrderLowPass
from .law import Internals
from .learning_rate import rank_one_solve
from .projection import ProjectionBound, projected_step
from .step_bound import bounded_step, check_max_step
from .validation import require_finite, require_positive

_TOL = 1e-9


@dataclass(frozen=True)
class LateralCCFDesign:
    """The CCF form of 7.3.1: x = T x_p, A_0 = T A_p0 T^-1, B_0 = T B_p0, D_0 (Eq 7.28), and
    the Design of the reference model of Eq 7.29."""

    T: np.ndarray
    T_inv: np.ndarray
    A_0: np.ndarray
    B_0: np.ndarray
    D_0: np.ndarray
    design: Design


def lateral_ccf_design(A_p0: np.ndarray, B_p0: np.ndarray, omegas: tuple[float, float],
                       zetas: tuple[float, float], Q: np.ndarray) -> LateralCCFDesign:
    """7.3.1 for 4 states and 2 inputs: T from ``ccf_transform`` (T B_p0 = B_0 exactly, up to
    rounding, which is removed after checking it is below 1e-9), the reference model of
    Eq 7.29 with natural frequencies ``omegas`` and damping ratios ``zetas``, K_r = diag(omega^2)
    and K_x from the matching condition A_r = A_0 - B_0 K_x (7.7).

    D_0 as printed in 7.4.1, [[0, 1], [0, 0], [1, 0], [0, 0]]: its first column enters the
    bank chain (x_3), its second the sideslip chain (x_1), as Eq 7.30 pairs them.
    """
    A_p0 = np.atleast_2d(require_finite("A_p0", A_p0))
    B_p0 = np.atleast_2d(require_finite("B_p0", B_p0))
    if A_p0.shape != (4, 4) or B_p0.shape != (4, 2):
        raise ValueError(f"lateral CCF needs A_p0 4x4 and B_p0 4x2, got {A_p0.shape}, "
                         f"{B_p0.shape}")
    T = ccf_transform(A_p0, B_p0)
    T_inv = np.linalg.inv(T)
    A_0 = T @ A_p0 @ T_inv
    B_0 = T @ B_p0
    B_exact = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 0.0], [0.0, 1.0]])
    chain = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])
    scale = max(1.0, float(np.abs(A_0).max()))
    if (np.abs(B_0 - B_exact).max() > 1e-9 or
            np.abs(A_0[[0, 2]] - chain).max() > 1e-9 * scale):
        raise ValueError("ccf_transform did not give the CCF of Eq 7.28")
    B_0 = B_exact
    A_0[[0, 2]] = chain
    w1, w2 = (require_positive("omega", w) for w in omegas)
    z1, z2 = (require_positive("zeta", z) for z in zetas)
    A_r = np.array([[0.0, 1.0, 0.0, 0.0],
                    [-w1**2, -2 * z1 * w1, 0.0, 0.0],
                    [0.0, 0.0, 0.0, 1.0],
                    [0.0, 0.0, -w2**2, -2 * z2 * w2]])
    B_r = B_0 @ np.diag([w1**2, w2**2])
    design = Design.from_reference(A_0, B_0, A_r, B_r, Q)
    D_0 = np.array([[0.0, 1.0], [0.0, 0.0], [1.0, 0.0], [0.0, 0.0]])
    return LateralCCFDesign(T=T, T_inv=T_inv, A_0=A_0, B_0=B_0, D_0=D_0, design=design)


class MappedBasis(Basis):
    """phi(M x): a basis of the physical states x_p = M x evaluated on CCF states x
    (M = T^-1), so that kernels can be placed where the aircraft flies."""

    def __init__(self, inner: Basis, M: np.ndarray) -> None:
        self.inner = inner
        self.M = np.atleast_2d(require_finite("basis map M", M))
        self.size = inner.size
        self.names = list(inner.names)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return self.inner(self.M @ np.asarray(x, dtype=float))


def decoupled_governors(A_r: np.ndarray, B_r: np.ndarray, D: np.ndarray,
                        gammas: tuple[float, float], Gamma_f: float, k_lambda: float,
                        dt: float) -> BlockGovernor:
    """Split (A_r, B_r, D) of Eq 7.29 into decoupled 2-state chains (Eq 7.30), one
    ``SecondOrderGovernor`` each with the same gains, composed as a ``BlockGovernor``
    (its ``blocks`` say which states, z entry and unmatched channel each chain has).

    Requires A_r block diagonal with 2x2 blocks, B_r (n x m, n = 2 m) with command j entering
    only block j, and every D column nonzero only in the first state of one block (one column
    per block); raises ValueError naming what breaks the form.
    """
    A_r = np.atleast_2d(require_finite("A_r", A_r))
    B_r = np.atleast_2d(require_finite("B_r", B_r))
    D = np.atleast_2d(require_finite("D", D))
    n = A_r.shape[0]
    m = B_r.shape[1]
    if A_r.shape != (n, n) or n != 2 * m or B_r.shape[0] != n:
        raise ValueError(f"decoupled governors need A_r n x n and B_r n x m with n = 2 m, got "
                         f"A_r {A_r.shape}, B_r {B_r.shape}")
    if D.shape != (n, m):
        raise ValueError(f"D must be {n} x {m} (one unmatched channel per chain), got {D.shape}")
    scale = max(1.0, float(np.abs(A_r).max()))
    blocks = []
    for j in range(m):
        rows = slice(2 * j, 2 * j + 2)
        off = A_r[rows].copy()
        off[:, rows] = 0.0
        if np.abs(off).max() > _TOL * scale:
            raise ValueError(f"A_r is not block diagonal (Eq 7.29): block {j} couples to others")
        others = np.delete(np.arange(m), j)
        if others.size and np.abs(B_r[rows][:, others]).max() > _TOL * max(1.0, np.abs(B_r).max()):
            raise ValueError(f"B_r is not block diagonal (Eq 7.29): block {j} sees other commands")
        cols = [c for c in range(m) if np.abs(D[rows, c]).max() > _TOL]
        if len(cols) != 1:
            raise ValueError(f"block {j} must be driven by exactly one D column, got {cols}")
        blocks.append(GovernorBlock((2 * j, 2 * j + 1), j, cols[0]))
    if sorted(b.channel for b in blocks) != list(range(m)):
        raise ValueError("every unmatched channel must drive exactly one chain")
    return BlockGovernor(A_r, B_r, D, blocks, [gammas] * m, Gamma_f, k_lambda, dt)


@dataclass(frozen=True)
class GainsCh7:
    """Tunables of Eq 7.13, 7.18, 7.21 (names of 7.4.1) and the projection bounds.

    gamma_lambda=None means gamma_1 (Eq 7.21 as printed). Gamma_m, Gamma_u, Gamma_Lambda are
    positive scalars (7.4.1 gives scalars). ``governor_gammas``: (Gamma_0, Gamma_1) of 5.5.1,
    ``Gamma_f``: the governors' cascade gain of Eq 5.17 (7.4.1: 5, 15 and 10).
    """

    Gamma_m: float
    Gamma_u: float
    Gamma_Lambda: float
    gamma_1: float
    mu_1: float
    omega_f: float
    k_lambda: float
    W_m_bound: ProjectionBound
    W_u_bound: ProjectionBound
    Lambda_bound: ProjectionBound
    gamma_lambda: float | None = None
    governor_gammas: tuple[float, float] = (5.0, 15.0)
    Gamma_f: float = 10.0

    def __post_init__(self) -> None:
        for name in ("Gamma_m", "Gamma_u", "Gamma_Lambda", "gamma_1", "mu_1", "omega_f",
                     "k_lambda"):
            require_positive(name, getattr(self, name))
        require_positive("Gamma_f", self.Gamma_f)
        if self.gamma_lambda is not None:
            require_positive("gamma_lambda", self.gamma_lambda)
        for name in ("W_m_bound", "W_u_bound", "Lambda_bound"):
            if not isinstance(getattr(self, name), ProjectionBound):
                raise TypeError(f"{name} must be a ProjectionBound(theta_max, epsilon)")
        if self.Lambda_bound.outer_radius >= 1.0:
            raise ValueError("Lambda_bound must keep Lambda_hat positive: its outer radius "
                             f"around I must be < 1, got {self.Lambda_bound.outer_radius}")

    @property
    def gamma_L(self) -> float:
        return self.gamma_1 if self.gamma_lambda is None else self.gamma_lambda


@dataclass(frozen=True, eq=False)
class LateralCGMRACInternals(Internals):
    """Chapter 7's, in CCF coordinates: W_m_hat, W_u_hat, Lambda_hat (Eq 7.21); x_r (7.7),
    x_m (7.13), e = x_m - x, e_m = x_r - x_m; z (Eq 7.30); u_n, u_ad (7.5, 7.6); Delta_m_hat =
    W_m_hat^T phi_m, Delta_u_hat = W_u_hat^T phi_u; Delta_uf (7.19) and its estimate; Y (7.17),
    Y_hat, e_Y (7.22); Delta_mf_hat = W_m_hat^T phi_m,f."""

    W_m_hat: np.ndarray
    W_u_hat: np.ndarray
    Lambda_hat: np.ndarray
    x_r: np.ndarray
    x_m: np.ndarray
    e: np.ndarray
    e_m: np.ndarray
    z: np.ndarray
    u_n: np.ndarray
    u_ad: np.ndarray
    Delta_m_hat: np.ndarray
    Delta_u_hat: np.ndarray
    Delta_uf: np.ndarray
    Delta_uf_hat: np.ndarray
    Y: np.ndarray
    Y_hat: np.ndarray
    e_Y: np.ndarray
    Delta_mf_hat: np.ndarray


class LateralCGMRAC(GovernedReferenceLaw):
    """Chapter 7's CG-MRAC (Theorem 7.1 with the governors of 7.3.1), on CCF states.

    ``design``: Design(A_0, B_0, K_x, K_r, Q) in CCF coordinates (E_r = 0).
    ``D``: D_0 with B_0^T D_0 = 0, n x (n - m). ``delta_basis``: phi_delta (known structure of
    delta, Assumption 7.1); ``theta_basis``: phi_theta (RBF); ``unmatched_basis``: phi_u (RBF).
    ``max_weight_step``: each column's change per step of W_m_hat, W_u_hat (and each entry of
    Lambda_hat's) bounded (``step_bound``; None: no bound).
    """

    name = "cg_mrac_lateral"

    def __init__(self, design: Design, D: np.ndarray, delta_basis: Basis, theta_basis: Basis,
                 unmatched_basis: Basis, gains: GainsCh7, dt: float, *,
                 max_weight_step: float | None = None) -> None:
        super().__init__(design.n, design.m, design.q, dt)
        if np.any(design.E_r != 0.0):
            raise ValueError("chapter 7 needs B_r = B_0 K_r (Eq 7.7): the design's E_r must be 0")
        n, m = design.n, design.m
        D = np.atleast_2d(require_finite("D", D))
        if D.shape != (n, n - m):
            raise ValueError(f"D must be {n} x {n - m}, got {D.shape}")
        if np.abs(design.B.T @ D).max() > 1e-9 * max(1.0, float(np.abs(design.B).max())):
            raise ValueError("D must satisfy B_0^T D_0 = 0 (7.2)")
        self.design, self.D, self.gains = design, D, gains
        self.max_weight_step = check_max_step(max_weight_step)
        self.delta_basis, self.theta_basis = delta_basis, theta_basis
        self.unmatched_basis = unmatched_basis
        self.B_pinv = design.B_pinv
        self.D_pinv = left_pinv(D)
        self.PB = design.P @ design.B
        self.PD = design.P @ D
        self._init_references(design, D, decoupled_governors(
            design.A_r, design.B_r, D, gains.governor_gammas, gains.Gamma_f, gains.k_lambda,
            dt),
            gains.k_lambda, dt)
        self.s_delta, self.s_theta = delta_basis.size, theta_basis.size
        s_m = self.s_delta + m + self.s_theta
        s_u = unmatched_basis.size
        w = gains.omega_f
        self.f_x = FirstOrderLowPass(w, dt, "foh")
        self.f_phi_x = FirstOrderLowPass(w, dt, "foh")  # [phi_delta; phi_theta] of x
        self.f_phi_u = FirstOrderLowPass(w, dt, "foh")
        self.f_u_n = FirstOrderLowPass(w, dt, "zoh")
        self.f_u_ad = FirstOrderLowPass(w, dt, "zoh")
        self.W_m = np.zeros((s_m, m))
        self.W_u = np.zeros((s_u, n - m))
        self.Lambda_hat = np.ones(m)
        self._phi_x = np.zeros(self.s_delta + self.s_theta)
        self._phi_u = np.zeros(s_u)
        self._u_n = np.zeros(m)
        self._u_ad = np.zeros(m)
        self._delta_u_hat = np.zeros(n - m)
        self._Y = np.zeros(m)
        self._e_Y = np.zeros(m)
        self._delta_uf = np.zeros(n - m)

    def retune(self, other: LateralCGMRAC) -> None:
        """Take ``other``'s gains and all they shape (reference models of Eq 7.29 and 7.13,
        P, the governors, the filters' cut-off), keeping every state."""
        self.design, self.gains, self.PB, self.PD = other.design, other.gains, other.PB, \
            other.PD
        self.reference.take_matrices(other.reference)
        for name in ("Ad", "Bd", "G0", "G1"):
            setattr(self.auxiliary, name, getattr(other.auxiliary, name))
        for mine, theirs in zip(self.governor.governors, other.governor.governors,
                                strict=True):
            mine.coeffs, mine.gammas = theirs.coeffs, theirs.gammas
            mine.Gamma_f, mine.k_lambda = theirs.Gamma_f, theirs.k_lambda
            for a, b in zip(mine.cascade.stages, theirs.cascade.stages, strict=True):
                a.take_coefficients(b)
        self.governor.k_lambda = other.governor.k_lambda
        self.governor._A_r, self.governor._B_r = other.governor._A_r, other.governor._B_r
        for name in ("f_x", "f_phi_x", "f_phi_u", "f_u_n", "f_u_ad"):
            getattr(self, name).take_coefficients(getattr(other, name))

    # --- signals -----------------------------------------------------------------------------

    def _phi_m(self, phi_x: np.ndarray, u_n: np.ndarray) -> np.ndarray:
        """phi_m = [phi_delta; u_n; phi_theta] (Assumption 7.1)."""
        return np.concatenate([phi_x[:self.s_delta], u_n, phi_x[self.s_delta:]])

    def _phi_m_f(self) -> np.ndarray:
        return self._phi_m(self.f_phi_x.value, self.f_u_n.value)

    def _sample(self, x: np.ndarray) -> None:
        self._phi_x = np.concatenate([self.delta_basis(x), self.theta_basis(x)])
        self._phi_u = self.unmatched_basis(x)
        self._delta_u_hat = self.W_u.T @ self._phi_u

    def _filtered_errors(self) -> None:
        """Y, Delta_u,f (7.17 with u_n,f), e_Y (7.22)."""
        resid = self.f_x.rate - self.design.A @ self.f_x.value
        self._Y = self.B_pinv @ resid - self.f_u_n.value
        self._delta_uf = self.D_pinv @ resid
        self._e_Y = self._Y - self.Lambda_hat * (self.f_u_ad.value
                                                 + self.W_m.T @ self._phi_m_f())

    # --- Law interface -----------------------------------------------------------------------

    def _initialize(self, x, r, u0) -> None:
        self._sample(x)
        self.f_x.reset(x)
        self.f_phi_x.reset(self._phi_x)
        self.f_phi_u.reset(self._phi_u)
        self.f_u_n.reset(u0)
        self.f_u_ad.reset(np.zeros(self.m))
        self._filtered_errors()
        self._reset_references(x, r)

    def _advance(self, x, r, u_applied) -> None:
        self._update_weights()
        self.f_x.update(x)
        self.f_u_ad.update(self._u_ad)
        self.f_u_n.update(u_applied - self._u_ad)
        self._sample(x)
        self.f_phi_x.update(self._phi_x)
        self.f_phi_u.update(self._phi_u)
        self._filtered_errors()
        self._advance_references(x, r)

    def _update_weights(self) -> None:
        """Eq 7.21 over the last interval (decisions in the module docstring)."""
        g, dt = self.gains, self.dt
        phi_m = self._phi_m(self._phi_x, self._u_n)
        phi_mf = self._phi_m_f()
        u_adf = self.f_u_ad.value
        lam = self.Lambda_hat.copy()
        # W_m: e_Y = Y - lam (u_ad,f + W^T phi_m,f), linear part implicit
        rhs = self.W_m + dt * g.Gamma_m * (-np.outer(phi_m, self._e @ self.PB)
                                           + g.gamma_1 * np.outer(phi_mf, self._Y - lam * u_adf))
        W_m_new = rank_one_solve(g.Gamma_m, phi_mf, dt * g.gamma_1 * lam, rhs)
        # Lambda (diagonal), explicit, projected onto a ball around I
        reg = u_adf + self.W_m.T @ phi_mf
        lam_rate = g.gamma_L * g.Gamma_Lambda * self._e_Y * reg
        bound = self.max_weight_step
        self.Lambda_hat = bounded_step(
            lam, 1.0 + projected_step(lam - 1.0, lam_rate, dt, g.Lambda_bound), bound)
        self.W_m = bounded_step(
            self.W_m, projected_step(self.W_m, (W_m_new - self.W_m) / dt, dt, g.W_m_bound), bound)
        # W_u: Delta~_u,f = Delta_u,f - W_u^T phi_u,f, linear part implicit
        phi_uf = self.f_phi_u.value
        rhs_u = self.W_u + dt * g.Gamma_u * (-np.outer(self._phi_u, self._e @ self.PD)
                                             + g.mu_1 * np.outer(phi_uf, self._delta_uf))
        W_u_new = rank_one_solve(g.Gamma_u, phi_uf, dt * g.mu_1, rhs_u)
        self.W_u = bounded_step(
            self.W_u, projected_step(self.W_u, (W_u_new - self.W_u) / dt, dt, g.W_u_bound), bound)

    def _control(self, x, r) -> np.ndarray:
        u_n = self.design.nominal(x, r + self._governor_command())
        self._u_n = u_n
        self._u_ad = -self.W_m.T @ self._phi_m(self._phi_x, u_n)
        return u_n + self._u_ad

    def internals(self) -> LateralCGMRACInternals:
        phi_mf = self._phi_m_f()
        return LateralCGMRACInternals(
            W_m_hat=self.W_m.copy(), W_u_hat=self.W_u.copy(), Lambda_hat=self.Lambda_hat.copy(),
            x_r=self.reference.x_r.copy(), x_m=self.auxiliary.x_m.copy(), e=self._e.copy(),
            e_m=self._e_m.copy(), z=self.z.copy(), u_n=self._u_n.copy(), u_ad=self._u_ad.copy(),
            Delta_m_hat=self.W_m.T @ self._phi_m(self._phi_x, self._u_n),
            Delta_u_hat=self._delta_u_hat.copy(), Delta_uf=self._delta_uf.copy(),
            Delta_uf_hat=self.W_u.T @ self.f_phi_u.value, Y=self._Y.copy(),
            Y_hat=self._Y - self._e_Y, e_Y=self._e_Y.copy(), Delta_mf_hat=self.W_m.T @ phi_mf)
