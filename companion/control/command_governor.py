"""Command governors of CG-MRAC (5.5): backstepping on the auxiliary tracking error e_m.

With e_m = x_r - x_m, e = x_m - x and Delta_u_hat = W_u_hat^T psi(x), Eq 5.8 reads

    e_m' = A_r e_m - B_r z - D Delta_u_hat + k_lambda e,

and with (A_r, B_r, D) in controllable canonical form (CCF)

    A_r = [0 1 0..; ..; -a_1 -a_2 .. -a_n],  B_r = [0 .. 0 b_r]^T,  D = [d_1 .. d_{n-1} 0]^T

the governor z bounds e_m by making zeta = [e_m1, E_1, .., E_{n-1}] obey a triangular system
driven by bounded perturbations q~. Delta_u_hat enters z only through the cascade of Eq 5.17
(``CascadedLowPass``, p = n - 1 levels, gain Gamma_f), never directly.

Decisions on the printed text (5.5.1, 5.5.2):

- q~_1 is defined twice with different signs and scalings: 5.5.1 writes
  q~_1 = Delta_u_hat - Delta_uf,1 - (k_lambda / d_1) e_1 with e_m1' = .. - d_1 q~_1, 5.5.2 writes
  q~_1 = -d_1 (Delta_u_hat - Delta_uf,1) + k_lambda e_1 with e_m1' = .. + q~_1. They are the same
  signal up to the factor -d_1. Both orders here use the 5.5.2 form, which needs no division by
  d_1 (5.6.2 has d_2 = 0, against the text's d_i != 0; only b_r != 0 is required here).
- The compact forms print the perturbation as [d_1; 0] q~_1 (after 5.19) and
  [d_1 q~_1; d_2 q~_2; 0] (after 5.21). Derived from the open forms, the perturbation is
  [q~_1; 0] and [q~_1; q~_2; 0] with the 5.5.2 q~: the printed factors d_i are defects (for 5.5.1
  the printed sign is also wrong). The z-dependent rows are as printed: E_1' = -Gamma_1 E_1
  (second order), E_2' = -Gamma_2 E_2 (third order).
- With that reading, the printed z of Eq 5.19 and of 5.5.2 are exactly the z that produce
  those dynamics (derived by hand; checked numerically in
  tests/control/test_command_governor.py): 5.19's -d_1 Gamma_0 q~_1 (5.5.1 form) equals
  +Gamma_0 q~_1 (5.5.2 form).

Chapter 7.3 (Eq 7.30) uses two decoupled second-order governors on index blocks of a 4-state
CCF model: every governor here works on one scalar channel (one z entry, one Delta_u_hat
entry, ``n`` consecutive states), and ``BlockGovernor`` composes them on index blocks of a
block-diagonal CCF reference model (checked: no coupling in A_r, each block reached by one
column of B_r and one of D). All governors share one interface with CGMRAC: ``n``,
``k_lambda``, ``dt``, ``matches(A_r, B_r, D)``, ``reset``/``update`` (the cascade, with the
newest Delta_u_hat), ``command(e_m, e, Delta_u_hat) -> z`` and ``internals()``.

Not covered (a later issue): a chain entered by more than one unmatched channel (e.g. a
3-state chain of a 2-input CCF with D = null_complement(B0), where rows 1 and 2 of the chain
get different channels); the derivation then runs on the row signals (D Delta_u_hat)_i, each
with its own cascade.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import require_hurwitz
from .filters import CascadedLowPass
from .validation import require_finite, require_positive, require_shape

_TOL = 1e-9


@dataclass(frozen=True)
class CCFCoefficients:
    """a_1..a_n (last row of A_r is -a), b_r (last entry of B_r) and d_1..d_{n-1} (D)."""

    a: np.ndarray
    b_r: float
    d: np.ndarray

    @property
    def n(self) -> int:
        return self.a.size


def _column(name: str, M) -> np.ndarray:
    M = require_finite(name, M)
    return M.reshape(-1, 1) if M.ndim == 1 else np.atleast_2d(M)


def ccf_coefficients(A_r, B_r, D, order: int | None = None) -> CCFCoefficients:
    """Read (a_i, b_r, d_i) from a reference model in the CCF of 5.5, or raise ValueError
    naming the entry that breaks the form (A_r: ones on the superdiagonal, zeros elsewhere
    above the last row; B_r: one column, zero but the last entry; D: one column, last entry 0).
    """
    A_r = np.atleast_2d(require_finite("A_r", A_r))
    n = A_r.shape[0]
    if A_r.shape != (n, n):
        raise ValueError(f"A_r must be square, got shape {A_r.shape}")
    if order is not None and n != order:
        raise ValueError(f"this governor is for order {order}, A_r is {n}x{n}")
    if n < 2:
        raise ValueError("a command governor needs at least 2 states (5.5.1)")
    B_r = _column("B_r", B_r)
    D = _column("D", D)
    if B_r.shape != (n, 1):
        raise ValueError(f"B_r must be {n}x1 for a scalar command governor, got {B_r.shape}")
    if D.shape != (n, 1):
        raise ValueError(f"D must be {n}x1 (one unmatched channel), got {D.shape}")
    scale = max(1.0, float(np.abs(A_r).max()))
    for i in range(n - 1):
        for j in range(n):
            want = 1.0 if j == i + 1 else 0.0
            if abs(A_r[i, j] - want) > _TOL * scale:
                raise ValueError(f"A_r is not in controllable canonical form: A_r[{i},{j}] = "
                                 f"{A_r[i, j]:.6g}, expected {want:g}")
    require_hurwitz("A_r", A_r)
    for i in range(n - 1):
        if abs(B_r[i, 0]) > _TOL * max(1.0, float(np.abs(B_r).max())):
            raise ValueError(f"B_r is not in CCF: B_r[{i}] = {B_r[i, 0]:.6g}, expected 0")
    b_r = float(B_r[n - 1, 0])
    if abs(b_r) <= _TOL:
        raise ValueError("B_r's last entry b_r must be nonzero (z is divided by b_r)")
    if abs(D[n - 1, 0]) > _TOL * max(1.0, float(np.abs(D).max())):
        raise ValueError(f"D's last entry must be 0 (D = [d_1 .. d_{n - 1} 0]^T), "
                         f"got {D[n - 1, 0]:.6g}")
    return CCFCoefficients(a=-A_r[n - 1].copy(), b_r=b_r, d=D[: n - 1, 0].copy())


@dataclass(frozen=True)
class GovernorSignals:
    """One evaluation of a governor: z, the backstepping state zeta and the perturbations q~."""

    z: float
    zeta: np.ndarray
    q_tilde: np.ndarray


class _CascadeGovernor:
    """Shared part: the CCF coefficients, the cascade of Eq 5.17 on Delta_u_hat, the gains."""

    order: int = 0

    def __init__(self, coeffs: CCFCoefficients, gammas, Gamma_f: float, k_lambda: float,
                 dt: float) -> None:
        if coeffs.n != self.order:
            raise ValueError(f"{type(self).__name__} needs order-{self.order} coefficients, "
                             f"got order {coeffs.n}")
        self.coeffs = coeffs
        self.gammas = tuple(require_positive(f"Gamma_{i}", g) for i, g in enumerate(gammas))
        if len(self.gammas) != self.order:
            raise ValueError(f"{type(self).__name__} needs {self.order} gains Gamma_0.."
                             f"Gamma_{self.order - 1}, got {len(self.gammas)}")
        self.Gamma_f = require_positive("Gamma_f", Gamma_f)
        self.k_lambda = require_positive("k_lambda", k_lambda)
        self.dt = require_positive("dt", dt)
        self.cascade = CascadedLowPass(self.order - 1, self.Gamma_f, dt)
        self.cascade.reset(np.zeros(1))
        self.last = GovernorSignals(0.0, np.zeros(self.order), np.zeros(self.order - 1))

    @classmethod
    def from_reference(cls, A_r, B_r, D, gammas, Gamma_f: float, k_lambda: float,
                       dt: float):
        """Build from the reference model (A_r, B_r) and D, checking the CCF of 5.5."""
        return cls(ccf_coefficients(A_r, B_r, D, cls.order), gammas, Gamma_f, k_lambda, dt)

    @property
    def n(self) -> int:
        return self.order

    def matches(self, A_r, B_r, D) -> bool:
        """True if (A_r, B_r, D) have this governor's CCF coefficients."""
        c = ccf_coefficients(A_r, B_r, D, self.order)
        return bool(np.allclose(c.a, self.coeffs.a) and np.isclose(c.b_r, self.coeffs.b_r)
                    and np.allclose(c.d, self.coeffs.d))

    def reset(self, delta_u_hat) -> None:
        """Eq 5.17 initial state: stage 1 at Delta_u_hat(t0), the others at 0."""
        self.cascade.reset(np.atleast_1d(require_finite("Delta_u_hat", delta_u_hat)))

    def update(self, delta_u_hat) -> None:
        """Advance the cascade one sample with the newest Delta_u_hat."""
        self.cascade.update(np.atleast_1d(require_finite("Delta_u_hat", delta_u_hat)))

    def command(self, e_m, e, delta_u_hat) -> np.ndarray:
        """z (shape (1,)) from the current cascade, e_m = x_r - x_m, e = x_m - x."""
        e_m = require_shape("e_m", require_finite("e_m", e_m), (self.order,))
        e = require_shape("e", require_finite("e", e), (self.order,))
        du = float(np.asarray(require_finite("Delta_u_hat", delta_u_hat)).reshape(()))
        values = [float(v[0]) for v in self.cascade.values]
        rates = [float(v[0]) for v in self.cascade.rates]
        self.last = self.signals(e_m, e, du, values, rates)
        return np.array([self.last.z])

    def signals(self, e_m, e, delta_u_hat: float, values, rates) -> GovernorSignals:
        """z, zeta and q~ from explicit cascade values Delta_uf,i and rates Delta_uf,i'."""
        raise NotImplementedError

    def triangular(self) -> np.ndarray:
        """The matrix of the closed-loop zeta dynamics (compact forms of 5.19 / 5.21)."""
        T = -np.diag(self.gammas)
        T += np.diag(np.ones(self.order - 1), 1)
        return T

    def internals(self) -> dict[str, float | np.ndarray]:
        return {"z": self.last.z, "zeta": self.last.zeta.copy(),
                "q_tilde": self.last.q_tilde.copy(),
                "Delta_uf": np.array([float(v[0]) for v in self.cascade.values])}


