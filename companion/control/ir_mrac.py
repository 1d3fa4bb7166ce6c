"""Information-recovery MRAC (IR-MRAC, Eq 3.2-3.4) with the inverse-free rate of Lemma 3.3.

W_hat' = L(t) [ -phi e^T P B + gamma_m phi_f' Delta_f~^T + gamma_1 phi_f Delta_f~^T
                + gamma_2 M~ ],                                                    (Eq 3.4)
L(t) = (Gamma^-1 + gamma_m phi_f phi_f^T)^-1,  Delta_f~ = Delta_f - W_hat^T phi_f,
Phi = int phi_f phi_f^T,  M = int phi_f Delta_f^T,  M~ = M - Phi W_hat           (Eq 3.2)

Decisions on the text (INDEX.md): the learning rate has gamma_m, not Remark 3.4's gamma_m^-1;
Eq 3.15c drops terms, Eq 3.4 is the law; e = x_r - x and W~ = W - W_hat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .bases import Basis
from .cmrac import Discretization, FilteredInternals, FilteredMRAC
from .design import Design
from .gains import RangedGains, gain
from .learning_rate import (
    InformationData,
    InformationGains,
    explicit_information_step,
    information_step,
    inverse_free_rate,
    lemma_3_3,
)
from .projection import ProjectionBound

__all__ = ["IRMRAC", "IRMRACGains", "inverse_free_rate"]


@dataclass(frozen=True, eq=False)
class IRMRACInternals(FilteredInternals):
    """CMRAC's, and trace(Phi) and ||M~|| = ||M - Phi W_hat|| (Eq 3.2)."""

    Phi_trace: float
    M_tilde_norm: float


@dataclass(frozen=True)
class IRMRACGains(RangedGains):
    """Eq 3.4: learning rate Gamma, gamma_1 (Delta_f~), gamma_2 (M~), gamma_m (the learning
    rate's phi_f phi_f^T), filter corner omega_f (rad/s, Eq 2.12); defaults of 3.5.5."""

    Gamma: float = gain(2.0, 0.0, 1e4, matrix=True)
    gamma_1: float = gain(1.0, 0.0, 1e3)
    gamma_2: float = gain(20.0, 0.0, 1e4)
    gamma_m: float = gain(20.0, 0.0, 1e4)
    omega_f: float = gain(8.0, 0.0, 1e3)


class IRMRAC(FilteredMRAC):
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
    The step itself is ``learning_rate.information_step``, shared with CG-MRAC (Eq 5.13) and
    the indirect law of IR-CMRAC (Eq 4.14).
    ``discretization="explicit"`` is the literal Euler step of Eq 3.4 with Lemma 3.3's
    inverse-free rate, kept as the reference the tests compare against (Lemma 3.3 is the
    cheaper route there: a rank-one update, no solve; the implicit step needs the s x s
    Cholesky solve because Phi is full rank). Phi and M are integrated with the trapezoidal
    rule between samples.

    Optional ``projection``: the step's rate (W+ - W)/dt goes through Proj column by column
    (Eq 2.21), kept inside Omega_1 (``projected_step``). Optional ``max_weight_step``: each
    column's change per step bounded (``step_bound``); Phi and M still integrate the sample.

    ``internals()`` is cheap (it runs every control frame); the eigenvalues of Phi and of the
    learning rate, an s x s eigen-decomposition each, are in ``information_diagnostics()``.
    """

    name = "ir_mrac"

    def __init__(self, design: Design, basis: Basis, gains: IRMRACGains, dt: float, *,
                 W0: np.ndarray | None = None, projection: ProjectionBound | None = None,
                 discretization: Discretization = "implicit",
                 max_weight_step: float | None = None) -> None:
        super().__init__(design, basis, gains, dt, W0, projection, discretization,
                         max_weight_step)
        s = basis.size
        self.Gamma_inv = np.linalg.inv(self.Gamma)
        self.Gamma_inv = 0.5 * (self.Gamma_inv + self.Gamma_inv.T)
        self.gamma_1, self.gamma_2, self.gamma_m = gains.gamma_1, gains.gamma_2, gains.gamma_m
        self._rates = InformationGains(gains.gamma_m, gains.gamma_1, gains.gamma_2)
        self.Phi = np.zeros((s, s))
        self.M = np.zeros((s, design.m))
        self._phi_f = np.zeros(s)
        self._phi_f_rate = np.zeros(s)
        self._ff = np.zeros((s, s))  # phi_f phi_f^T at the latest sample

    def _initialize(self, x, r, u0) -> None:
        super()._initialize(x, r, u0)
        self.Phi[:] = 0.0
        self.M[:] = 0.0

    def _read_filters(self) -> None:
        super()._read_filters()
        self._phi_f = self.filters.phi.value.copy()
        self._phi_f_rate = self.filters.phi.rate.copy()
        self._ff = self._phi_f[:, None] * self._phi_f[None, :]

    def _update_weights(self) -> None:
        forcing = -self._phi[:, None] * (self._e @ self.PB)[None, :]
        data = InformationData(self._phi_f, self._phi_f_rate, self._delta_f, self.Phi, self.M)
        if self.discretization == "explicit":
            W_new = explicit_information_step(self.W_hat, self.Gamma, data, self._rates,
                                              self.dt, forcing=forcing)
        else:
            W_new = information_step(self.W_hat, self.Gamma_inv, data, self._rates, self.dt,
                                     forcing=forcing, ff=self._ff)
        self.W_hat = self._accepted(W_new)

    def _advance(self, x, r, u_applied) -> None:
        phi_f_prev, delta_f_prev, ff_prev = self._phi_f, self._delta_f, self._ff
        super()._advance(x, r, u_applied)
        # Eq 3.2 integrals, trapezoidal rule over the interval just ended
        half = 0.5 * self.dt
        self.Phi += half * (ff_prev + self._ff)
        self.M += half * (phi_f_prev[:, None] * delta_f_prev[None, :]
                          + self._phi_f[:, None] * self._delta_f[None, :])

    def retune(self, other: IRMRAC) -> None:
        super().retune(other)
        self.Gamma_inv, self._rates = other.Gamma_inv, other._rates
        self.gamma_1, self.gamma_2, self.gamma_m = other.gamma_1, other.gamma_2, other.gamma_m

    def learning_rate(self) -> np.ndarray:
        """The current L = (Gamma^-1 + gamma_m phi_f phi_f^T)^-1 (Lemma 3.3)."""
        return lemma_3_3(self.Gamma, self._phi_f, self.gamma_m)

    def internals(self) -> IRMRACInternals:
        return IRMRACInternals(**self._filtered_internals(),
                               Phi_trace=float(np.trace(self.Phi)),
                               M_tilde_norm=float(np.linalg.norm(self.M - self.Phi @ self.W_hat)))

    def information_diagnostics(self) -> dict[str, float | np.ndarray]:
        """On request (two s x s eigen-decompositions, too costly for every control frame):
        lambda_min(Phi) (Assumption 3.1's excitation, Remark 3.2's beta) and the eigenvalues
        of the learning rate L of Lemma 3.3."""
        return {"Phi_min_eig": float(np.linalg.eigvalsh(self.Phi)[0]),
                "learning_rate_eig": np.linalg.eigvalsh(self.learning_rate())}
