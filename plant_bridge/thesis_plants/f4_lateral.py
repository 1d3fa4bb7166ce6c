"""F-4 Phantom II lateral linear model of 3.5.3 with the integrators of 3.5.4 and a matched
uncertainty, for the IR-MRAC example of 3.5 on the linear model (the thesis flew X-Plane).

States x = [beta, p, r, phi, z_beta, z_phi] (rad, rad/s; z = integral of command - output),
inputs u = [delta_a, delta_r] normalized by the 20 deg maximum deflection (|u_i| <= 1),
command r_c = [beta_cmd, phi_cmd]:

    x_p' = A_p x_p + B_p [u + Delta(x)],   z' = r_c - E_p x_p,   E_p = [[1,0,0,0],[0,0,0,1]]

i.e. x' = A x + B [u + Delta(x)] + E_r r_c with A = [A_p 0; -E_p 0], B = [B_p; 0], E_r = [0; I]
(3.5.4; the thesis calls E_r "B_r": with K_r = 0 the reference model's B_r is E_r).

Matched uncertainty (my choice; the X-Plane one is unknown, 3.5.5)::

    Delta_a = 0.60 beta + 0.35 p - 0.20 r + 0.40 |p| p + 0.02
    Delta_r = -1.00 beta + 0.20 p + 0.30 r + 0.50 |beta| beta

In physical terms: an effective dihedral change (0.6 * 8.48 = 5.1 rad/s^2 of roll acceleration
per rad of sideslip), 40 % loss of roll damping (0.35 * 8.48 of the 7.52), a nonlinear roll
damping term, an aileron trim offset of 0.4 deg, 26 % loss of weathercock stability
(1.0 * 3.94 of 15.15) and 15 % of yaw damping, and a nonlinear directional term. It keeps the
nominal closed loop stable but visibly degrades its bank tracking and coordination. The linear
part is in the span of the state regressors of 3.5.2's basis; the |p| p and |beta| beta parts
are not in the span of any regressor and are left to the bias and the kernels (which, at 3.5.2's
centers on the corners of [-2, 2]^4 with unit width, are below exp(-8) = 3e-4 within the flight
envelope: a residual, epsilon(x) of Remark 2.2).

The printed K (3.5.4) was checked: A_r = A - B K is Hurwitz with eigenvalues -18.58,
-2.59 +- 1.90j, -1.24, -1.31 +- 0.56j (slowest time constant 0.81 s), so it is used as
printed. Flipping the sign of its integrator columns (a garble one might suspect) makes it
unstable (+0.66, +0.56). The open-loop A_p has eigenvalues -7.49 (roll subsidence; the text
says 7.66 rad/s), -4.53 +- 1.96j (Dutch roll), -0.04 (spiral).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sim import SampledPlant

A_P = np.array([[-1.47, 0.0, -1.0, 0.075],
                [-18.85, -7.52, 2.89, 0.0],
                [15.15, 0.56, -7.61, 0.0],
                [0.0, 1.0, 0.0, 0.0]])
B_P = np.array([[0.0, -0.15],
                [8.48, -0.96],
                [-0.18, 3.94],
                [0.0, 0.0]])
E_P = np.array([[1.0, 0.0, 0.0, 0.0],
                [0.0, 0.0, 0.0, 1.0]])
K_PRINTED = np.array([[1.14, 1.15, -0.81, 4.14, -3.25, -3.02],
                      [-0.58, -0.69, 0.09, -1.32, 4.76, 0.97]])
STATE_NAMES = ("beta", "p", "r", "phi", "z_beta", "z_phi")
INPUT_NAMES = ("delta_a", "delta_r")
INPUT_LIMIT = 1.0  # normalized deflection (20 deg)
TRUE_AIRSPEED_MPS = 186.0
ALTITUDE_FT = 24000.0

# Delta(x) = W^T phi_true(x), phi_true = [beta, p, r, |p| p, |beta| beta, 1]
UNCERTAINTY_W = np.array([[0.60, -1.00],
                          [0.35, 0.20],
                          [-0.20, 0.30],
                          [0.40, 0.0],
                          [0.0, 0.50],
                          [0.02, 0.0]])


def augmented_matrices() -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A (6x6), B (6x2), E_r (6x2) of 3.5.4."""
    A = np.zeros((6, 6))
    A[:4, :4] = A_P
    A[4:, :4] = -E_P
    B = np.zeros((6, 2))
    B[:4] = B_P
    E_r = np.zeros((6, 2))
    E_r[4:] = np.eye(2)
    return A, B, E_r


def _phi_true(x: np.ndarray) -> np.ndarray:
    beta, p, r = x[0], x[1], x[2]
    return np.array([beta, p, r, abs(p) * p, abs(beta) * beta, 1.0])


@dataclass(frozen=True)
class F4LateralPlant:
    """The augmented F-4 lateral model with its matched uncertainty (module docstring)."""

    A: np.ndarray
    B: np.ndarray
    E_r: np.ndarray
    W: np.ndarray
    uncertain: bool = True

    @property
    def n(self) -> int:
        return 6

    @property
    def m(self) -> int:
        return 2

    def matched(self, x: np.ndarray) -> np.ndarray:
        """Delta(x) (2,), zero for the nominal plant."""
        if not self.uncertain:
            return np.zeros(2)
        return self.W.T @ _phi_true(np.asarray(x, dtype=float))

    def dynamics(self, t: float, x: np.ndarray, v: np.ndarray) -> np.ndarray:
        """x' for the held vector v = [u (2, saturated to +-1), r_c (2)]."""
        u = np.clip(v[:2], -INPUT_LIMIT, INPUT_LIMIT)
        return self.A @ x + self.B @ (u + self.matched(x)) + self.E_r @ v[2:]

    def plant(self, x0: np.ndarray | None = None, dt: float = 0.01,
              substeps: int = 2) -> SampledPlant:
        """Sampled plant whose held input is [u, r_c] (the command drives the integrators)."""
        x0 = np.zeros(6) if x0 is None else np.asarray(x0, dtype=float)
        if x0.shape != (6,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"F-4 lateral x0 must be 6 finite numbers, got {x0}")
        return SampledPlant(self.dynamics, x0, 4, dt=dt, substeps=substeps)


def f4_lateral_plant(uncertain: bool = True) -> F4LateralPlant:
    """The F-4 lateral model of 3.5.3-3.5.4 at 186 m/s, 24000 ft."""
    A, B, E_r = augmented_matrices()
    return F4LateralPlant(A=A, B=B, E_r=E_r, W=UNCERTAINTY_W.copy(), uncertain=uncertain)


def saturate(u: np.ndarray) -> np.ndarray:
    """The normalized surface limit |u_i| <= 1 (3.5.3)."""
    return np.clip(np.asarray(u, dtype=float), -INPUT_LIMIT, INPUT_LIMIT)