class SecondOrderGovernor(_CascadeGovernor):
    """Eq 5.18-5.19 (n = 2, one cascade level).

    E_1 = e_m2 - d_1 Delta_uf,1 + Gamma_0 e_m1, q~_1 = -d_1 (Delta_u_hat - Delta_uf,1) + k_l e_1,
    z = b_r^-1 { e_m1 (-a_1 + a_2 G_0 - G_0^2) + E_1 (G_0 + G_1 - a_2) + k_l e_2
                 - d_1 (Delta_uf,1' + a_2 Delta_uf,1) + G_0 q~_1 },
    giving e_m1' = -G_0 e_m1 + E_1 + q~_1, E_1' = -G_1 E_1.
    """

    order = 2

    def signals(self, e_m, e, delta_u_hat: float, values, rates) -> GovernorSignals:
        a1, a2 = self.coeffs.a
        d1 = self.coeffs.d[0]
        G0, G1 = self.gammas
        kl = self.k_lambda
        v1, r1 = values[0], rates[0]
        E1 = e_m[1] - d1 * v1 + G0 * e_m[0]
        q1 = -d1 * (delta_u_hat - v1) + kl * e[0]
        z = (e_m[0] * (-a1 + a2 * G0 - G0**2) + E1 * (G0 + G1 - a2) + kl * e[1]
             - d1 * (r1 + a2 * v1) + G0 * q1) / self.coeffs.b_r
        return GovernorSignals(float(z), np.array([e_m[0], E1]), np.array([q1]))


