"""The projection operator of Eq 2.20-2.22, for vectors and, column by column, for matrices.

With ``f(theta) = (||theta||^2 - v^2) / (2 eps v + eps^2)`` (Eq 2.22), Omega_0 = {f <= 0} is
the ball of radius v and Omega_1 = {f <= 1} the ball of radius v + eps (Eq 2.23).

Proj(theta, y) (Eq 2.21) equals y unless theta is outside Omega_0 and y points outward, where
the outward component of y is scaled down by f(theta), vanishing on the boundary of Omega_1.
In continuous time (Lemma 2.2) that keeps theta in Omega_1. A discrete step can still cross the
boundary when ``dt * ||y||`` is comparable to eps; ``projected_step`` then puts the new value
back on the boundary of Omega_1 along its own direction, which is the discrete counterpart of
Lemma 2.2's guarantee and is inactive for steps that stay inside.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .validation import require_positive


@dataclass(frozen=True)
class ProjectionBound:
    """Bounds of Eq 2.22: ``theta_max`` (v, radius of Omega_0) and ``epsilon`` (tolerance)."""

    theta_max: float
    epsilon: float

    def __post_init__(self) -> None:
        require_positive("projection theta_max", self.theta_max)
        require_positive("projection epsilon", self.epsilon)

    @property
    def outer_radius(self) -> float:
        """Radius of Omega_1 (Eq 2.23): v + eps."""
        return self.theta_max + self.epsilon

    def f(self, theta: np.ndarray) -> float:
        """The convex function of Eq 2.22."""
        v, e = self.theta_max, self.epsilon
        return (float(theta @ theta) - v * v) / (2.0 * e * v + e * e)

    def grad_f(self, theta: np.ndarray) -> np.ndarray:
        v, e = self.theta_max, self.epsilon
        return 2.0 * theta / (2.0 * e * v + e * e)


def proj(theta: np.ndarray, y: np.ndarray, bound: ProjectionBound) -> np.ndarray:
    """Proj(theta, y) of Eq 2.21 for a vector ``theta``."""
    theta = np.asarray(theta, dtype=float)
    y = np.asarray(y, dtype=float)
    f = bound.f(theta)
    g = bound.grad_f(theta)
    gy = float(g @ y)
    if f > 0.0 and gy > 0.0:
        return y - g * (gy * f / float(g @ g))
    return y


def proj_columns(Theta: np.ndarray, Y: np.ndarray, bound: ProjectionBound) -> np.ndarray:
    """Proj applied column by column, for a weight matrix (each column one input channel)."""
    Theta = np.atleast_2d(np.asarray(Theta, dtype=float))
    Y = np.atleast_2d(np.asarray(Y, dtype=float))
    if Theta.shape != Y.shape:
        raise ValueError(f"projection shapes differ: theta {Theta.shape}, y {Y.shape}")
    return np.column_stack([proj(Theta[:, j], Y[:, j], bound) for j in range(Theta.shape[1])])


def clamp_to_outer(Theta: np.ndarray, bound: ProjectionBound) -> np.ndarray:
    """Put every column of ``Theta`` that lies outside Omega_1 back on its boundary."""
    Theta = np.array(Theta, dtype=float)
    cols = Theta if Theta.ndim == 2 else Theta[:, None]
    norms = np.linalg.norm(cols, axis=0)
    outside = norms > bound.outer_radius
    cols[:, outside] *= bound.outer_radius / norms[outside]
    return Theta


def projected_step(Theta: np.ndarray, Y: np.ndarray, dt: float, bound: ProjectionBound):
    """One Euler step ``Theta + dt Proj(Theta, Y)`` that never leaves Omega_1 (columns)."""
    Theta = np.asarray(Theta, dtype=float)
    if Theta.ndim == 1:
        return clamp_to_outer(Theta + dt * proj(Theta, Y, bound), bound)
    return clamp_to_outer(Theta + dt * proj_columns(Theta, Y, bound), bound)
