"""Combined/composite MRAC (Lavretsky's CMRAC, Eq 2.14-2.16), and the filtered uncertainty
Delta_f of Eq 2.13 / 2.15b that CMRAC and IR-MRAC share.

W_hat' = Gamma [ -phi e^T P B + gamma_c phi_f Delta_f~^T ],  Delta_f~ = Delta_f - W_hat^T phi_f,
u = u_n - W_hat^T phi(x), with e = x_r - x and W~ = W - W_hat (INDEX.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from .bases import Basis
from .design import Design
from .filters import FilterBank
from .gains import RangedGains, gain
from .law import Internals, Law, ReferenceModel
from .learning_rate import gain_matrix, rank_one_solve
from .projection import ProjectionBound, projected_step
from .step_bound import bounded_step, check_max_step

Discretization = Literal["implicit", "explicit"]


@dataclass(frozen=True)
class CMRACGains(RangedGains):
    """Eq 2.16: learning rate Gamma, composite gain gamma_c, filter corner omega_f (rad/s,
    Eq 2.12)."""

    Gamma: float = gain(2.0, 0.0, 1e4, matrix=True)
    gamma_c: float = gain(1.0, 0.0, 1e3)
    omega_f: float = gain(8.0, 0.0, 1e3)


@dataclass(frozen=True, eq=False)
class FilteredInternals(Internals):
    """CMRAC's and IR-MRAC's: W_hat (s x m), e = x_r - x, x_r; Delta_f (Eq 2.13), its estimate
    Delta_f_hat = W_hat^T phi_f and Delta_f_tilde = Delta_f - Delta_f_hat; Delta_hat = W_hat^T
    phi(x); phi_f (s)."""

    W_hat: np.ndarray
    e: np.ndarray
    x_r: np.ndarray
    Delta_f: np.ndarray
    Delta_f_hat: np.ndarray
    Delta_f_tilde: np.ndarray
    Delta_hat: np.ndarray
    phi_f: np.ndarray


class FilteredGains(Protocol):
    """What the filtered laws' common part reads from their gains."""

    Gamma: float
    omega_f: float


def filtered_uncertainty(design: Design, filters: FilterBank,
                         B_pinv: np.ndarray | None = None) -> np.ndarray:
    """Delta_f = B^+ [x_f' - A x_f - E_r r_f] - u_f (Eq 2.13/2.14), from the filter bank.

    The filtered plant is x_f' = A x_f + B [u_f + Delta_f] + E_r r_f (Eq 2.11, with the
    command term a design with E_r adds), and x_f' = omega_f (x - x_f) is known exactly from
    Eq 2.12. The identity holds from t0 if the plant is at rest at t0 (x_f(t0) = x(t0) makes
    x_f'(t0) = 0, so an initial x'(t0) != 0 is an inconsistency that decays with omega_f).
    ``B_pinv``: B^+ if the caller has it cached (``design.B_pinv`` recomputes it).
    """
    rhs = filters.x.rate - design.A @ filters.x.value
    if design.E_r.any():
        rhs = rhs - design.E_r @ filters.r.value
    B_pinv = design.B_pinv if B_pinv is None else B_pinv
    return B_pinv @ rhs - filters.u.value


def check_discretization(discretization: str) -> Discretization:
    if discretization not in ("implicit", "explicit"):
        raise ValueError(f"discretization must be 'implicit' or 'explicit', got "
                         f"{discretization!r}")
    return discretization  # type: ignore[return-value]


