"""Standard MRAC (Eq 2.10): W_hat' = -Gamma phi(x) e^T P B, u = u_n - W_hat^T phi(x)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bases import Basis
from .design import Design
from .gains import RangedGains, gain
from .law import Internals, Law, ReferenceModel
from .learning_rate import gain_matrix
from .step_bound import bounded_step, check_max_step


@dataclass(frozen=True, eq=False)
class MRACInternals(Internals):
    """W_hat (s x m), e = x_r - x, x_r (n), Delta_hat = W_hat^T phi(x) (m)."""

    W_hat: np.ndarray
    e: np.ndarray
    x_r: np.ndarray
    Delta_hat: np.ndarray


@dataclass(frozen=True)
class MRACGains(RangedGains):
    """Eq 2.10: the learning rate Gamma (a positive scalar times I, or an SPD matrix)."""

    Gamma: float = gain(2.0, 0.0, 1e4, matrix=True)


class StandardMRAC(Law):
    """Eq 2.7 with the update law of Eq 2.10, e = x_r - x.

    Discretization: the reference model exactly (ZOH in r); the weights by an explicit Euler
    step over each sample with the regressor and error at the start of the interval. The law
    has no stiff term (its rate does not grow with the weights), so Euler keeps its
    continuous-time behaviour at the thesis's 100 Hz.

    ``max_weight_step``: a bound on each column's change per step (``step_bound``; None, the
    default: none).
    """

    name = "mrac"

    def __init__(self, design: Design, basis: Basis, gains: MRACGains, dt: float, *,
                 W0: np.ndarray | None = None, max_weight_step: float | None = None) -> None:
        super().__init__(design.n, design.m, design.q, dt)
        self.design = design
        self.basis = basis
        self.gains = gains
        self.max_weight_step = check_max_step(max_weight_step)
        self.Gamma = gain_matrix("Gamma", gains.Gamma, basis.size)
        self.PB = design.P @ design.B
        self.reference = ReferenceModel(design.A_r, design.B_r, dt)
        self.W_hat = np.zeros((basis.size, design.m)) if W0 is None else np.array(W0, float)
        self._r_prev = np.zeros(design.q)
        self._phi_prev = np.zeros(basis.size)
        self._e = np.zeros(design.n)

    def _initialize(self, x, r, u0) -> None:
        self.reference.reset(x)
        self._r_prev = r
        self._phi_prev = self.basis(x)
        self._e = np.zeros(self.n)

    def _advance(self, x, r, u_applied) -> None:
        # Eq 2.10 over the last interval, evaluated at its start
        W_new = self.W_hat - self.dt * self.Gamma @ np.outer(self._phi_prev, self._e @ self.PB)
        self.W_hat = bounded_step(self.W_hat, W_new, self.max_weight_step)
        self.reference.advance(self._r_prev)
        self._r_prev = r
        self._phi_prev = self.basis(x)
        self._e = self.reference.x_r - x

    def _control(self, x, r) -> np.ndarray:
        return self.design.nominal(x, r) - self.W_hat.T @ self._phi_prev

    def retune(self, other: StandardMRAC) -> None:
        self.gains, self.Gamma = other.gains, other.Gamma

    def internals(self) -> MRACInternals:
        return MRACInternals(W_hat=self.W_hat.copy(), e=self._e.copy(),
                             x_r=self.reference.x_r.copy(),
                             Delta_hat=self.W_hat.T @ self._phi_prev)
