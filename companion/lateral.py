"""The lateral loop: sideslip and bank through aileron and rudder (3.5.3-3.5.4).

States x_p = [beta, p, r, phi] (rad, rad/s), inputs u = [aileron, rudder] as normalized
deflections *from trim*. Integrators on the sideslip and bank errors (3.5.4),
``z' = [beta_cmd, phi_cmd] - [beta, phi]``, make the design state x = [x_p, z] with
``A = [[A_p, 0], [-E_p, 0]]``, ``B = [B_p; 0]`` and the command entering the plant directly
through ``E_r = [0; I]`` (so B_r = E_r, K_r = 0). The nominal gain is LQR on (A, B); the
reference model is A_r = A - B K (matching by construction). The adaptive element is one of the
laws of ``companion.control`` with the basis of 3.5.2 (states + bias + RBF, the RBF over the
four plant states scaled by their expected ranges).

``cg_mrac`` is chapter 7's CG-MRAC instead (``CCFLateralLaw`` around
``control.cg_mrac_lateral.LateralCGMRAC``): it flies the four plant states in the CCF
coordinates x = T x_p of 7.3.1 with its own reference model (Eq 7.29) and governors (Eq 7.30),
not the integrators nor the LQR gain (see ``CCFLateralLaw``).

Anti-windup: while a surface is saturated or rate limited the integrators hold their value;
the laws' filters are fed the input the autopilot really applied, so their uncertainty
estimate stays consistent through saturation.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .control.bases import (
    Basis,
    BiasBasis,
    ConcatBasis,
    RBFBasis,
    StateBasis,
    grid_centers,
    states_rbf_bias,
)
from .control.cg_mrac_lateral import (
    GainsCh7,
    LateralCCFDesign,
    LateralCGMRAC,
    MappedBasis,
    lateral_ccf_design,
)
from .control.cmrac import CMRACGains
from .control.design import Design, lqr
from .control.gains import RangedGains, gain
from .control.ir_mrac import IRMRACGains
from .control.law import Internals, Law
from .control.mrac import MRACGains
from .control.nominal import NominalLaw
from .control.projection import ProjectionBound
from .control.registry import NominalGains, build_law
from .control.validation import NonFiniteError

STATES = ("beta", "p", "r", "phi")
INPUTS = ("aileron", "rudder")
LAWS = ("nominal", "mrac", "cmrac", "ir_mrac", "cg_mrac")  # the registry's, and chapter 7's
RBF_PER_AXIS_MAX = 4
E_P = np.array([[1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0]])  # [beta, phi] = E_p x_p


def augment(A_p: np.ndarray, B_p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, E_r) of the plant with sideslip and bank integrators (3.5.4)."""
    A_p, B_p = np.asarray(A_p, float), np.asarray(B_p, float)
    if A_p.shape != (4, 4) or B_p.shape != (4, 2):
        raise ValueError(f"lateral model must be 4x4 and 4x2, got {A_p.shape}, {B_p.shape}")
    A = np.zeros((6, 6))
    A[:4, :4] = A_p
    A[4:, :4] = -E_P
    B = np.vstack([B_p, np.zeros((2, 2))])
    E_r = np.vstack([np.zeros((4, 2)), np.eye(2)])
    return A, B, E_r


