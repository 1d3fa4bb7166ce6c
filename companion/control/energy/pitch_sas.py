"""Pitch stability augmentation (6.3.1): nominal elevator by dynamic inversion of the
short-period model (Eq 6.2-6.4) and an adaptive elevator term (Eq 6.5-6.8, 6.12).

Short-period model: x_sp = [alpha, theta, q] (perturbations), obtained from the body model
x = [u, w, theta, q] by the exact linear change of variables
alpha = (u0 w - w0 u) / V0^2 and truncation of the u row and column (the phugoid is left to
the outer loops). Outputs y_sp = [theta, q], C_sp B_sp = [0, M_de]^T has full column rank.

Nominal law (Eq 6.4) with y_d' = [q, omega^2 (theta_cmd - theta) - 2 zeta omega q] (Eq 6.2),
written as delta_e,n = -K_sp x_sp + k_r theta_cmd. Decision on a defect of the text: Eq 6.3
leaves the alpha row of A_sp,d (and of B_sp,d) unspecified; it follows from the matching
condition A_sp,d = A_sp - B_sp K_sp, B_sp,d = B_sp k_r with the K_sp, k_r of Eq 6.4 (INDEX.md).

Adaptive part (Eq 6.8 with the optimal control modification after Remark 6.2). Decision: the
reference model of Eq 6.7 is written on the short-period state, x_m' = A_sp,d x_m + B_m r with
B_m = [T_sp B_1, B_sp k_r], r = [delta_th, theta_cmd] (Eq 6.6 restricted to [alpha, theta, q];
the throttle input is the throttle actually applied). The text writes Eq 6.6-6.7 on the body
state [u, w, theta, q]; there the tracking error e carries the speed error that the outer loop
owns (and the Eq 6.20 throttle-channel term makes large), and through e^T P B_2 the elevator
weights chase it and drift: measured on the UAV with the body-state form, the elevator weights
followed the speed error and the pitch stopped following theta_cmd in the inner-only airspeed
step, which then diverged. The auxiliary error e_2 = B_2^T e of Eq 6.9-6.10 is the text's own
device for keeping only what the elevator can reach; on the short-period state it is what is
left.
B_2u = null_complement(B_2) of the body model spans the part of the throttle-channel
uncertainty the elevator cannot reach (Eq 6.5); reported, not used by the law, as in the text.
Eq 6.12 (B_2 P_2 B_2^T = P) has no exact solution when B_2 has fewer columns than rows;
P_2 = B_2^+ P (B_2^+)^T, the text's pseudo-inverse construction, is its least-squares solution
and enters only the Lyapunov function (reported).

Regressor phi = [1, du/V0, dalpha, dtheta, q, dalpha^2]: bias, the short-period states, speed
(for the throttle-channel part the elevator can reach, delta_12) and the lift/moment curvature;
generic for a longitudinal airframe, not fitted to the thesis's Eq 6.20.
"""

from __future__ import annotations

import importlib.util
from dataclasses import dataclass

import numpy as np

from ..design import Design, left_pinv, lyapunov_P, null_complement, require_hurwitz
from ..law import ReferenceModel
from .ocm import OptimalControlModification
from .params import AirframeModel, PitchSASParams

N_INNER_BASIS = 6


@dataclass(frozen=True)
class PitchSASDesign:
    """Matrices of the inner loop, computed from the airframe model and the parameters."""

    A_sp: np.ndarray
    B_sp: np.ndarray
    C_sp: np.ndarray
    K_sp: np.ndarray          # (3,) on [alpha, theta, q]
    k_r: float
    A_sp_d: np.ndarray
    B_sp_d: np.ndarray
    T_sp: np.ndarray          # (3, 4): [alpha, theta, q] = T_sp [u, w, theta, q]
    K_x: np.ndarray           # (1, 4) inversion gain on the body state
    A: np.ndarray             # body model, x = [u, w, theta, q]
    B: np.ndarray
    A_m: np.ndarray           # (3, 3) = A_sp_d
    B_m: np.ndarray           # (3, 2)
    P: np.ndarray             # (3, 3), Eq 6.11 for A_m
    P_2: np.ndarray
    B_2u: np.ndarray
    omega_sp_airframe: float
    omega_sp_d: float
    zeta_sp_d: float

    @property
    def B_1(self) -> np.ndarray:
        return self.B[:, :1]

    @property
    def B_2(self) -> np.ndarray:
        """Elevator input matrix of the adaptive element (short-period state)."""
        return self.B_sp

    def nominal(self, x_sp: np.ndarray, theta_cmd: float) -> float:
        """Eq 6.4 as a linear law: -K_sp x_sp + k_r theta_cmd (perturbations)."""
        return float(-self.K_sp @ x_sp + self.k_r * theta_cmd)

    def as_design(self) -> Design:
        """The inner loop as a ``Design`` on x_sp (plant B = B_sp, throttle entering via E_r)."""
        E_r = np.hstack([self.B_m[:, :1], np.zeros((3, 1))])
        return Design(self.A_sp, self.B_sp, self.K_sp[None, :], np.array([[0.0, self.k_r]]),
                      np.eye(3), E_r=E_r)


