"""First-order roll dynamics with unknown aileron effectiveness (thesis 4.3).

Eq 4.23: ``p' = L_p p + L_delta Lambda [u + Delta(p)]`` with L_p = -1, L_delta = 1,
``Delta(p) = 0.2 + p|p| = w^T phi_w(p)``, ``phi_w = [1, p|p|]``, ``w = [0.2, 1]`` and
Lambda = 0.2 (80 % loss of aileron control). The uncertainty reads as a wrong roll-mode time
constant plus a constant wind moment trying to roll the aircraft.

4.3.2 augments the integrator ``x_i' = -p + r`` (the command r enters the plant directly):
``[p, x_i]' = [[L_p, 0], [-1, 0]] [p, x_i] + [L_delta, 0]^T Lambda [u + Delta(p)] + [0, 1]^T r``.

Plain numpy: the dynamics, the matrices the designs are built from and the regressor phi_w.
Both plants run on ``SampledPlant`` (control held between samples, RK4 sub-steps).
"""

from __future__ import annotations

import numpy as np

from .sim import SampledPlant

L_P = -1.0
"""Roll damping L_p (1/s), Eq 4.23."""
L_DELTA = 1.0
"""Aileron control derivative L_delta, Eq 4.23."""
LAMBDA_LOSS = 0.2
"""Control effectiveness with 80 % aileron loss (4.3.1)."""
W_TRUE = np.array([0.2, 1.0])
"""Weights of Delta(p) = 0.2 + p|p| on phi_w = [1, p|p|]."""


def roll_phi_w(x: np.ndarray) -> np.ndarray:
    """phi_w = [1, p|p|] with p = x[0] (both roll plants)."""
    p = float(x[0])
    return np.array([1.0, p * abs(p)])


ROLL_PHI_W_NAMES = ["bias", "p|p|"]


def _check_effectiveness(Lambda: float) -> float:
    Lambda = float(Lambda)
    if not np.isfinite(Lambda) or Lambda <= 0:
        raise ValueError(f"roll control effectiveness Lambda must be positive, got {Lambda}")
    return Lambda


def _check_w(w) -> np.ndarray:
    w = np.asarray(w, dtype=float)
    if w.shape != (2,) or not np.all(np.isfinite(w)):
        raise ValueError(f"roll uncertainty weights w must be 2 finite numbers, got {w}")
    return w


def roll_matrices(L_p: float = L_P, L_delta: float = L_DELTA) -> tuple[np.ndarray, np.ndarray]:
    """Known A, B of Eq 4.23 (1 x 1)."""
    return np.array([[L_p]]), np.array([[L_delta]])


def roll_integrator_matrices(L_p: float = L_P, L_delta: float = L_DELTA
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Known A, B and the command matrix E_r of the integrator-augmented roll (4.3.2)."""
    A = np.array([[L_p, 0.0], [-1.0, 0.0]])
    B = np.array([[L_delta], [0.0]])
    E_r = np.array([[0.0], [1.0]])
    return A, B, E_r


def roll_dynamics(Lambda: float = LAMBDA_LOSS, w=W_TRUE, L_p: float = L_P,
                  L_delta: float = L_DELTA):
    """f(t, x, u) of Eq 4.23 for ``SampledPlant``."""
    Lambda = _check_effectiveness(Lambda)
    w = _check_w(w)

    def f(t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        p = x[0]
        delta = w[0] + w[1] * p * abs(p)
        return np.array([L_p * p + L_delta * Lambda * (u[0] + delta)])

    return f


def make_roll_plant(Lambda: float = LAMBDA_LOSS, w=W_TRUE, p0: float = 0.0, dt: float = 0.01,
                    substeps: int = 4, delay_s: float = 0.0) -> SampledPlant:
    """The roll of Eq 4.23 sampled at ``dt`` (the thesis: 100 Hz)."""
    return SampledPlant(roll_dynamics(Lambda, w), np.array([p0]), 1, dt, substeps, delay_s)


class RollWithIntegrator:
    """The integrator-augmented roll of 4.3.2, state [p, x_i].

    The command r drives the integrator inside the plant; it is held between samples like
    the control (``step(u, r)``), as a digital integrator of the tracking error would be.
    """

    def __init__(self, Lambda: float = LAMBDA_LOSS, w=W_TRUE, p0: float = 0.0,
                 dt: float = 0.01, substeps: int = 4, delay_s: float = 0.0,
                 L_p: float = L_P, L_delta: float = L_DELTA) -> None:
        Lambda = _check_effectiveness(Lambda)
        w = _check_w(w)
        self._r_held = 0.0

        def f(t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
            p = x[0]
            delta = w[0] + w[1] * p * abs(p)
            return np.array([L_p * p + L_delta * Lambda * (u[0] + delta), -p + self._r_held])

        self.sim = SampledPlant(f, np.array([p0, 0.0]), 1, dt, substeps, delay_s)

    @property
    def x(self) -> np.ndarray:
        return self.sim.x.copy()

    @property
    def applied_mean(self) -> np.ndarray:
        return self.sim.applied_mean

    def step(self, u: np.ndarray, r: float) -> np.ndarray:
        """Hold ``u`` and the command ``r`` over one sample; return the next state."""
        r = float(np.asarray(r, dtype=float).reshape(-1)[0])
        if not np.isfinite(r):
            raise ValueError(f"roll command r is not finite: {r}")
        self._r_held = r
        return self.sim.step(u)