@dataclass(frozen=True)
class CGMRACLateralGains(RangedGains):
    """Chapter 7's tunables for the lateral loop (``CCFLateralLaw``).

    The reference model of Eq 7.29: bank chain (aileron) omega_phi rad/s, zeta_phi; sideslip
    chain (rudder) omega_beta, zeta_beta. 7.4.1's gains (Gamma_m = gamma_1 = mu_1 = k_lambda =
    Gamma_f = 10, Gamma_u = Gamma_Lambda = 1, governors Gamma_0 = 5, Gamma_1 = 15) with omega_f
    8 rad/s instead of 5. Projection bounds (not in the text): ||W_m col|| <= W_m_max,
    ||W_u col|| <= W_u_max, ||Lambda_hat - 1|| <= Lambda_max, tolerances 10 % (0.1 for
    Lambda, whose outer radius must stay below 1: Lambda_max < 0.9).
    """

    omega_phi: float = gain(1.7, 0.0, 50.0)
    zeta_phi: float = gain(1.0, 0.0, 5.0)
    omega_beta: float = gain(3.0, 0.0, 50.0)
    zeta_beta: float = gain(1.0, 0.0, 5.0)
    Gamma_m: float = gain(10.0, 0.0, 1e4)
    Gamma_u: float = gain(1.0, 0.0, 1e4)
    Gamma_Lambda: float = gain(1.0, 0.0, 1e4)
    gamma_1: float = gain(10.0, 0.0, 1e4)
    mu_1: float = gain(10.0, 0.0, 1e4)
    omega_f: float = gain(8.0, 0.0, 1e3)
    k_lambda: float = gain(10.0, 0.0, 1e3)
    Gamma_0: float = gain(5.0, 0.0, 1e4)
    Gamma_1: float = gain(15.0, 0.0, 1e4)
    Gamma_f: float = gain(10.0, 0.0, 1e4)
    W_m_max: float = gain(10.0, 0.0, 1e3)
    W_u_max: float = gain(1.0, 0.0, 1e3)
    Lambda_max: float = gain(0.8, 0.0, 0.89)

    def ch7(self) -> GainsCh7:
        """The law's own gains (Eq 7.13, 7.18, 7.21) with the projection bounds."""
        return GainsCh7(Gamma_m=self.Gamma_m, Gamma_u=self.Gamma_u,
                        Gamma_Lambda=self.Gamma_Lambda, gamma_1=self.gamma_1, mu_1=self.mu_1,
                        omega_f=self.omega_f, k_lambda=self.k_lambda,
                        W_m_bound=ProjectionBound(self.W_m_max, 0.1 * self.W_m_max),
                        W_u_bound=ProjectionBound(self.W_u_max, 0.1 * self.W_u_max),
                        Lambda_bound=ProjectionBound(self.Lambda_max, 0.1),
                        governor_gammas=(self.Gamma_0, self.Gamma_1), Gamma_f=self.Gamma_f)


@dataclass(frozen=True)
class LateralGains:
    """``[lateral.gains]``: one sub-table per adaptive law (``[lateral.gains.ir_mrac]`` ...),
    each read into the law's gains dataclass of ``companion.control.registry``; the law the
    loop flies takes its own (``nominal`` has none)."""

    mrac: MRACGains = MRACGains()
    cmrac: CMRACGains = CMRACGains()
    ir_mrac: IRMRACGains = IRMRACGains()
    cg_mrac: CGMRACLateralGains = CGMRACLateralGains()

    def of(self, law: str) -> RangedGains:
        return NominalGains() if law == "nominal" else getattr(self, law)


def steady_state_map(A_p: np.ndarray, B_p: np.ndarray) -> np.ndarray:
    """S (4x2) with x_p* = S [beta_cmd, phi_cmd] the trimmed state of the linear model,
    A_p x_p* + B_p u* = 0 with E_p x_p* = the command (a steady sideslip / coordinated turn)."""
    M = np.block([[A_p, B_p], [E_P, np.zeros((2, 2))]])
    if np.linalg.matrix_rank(M) < 6:
        raise ValueError("the lateral model has no unique steady state for a [beta, phi] command")
    return np.linalg.solve(M, np.vstack([np.zeros((4, 2)), np.eye(2)]))[:4]


@dataclass(frozen=True, eq=False)
class CCFLateralInternals(Internals):
    """``LateralCGMRACInternals`` with its x_r, x_m, e, e_m renamed ``*_ccf`` (CCF
    coordinates), then the physical ones (``CCFLateralLaw``) and the names the other laws
    publish: Delta_hat, Delta_f, W_hat."""

    x_r_ccf: np.ndarray
    x_m_ccf: np.ndarray
    e_ccf: np.ndarray
    e_m_ccf: np.ndarray
    W_m_hat: np.ndarray
    W_u_hat: np.ndarray
    Lambda_hat: np.ndarray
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
    x_r: np.ndarray
    x_m: np.ndarray
    e: np.ndarray
    Delta_hat: np.ndarray
    Delta_f: np.ndarray
    W_hat: np.ndarray