def short_period_model(model: AirframeModel) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A_sp, B_sp, T_sp) for x_sp = [alpha, theta, q], elevator input."""
    A4, B4 = model.body_model()
    V0, u0, w0 = model.airspeed_mps, model.u0, model.w0
    T = np.eye(4)
    T[1] = [-w0 / V0**2, u0 / V0**2, 0.0, 0.0]
    A_z = T @ A4 @ np.linalg.inv(T)
    B_z = T @ B4
    return A_z[1:, 1:].copy(), B_z[1:, 1:].copy(), T[1:].copy()


def design_pitch_sas(model: AirframeModel, params: PitchSASParams) -> PitchSASDesign:
    """Eq 6.2-6.4, 6.7, 6.11, 6.12 from the model: no hand-typed matrix."""
    A_sp, B_sp, T_sp = short_period_model(model)
    C_sp = np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    eig = np.linalg.eigvals(A_sp)
    omega_air = float(np.max(np.abs(eig)))
    w, z = params.omega_sp_d, params.zeta_sp_d
    if w <= omega_air:
        raise ValueError(f"omega_sp_d ({w}) must exceed the airframe short-period frequency "
                         f"({omega_air:.3g} rad/s) to damp it (6.3.1.1)")
    CB = C_sp @ B_sp
    if np.linalg.matrix_rank(CB) < 1 or abs(CB[1, 0]) < 1e-9:
        raise ValueError("model B: the elevator has no pitch-rate authority (C_sp B_sp = 0)")
    CB_pinv = left_pinv(CB)
    D_d = np.array([[0.0, 0.0, 1.0], [0.0, -w * w, -2.0 * z * w]])  # y_d' = D_d x_sp + ...
    K_sp = (CB_pinv @ (C_sp @ A_sp - D_d)).ravel()
    k_r = float((CB_pinv @ np.array([0.0, w * w]))[0])
    A_sp_d = A_sp - B_sp @ K_sp[None, :]
    B_sp_d = B_sp * k_r
    require_hurwitz("A_sp,d (pitch reference dynamics)", A_sp_d)
    A4, B4 = model.body_model()
    K_x = (K_sp @ T_sp)[None, :]
    A_m = A_sp_d
    B_m = np.hstack([T_sp @ B4[:, :1], B_sp * k_r])
    P = lyapunov_P(A_m, params.Q_scale * np.eye(3))
    B2_pinv = left_pinv(B_sp)
    P_2 = B2_pinv @ P @ B2_pinv.T
    return PitchSASDesign(A_sp, B_sp, C_sp, K_sp, k_r, A_sp_d, B_sp_d, T_sp, K_x, A4, B4,
                          A_m, B_m, P, P_2, null_complement(B4[:, 1:]), omega_air, w, z)


def ocm_limit_gains(design: PitchSASDesign, nu: float) -> np.ndarray:
    """The OCM element of Eq 6.8 as Gamma grows without bound (Nguyen's linear asymptotic
    property): the weights settle where e^T P B_2 = nu (phi^T W_hat) M, M = B_2^T P A_m^-1 B_2
    < 0, so u_ad -> B_2^T P e / (nu |M|), a proportional feedback on the tracking error
    e = x_m - x_sp; its gains on [alpha, theta, q]. Added to the inversion's K_sp (Eq 6.4) it
    sets the pitch loop's delay margin (``PitchSASParams``)."""
    B = design.B_2
    M = float((B.T @ design.P @ np.linalg.solve(design.A_m, B))[0, 0])
    return (design.P @ B).ravel() / (nu * abs(M))


def inner_basis(du_over_V: float, x_sp: np.ndarray) -> np.ndarray:
    """phi = [1, du/V0, dalpha, dtheta, q, dalpha^2]."""
    a, th, q = x_sp
    return np.array([1.0, du_over_V, a, th, q, a * a])


def ir_mrac_available() -> bool:
    return importlib.util.find_spec("companion.control.ir_mrac") is not None


@dataclass
class PitchSASOutput:
    delta_e_nominal: float
    delta_e_adaptive: float

    @property
    def delta_e(self) -> float:
        return self.delta_e_nominal + self.delta_e_adaptive