class FilteredMRAC(Law):
    """What CMRAC (Eq 2.16) and IR-MRAC (Eq 3.4) share: u = u_n - W_hat^T phi(x) (Eq 2.7), the
    reference model, the filters of Eq 2.12 fed the input actually applied, Delta_f of
    Eq 2.13 at every sample, the optional projection, and the order within a sample:
    the weights step with the data of the previous sample (``_update_weights``, so that every
    law has StandardMRAC's one-sample latency), then the reference model and the filters
    advance over the interval, then Delta_f is read (``_read_filters``).
    """

    def __init__(self, design: Design, basis: Basis, gains: FilteredGains, dt: float,
                 W0: np.ndarray | None, projection: ProjectionBound | None,
                 discretization: Discretization, max_weight_step: float | None) -> None:
        super().__init__(design.n, design.m, design.q, dt)
        self.design = design
        self.basis = basis
        self.gains = gains
        s = basis.size
        self.Gamma = gain_matrix("Gamma", gains.Gamma, s)
        self.filters = FilterBank(gains.omega_f, dt)
        self.projection = projection
        self.max_weight_step = check_max_step(max_weight_step)
        self.discretization = check_discretization(discretization)
        self.PB = design.P @ design.B
        self.B_pinv = design.B_pinv
        self.reference = ReferenceModel(design.A_r, design.B_r, dt)
        self.W_hat = np.zeros((s, design.m)) if W0 is None else np.array(W0, dtype=float)
        if self.W_hat.shape != (s, design.m):
            raise ValueError(f"W0 must have shape {(s, design.m)}, got {self.W_hat.shape}")
        self._r_prev = np.zeros(design.q)
        self._phi = np.zeros(s)
        self._e = np.zeros(design.n)
        self._delta_f = np.zeros(design.m)

    def _initialize(self, x, r, u0) -> None:
        self.reference.reset(x)
        self._r_prev = r
        self._phi = self.basis(x)
        self.filters.reset(x, u0, r, self._phi)
        self._e = np.zeros(self.n)
        self._read_filters()

    def _read_filters(self) -> None:
        self._delta_f = filtered_uncertainty(self.design, self.filters, self.B_pinv)

    def _update_weights(self) -> None:
        raise NotImplementedError

    def _accepted(self, W_new: np.ndarray) -> np.ndarray:
        """The step's rate (W+ - W)/dt through Proj column by column (Eq 2.21), in Omega_1,
        then each column's change bounded by ``max_weight_step`` (``step_bound``)."""
        if self.projection is not None:
            W_new = projected_step(self.W_hat, (W_new - self.W_hat) / self.dt, self.dt,
                                   self.projection)
        return bounded_step(self.W_hat, W_new, self.max_weight_step)

    def _advance(self, x, r, u_applied) -> None:
        self._update_weights()
        self.reference.advance(self._r_prev)
        self._r_prev = r
        self._phi = self.basis(x)
        self.filters.update(x, u_applied, r, self._phi)
        self._e = self.reference.x_r - x
        self._read_filters()

    def _control(self, x, r) -> np.ndarray:
        return self.design.nominal(x, r) - self.W_hat.T @ self._phi

    def retune(self, other: FilteredMRAC) -> None:
        self.gains, self.Gamma = other.gains, other.Gamma
        self.filters.take_coefficients(other.filters)

    def internals(self) -> FilteredInternals:
        return FilteredInternals(**self._filtered_internals())

    def _filtered_internals(self) -> dict[str, np.ndarray]:
        phi_f = self.filters.phi.value
        delta_f_hat = self.W_hat.T @ phi_f
        return dict(W_hat=self.W_hat.copy(), e=self._e.copy(), x_r=self.reference.x_r.copy(),
                    Delta_f=self._delta_f.copy(), Delta_f_hat=delta_f_hat,
                    Delta_f_tilde=self._delta_f - delta_f_hat,
                    Delta_hat=self.W_hat.T @ self._phi, phi_f=phi_f.copy())


class CMRAC(FilteredMRAC):
    """CMRAC, Eq 2.16, with the filters of Eq 2.12 fed the input actually applied.

    Discretization (``discretization="implicit"``, the default): the term linear in W_hat,
    -gamma_c Gamma phi_f phi_f^T W_hat, is taken at the end of the interval (backward Euler),
    the rest at its start, as StandardMRAC does:
    ``(I + dt gamma_c Gamma phi_f phi_f^T) W+ = W + dt Gamma (-phi e^T P B + gamma_c phi_f
    Delta_f^T)``, a rank-one system solved with Sherman-Morrison. In error coordinates the
    homogeneous part is W~+ = (Gamma^-1 + dt gamma_c phi_f phi_f^T)^-1 Gamma^-1 W~, a
    contraction in the Gamma^-1 norm for any dt and any size of phi_f, the discrete form of
    Remark 2.5's -gamma_c ||Delta_f~||^2. Explicit Euler is the same when dt gamma_c
    phi_f^T Gamma phi_f << 1, and unstable when that exceeds 2 (large regressors).
    All data (e, phi, phi_f, Delta_f) are those of the previous sample, so the adaptive loop
    has the same one-sample latency as StandardMRAC and the laws compare fairly.

    Optional ``projection``: the step's rate (W+ - W)/dt goes through Proj column by column
    (Eq 2.21) and the result is kept inside Omega_1 (``projected_step``). Optional
    ``max_weight_step``: each column's change per step bounded (``step_bound``).
    """

    name = "cmrac"

    def __init__(self, design: Design, basis: Basis, gains: CMRACGains, dt: float, *,
                 W0: np.ndarray | None = None, projection: ProjectionBound | None = None,
                 discretization: Discretization = "implicit",
                 max_weight_step: float | None = None) -> None:
        super().__init__(design, basis, gains, dt, W0, projection, discretization,
                         max_weight_step)
        self.gamma_c = gains.gamma_c

    def retune(self, other: CMRAC) -> None:
        super().retune(other)
        self.gamma_c = other.gamma_c

    def _update_weights(self) -> None:
        phi, phi_f = self._phi, self.filters.phi.value
        dt, Gamma = self.dt, self.Gamma
        if self.discretization == "explicit":
            rate = Gamma @ (-phi[:, None] * (self._e @ self.PB)[None, :]
                            + self.gamma_c * np.outer(phi_f, self._delta_f
                                                      - self.W_hat.T @ phi_f))
            W_new = self.W_hat + dt * rate
        else:
            # (I + c Gamma phi_f phi_f^T) W+ = W + dt Gamma (-phi e^T PB + gamma_c phi_f Delta_f^T)
            rhs = self.W_hat + dt * Gamma @ (-phi[:, None] * (self._e @ self.PB)[None, :]
                                             + self.gamma_c * np.outer(phi_f, self._delta_f))
            W_new = rank_one_solve(Gamma, phi_f, dt * self.gamma_c, rhs)
        self.W_hat = self._accepted(W_new)
