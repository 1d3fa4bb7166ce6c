"""The lateral loop: sideslip and bank through aileron and rudder (3.5.3-3.5.4).

States x_p = [beta, p, r, phi] (rad, rad/s), inputs u = [aileron, rudder] as normalized
deflections *from trim*. Integrators on the sideslip and bank errors (3.5.4),
``z' = [beta_cmd, phi_cmd] - [beta, phi]``, make the design state x = [x_p, z] with
``A = [[A_p, 0], [-E_p, 0]]``, ``B = [B_p; 0]`` and the command entering the plant directly
through ``E_r = [0; I]`` (so B_r = E_r, K_r = 0). The nominal gain is LQR on (A, B); the
reference model is A_r = A - B K (matching by construction). The adaptive element is one of the
laws of ``companion.control`` with the basis of 3.5.2 (states + bias + RBF, the RBF over the
four plant states scaled by their expected ranges).

Anti-windup: while a surface is saturated or rate limited the integrators hold their value;
the laws' filters are fed the input the autopilot really applied, so their uncertainty
estimate stays consistent through saturation.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .control.bases import Basis, grid_centers, states_rbf_bias
from .control.cmrac import CMRAC
from .control.design import Design, lqr
from .control.ir_mrac import IRMRAC
from .control.law import Law
from .control.mrac import StandardMRAC
from .control.nominal import NominalLaw

STATES = ("beta", "p", "r", "phi")
INPUTS = ("aileron", "rudder")
LAWS = ("nominal", "mrac", "cmrac", "ir_mrac")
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

    def design(self) -> Design:
        A, B, E_r = augment(self.A_p, self.B_p)
        return Design(A, B, self.K, np.zeros((2, 2)), self.Q, E_r)

    def basis(self) -> Basis:
        """3.5.2: [x (6), 1, RBF over the scaled plant states on a per_axis^4 grid]."""
        centers = grid_centers([-1.0] * 4, [1.0] * 4, self.rbf_per_axis)
        return states_rbf_bias(6, centers, self.rbf_width, select=[0, 1, 2, 3],
                               scale=self.rbf_scale)

    def build_law(self) -> Law:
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