class PitchSAS:
    """Inner loop: dynamic inversion (Eq 6.4) plus the adaptive element (Eq 6.8).

    Per sample: advance the reference model x_m over the last interval (r held: applied
    throttle, theta_cmd), update the weights with the regressor and error of the interval's
    start (frozen while the elevator is saturated or adaptation is off), then compute the
    elevator. The weights are kept when adaptation is switched off (they are then not applied).
    """

    def __init__(self, design: PitchSASDesign, params: PitchSASParams, dt: float,
                 V0: float) -> None:
        self.design = design
        self.params = params
        self.dt = dt
        self.V0 = V0
        self.reference = ReferenceModel(design.A_m, design.B_m, dt)
        self.element_kind = params.adaptive_element
        self.Gamma = np.diag(params.gamma / np.square(params.basis_scales))
        self.ocm = OptimalControlModification(design.P, design.A_m, design.B_2, self.Gamma,
                                              params.nu, N_INNER_BASIS, dt, params.weight_bound)
        self.ir_mrac = None
        if self.element_kind == "ir_mrac":
            self.ir_mrac = _make_ir_mrac(self, design, params, dt)
        self._du_over_V = 0.0
        self._r_prev = np.zeros(2)
        self._phi_prev = np.zeros(N_INNER_BASIS)
        self._e = np.zeros(3)
        self.initialized = False

    def step(self, x_body: np.ndarray, x_sp: np.ndarray, theta_cmd: float,
             delta_th_applied: float, delta_e_applied: float, adapt: bool,
             elevator_saturated: bool) -> PitchSASOutput:
        """All arguments are perturbations from trim; returns the elevator split."""
        r = np.array([delta_th_applied, theta_cmd])
        phi = inner_basis(x_body[0] / self.V0, x_sp)
        nominal = self.design.nominal(x_sp, theta_cmd)
        if self.ir_mrac is not None:
            # IR-MRAC owns its reference model, filters and weights; it is fed the elevator
            # actually applied. Its output is nominal - W_hat^T phi on the same design.
            self._du_over_V = x_body[0] / self.V0
            total = float(self.ir_mrac.step(x_sp, r, np.array([delta_e_applied]))[0])
            self._e = np.asarray(self.ir_mrac.internals()["e"], float)
            return PitchSASOutput(nominal, total - nominal if adapt else 0.0)
        if not self.initialized:
            self.reference.reset(x_sp)
            self.initialized = True
        else:
            self.ocm.update(self._phi_prev, self._e, freeze=(not adapt) or elevator_saturated)
            self.reference.advance(self._r_prev)
        self._r_prev = r
        self._phi_prev = phi
        self._e = self.reference.x_r - x_sp
        adaptive = float(self.ocm.control(phi)[0]) if adapt else 0.0
        return PitchSASOutput(nominal, adaptive)

    @property
    def W_hat(self) -> np.ndarray:
        if self.ir_mrac is not None:
            return np.asarray(self.ir_mrac.W_hat, float).ravel().copy()
        return self.ocm.W_hat.ravel().copy()

    @property
    def error(self) -> np.ndarray:
        return self._e.copy()

    @property
    def x_m(self) -> np.ndarray:
        if self.ir_mrac is not None:
            return self.ir_mrac.reference.x_r.copy()
        return self.reference.x_r.copy()


def _make_ir_mrac(sas: PitchSAS, design: PitchSASDesign, params: PitchSASParams, dt: float):
    """IR-MRAC (chapter 3, Eq 3.4) as the inner adaptive element on the same design, basis and
    Gamma. Its filters see the elevator actually applied (INDEX.md: the delay-margin advantage
    needs it). Adaptation cannot be frozen from outside (IRMRAC has no freeze; with adaptation
    switched off it keeps learning, its term is just not applied): with this
    element the elevator-saturation freeze of the OCM element does not apply."""
    if not ir_mrac_available():
        raise ValueError("adaptive_element='ir_mrac' needs companion.control.ir_mrac, "
                         "which is not in this tree; use 'ocm'")
    from ..bases import FunctionBasis
    from ..ir_mrac import IRMRAC, IRMRACGains

    def entry(i: int):
        def f(x_sp: np.ndarray) -> float:
            return float(inner_basis(sas._du_over_V, x_sp)[i])
        return f

    basis = FunctionBasis([entry(i) for i in range(N_INNER_BASIS)])
    gains = IRMRACGains(Gamma=sas.Gamma, gamma_1=params.ir_gamma_1, gamma_2=params.ir_gamma_2,
                        gamma_m=params.ir_gamma_m, omega_f=params.ir_omega_f)
    return IRMRAC(design.as_design(), basis, gains, dt)