class CCFLateralLaw(Law):
    """Chapter 7's CG-MRAC (``LateralCGMRAC``) on the companion's physical states.

    The law sees x = T x_p (T = ``ccf_transform`` of A_p, B_p; the 6-state x of the loop is
    cut to its plant states, the integrators are not used) and the CCF command
    r = [T_1; T_3] x_p* with x_p* = S [beta_cmd, phi_cmd] (``steady_state_map``), so that the
    reference model of Eq 7.29 settles at T x_p* (every CCF steady state has x_2 = x_4 = 0).

    On our ordering (x_p = [beta, p, r, phi], u = [aileron, rudder]) the first chain
    (x_1, x_2) is the aileron's, x_1 mostly bank (c172p: 0.128 phi - 0.094 beta), the second
    the rudder's, x_3 mostly sideslip (-0.863 beta - 0.022 r): the thesis's order of inputs is
    the reverse, and the chains with it. Internals: the law's own (CCF) under ``*_ccf``;
    ``x_r``, ``x_m`` physical (T^-1 x), ``e`` = T^-1 (x_r - x) (the sign the other laws
    publish), ``Delta_hat`` the matched estimate W_m^T phi_m and ``Delta_f`` its filtered
    target Y (Eq 7.17), ``W_hat`` = W_m_hat.
    """

    name = "cg_mrac"

    def __init__(self, inner: LateralCGMRAC, ccf: LateralCCFDesign, S: np.ndarray,
                 dt: float) -> None:
        super().__init__(6, 2, 2, dt)
        self.inner, self.ccf = inner, ccf
        self.R = ccf.T[[0, 2]] @ S  # r = R [beta_cmd, phi_cmd]
        self._u = np.zeros(2)
        self._x_ccf = np.zeros(4)

    def _run(self, x: np.ndarray, r: np.ndarray, u: np.ndarray) -> None:
        self._x_ccf = self.ccf.T @ x[:4]
        self._u = self.inner.step(self._x_ccf, self.R @ r, u)

    def _initialize(self, x, r, u0) -> None:
        self._run(x, r, u0)

    def _advance(self, x, r, u_applied) -> None:
        self._run(x, r, u_applied)

    def _control(self, x, r) -> np.ndarray:
        return self._u

    def retune(self, other: CCFLateralLaw) -> None:
        self.inner.retune(other.inner)

    def internals(self) -> CCFLateralInternals:
        i = self.inner.internals()
        T_inv = self.ccf.T_inv
        return CCFLateralInternals(
            x_r_ccf=i.x_r, x_m_ccf=i.x_m, e_ccf=i.e, e_m_ccf=i.e_m, W_m_hat=i.W_m_hat,
            W_u_hat=i.W_u_hat, Lambda_hat=i.Lambda_hat, z=i.z, u_n=i.u_n, u_ad=i.u_ad,
            Delta_m_hat=i.Delta_m_hat, Delta_u_hat=i.Delta_u_hat, Delta_uf=i.Delta_uf,
            Delta_uf_hat=i.Delta_uf_hat, Y=i.Y, Y_hat=i.Y_hat, e_Y=i.e_Y,
            Delta_mf_hat=i.Delta_mf_hat, x_r=T_inv @ i.x_r, x_m=T_inv @ i.x_m,
            e=T_inv @ (i.x_r - self._x_ccf), Delta_hat=i.Delta_m_hat, Delta_f=i.Y,
            W_hat=i.W_m_hat)


