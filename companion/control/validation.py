"""Checks shared by the control modules: a clear exception naming what is wrong, never a NaN."""

from __future__ import annotations

import numpy as np


class NonFiniteError(ValueError):
    """A number the loop cannot use reached it: NaN or inf in a state, command, input or
    weight (or telemetry outside every model, e.g. air data beyond the atmosphere's)."""


def require_finite(name: str, value) -> np.ndarray:
    """Return ``value`` as a float array, or raise NonFiniteError naming it."""
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} is not finite: {arr}")
    return arr


def require_positive(name: str, value: float) -> float:
    """Return ``value`` as a float, or raise ValueError unless it is finite and > 0."""
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise ValueError(f"{name} must be positive and finite, got {value}")
    return v


def require_shape(name: str, value, shape: tuple[int, ...]) -> np.ndarray:
    """Return ``value`` as a float array of exactly ``shape``, or raise ValueError."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ValueError(f"{name} must have shape {shape}, got {arr.shape}")
    return arr


def require_spd(name: str, M, tol: float = 1e-12) -> np.ndarray:
    """Return ``M`` if it is symmetric positive definite, else raise ValueError."""
    M = np.atleast_2d(np.asarray(M, dtype=float))
    if M.shape[0] != M.shape[1]:
        raise ValueError(f"{name} must be square, got {M.shape}")
    if not np.allclose(M, M.T, atol=1e-9 * max(1.0, np.abs(M).max())):
        raise ValueError(f"{name} must be symmetric")
    eig = np.linalg.eigvalsh(M)
    if eig.min() <= tol * max(1.0, eig.max()):
        raise ValueError(f"{name} must be positive definite (smallest eigenvalue {eig.min():.3g})")
    return M
