"""Flight-path-angle PI loop (6.3.2): theta_cmd = (K_p + K_i / s)(gamma_cmd - gamma).

Gains by the text's rule, computed from the model: the PI zero -K_i/K_p cancels the slow pole
of gamma(s)/theta_cmd(s) of the SAS-augmented short-period model, and K_p puts the loop's
crossover at omega_gamma, at least five times below omega_sp,d ([103]).

The slow pole: A_sp,d is block-triangular (the inversion makes theta, q independent of alpha),
so its eigenvalues are the designed pitch pair and A_sp,d[0, 0], the path (alpha) lag of the
airframe with the pitch loop closed. That real pole is the one the zero cancels; the design
checks that it is real, stable and slower than the pitch pair.

Anti-windup: conditional integration. The integrator is frozen over a sample whose theta
command was clipped by the pitch limits and whose error would drive it further into the limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import FlightPathParams
from .pitch_sas import PitchSASDesign


@dataclass(frozen=True)
class FlightPathGains:
    K_p: float
    K_i: float
    slow_pole: float
    omega_gamma: float


def gamma_over_theta_cmd(sas: PitchSASDesign, s: complex) -> complex:
    """gamma(s)/theta_cmd(s) = C_gamma (s I - A_sp,d)^-1 B_sp,d, gamma = theta - alpha."""
    C_gamma = np.array([-1.0, 1.0, 0.0])
    return complex(C_gamma @ np.linalg.solve(s * np.eye(3) - sas.A_sp_d, sas.B_sp_d[:, 0]))


def design_flight_path_pi(sas: PitchSASDesign, params: FlightPathParams) -> FlightPathGains:
    """K_p, K_i from the rule of 6.3.2 (zero on the slow pole, crossover at omega_gamma)."""
    if params.omega_gamma * params.separation > sas.omega_sp_d:
        raise ValueError(f"omega_gamma ({params.omega_gamma}) must be at least "
                         f"{params.separation} times below omega_sp_d ({sas.omega_sp_d})")
    pole = float(sas.A_sp_d[0, 0])
    if pole >= 0.0:
        raise ValueError(f"the path-lag pole of the pitch-augmented model is not stable "
                         f"({pole:.3g}); the flight-path PI cannot cancel it")
    if abs(pole) >= sas.omega_sp_d:
        raise ValueError(f"the path-lag pole ({pole:.3g}) is not slower than omega_sp_d")
    jw = 1j * params.omega_gamma
    shape = (jw - pole) / jw * gamma_over_theta_cmd(sas, jw)  # L(s) / K_p
    K_p = 1.0 / abs(shape)
    return FlightPathGains(K_p=K_p, K_i=-pole * K_p, slow_pole=pole,
                           omega_gamma=params.omega_gamma)


class FlightPathPI:
    """theta_cmd (perturbation) from gamma_cmd - gamma, with clipped output and anti-windup."""

    def __init__(self, gains: FlightPathGains, dt: float, theta_min: float,
                 theta_max: float) -> None:
        self.gains = gains
        self.dt = dt
        self.theta_min = theta_min
        self.theta_max = theta_max
        self.integral = 0.0
        self.saturated = 0  # -1 at the lower limit, +1 at the upper, 0 inside
        self._err_prev = 0.0
        self.initialized = False

    def step(self, gamma_error: float) -> float:
        if self.initialized:
            pushes_out = (self.saturated > 0 and self._err_prev > 0) or \
                         (self.saturated < 0 and self._err_prev < 0)
            if not pushes_out:
                self.integral += self.gains.K_i * self.dt * self._err_prev
        self.initialized = True
        self._err_prev = gamma_error
        raw = self.gains.K_p * gamma_error + self.integral
        cmd = min(max(raw, self.theta_min), self.theta_max)
        self.saturated = 1 if raw > self.theta_max else (-1 if raw < self.theta_min else 0)
        return cmd
