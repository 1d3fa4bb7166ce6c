"""CMRAC with unknown control effectiveness (Eq 2.17-2.19, Lavretsky's bilinear predictor), and
the pieces chapter 4 shares with it: the aggregated regressor of Eq 4.4, the measurable
``Y`` of Eq 4.9, the positive box for Lambda_hat, the implicit W_hat and Lambda_hat steps.

Plant ``x' = A x + B Lambda [u + w^T phi_w(x)] (+ E_r r)`` with Lambda diagonal positive.

Decision (the form of the control): Eq 2.18, ``e' = A_r e - B Lambda W~^T phi``, is exact
only for the aggregated form of Eq 4.3-4.6, ``u = -W_hat^T phi`` with
``phi = [x; r; phi_w(x)]`` and ideal ``W^T = [Lambda^-1 K_x, -Lambda^-1 K_r, w^T]``: with
``u = u_n - W_hat^T phi_w`` a Lambda != I leaves a ``B (Lambda - I) u_n`` term that no
weight can cancel. Both laws of this module and ``ir_cmrac`` therefore use the aggregated
regressor, starting from the nominal law (W_hat0 = [K_x^T; -K_r^T; 0], Lambda_hat0 = I),
which is also how 4.3 compares them. With ``gamma_c = 0`` Eq 2.19 is Eq 2.10 on that
regressor: the Std-MRAC of 4.3.1.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .bases import Basis
from .design import Design
from .filters import FilterBank
from .gains import RangedGains, gain
from .law import Internals, Law, ReferenceModel
from .learning_rate import gain_matrix, rank_one_solve
from .validation import NonFiniteError, require_finite, require_positive


def diagonal_gain(name: str, G, m: int) -> np.ndarray:
    """A diagonal positive gain (Gamma_Lambda) as its m diagonal entries.

    Lambda_hat is kept diagonal (Eq 2.17: Lambda is diagonal), so its learning rate must be
    diagonal for the diagonal part of Eq 2.19 to remain a descent direction."""
    arr = np.asarray(G, dtype=float)
    if arr.ndim == 0:
        arr = np.full(m, float(arr))
    elif arr.ndim == 2:
        if arr.shape != (m, m) or np.any(arr - np.diag(np.diag(arr))):
            raise ValueError(f"{name} must be a diagonal {m} x {m} matrix, got {arr.shape}")
        arr = np.diag(arr).copy()
    if arr.shape != (m,) or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError(f"{name} must be positive (scalar, {m} entries or diagonal), got {G}")
    return arr


@dataclass(frozen=True)
class LambdaBox:
    """Bounds ``lower <= Lambda_hat_ii <= upper`` keeping Lambda_hat positive definite.

    Decision: Lambda_hat is kept positive by projection onto this box (for a diagonal
    learning rate the box projection keeps the Lyapunov argument of Remark 2.7 / Theorem 4.2:
    the true Lambda lies inside, so clipping only removes a component that points away from
    it). Discretely: the implicit step, then clipping to the box.
    """

    lower: float
    upper: float

    def __post_init__(self) -> None:
        for name, v in (("lower", self.lower), ("upper", self.upper)):
            if not np.isfinite(v) or v <= 0:
                raise ValueError(f"Lambda_hat {name} bound must be positive and finite, got {v}")
        if self.upper <= self.lower:
            raise ValueError(f"Lambda_hat bounds need lower < upper, got "
                             f"{self.lower} >= {self.upper}")

    def clip(self, lam: np.ndarray) -> np.ndarray:
        return np.clip(lam, self.lower, self.upper)


def lambda_box(bounds: LambdaBox | Sequence[float]) -> LambdaBox:
    return bounds if isinstance(bounds, LambdaBox) else LambdaBox(*map(float, bounds))


class AggregatedRegressor:
    """phi(x, r) = [x; r; phi_w(x)] of Eq 4.4 (size n + q + s)."""

    def __init__(self, design: Design, basis: Basis) -> None:
        self.n, self.q, self.basis = design.n, design.q, basis
        self.size = design.n + design.q + basis.size
        self.names = ([f"x{i}" for i in range(design.n)] + [f"r{i}" for i in range(design.q)]
                      + list(basis.names))

    def __call__(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        return np.concatenate([x, r, self.basis(x)])

    def nominal_weights(self, design: Design) -> np.ndarray:
        """W0 = [K_x^T; -K_r^T; 0]: u = -W0^T phi is the nominal law u_n (Eq 2.4)."""
        return np.vstack([design.K_x.T, -design.K_r.T, np.zeros((self.basis.size, design.m))])


def ideal_weights(design: Design, Lambda, w) -> np.ndarray:
    """The ideal aggregated W of Eq 4.4, [Lambda^-1 K_x, -Lambda^-1 K_r, w^T]^T, for
    evaluating a run against the truth (Lambda: diagonal entries or matrix; w: s x m)."""
    lam = np.atleast_1d(np.asarray(Lambda, dtype=float))
    lam = np.diag(lam) if lam.ndim == 2 else lam
    w = np.asarray(w, dtype=float).reshape(-1, design.m)
    Li = np.diag(1.0 / lam)
    return np.vstack([(Li @ design.K_x).T, (-Li @ design.K_r).T, w])


class FilteredSignals:
    """The filters of Eq 2.12 on x, u, r, phi_w, and the filtered aggregated regressors
    phi_f = [x_f; r_f; phi_wf], Phi_f = [u_f; phi_f] (Eq 4.10), Phi_f' and Y (Eq 4.9).

    Decision (initial filter states): with Eq 2.12's x_f(t0) = x(t0), u_f(t0) = u(t0), ...
    the filtered plant (Eq 4.8) is off by exactly ``-x'(t0) exp(-omega_f (t - t0))`` unless
    the plant is at rest at t0; that error is integrated into M and never forgotten
    (INDEX.md; measured on the roll of 4.3.1 from p0 = 0 with the wind moment acting: a
    1.2 % bias in Lambda_hat and every Theta_hat entry that did not shrink between 60 and
    100 s). The laws therefore use the zero-state filter responses (the filters start at
    zero, their inputs at the measured values): then
    ``x_f' - omega_f x(t0) exp(-omega_f (t - t0)) = A x_f + B Lambda [u_f + Delta_f]
    (+ E_r r_f)`` holds exactly from t0 for any initial state, and so does
    ``Y = B^+ [x_f' - omega_f x0 e^{-omega_f t} - A_r x_f - B_r r_f] = Theta^T Phi_f``.

    Eq 4.9 prints ``B^+ [x_f' - A_r x_f] - K_r r_f``, which is this when B^+ B_r = K_r; with a
    command entering the plant directly (E_r, 4.3.2) only the B_r form is Y
    (B_r = B K_r + E_r). x_f' = omega_f (x - x_f) comes from the filter.
    """

    def __init__(self, design: Design, regressor: AggregatedRegressor, omega_f: float,
                 dt: float) -> None:
        self.design = design
        self.regressor = regressor
        self.omega_f = require_positive("omega_f", omega_f)
        self.bank = FilterBank(self.omega_f, dt)
        self.B_pinv = design.B_pinv
        self._a = float(np.exp(-self.omega_f * dt))
        self._x0 = np.zeros(design.n)
        self._decay = 1.0

    def reset(self, x, u0, r) -> None:
        """Start at t0: filter states zero, their inputs at the measured values."""
        b = self.bank
        phi_w = self.regressor.basis(x)
        for filt, v in ((b.x, x), (b.u, u0), (b.r, r), (b.phi, phi_w)):
            v = np.asarray(v, dtype=float)
            filt.reset(np.zeros_like(v), input_value=v)
        self._x0 = np.array(x, dtype=float)
        self._decay = 1.0
        self._snapshot(x, r, phi_w)

    def update(self, x, u_applied, r) -> None:
        """Advance one sample (u_applied: the input the plant received over it)."""
        phi_w = self.regressor.basis(x)
        self.bank.update(x, u_applied, r, phi_w)
        self._decay *= self._a
        self._snapshot(x, r, phi_w)

    def _snapshot(self, x, r, phi_w) -> None:
        b, d = self.bank, self.design
        #: phi(x, r) of Eq 4.4 at the newest sample
        self.phi = np.concatenate([x, r, phi_w])
        self.u_f = b.u.value
        self.phi_f = np.concatenate([b.x.value, b.r.value, b.phi.value])
        self.Phi_f = np.concatenate([self.u_f, self.phi_f])
        self.Phi_f_rate = np.concatenate([b.u.rate, b.x.rate, b.r.rate, b.phi.rate])
        x_f_rate = b.x.rate - self.omega_f * self._decay * self._x0
        self.Y = self.B_pinv @ (x_f_rate - d.A_r @ b.x.value - d.B_r @ b.r.value)


def implicit_direct_W(W_hat: np.ndarray, Gamma_shifted: np.ndarray, Gamma_inv: np.ndarray,
                      forcing: np.ndarray, phi_f: np.ndarray, c: np.ndarray,
                      dt: float) -> np.ndarray:
    """One step of ``Gamma^-1 W' = forcing_j - c_j phi_f phi_f^T W_j - k W_j`` per column j,
    with the terms linear in W implicit: (Gamma^-1 + dt k I + dt c_j phi_f phi_f^T) W+_j =
    Gamma^-1 W_j + dt forcing_j. ``Gamma_shifted`` = (Gamma^-1 + dt k I)^-1 (precomputed);
    the rank-one part is inverted without an inverse (Lemma 3.3, ``rank_one_solve``)."""
    rhs = Gamma_inv @ W_hat + dt * forcing
    return rank_one_solve(Gamma_shifted, phi_f, dt * np.asarray(c, dtype=float),
                          Gamma_shifted @ rhs)


def implicit_lambda(lam: np.ndarray, g: np.ndarray, Y: np.ndarray, v: np.ndarray,
                    pull: float, target: np.ndarray, dt: float) -> np.ndarray:
    """One step of ``Lambda_jj' = g_j [(Y_j - Lambda_jj v_j) v_j - pull (Lambda_jj - target_j)]``
    (the diagonal of Eq 2.19 / 4.21), implicit in Lambda_jj: stable for any |v|."""
    return (lam + dt * g * (Y * v + pull * target)) / (1.0 + dt * g * (v * v + pull))



@dataclass(frozen=True, eq=False)
class LambdaInternals(Internals):
    """The Lambda-adaptive laws' (``LambdaAdaptiveLaw``, its docstring says what each is)."""

    W_hat: np.ndarray
    Lambda_hat: np.ndarray
    e: np.ndarray
    e_Y: np.ndarray
    x_r: np.ndarray
    Y: np.ndarray
    Y_hat: np.ndarray
    Lambda_regressor: np.ndarray
    Delta_f: np.ndarray
    Delta_f_hat: np.ndarray


class LambdaAdaptiveLaw(Law):
    """What CMRAC (Eq 2.19) and IR-CMRAC (chapter 4) share: the aggregated regressor,
    u = -W_hat^T phi (Eq 4.6), the reference model, the filters, W_hat and a diagonal
    positive Lambda_hat, and the bilinear error e_Y = Y - Lambda_hat (u_f + W_hat^T phi_f).

    Order within a sample t_k: reference model and filters advance over [t_{k-1}, t_k) (the
    filters with the input actually applied), then the estimates step with the signals
    measured at t_k (``_update``), then u_k is computed.

    Internals: W_hat, Lambda_hat (its diagonal, m entries), e = x_r - x, e_Y, x_r, Y (Eq 4.9),
    Y_hat = Lambda_hat v, Lambda_regressor v = u_f + W_hat^T phi_f, Delta_f = Lambda_hat^-1 Y
    - u_f (the filtered aggregated uncertainty as measured with Lambda_hat) and its estimate
    Delta_f_hat = W_hat^T phi_f.
    """

    def __init__(self, design: Design, basis: Basis, dt: float, omega_f: float,
                 Gamma_Lambda: float, lambda_bounds: LambdaBox | Sequence[float], Lambda0,
                 W0) -> None:
        super().__init__(design.n, design.m, design.q, dt)
        self.design = design
        self.regressor = AggregatedRegressor(design, basis)
        self.box = lambda_box(lambda_bounds)
        self.Gamma_Lambda = diagonal_gain("Gamma_Lambda", Gamma_Lambda, design.m)
        self.PB = design.P @ design.B
        self.reference = ReferenceModel(design.A_r, design.B_r, dt)
        self.filters = FilteredSignals(design, self.regressor, omega_f, dt)
        self.W_hat = self._initial_W(W0)
        self.Lambda_hat = self._initial_lambda(Lambda0)
        self._r_prev = np.zeros(design.q)
        self._e = np.zeros(design.n)
        self._v = np.zeros(design.m)
        self._e_Y = np.zeros(design.m)

    def _initial_W(self, W0) -> np.ndarray:
        shape = (self.regressor.size, self.m)
        if W0 is None:
            return self.regressor.nominal_weights(self.design)
        W0 = require_finite("W0", W0)
        if W0.size != shape[0] * shape[1]:
            raise ValueError(f"W0 must have shape {shape} (aggregated regressor "
                             f"{self.regressor.names}), got {W0.shape}")
        return W0.reshape(shape).copy()

    def _initial_lambda(self, Lambda0) -> np.ndarray:
        if Lambda0 is None:
            return self.box.clip(np.ones(self.m))
        lam = np.atleast_1d(require_finite("Lambda0", Lambda0))
        lam = np.diag(lam).copy() if lam.ndim == 2 else lam
        if lam.shape != (self.m,):
            raise ValueError(f"Lambda0 must have {self.m} diagonal entries, got {lam.shape}")
        if np.any(lam < self.box.lower) or np.any(lam > self.box.upper):
            raise ValueError(f"Lambda0 {lam} lies outside the bounds "
                             f"[{self.box.lower}, {self.box.upper}]")
        return lam.astype(float)

    def _initialize(self, x, r, u0) -> None:
        self.reference.reset(x)
        self.filters.reset(x, u0, r)
        self._r_prev = r
        self._e = np.zeros(self.n)
        self._read_e_Y()

    def _read_e_Y(self) -> None:
        f = self.filters
        self._v = f.u_f + self.W_hat.T @ f.phi_f
        self._e_Y = f.Y - self.Lambda_hat * self._v

    def _advance(self, x, r, u_applied) -> None:
        self.reference.advance(self._r_prev)
        self._r_prev = r
        self.filters.update(x, u_applied, r)
        self._e = self.reference.x_r - x
        self._read_e_Y()
        self._update()
        if not np.all(np.isfinite(self.W_hat)):
            raise NonFiniteError(f"{self.name}: W_hat diverged at t={self.t:.2f} s")

    def _update(self) -> None:
        raise NotImplementedError

    def _control(self, x, r) -> np.ndarray:
        return -self.W_hat.T @ self.filters.phi

    def internals(self) -> LambdaInternals:
        return LambdaInternals(**self._lambda_internals())

    def _lambda_internals(self) -> dict[str, np.ndarray]:
        f = self.filters
        return dict(W_hat=self.W_hat.copy(), Lambda_hat=self.Lambda_hat.copy(),
                    e=self._e.copy(), e_Y=self._e_Y.copy(), x_r=self.reference.x_r.copy(),
                    Y=f.Y.copy(), Y_hat=self.Lambda_hat * self._v,
                    Lambda_regressor=self._v.copy(), Delta_f=f.Y / self.Lambda_hat - f.u_f,
                    Delta_f_hat=self.W_hat.T @ f.phi_f)


@dataclass(frozen=True)
class CMRACLambdaGains(RangedGains):
    """Eq 2.19; defaults: Table 4.2's CMRAC column (it names gamma_c "gamma_lambda" = 10).
    gamma_c = 0 is standard MRAC on the aggregated regressor (Lambda_hat then frozen)."""

    Gamma: float = gain(1.0, 0.0, 1e4, matrix=True)
    gamma_c: float = gain(10.0, 0.0, 1e3, include_low=True)
    Gamma_Lambda: float = gain(1.0, 0.0, 1e4, matrix=True)
    omega_f: float = gain(1.0, 0.0, 1e3)


class CMRACLambda(LambdaAdaptiveLaw):
    """Eq 2.19 on the aggregated regressor:

    ``W_hat' = -Gamma [phi e^T P B - gamma_c phi_f e_Y^T]``,
    ``Lambda_hat' = Gamma_Lambda gamma_c e_Y (u_f + W_hat^T phi_f)^T``,
    ``e_Y = Y - Lambda_hat (u_f + W_hat^T phi_f)`` (Y of Eq 4.9), ``u = -W_hat^T phi``.

    Defaults: Table 4.2's CMRAC column (it names gamma_c "gamma_lambda" = 10; Gamma =
    Gamma_Lambda = 1; omega_f = 1 rad/s). Lambda_hat is diagonal (its update keeps the
    diagonal of Eq 2.19) and projected onto ``LambdaBox`` (positive).

    Discretization at the loop's dt: the reference model and the filters exactly, the rates
    with the signals measured at the end of the interval (before u_k is computed), the terms
    linear in the estimate being updated (``-gamma_c Gamma phi_f phi_f^T W_hat Lambda_hat``
    and ``-gamma_c Gamma_Lambda Lambda_hat v v^T``) implicitly, so that the step is stable
    however large phi_f or Lambda_hat get; the W_hat step is a rank-one solve (Lemma 3.3).
    Each estimate's step uses the other's value at the start of the step.

    What 4.3.1 reports and this law shows (tests/examples/test_roll.py): e_Y goes to ~0 but
    Lambda_hat does not identify Lambda. Lambda_hat's regressor v = u_f + W_hat^T phi_f
    (internals ``Lambda_regressor``) is, with u = -W_hat^T phi, only the commutator of the
    filter with the time-varying W_hat: it vanishes as W_hat settles, so Lambda_hat stops
    wherever the transients left it (on the roll with Lambda = 0.2 it climbs from 1 to
    2.14 at 40 s and 2.52 at 400 s: the wrong way, then frozen).
    """

    name = "cmrac_lambda"

    def __init__(self, design: Design, basis: Basis, gains: CMRACLambdaGains, dt: float, *,
                 lambda_bounds: LambdaBox | Sequence[float] = (0.01, 10.0),
                 Lambda0=None, W0: np.ndarray | None = None) -> None:
        super().__init__(design, basis, dt, gains.omega_f, gains.Gamma_Lambda, lambda_bounds,
                         Lambda0, W0)
        self.gains = gains
        self.Gamma = gain_matrix("Gamma", gains.Gamma, self.regressor.size)
        self.Gamma_inv = np.linalg.inv(self.Gamma)
        self.gamma_c = gains.gamma_c

    def _update(self) -> None:
        dt, gc, lam, f = self.dt, self.gamma_c, self.Lambda_hat, self.filters
        # Gamma^-1 W' = -phi e^T P B + gc phi_f (Y - Lam u_f)^T - gc phi_f phi_f^T W Lam
        forcing = (-np.outer(f.phi, self._e @ self.PB)
                   + gc * np.outer(f.phi_f, f.Y - lam * f.u_f))
        W_new = implicit_direct_W(self.W_hat, self.Gamma, self.Gamma_inv, forcing, f.phi_f,
                                  gc * lam, dt)
        lam_new = implicit_lambda(lam, gc * self.Gamma_Lambda, f.Y, self._v, 0.0, lam, dt)
        self.W_hat = W_new
        self.Lambda_hat = self.box.clip(lam_new)