class ThirdOrderGovernor(_CascadeGovernor):
    """Eq 5.20-5.21 (n = 3, two cascade levels).

    E_1 = e_m2 - d_1 Delta_uf,1 + G_0 e_m1                                      (5.20a)
    E_2 = e_m3 - d_2 Delta_uf,1 - d_1 Delta_uf,2 - G_0^2 e_m1 + (G_0 + G_1) E_1      (5.20b)
    q~_1 = -d_1 (Delta_u_hat - Delta_uf,1) + k_l e_1
    q~_2 = k_l e_2 + G_0 q~_1 - d_2 (Delta_u_hat - Delta_uf,1) - d_1 (Delta_uf,1' - Delta_uf,2)
    z as printed before 5.20, giving e_m1' = -G_0 e_m1 + E_1 + q~_1,
    E_1' = -G_1 E_1 + E_2 + q~_2, E_2' = -G_2 E_2 (5.21, open form).
    """

    order = 3

    def signals(self, e_m, e, delta_u_hat: float, values, rates) -> GovernorSignals:
        a1, a2, a3 = self.coeffs.a
        d1, d2 = self.coeffs.d
        G0, G1, G2 = self.gammas
        kl = self.k_lambda
        v1, v2 = values[0], values[1]
        r1, r2 = rates[0], rates[1]
        E1 = e_m[1] - d1 * v1 + G0 * e_m[0]
        E2 = e_m[2] - d2 * v1 - d1 * v2 - G0**2 * e_m[0] + (G0 + G1) * E1
        q1 = -d1 * (delta_u_hat - v1) + kl * e[0]
        q2 = kl * e[1] + G0 * q1 - d2 * (delta_u_hat - v1) - d1 * (r1 - v2)
        z = (e_m[0] * (-a1 + a2 * G0 - a3 * G0**2 + G0**3) + kl * e[2]
             + E1 * (-a2 + a3 * (G0 + G1) - G0**2 - G1 * (G0 + G1))
             + E2 * (-a3 + G0 + G1 + G2)
             + d1 * (-a2 * v1 - a3 * v2 - r2) + d2 * (-a3 * v1 - r1)
             - G0**2 * q1 + (G0 + G1) * q2) / self.coeffs.b_r
        return GovernorSignals(float(z), np.array([e_m[0], E1, E2]), np.array([q1, q2]))