def lqr_gain(A_p, B_p, state_weights, input_weights) -> np.ndarray:
    """The nominal lateral gain K (2x6) by LQR on the integrator-augmented model."""
    A, B, _ = augment(A_p, B_p)
    return lqr(A, B, np.diag(state_weights), np.diag(input_weights))


@dataclass(frozen=True)
class LateralDesign:
    """Everything the lateral loop is built from (written by ``mission design``).

    ``max_weight_step``: no single sample may move an adaptive law's weights by more than this
    per column and step (``control.step_bound``; 0.5 = 25 /s at 50 Hz). Why this value: it is
    3.6 times the largest step any law takes on the default flight (IR-MRAC 0.14; MRAC, CMRAC
    and CG-MRAC below 0.025), so it never acts in normal flight, while one implausible sample
    (a rollspeed of 10 rad/s) asks for steps of 6 (MRAC, CMRAC, CG-MRAC) to 540 (IR-MRAC).
    """

    A_p: np.ndarray
    B_p: np.ndarray
    K: np.ndarray
    Q: np.ndarray
    dt: float
    law: str = "ir_mrac"
    gains: LateralGains = LateralGains()
    rbf_scale: tuple[float, float, float, float] = (0.1, 0.5, 0.3, 0.5)
    rbf_per_axis: int = 2
    rbf_width: float = 1.0
    max_weight_step: float = 0.5

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ValueError(f"lateral law must be one of {', '.join(LAWS)}, got {self.law!r}")
        for name, shape in (("A_p", (4, 4)), ("B_p", (4, 2)), ("K", (2, 6)), ("Q", (6, 6))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"{name} must be {shape[0]} x {shape[1]}, got "
                                 f"{np.shape(getattr(self, name))}")
        # the basis has 7 + per_axis^4 functions and IR-MRAC solves that size every frame
        if not 1 <= self.rbf_per_axis <= RBF_PER_AXIS_MAX:
            raise ValueError(f"rbf_per_axis must be in 1..{RBF_PER_AXIS_MAX}, got "
                             f"{self.rbf_per_axis}")
        if len(self.rbf_scale) != 4 or not all(0.0 < v <= 100.0 for v in self.rbf_scale):
            raise ValueError(f"rbf_scale must be 4 numbers in (0, 100], got {self.rbf_scale}")
        if not 0.0 < self.rbf_width <= 100.0:
            raise ValueError(f"rbf_width must be in (0, 100], got {self.rbf_width}")
        if not 0.0 < self.max_weight_step <= 100.0:
            raise ValueError(f"max_weight_step must be in (0, 100], got {self.max_weight_step}")

    def design(self) -> Design:
        A, B, E_r = augment(self.A_p, self.B_p)
        return Design(A, B, self.K, np.zeros((2, 2)), self.Q, E_r)

    def basis(self) -> Basis:
        """3.5.2: [x (6), 1, RBF over the scaled plant states on a per_axis^4 grid]."""
        centers = grid_centers([-1.0] * 4, [1.0] * 4, self.rbf_per_axis)
        return states_rbf_bias(6, centers, self.rbf_width, select=[0, 1, 2, 3],
                               scale=self.rbf_scale)

    def ccf(self) -> LateralCCFDesign:
        """7.3.1 on (A_p, B_p) with the reference model of Eq 7.29 (Q = I, Eq 2.3)."""
        g = self.gains.cg_mrac
        return lateral_ccf_design(self.A_p, self.B_p, (g.omega_phi, g.omega_beta),
                                  (g.zeta_phi, g.zeta_beta), np.eye(4))

    def build_cg_mrac(self) -> CCFLateralLaw:
        """Chapter 7's law: phi_delta = [x_p / scale, 1], phi_theta = phi_u = the 3.5.2 RBF
        grid, all evaluated on T^-1 x (``MappedBasis``) with the states scaled by rbf_scale."""
        g = self.gains.cg_mrac
        ccf = self.ccf()
        to_scaled = np.diag(1.0 / np.asarray(self.rbf_scale, float)) @ ccf.T_inv
        delta = MappedBasis(ConcatBasis(StateBasis(4, names=list(STATES)), BiasBasis()),
                            to_scaled)
        rbf = MappedBasis(RBFBasis(grid_centers([-1.0] * 4, [1.0] * 4, self.rbf_per_axis),
                                   self.rbf_width), to_scaled)
        inner = LateralCGMRAC(ccf.design, ccf.D_0, delta, rbf, rbf, g.ch7(), self.dt,
                              max_weight_step=self.max_weight_step)
        return CCFLateralLaw(inner, ccf, steady_state_map(self.A_p, self.B_p), self.dt)

    def build_law(self) -> Law:
        """The law named ``law`` with its gains of ``[lateral.gains.<law>]``; chapter 7's flies
        its own coordinates and reference model (``CCFLateralLaw``), the others are built by the
        registry on the integrator-augmented design and the 3.5.2 basis."""
        if self.law == "cg_mrac":
            return self.build_cg_mrac()
        options = {} if self.law == "nominal" else {"max_weight_step": self.max_weight_step}
        return build_law(self.law, self.design(), self.basis(), self.dt,
                         self.gains.of(self.law), **options)


