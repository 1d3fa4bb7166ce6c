"""Energy management and outer-most loop (6.3.3): specific energies, the outer reference
model, the nominal law with integral action and the outer adaptive element.

- Eq 6.14 (as specific quantities): H_s = V^2/(2g) + h, L_s = V^2/(2g) - h; commands the same
  from (V_cmd, h_cmd). Decision on a defect of the text: the printed H_s' = m V V' + m g h' is
  the rate of the energy, not of the *specific* energy; H_s' = (V V' + g h')/g is used, which
  is what Eq 6.15 linearizes.
- Eq 6.16: x_out = [H_s - H_0, L_s - L_0], A_out = 0, B_out = [[k_th V0, 0], [k_th V0, -2 V0]],
  u_out = [delta_th,cmd, dgamma_cmd].
- Eq 6.17: A_r = diag(-omega_H, -omega_L), B_r = diag(omega_H, omega_L). The text's B_r
  writes omega_h for omega_H (INDEX.md): it is omega_H (a unit-gain low pass, as the text says).
- Eq 6.18: u_out = -K_x,out x_out + K_r,out r_out + K_iz z, z' = e_out = x_des - x_out,
  K_iz = (P_out B_out)^+ K_z, K_x,out and K_r,out from the matching condition (solved, checked).
- Eq 6.19: u_ad = -Theta_hat^T sigma, sigma = [psi, x_out/E, r_out/E] with psi = [1, q]
  (bias and pitch rate: the known basis psi of 6.3.3.2; q because a throttle-channel
  uncertainty may depend on the fast states, as Eq 6.20's beta_5 q does, and x_out only
  carries the slow ones; E = V0^2/g scales energies to order one; Gamma_o is diagonal,
  gamma_o / scale^2 per entry), optimal control
  modification as in the inner loop. Decision (channels): by default the outer adaptive element
  drives the throttle only (``outer_adaptive_channels="throttle"``, B_out's first column): the
  uncertainty left for the outer loop is the part of the throttle channel the elevator cannot
  reach (B_2u delta_11, 6.3.3.2), and the flight-path channel is already adapted by the inner
  loop. Measured on the UAV: adapting dgamma too ("both", the text's full B_out) closes a
  second high-gain loop (its P_out B_out entry is -2 V0 / (2 omega_L) per metre) through the
  flight-path and pitch loops, and the pitch oscillation it excites diverged every step
  command at the gains that made the throttle channel converge. Decision (form): the text's
  Eq 6.19 writes u_out itself as the adaptive law with Theta containing K_x,out and K_r,out;
  here the adaptive term augments the nominal law of Eq 6.18 (Theta_hat(0) = 0), so that the
  nominal and the adaptive cases differ only by this term, and the integral action is kept in both.
  Gains: the text gives none; ``EnergyParams`` states the rule (OCM corner gamma_o nu_o |M|
  about ten times omega_H, rate gamma_o b^T P_out b as high as the throttle path allows) and
  ``outer_adaptation_figures`` / ``outer_gains_for`` compute it.

Anti-windup (both say "freeze"): while a channel of u_out is saturated (throttle at its limit,
or the flight-path or pitch command clipped in the direction the channel pushes), the
integrator z is not advanced over that sample if its increment would push that channel
further into the limit, and the outer adaptation is frozen.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..design import Design, left_pinv
from ..law import ReferenceModel
from .ocm import OptimalControlModification
from .params import AirframeModel, EnergyParams


class CommandShaper:
    """Slew-rate limits on the airspeed and altitude commands (PX4's TECS limits its height
    rate and speed rate demands the same way). Not in the text: without it a step command
    passes the feed-forward K_r,out of Eq 6.18 straight into dgamma_cmd (an altitude step of
    10 m at omega_H = 1 asks for 20 deg of flight path) and saturates the pitch loop. Starts at
    the measured airspeed and altitude, so engaging away from the command is smooth.

    ``for_model`` caps the rates at what the throttle range can supply by Eq 6.15 (climb
    k_th V0 delta_th_max, descent k_th V0 |delta_th_min|, airspeed g k_th times the same
    throttle, each at 80 %): a ramp the engine cannot follow would otherwise be flown by
    trading airspeed for height until the aircraft stalls (the TECS underspeed problem)."""

    FEASIBLE_FRACTION = 0.8

    def __init__(self, climb_mps: float, descent_mps: float, accel_mps2: float,
                 decel_mps2: float, dt: float) -> None:
        self.dh_up, self.dh_down = climb_mps * dt, descent_mps * dt
        self.dv_up, self.dv_down = accel_mps2 * dt, decel_mps2 * dt
        self.airspeed: float | None = None
        self.altitude = 0.0

    @classmethod
    def for_model(cls, model: AirframeModel, params: EnergyParams, dt: float) -> CommandShaper:
        lim, f = model.limits, cls.FEASIBLE_FRACTION
        up = f * model.k_th * model.airspeed_mps * lim.delta_th_max
        down = f * model.k_th * model.airspeed_mps * abs(lim.delta_th_min)
        g_k = f * model.g * model.k_th
        return cls(min(params.max_climb_rate_mps, up), min(params.max_climb_rate_mps, down),
                   min(params.max_airspeed_rate_mps2, g_k * lim.delta_th_max),
                   min(params.max_airspeed_rate_mps2, g_k * abs(lim.delta_th_min)), dt)

    def step(self, airspeed_cmd: float, altitude_cmd: float, airspeed: float,
             altitude: float) -> tuple[float, float]:
        if self.airspeed is None:
            self.airspeed, self.altitude = airspeed, altitude
        self.airspeed += min(max(airspeed_cmd - self.airspeed, -self.dv_down), self.dv_up)
        self.altitude += min(max(altitude_cmd - self.altitude, -self.dh_down), self.dh_up)
        return self.airspeed, self.altitude


def specific_energies(airspeed_mps: float, altitude_m: float, g: float) -> tuple[float, float]:
    """(H_s, L_s) of 6.3.3.1, in metres."""
    kinetic = airspeed_mps * airspeed_mps / (2.0 * g)
    return kinetic + altitude_m, kinetic - altitude_m


@dataclass(frozen=True)
class OuterLoopDesign:
    A_out: np.ndarray
    B_out: np.ndarray
    A_r: np.ndarray
    B_r: np.ndarray
    K_x: np.ndarray
    K_r: np.ndarray
    K_iz: np.ndarray
    P_out: np.ndarray
    H_0: float
    L_0: float
    energy_scale_m: float
    omega_H: float
    omega_L: float


def design_outer_loop(model: AirframeModel, params: EnergyParams) -> OuterLoopDesign:
    """Eq 6.16-6.18 from V0, k_th and the bandwidths."""
    V0, k = model.airspeed_mps, model.k_th
    A_out = np.zeros((2, 2))
    B_out = np.array([[k * V0, 0.0], [k * V0, -2.0 * V0]])
    A_r = np.diag([-params.omega_H, -params.omega_L])
    B_r = np.diag([params.omega_H, params.omega_L])
    d = Design.from_reference(A_out, B_out, A_r, B_r, params.Q_out_scale * np.eye(2))
    K_iz = left_pinv(d.P @ B_out) @ np.diag(params.K_z)
    H_0, L_0 = specific_energies(V0, model.altitude_m, model.g)
    return OuterLoopDesign(A_out, B_out, A_r, B_r, d.K_x, d.K_r, K_iz, d.P, H_0, L_0,
                           V0 * V0 / model.g, params.omega_H, params.omega_L)


def outer_adaptation_figures(design: OuterLoopDesign, gamma_o: float,
                             nu_o: float) -> dict[str, float]:
    """The outer adaptive element's airframe-free figures (``EnergyParams``): ``rate_rps`` =
    gamma_o b^T P_out b and ``ocm_corner_rps`` = gamma_o nu_o |b^T P_out A_r^-1 b|, b the
    throttle column of B_out (its bias weight is a lag with this corner on b^T P_out e)."""
    b = design.B_out[:, :1]
    bPb = float((b.T @ design.P_out @ b)[0, 0])
    M = float((b.T @ design.P_out @ np.linalg.solve(design.A_r, b))[0, 0])
    return {"rate_rps": gamma_o * bPb, "ocm_corner_rps": gamma_o * nu_o * abs(M)}


def outer_gains_for(design: OuterLoopDesign, rate_rps: float,
                    corner_rps: float) -> tuple[float, float]:
    """(gamma_o, nu_o) giving the rate and OCM corner of ``outer_adaptation_figures``."""
    if not (math.isfinite(rate_rps) and rate_rps > 0.0):
        raise ValueError(f"outer adaptation rate_rps must be positive, got {rate_rps}")
    if not (math.isfinite(corner_rps) and corner_rps > 0.0):
        raise ValueError(f"outer OCM corner_rps must be positive, got {corner_rps}")
    unit = outer_adaptation_figures(design, 1.0, 1.0)
    gamma_o = rate_rps / unit["rate_rps"]
    return gamma_o, corner_rps / (gamma_o * unit["ocm_corner_rps"])


@dataclass
class EnergyLoopOutput:
    u_nominal: np.ndarray     # [delta_th, dgamma] of Eq 6.18
    u_adaptive: np.ndarray    # of Eq 6.19

    @property
    def u(self) -> np.ndarray:
        return self.u_nominal + self.u_adaptive


class EnergyLoop:
    """The outer loop: reference model (6.17), nominal law (6.18), adaptive element (6.19)."""

    N_BASIS = 6

    def __init__(self, design: OuterLoopDesign, params: EnergyParams, dt: float) -> None:
        self.design = design
        self.params = params
        self.dt = dt
        self.reference = ReferenceModel(design.A_r, design.B_r, dt)
        self.Gamma = np.diag(params.gamma_o / np.square(params.basis_scales))
        self.channels = [0] if params.outer_adaptive_channels == "throttle" else [0, 1]
        self.ocm = OptimalControlModification(design.P_out, design.A_r,
                                              design.B_out[:, self.channels], self.Gamma,
                                              params.nu_o, self.N_BASIS, dt, params.weight_bound)
        self.z = np.zeros(2)
        self.x_out = np.zeros(2)
        self.r_out = np.zeros(2)
        self._r_prev = np.zeros(2)
        self._e = np.zeros(2)
        self._sigma_prev = np.zeros(self.N_BASIS)
        self.z_frozen = False
        self.initialized = False

    def deviations(self, H_s: float, L_s: float) -> np.ndarray:
        return np.array([H_s - self.design.H_0, L_s - self.design.L_0])

    def sigma(self, x_out: np.ndarray, r_out: np.ndarray, q: float) -> np.ndarray:
        E = self.design.energy_scale_m
        return np.concatenate([[1.0, q], x_out / E, r_out / E])

    def step(self, x_out: np.ndarray, r_out: np.ndarray, adapt: bool,
             saturation: np.ndarray, q: float = 0.0) -> EnergyLoopOutput:
        """x_out, r_out: deviations from trim energies; q: pitch rate (rad/s), in psi;
        ``saturation``: per channel of
        u_out, +1/-1 if it was clipped high/low over the last interval, else 0."""
        if not self.initialized:
            self.reference.reset(x_out)
            self.initialized = True
        else:
            dz = self.dt * self._e
            du = self.design.K_iz @ dz
            self.z_frozen = bool(np.any(saturation * du > 0.0))
            if not self.z_frozen:
                self.z = self.z + dz
            self.ocm.update(self._sigma_prev, self._e,
                            freeze=(not adapt) or bool(np.any(saturation != 0)))
            self.reference.advance(self._r_prev)
        self._r_prev = r_out
        self.x_out, self.r_out = x_out, r_out
        self._e = self.reference.x_r - x_out
        sigma = self.sigma(x_out, r_out, q)
        self._sigma_prev = sigma
        d = self.design
        u_nom = -d.K_x @ x_out + d.K_r @ r_out + d.K_iz @ self.z
        u_ad = np.zeros(2)
        if adapt:
            u_ad[self.channels] = self.ocm.control(sigma)
        return EnergyLoopOutput(u_nom, u_ad)

    @property
    def x_des(self) -> np.ndarray:
        return self.reference.x_r.copy()

    @property
    def error(self) -> np.ndarray:
        return self._e.copy()
