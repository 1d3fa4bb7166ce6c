"""Regressor bases phi(x): known functions, an RBF grid with a bias unit, and concatenations.

A basis maps the state x (n,) to the regressor phi(x) (s,). Section 3.5.2 (and 5.1b) builds
phi = [x_1 .. x_n, 1, exp(-||x - c_i||^2 / (2 mu_i^2)) ...]: the states for the linear part of
the uncertainty, a bias unit, and Gaussian kernels for the nonlinear part.
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import numpy as np

from .validation import require_finite, require_positive


class Basis:
    """A regressor vector-function with a fixed size and a name for every element."""

    size: int
    names: list[str]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class FunctionBasis(Basis):
    """Known regressors, each a scalar function of the state (Assumption 2.2)."""

    def __init__(self, functions: Sequence[Callable[[np.ndarray], float]],
                 names: Sequence[str] | None = None) -> None:
        if not functions:
            raise ValueError("a function basis needs at least one function")
        self.functions = list(functions)
        self.size = len(self.functions)
        self.names = list(names) if names else [f"phi{i}" for i in range(self.size)]
        if len(self.names) != self.size:
            raise ValueError(f"{self.size} functions but {len(self.names)} names")

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.array([f(x) for f in self.functions], dtype=float)


class StateBasis(Basis):
    """phi(x) = x (or the selected entries of x)."""

    def __init__(self, n: int, indices: Sequence[int] | None = None,
                 names: Sequence[str] | None = None) -> None:
        self.indices = np.arange(n) if indices is None else np.asarray(indices, dtype=int)
        if self.indices.size == 0 or self.indices.min() < 0 or self.indices.max() >= n:
            raise ValueError(f"state basis indices must lie in 0..{n - 1}, got {self.indices}")
        self.size = int(self.indices.size)
        self.names = list(names) if names else [f"x{i}" for i in self.indices]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x, dtype=float)[self.indices]


class BiasBasis(Basis):
    """The bias unit phi = 1 (3.5.2)."""

    size = 1
    names = ["bias"]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.ones(1)


class RBFBasis(Basis):
    """Gaussian kernels exp(-||z - c_i||^2 / (2 mu_i^2)), z = x[select] / scale (3.5.2).

    ``select`` picks which state entries the kernels see (all by default); ``scale`` divides
    them first, so that one width fits states of different units (a sideslip of 0.1 rad and
    a roll rate of 1 rad/s); the thesis's F-4 grid uses the states as they are.
    """

    def __init__(self, centers: np.ndarray, widths: float | np.ndarray,
                 select: Sequence[int] | None = None,
                 scale: Sequence[float] | None = None) -> None:
        self.centers = np.atleast_2d(np.asarray(centers, dtype=float))
        require_finite("RBF centers", self.centers)
        widths = np.broadcast_to(np.asarray(widths, dtype=float), (self.centers.shape[0],))
        for w in widths:
            require_positive("RBF width", w)
        self._inv_two_mu2 = 1.0 / (2.0 * widths**2)
        self.select = None if select is None else np.asarray(select, dtype=int)
        self.inv_scale = None
        if scale is not None:
            scale = require_finite("RBF scale", scale)
            if scale.shape != (self.centers.shape[1],) or np.any(scale <= 0):
                raise ValueError(f"RBF scale must be {self.centers.shape[1]} positive numbers, "
                                 f"got {scale}")
            self.inv_scale = 1.0 / scale
        self.size = self.centers.shape[0]
        self.names = [f"rbf{i}" for i in range(self.size)]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        z = np.asarray(x, dtype=float)
        if self.select is not None:
            z = z[self.select]
        if self.inv_scale is not None and z.shape == self.inv_scale.shape:
            z = z * self.inv_scale
        if z.shape != (self.centers.shape[1],):
            raise ValueError(f"RBF basis expects {self.centers.shape[1]} inputs, got {z.shape}")
        d2 = np.sum((self.centers - z) ** 2, axis=1)
        return np.exp(-d2 * self._inv_two_mu2)


def grid_centers(lower: Sequence[float], upper: Sequence[float], per_axis: int) -> np.ndarray:
    """Centers uniformly distributed over a box: ``per_axis`` points on each axis, the box's
    edges included (3.5.2 places 16 centers over [-2, 2]^4: ``per_axis=2``)."""
    if per_axis < 1:
        raise ValueError(f"per_axis must be >= 1, got {per_axis}")
    lower = np.asarray(lower, dtype=float)
    upper = np.asarray(upper, dtype=float)
    if lower.shape != upper.shape or np.any(upper < lower):
        raise ValueError(f"grid box needs lower <= upper of equal length: {lower}, {upper}")
    axes = [np.linspace(lo, hi, per_axis) if per_axis > 1 else np.array([(lo + hi) / 2])
            for lo, hi in zip(lower, upper, strict=True)]
    return np.array(list(itertools.product(*axes)))


class ConcatBasis(Basis):
    """Several bases stacked: e.g. states + bias + RBF (3.5.2)."""

    def __init__(self, *bases: Basis) -> None:
        if not bases:
            raise ValueError("concatenation of no bases")
        self.bases = bases
        self.size = sum(b.size for b in bases)
        self.names = [n for b in bases for n in b.names]

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return np.concatenate([b(x) for b in self.bases])


def states_rbf_bias(n: int, centers: np.ndarray, width: float,
                    select: Sequence[int] | None = None,
                    scale: Sequence[float] | None = None) -> ConcatBasis:
    """The basis of 3.5.2: [x_1..x_n, 1, RBF kernels]."""
    return ConcatBasis(StateBasis(n), BiasBasis(), RBFBasis(centers, width, select, scale))
