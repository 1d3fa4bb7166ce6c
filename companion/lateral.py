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

from dataclasses import dataclass, field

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
from .control.cmrac import CMRAC
from .control.design import Design, lqr
from .control.ir_mrac import IRMRAC
from .control.law import Internals, Law
from .control.mrac import StandardMRAC
from .control.nominal import NominalLaw
from .control.projection import ProjectionBound

STATES = ("beta", "p", "r", "phi")
INPUTS = ("aileron", "rudder")
LAWS = ("nominal", "mrac", "cmrac", "ir_mrac", "cg_mrac")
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


# Chapter 7's tunables, read from [lateral.gains] under these names (prefixed cg_, so that one
# controller file holds both sets); a file without them flies these values.
# - Eq 7.29: bank chain omega 1.7 rad/s, zeta 1: 10-90 % bank rise 1.98 s without overshoot,
#   as the LQR reference model's (1.98 s) on the c172p; sideslip chain 3 rad/s, zeta 1.
# - 7.4.1's gains (Gamma_m = gamma_1 = mu_1 = k_lambda = Gamma_f = 10, Gamma_u =
#   Gamma_Lambda = 1, governors Gamma_0 = 5, Gamma_1 = 15) except omega_f: 8 rad/s instead of
#   5 (ir_mrac's value). Measured on the c172p: default flight in process (bank RMS vs the
#   reference before / after the aileron loss) and ``mission.margin`` (MAVLink, 40 s, bank RMS
#   at 0.1 s actuator delay; margin: largest delay with RMS <= 5 deg): omega_f 5: 0.043 /
#   0.244 deg; 8: 0.033 / 0.183 deg, 2.0 deg, margin 0.1375-0.15 s; 16: 0.024 / 0.120 deg,
#   3.9 deg, margin 0.125-0.1375 s; 30: 0.020 / 0.087 deg. 8 keeps the larger delay margin
#   (ir_mrac's: 0.0375-0.05 s). k_lambda 20 (omega_f 16) tracks better (0.017 / 0.063) but
#   fails the in-process 0.1375 s delay flight (6.4 deg) that omega_f 16 alone holds (3.2);
#   k_lambda 3 is worse everywhere (0.087 / 0.512); Gamma_m 30: 0.032 / 0.177, not worth it.
# - Projection bounds (not in the text): ||W_m col|| <= 10, ||W_u col|| <= 1,
#   ||Lambda_hat - 1|| <= 0.8, tolerances 10 %; the default flight reaches 1.03, 0.04, 0.07.
CG_MRAC_GAINS = {
    "cg_omega_phi": 1.7, "cg_zeta_phi": 1.0,     # bank chain (aileron) of Eq 7.29
    "cg_omega_beta": 3.0, "cg_zeta_beta": 1.0,   # sideslip chain (rudder)
    "cg_Gamma_m": 10.0, "cg_Gamma_u": 1.0, "cg_Gamma_Lambda": 1.0, "cg_gamma_1": 10.0,
    "cg_mu_1": 10.0, "cg_omega_f": 8.0, "cg_k_lambda": 10.0,
    "cg_Gamma_0": 5.0, "cg_Gamma_1": 15.0, "cg_Gamma_f": 10.0,
    "cg_W_m_max": 10.0, "cg_W_u_max": 1.0, "cg_Lambda_max": 0.8,
}


def steady_state_map(A_p: np.ndarray, B_p: np.ndarray) -> np.ndarray:
    """S (4x2) with x_p* = S [beta_cmd, phi_cmd] the trimmed state of the linear model,
    A_p x_p* + B_p u* = 0 with E_p x_p* = the command (a steady sideslip / coordinated turn)."""
    M = np.block([[A_p, B_p], [E_P, np.zeros((2, 2))]])
    if np.linalg.matrix_rank(M) < 6:
        raise ValueError("the lateral model has no unique steady state for a [beta, phi] command")
    return np.linalg.solve(M, np.vstack([np.zeros((4, 2)), np.eye(2)]))[:4]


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

    def internals(self) -> Internals:
        inner = self.inner.internals()
        T_inv = self.ccf.T_inv
        out: Internals = {f"{k}_ccf": v for k, v in inner.items()
                          if k in ("x_r", "x_m", "e", "e_m")}
        out.update({k: v for k, v in inner.items() if k not in ("x_r", "x_m", "e", "e_m")})
        out["x_r"] = T_inv @ inner["x_r"]
        out["x_m"] = T_inv @ inner["x_m"]
        out["e"] = T_inv @ (inner["x_r"] - self._x_ccf)
        out["Delta_hat"] = inner["Delta_m_hat"]
        out["Delta_f"] = inner["Y"]
        out["W_hat"] = inner["W_m_hat"]
        return out


def lqr_gain(A_p, B_p, state_weights, input_weights) -> np.ndarray:
    """The nominal lateral gain K (2x6) by LQR on the integrator-augmented model."""
    A, B, _ = augment(A_p, B_p)
    return lqr(A, B, np.diag(state_weights), np.diag(input_weights))