@dataclass(frozen=True)
class GovernorBlock:
    """Where one scalar governor sits in a larger model: its consecutive ``states`` (a CCF
    chain of A_r), the entry of z it drives (column ``command`` of B_r) and the entry of
    Delta_u_hat that enters it (column ``channel`` of D)."""

    states: tuple[int, ...]
    command: int
    channel: int


class BlockGovernor:
    """Decoupled scalar governors on index blocks of A_r (the structure of Eq 7.30).

    For a reference model that is block diagonal with each block a CCF chain (Eq 7.29), B_r
    with one command per block and D with one unmatched channel per block, e_m splits into
    independent chains and each gets its own governor of 5.5. Checked on construction:
    the blocks partition the states, A_r has no coupling between blocks, and B_r and D enter
    each block only through its own command and channel.
    """

    def __init__(self, A_r, B_r, D, blocks, gammas, Gamma_f: float, k_lambda: float,
                 dt: float) -> None:
        A_r = np.atleast_2d(require_finite("A_r", A_r))
        B_r, D = _column("B_r", B_r), _column("D", D)
        n = A_r.shape[0]
        if A_r.shape != (n, n) or B_r.shape[0] != n or D.shape[0] != n:
            raise ValueError(f"A_r {A_r.shape}, B_r {B_r.shape}, D {D.shape} do not fit")
        self.blocks = [b if isinstance(b, GovernorBlock) else GovernorBlock(*b) for b in blocks]
        if len(gammas) != len(self.blocks):
            raise ValueError(f"{len(self.blocks)} blocks but {len(gammas)} gain sets")
        covered = sorted(i for b in self.blocks for i in b.states)
        if covered != list(range(n)):
            raise ValueError(f"governor blocks must partition the {n} states, got {covered}")
        if sorted(b.command for b in self.blocks) != list(range(B_r.shape[1])):
            raise ValueError(f"each of the {B_r.shape[1]} commands needs exactly one block")
        self.governors = []
        for block, g in zip(self.blocks, gammas, strict=True):
            idx = np.array(block.states)
            if np.any(np.diff(idx) != 1):
                raise ValueError(f"block states must be consecutive, got {block.states}")
            rest = np.setdiff1d(np.arange(n), idx)
            if rest.size and np.abs(A_r[np.ix_(idx, rest)]).max() > _TOL:
                raise ValueError(f"A_r couples block {block.states} to other states")
            for name, M, col in (("B_r", B_r, block.command), ("D", D, block.channel)):
                if not 0 <= col < M.shape[1]:
                    raise ValueError(f"block {block.states}: {name} has no column {col}")
                others = np.delete(M[idx], col, axis=1)
                if others.size and np.abs(others).max() > _TOL:
                    raise ValueError(f"{name} enters block {block.states} through more than "
                                     f"column {col}")
            self.governors.append(governor_for(A_r[np.ix_(idx, idx)], B_r[idx, block.command],
                                               D[idx, block.channel], g, Gamma_f, k_lambda, dt))
        self.n, self.q, self.mu = n, B_r.shape[1], D.shape[1]
        self.k_lambda, self.dt = float(k_lambda), float(dt)
        self._A_r, self._B_r, self._D = A_r.copy(), B_r.copy(), D.copy()

    def matches(self, A_r, B_r, D) -> bool:
        return bool(np.allclose(A_r, self._A_r) and np.allclose(_column("B_r", B_r), self._B_r)
                    and np.allclose(_column("D", D), self._D))

    def reset(self, delta_u_hat) -> None:
        du = np.atleast_1d(require_finite("Delta_u_hat", delta_u_hat))
        for block, gov in zip(self.blocks, self.governors, strict=True):
            gov.reset(du[block.channel])

    def update(self, delta_u_hat) -> None:
        du = np.atleast_1d(require_finite("Delta_u_hat", delta_u_hat))
        for block, gov in zip(self.blocks, self.governors, strict=True):
            gov.update(du[block.channel])

    def command(self, e_m, e, delta_u_hat) -> np.ndarray:
        e_m = require_shape("e_m", require_finite("e_m", e_m), (self.n,))
        e = require_shape("e", require_finite("e", e), (self.n,))
        du = require_shape("Delta_u_hat", require_finite("Delta_u_hat", delta_u_hat),
                           (self.mu,))
        z = np.zeros(self.q)
        for block, gov in zip(self.blocks, self.governors, strict=True):
            idx = list(block.states)
            z[block.command] = gov.command(e_m[idx], e[idx], du[block.channel])[0]
        return z

    def internals(self) -> dict[str, float | np.ndarray]:
        parts = [g.internals() for g in self.governors]
        return {"z": np.array([p["z"] for p in parts]),
                "zeta": np.concatenate([p["zeta"] for p in parts]),
                "q_tilde": np.concatenate([p["q_tilde"] for p in parts]),
                "Delta_uf": np.concatenate([p["Delta_uf"] for p in parts])}


CommandGovernor = SecondOrderGovernor | ThirdOrderGovernor | BlockGovernor


def governor_for(A_r, B_r, D, gammas, Gamma_f: float, k_lambda: float,
                 dt: float) -> SecondOrderGovernor | ThirdOrderGovernor:
    """The governor matching the order of A_r (2 or 3), checked against the CCF of 5.5."""
    n = np.atleast_2d(A_r).shape[0]
    kinds = {2: SecondOrderGovernor, 3: ThirdOrderGovernor}
    if n not in kinds:
        raise ValueError(f"command governors exist for 2 and 3 states (5.5), A_r has {n}")
    return kinds[n].from_reference(A_r, B_r, D, gammas, Gamma_f, k_lambda, dt)