FALLBACK_FADE_S = 1.0
"""``LateralLoop.fall_back_to_nominal``: the adaptive contribution fades out over this time."""


class LateralLoop:
    """One lateral control step per telemetry frame: the law of the design on the reference
    classes, or (``compiled``) on the compiled kernels (``companion.control.kernels``) with
    the same constants, built and warmed here. ``law`` is the one stepped (a kernel wrapper
    when compiled); both have ``internals()``."""

    def __init__(self, design: LateralDesign, compiled: bool = False) -> None:
        self.design = design
        self.z = np.zeros(2)
        self._x = np.zeros(6)
        self._r = np.zeros(2)
        self._u = np.zeros(2)
        law = design.build_law()
        self._law_kernel = self._kernel(law, compiled)
        self.law = self._law_kernel or law
        nominal = NominalLaw(design.design(), design.dt)
        self._nominal_kernel = self._kernel(nominal, compiled)
        self._nominal = self._nominal_kernel or nominal
        self._on_nominal = False
        self._fade: list[float] | None = None  # [du_aileron, du_rudder, frames left]
        self._fade_frames = max(1.0, round(FALLBACK_FADE_S / design.dt))
        self._fresh = None if self._law_kernel is None else self._law_kernel.state.copy()

    @staticmethod
    def _kernel(law: Law, compiled: bool):
        if not compiled:
            return None
        from .control.kernels.ccf import CompiledCCF  # numba: for a compiled loop only
        from .control.kernels.lateral import CompiledLateral

        if isinstance(law, CCFLateralLaw):
            return CompiledCCF(law, law.dt, (0, 3))
        return CompiledLateral(law, law.dt, (0, 3))

    def step(self, x_p: np.ndarray, command: np.ndarray, applied: np.ndarray,
             hold_integrators: bool) -> np.ndarray:
        """u (aileron, rudder from trim) for the measured x_p, the [beta, phi] command and the
        input the autopilot applied over the last frame (from trim)."""
        return np.array(self.step_values(*map(float, x_p), *map(float, command),
                                         *map(float, applied), hold_integrators))

    def step_values(self, beta: float, p: float, r: float, phi: float, beta_cmd: float,
                    phi_cmd: float, aileron: float, rudder: float,
                    hold: bool) -> tuple[float, float]:
        """``step`` on numbers: x_p = [beta, p, r, phi], command [beta_cmd, phi_cmd]."""
        kernel = self._nominal_kernel if self._on_nominal else self._law_kernel
        if kernel is not None:
            status = kernel.step(beta, p, r, phi, beta_cmd, phi_cmd, aileron, rudder, hold)
            if status:
                raise NonFiniteError(f"{self.design.law} lateral step: " + (
                    "the information step has no finite solution" if status == 1
                    else "non-finite control output"))
            u0, u1 = kernel.views["u"].tolist()
        else:
            law = self._nominal if self._on_nominal else self.law
            x_p = np.array([beta, p, r, phi])
            command = np.array([beta_cmd, phi_cmd])
            x = np.concatenate([x_p, self.z])
            self._x, self._r = x, command
            u = law.step(x, command, np.array([aileron, rudder]))
            self._u = u
            if not hold:
                self.z = self.z + self.design.dt * (command - E_P @ x_p)
            u0, u1 = float(u[0]), float(u[1])
        if self._fade is not None:
            self._fade[2] = max(0.0, self._fade[2] - 1.0)
            du0, du1 = self._fading()
            u0, u1 = u0 + du0, u1 + du1
        return u0, u1

    def _fading(self) -> tuple[float, float]:
        """The part of the last fall back's adaptive contribution still added."""
        if self._fade is None:
            return 0.0, 0.0
        share = self._fade[2] / self._fade_frames
        return share * self._fade[0], share * self._fade[1]

    def retune(self, gains: RangedGains) -> None:
        """Fly the law's gains ``gains`` (its own gains dataclass) from the next step, every
        state kept (weights, filters, information matrices, reference models, integrators)."""
        law = self.design.law
        if not isinstance(gains, type(self.design.gains.of(law))):
            raise TypeError(f"{law} takes {type(self.design.gains.of(law)).__name__}, got "
                            f"{type(gains).__name__}")
        if self._on_nominal:
            raise ValueError("the lateral loop has fallen back to the nominal law: no gains")
        if law == "nominal":
            return
        design = replace(self.design, gains=replace(self.design.gains, **{law: gains}))
        if self._law_kernel is not None:
            self._law_kernel.set_law(design.build_law())
        else:
            self.law.retune(design.build_law())
        self.design = design

    def fall_back_to_nominal(self) -> None:
        """From the next step fly the nominal law (Eq 2.4 on the integrator-augmented design:
        u = -K [x_p, z], the baseline every adaptive law of the registry adds to), the
        integrators kept. The adaptive contribution of the last step (its command minus the
        nominal command at the same state) is added, held, and faded linearly to zero over
        ``FALLBACK_FADE_S``, so that the surfaces do not jump."""
        if self._on_nominal:
            return
        if self._law_kernel is not None:
            v = self._law_kernel.views
            x, r, u = v["x"].copy(), v["cmd"].copy(), v["u"].copy()
            self._nominal_kernel.views["z"][:] = v["z"]
        else:
            x, r, u = self._x, self._r, self._u
        du = u - self.design.design().nominal(x, r) + np.array(self._fading())
        self._fade = [float(du[0]), float(du[1]), self._fade_frames + 1.0]
        self._on_nominal = True

    def resume_law(self) -> None:
        """After ``fall_back_to_nominal``, fly the design's law again from the next step,
        started afresh as at an engagement (weights 0, reference model and filters from that
        sample: its command is the nominal one), the integrators kept; a fade not finished goes
        on."""
        if not self._on_nominal:
            return
        if self._law_kernel is not None:
            self._law_kernel.state[:] = self._fresh
            self._law_kernel.views["z"][:] = self._nominal_kernel.views["z"]
        else:
            self.law = self.design.build_law()
        self._on_nominal = False

    @property
    def fallen_back(self) -> bool:
        """Flying the nominal law since ``fall_back_to_nominal`` (and no ``resume_law``)."""
        return self._on_nominal

    def internals(self, prefix: str = "") -> dict[str, float | np.ndarray]:
        """The law's internals and the integrators z and the state x, each name after
        ``prefix`` (compiled: views on the kernel's state, valid until the next step)."""
        if self._law_kernel is not None:
            return (self._nominal_kernel if self._on_nominal
                    else self._law_kernel).internals(prefix)
        law = self._nominal if self._on_nominal else self.law
        out = {prefix + k: v for k, v in law.internals().items()}
        out[prefix + "z"] = self.z.copy()
        out[prefix + "x"] = self._x.copy()
        return out
