"""The uncertain systems of the CG-MRAC examples (5.6.1 and 5.6.2, Eq 5.1 / 5.22):

    x' = A x + B [u + W^T phi(x)] + D Delta_u(x),    y = x_1

with the matched uncertainty W^T phi(x) and the unmatched uncertainty Delta_u(x) exactly as
printed. The controller is told A, B, D and the structure of phi (Assumption 5.1a), never W
or Delta_u; those live only here, in the plant.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from .sim import SampledPlant


@dataclass(frozen=True)
class UnmatchedSystem:
    """A plant of Eq 5.1 with a known structure phi and the true W and Delta_u."""

    name: str
    A: np.ndarray
    B: np.ndarray
    D: np.ndarray
    W: np.ndarray
    phi: Callable[[np.ndarray], np.ndarray]
    phi_names: tuple[str, ...]
    delta_u: Callable[[np.ndarray], float]
    rhs: Callable[[np.ndarray, float], np.ndarray]

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    def matched(self, x: np.ndarray) -> np.ndarray:
        """The matched uncertainty Delta(x) = W^T phi(x) (m,)."""
        return self.W.T @ self.phi(np.asarray(x, dtype=float))

    def unmatched(self, x: np.ndarray) -> np.ndarray:
        """The unmatched uncertainty Delta_u(x) (1,)."""
        return np.array([self.delta_u(np.asarray(x, dtype=float))])

    def dynamics(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Eq 5.1: x' = A x + B [u + Delta(x)] + D Delta_u(x) (written out in scalars for
        speed; ``matrix_dynamics`` is the same in matrix form)."""
        try:
            return self.rhs(x, float(u[0]))
        except OverflowError as exc:
            raise FloatingPointError(f"{self.name}: state diverged ({exc}) at x = {x}") from exc

    def matrix_dynamics(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """Eq 5.1 in matrix form."""
        return (self.A @ x + self.B @ (np.asarray(u, dtype=float) + self.matched(x))
                + self.D @ self.unmatched(x))

    def plant(self, x0: np.ndarray | None = None, dt: float = 0.01, substeps: int = 10,
              delay_s: float = 0.0) -> SampledPlant:
        """The system sampled at ``dt`` (control held between samples, RK4 sub-steps)."""
        x0 = np.zeros(self.n) if x0 is None else np.asarray(x0, dtype=float)
        if x0.shape != (self.n,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"{self.name}: x0 must be {self.n} finite numbers, got {x0}")
        return SampledPlant(self.dynamics, x0, self.m, dt=dt, substeps=substeps,
                            delay_s=delay_s)


def _phi_second(x: np.ndarray) -> np.ndarray:
    return np.array([1.0, abs(x[0]) * x[1], abs(x[1]) * x[1], x[0] ** 3])


def _delta_u_second(x: np.ndarray) -> float:
    return float(-0.65 * x[0] ** 2 + 0.8 * np.sin(x[1]) + 0.3 * x[0])


def _rhs_second(x: np.ndarray, u: float) -> np.ndarray:
    x1, x2 = float(x[0]), float(x[1])
    delta = -1.23 + 0.78 * abs(x1) * x2 - 0.62 * abs(x2) * x2 + 1.02 * x1**3
    delta_u = -0.65 * x1 * x1 + 0.8 * math.sin(x2) + 0.3 * x1
    return np.array([x2 + delta_u, 2.0 * x1 + 4.0 * x2 + u + delta])


def _phi_third(x: np.ndarray) -> np.ndarray:
    return np.array([1.0, x[0] * x[1], x[1] ** 2, x[0] ** 3, x[1] * x[2] ** 2])


def _delta_u_third(x: np.ndarray) -> float:
    return float(-0.26 * x[0] ** 2 - 0.32 * x[1] * x[2] - 0.12 * x[0] * x[2] ** 2)


def _rhs_third(x: np.ndarray, u: float) -> np.ndarray:
    x1, x2, x3 = float(x[0]), float(x[1]), float(x[2])
    delta = -1.2 + 0.8 * x1 * x2 - 0.6 * x2 * x2 + 1.0 * x1**3 + 0.4 * x2 * x3 * x3
    delta_u = -0.26 * x1 * x1 - 0.32 * x2 * x3 - 0.12 * x1 * x3 * x3
    return np.array([x2 + delta_u, x3, 2.0 * x1 + x2 + x3 + u + delta])


def second_order_system() -> UnmatchedSystem:
    """5.6.1 (Eq 5.22): A = [0 1; 2 4], B = [0; 1], D = [1; 0],
    W = [-1.23 0.78 -0.62 1.02]^T, phi = [1, |x1| x2, |x2| x2, x1^3]^T,
    Delta_u = -0.65 x1^2 + 0.8 sin(x2) + 0.3 x1."""
    return UnmatchedSystem(
        name="5.6.1 second-order system",
        A=np.array([[0.0, 1.0], [2.0, 4.0]]),
        B=np.array([[0.0], [1.0]]),
        D=np.array([[1.0], [0.0]]),
        W=np.array([[-1.23], [0.78], [-0.62], [1.02]]),
        phi=_phi_second,
        phi_names=("1", "|x1|x2", "|x2|x2", "x1^3"),
        delta_u=_delta_u_second,
        rhs=_rhs_second,
    )


def third_order_system() -> UnmatchedSystem:
    """5.6.2: A = [0 1 0; 0 0 1; 2 1 1], B = [0; 0; 1], D = [1; 0; 0],
    W = [-1.2 0.8 -0.6 1.0 0.4]^T, phi = [1, x1 x2, x2^2, x1^3, x2 x3^2]^T,
    Delta_u = -0.26 x1^2 - 0.32 x2 x3 - 0.12 x1 x3^2."""
    return UnmatchedSystem(
        name="5.6.2 third-order system",
        A=np.array([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [2.0, 1.0, 1.0]]),
        B=np.array([[0.0], [0.0], [1.0]]),
        D=np.array([[1.0], [0.0], [0.0]]),
        W=np.array([[-1.2], [0.8], [-0.6], [1.0], [0.4]]),
        phi=_phi_third,
        phi_names=("1", "x1x2", "x2^2", "x1^3", "x2x3^2"),
        delta_u=_delta_u_third,
        rhs=_rhs_third,
    )