@dataclass(frozen=True)
class LateralDesign:
    """Everything the lateral loop is built from (written by ``mission design``)."""

    A_p: np.ndarray
    B_p: np.ndarray
    K: np.ndarray
    Q: np.ndarray
    dt: float
    law: str = "ir_mrac"
    gains: dict[str, float] = field(default_factory=dict)
    rbf_scale: tuple[float, float, float, float] = (0.1, 0.5, 0.3, 0.5)
    rbf_per_axis: int = 2
    rbf_width: float = 1.0

    def __post_init__(self) -> None:
        if self.law not in LAWS:
            raise ValueError(f"lateral law must be one of {', '.join(LAWS)}, got {self.law!r}")
        unknown = sorted(k for k in self.gains if k.startswith("cg_") and k not in CG_MRAC_GAINS)
        if unknown:
            raise ValueError(f"unknown cg_mrac gain(s) {', '.join(unknown)}; known: "
                             f"{', '.join(CG_MRAC_GAINS)}")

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
        g = {**CG_MRAC_GAINS, **self.gains}
        return lateral_ccf_design(self.A_p, self.B_p, (g["cg_omega_phi"], g["cg_omega_beta"]),
                                  (g["cg_zeta_phi"], g["cg_zeta_beta"]), np.eye(4))

    def build_cg_mrac(self) -> CCFLateralLaw:
        """Chapter 7's law: phi_delta = [x_p / scale, 1], phi_theta = phi_u = the 3.5.2 RBF
        grid, all evaluated on T^-1 x (``MappedBasis``) with the states scaled by rbf_scale."""
        g = {**CG_MRAC_GAINS, **self.gains}
        ccf = self.ccf()
        to_scaled = np.diag(1.0 / np.asarray(self.rbf_scale, float)) @ ccf.T_inv
        delta = MappedBasis(ConcatBasis(StateBasis(4, names=list(STATES)), BiasBasis()),
                            to_scaled)
        rbf = MappedBasis(RBFBasis(grid_centers([-1.0] * 4, [1.0] * 4, self.rbf_per_axis),
                                   self.rbf_width), to_scaled)
        gains = GainsCh7(Gamma_m=g["cg_Gamma_m"], Gamma_u=g["cg_Gamma_u"],
                         Gamma_Lambda=g["cg_Gamma_Lambda"], gamma_1=g["cg_gamma_1"],
                         mu_1=g["cg_mu_1"], omega_f=g["cg_omega_f"], k_lambda=g["cg_k_lambda"],
                         W_m_bound=ProjectionBound(g["cg_W_m_max"], 0.1 * g["cg_W_m_max"]),
                         W_u_bound=ProjectionBound(g["cg_W_u_max"], 0.1 * g["cg_W_u_max"]),
                         Lambda_bound=ProjectionBound(g["cg_Lambda_max"], 0.1))
        inner = LateralCGMRAC(ccf.design, ccf.D_0, delta, rbf, rbf, gains,
                              (g["cg_Gamma_0"], g["cg_Gamma_1"]), g["cg_Gamma_f"], self.dt)
        return CCFLateralLaw(inner, ccf, steady_state_map(self.A_p, self.B_p), self.dt)

    def build_law(self) -> Law:
        if self.law == "cg_mrac":
            return self.build_cg_mrac()
        design, g, dt = self.design(), self.gains, self.dt
        if self.law == "nominal":
            return NominalLaw(design, dt)
        basis = self.basis()
        if self.law == "mrac":
            return StandardMRAC(design, basis, g.get("Gamma", 2.0), dt)
        if self.law == "cmrac":
            return CMRAC(design, basis, g.get("Gamma", 2.0), g.get("gamma_c", 1.0),
                         g.get("omega_f", 8.0), dt)
        return IRMRAC(design, basis, g.get("Gamma", 2.0), g.get("gamma_1", 1.0),
                      g.get("gamma_2", 20.0), g.get("gamma_m", 20.0), g.get("omega_f", 8.0), dt)


class LateralLoop:
    """One lateral control step per telemetry frame."""

    def __init__(self, design: LateralDesign) -> None:
        self.design = design
        self.law = design.build_law()
        self.z = np.zeros(2)
        self._x = np.zeros(6)

    def step(self, x_p: np.ndarray, command: np.ndarray, applied: np.ndarray,
             hold_integrators: bool) -> np.ndarray:
        """u (aileron, rudder from trim) for the measured x_p, the [beta, phi] command and the
        input the autopilot applied over the last frame (from trim)."""
        x = np.concatenate([x_p, self.z])
        self._x = x
        u = self.law.step(x, command, applied)
        if not hold_integrators:
            self.z = self.z + self.design.dt * (command - E_P @ x_p)
        return u

    def internals(self) -> dict[str, float | np.ndarray]:
        out = dict(self.law.internals())
        out["z"] = self.z.copy()
        out["x"] = self._x.copy()
        return out
