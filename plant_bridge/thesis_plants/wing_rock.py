"""The wing-rock plant of 3.4 (ref [76] of the thesis), with an optional true input delay:

    x' = [0 1; 0 0] x + [0; 1] [u(t - t_d) + Delta(x)],   x = [roll angle, roll rate] (rad, rad/s)
    Delta(x) = 0.2314 x1 + 0.6918 x2 - 0.6254 |x1| x2 + 0.095 |x2| x2 + 0.214 x1^3

and the design numbers of 3.4 (K_x = [2.46 2.22], K_r = 2.46, Q = I, omega_f = 8 rad/s,
100 Hz). Plain numpy: the example builds the law's basis and Design from these.
"""

from __future__ import annotations

import numpy as np

from .sim import SampledPlant

A = np.array([[0.0, 1.0], [0.0, 0.0]])
B = np.array([[0.0], [1.0]])
TRUE_WEIGHTS = np.array([0.2314, 0.6918, -0.6254, 0.095, 0.214])
BASIS_NAMES = ["x1", "x2", "|x1| x2", "|x2| x2", "x1^3"]
K_X = np.array([[2.46, 2.22]])
K_R = np.array([[2.46]])
Q = np.eye(2)
OMEGA_F = 8.0
DT = 0.01


def regressor(x: np.ndarray) -> np.ndarray:
    """phi(x) = [x1, x2, |x1| x2, |x2| x2, x1^3], the known basis of Delta (Assumption 2.2)."""
    x1, x2 = float(x[0]), float(x[1])
    return np.array([x1, x2, abs(x1) * x2, abs(x2) * x2, x1 * x1 * x1])


def regressor_functions() -> list:
    """The five basis functions one by one (for a FunctionBasis)."""
    return [lambda x: float(x[0]), lambda x: float(x[1]),
            lambda x: abs(float(x[0])) * float(x[1]),
            lambda x: abs(float(x[1])) * float(x[1]),
            lambda x: float(x[0]) ** 3]


def uncertainty(x: np.ndarray) -> float:
    """Delta(x) with the true weights."""
    return float(TRUE_WEIGHTS @ regressor(x))


def dynamics(t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
    """x' = A x + B [u + Delta(x)], ``u`` the input applied at the plant at time t."""
    x1, x2 = x[0], x[1]
    delta = (0.2314 * x1 + 0.6918 * x2 - 0.6254 * abs(x1) * x2 + 0.095 * abs(x2) * x2
             + 0.214 * x1 * x1 * x1)
    return np.array([x2, u[0] + delta])


def make_plant(x0: np.ndarray | None = None, delay_s: float = 0.0, dt: float = DT,
               substeps: int = 10) -> SampledPlant:
    """The wing rock sampled at ``dt`` (100 Hz in 3.4), input delayed by ``delay_s``
    (3.4.2), starting at ``x0`` (zero in 3.4)."""
    x0 = np.zeros(2) if x0 is None else np.asarray(x0, dtype=float)
    if x0.shape != (2,):
        raise ValueError(f"wing-rock state is [roll angle, roll rate], got shape {x0.shape}")
    return SampledPlant(dynamics, x0, m=1, dt=dt, substeps=substeps, delay_s=delay_s)
