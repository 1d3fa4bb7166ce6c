"""Parameters of the adaptive energy-based longitudinal controller (chapter 6), checked on
construction: a bad value raises ValueError naming the parameter, never a NaN later.

Everything the controller knows about the aircraft is in ``AirframeModel``: the linear model
about a trim (any state ordering, named), the trim itself, the thrust per unit throttle and the
mass (together k_th of Eq 6.15) and the ``Limits`` a real aircraft needs. Nothing else of the
thesis UAV is assumed, so the same classes run on a JSBSim aircraft from telemetry.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

STANDARD_GRAVITY = 9.80665
# Loop separation. The text's rule of thumb ([103]) is five per loop (pitch > 5 flight path >
# 5 energy). On the thesis UAV it cannot hold together with the claims of 6.4: case (iii)
# keeps the nominal energy loop, which is stable against Eq 6.20's throttle-channel term
# (0.12 du, a speed mode at +0.59 rad/s) only if omega_H = omega_L > 0.59 rad/s, while case
# (ii) diverges through the pitch loop only if omega_sp,d < ~11 rad/s (zeta 0.8); 25 x 0.59 >
# 11. The defaults use three per loop (8 / 2.5 / 0.8 rad/s); below two is refused.
MIN_SEPARATION = 2.0
REQUIRED_STATES = ("u", "w", "theta", "q")


def _finite(name: str, value: float) -> float:
    v = float(value)
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value}")
    return v


def _positive(name: str, value: float) -> float:
    v = _finite(name, value)
    if v <= 0.0:
        raise ValueError(f"{name} must be positive, got {value}")
    return v


def _interval(lo_name: str, lo: float, hi_name: str, hi: float) -> None:
    _finite(lo_name, lo)
    _finite(hi_name, hi)
    if not lo < hi:
        raise ValueError(f"{lo_name} ({lo}) must be smaller than {hi_name} ({hi})")


@dataclass(frozen=True)
class Limits:
    """Actuator and command limits, as perturbations from trim (model input units), and the
    absolute pitch and flight-path command limits (rad)."""

    delta_th_min: float = -0.5
    delta_th_max: float = 0.5
    delta_e_min: float = -0.35
    delta_e_max: float = 0.35
    theta_cmd_min_rad: float = math.radians(-15.0)
    theta_cmd_max_rad: float = math.radians(25.0)
    gamma_cmd_max_rad: float = math.radians(12.0)

    def __post_init__(self) -> None:
        _interval("limits.delta_th_min", self.delta_th_min, "limits.delta_th_max",
                  self.delta_th_max)
        _interval("limits.delta_e_min", self.delta_e_min, "limits.delta_e_max", self.delta_e_max)
        _interval("limits.theta_cmd_min_rad", self.theta_cmd_min_rad,
                  "limits.theta_cmd_max_rad", self.theta_cmd_max_rad)
        _positive("limits.gamma_cmd_max_rad", self.gamma_cmd_max_rad)
        for name in ("delta_th_min", "delta_e_min"):
            if getattr(self, name) > 0.0:
                raise ValueError(f"limits.{name} must be <= 0 (trim must be reachable)")
        for name in ("delta_th_max", "delta_e_max"):
            if getattr(self, name) < 0.0:
                raise ValueError(f"limits.{name} must be >= 0 (trim must be reachable)")


@dataclass(frozen=True)
class AirframeModel:
    """The design inputs: x' = A x + B [delta_th, delta_e] about the trim, x in ``state_order``
    (must name u, w, theta, q; h may be present and is ignored by the inner loop), perturbations
    from trim. ``thrust_per_throttle_n`` is dT/d(delta_th); with ``mass_kg`` it gives
    k_th = dT / (m g) of Eq 6.15."""

    A: np.ndarray
    B: np.ndarray
    state_order: Sequence[str]
    airspeed_mps: float
    alpha_rad: float
    theta_rad: float
    altitude_m: float
    mass_kg: float
    thrust_per_throttle_n: float
    throttle_trim: float = 0.0
    elevator_trim: float = 0.0
    limits: Limits = field(default_factory=Limits)
    g: float = STANDARD_GRAVITY

    def __post_init__(self) -> None:
        A = np.atleast_2d(np.asarray(self.A, dtype=float))
        B = np.atleast_2d(np.asarray(self.B, dtype=float))
        order = tuple(self.state_order)
        n = len(order)
        if A.shape != (n, n):
            raise ValueError(f"model A must be {n}x{n} for state_order {order}, got {A.shape}")
        if B.shape != (n, 2):
            raise ValueError(f"model B must be {n}x2 (delta_th, delta_e), got {B.shape}")
        for name, M in (("model A", A), ("model B", B)):
            if not np.all(np.isfinite(M)):
                raise ValueError(f"{name} is not finite")
        missing = [s for s in REQUIRED_STATES if s not in order]
        if missing:
            raise ValueError(f"model state_order must contain {missing}")
        if len(set(order)) != n:
            raise ValueError(f"model state_order has duplicates: {order}")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", B)
        object.__setattr__(self, "state_order", order)
        _positive("airspeed_mps", self.airspeed_mps)
        if abs(_finite("alpha_rad", self.alpha_rad)) >= math.pi / 2:
            raise ValueError(f"alpha_rad must be within +-90 deg, got {self.alpha_rad}")
        _finite("theta_rad", self.theta_rad)
        _finite("altitude_m", self.altitude_m)
        _positive("mass_kg", self.mass_kg)
        _positive("thrust_per_throttle_n", self.thrust_per_throttle_n)
        # normalized commands, as the autopilot's throttle (0..1) and elevator (-1..1) channels
        if not 0.0 <= _finite("throttle_trim", self.throttle_trim) <= 1.0:
            raise ValueError(f"throttle_trim must be in 0..1, got {self.throttle_trim}")
        if not -1.0 <= _finite("elevator_trim", self.elevator_trim) <= 1.0:
            raise ValueError(f"elevator_trim must be in -1..1, got {self.elevator_trim}")
        _positive("g", self.g)
        if not isinstance(self.limits, Limits):
            raise ValueError("limits must be a Limits instance")

    @property
    def k_th(self) -> float:
        """Eq 6.15: Delta T = k_th delta_th m g."""
        return self.thrust_per_throttle_n / (self.mass_kg * self.g)

    @property
    def u0(self) -> float:
        return self.airspeed_mps * math.cos(self.alpha_rad)

    @property
    def w0(self) -> float:
        return self.airspeed_mps * math.sin(self.alpha_rad)

    @property
    def gamma_rad(self) -> float:
        return self.theta_rad - self.alpha_rad

    def index(self, state: str) -> int:
        return self.state_order.index(state)

    def body_model(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) restricted to x = [u, w, theta, q] (6.3.1.2: altitude excluded)."""
        idx = [self.index(s) for s in REQUIRED_STATES]
        return self.A[np.ix_(idx, idx)], self.B[idx]


@dataclass(frozen=True)
class PitchSASParams:
    """Inner loop (6.3.1): desired pitch dynamics of Eq 6.2 and the adaptive element (6.8).

    ``adaptive_element`` is "ocm" (Eq 6.8 with the optimal control modification after
    Remark 6.2) or "ir_mrac" (chapter 3, ``companion.control.ir_mrac.IRMRAC``).
    ``Q_scale`` multiplies the identity Q of Eq 6.11; Gamma = diag(gamma / basis_scales^2).
    ``nu`` multiplies M = B_sp^T P A_sp,d^-1 B_sp, which is small here (|M| ~ 0.016 on the
    thesis UAV): nu = 5 makes the damping comparable to the gradient term and stops the slow
    drift of the weights along regressor directions that are constant in steady flight.

    Delay rule for nu (the text gives none): at a high Gamma the element acts as the feedback
    ``pitch_sas.ocm_limit_gains`` (gains 1/nu on the error, Eq 6.8 with P of Eq 6.11); choose
    nu so that its pitch-rate gain is at most half the inversion's K_sp,q (Eq 6.4), and the
    pitch loop's delay margin above the last delay band's (``mission.design.PITCH_RATE_SHARE``,
    ``ocm_nu``). On the c172p (|M| 0.0085, (P B_2)_q 0.373, K_sp,q 0.848) nu = 5 is ten times
    K_sp,q and the pitch loop limit-cycles at full elevator from 0.015 s of actuator delay; the
    shipped nu = 300 (0.17 K_sp,q) flies 0.15 s (in process, the 240 s default flight).
    """

    omega_sp_d: float = 9.0
    zeta_sp_d: float = 0.8
    Q_scale: float = 1.0
    gamma: float = 2.0
    nu: float = 5.0
    adaptive_element: str = "ocm"
    weight_bound: float = 50.0
    # typical size of each regressor entry [1, du/V0, dalpha, dtheta, q, dalpha^2]; Gamma is
    # diag(gamma / scale^2), so that every weight adapts at a comparable rate
    basis_scales: tuple[float, ...] = (1.0, 0.1, 0.05, 0.1, 0.1, 0.01)
    # IR-MRAC element (Eq 3.4), used when adaptive_element == "ir_mrac"
    ir_gamma_1: float = 1.0
    ir_gamma_2: float = 1.0
    ir_gamma_m: float = 1.0
    ir_omega_f: float = 8.0

    def __post_init__(self) -> None:
        _positive("omega_sp_d", self.omega_sp_d)
        _positive("zeta_sp_d", self.zeta_sp_d)
        _positive("Q_scale (inner)", self.Q_scale)
        _positive("gamma (inner adaptation gain)", self.gamma)
        _positive("nu (inner optimal control modification)", self.nu)
        _positive("weight_bound (inner)", self.weight_bound)
        scales = tuple(float(v) for v in self.basis_scales)
        if len(scales) != 6:
            raise ValueError(f"basis_scales must have 6 entries, got {len(scales)}")
        for i, v in enumerate(scales):
            _positive(f"basis_scales[{i}]", v)
        object.__setattr__(self, "basis_scales", scales)
        for name in ("ir_gamma_1", "ir_gamma_2", "ir_gamma_m", "ir_omega_f"):
            _positive(name, getattr(self, name))
        if self.adaptive_element not in ("ocm", "ir_mrac"):
            raise ValueError(f"adaptive_element must be 'ocm' or 'ir_mrac', "
                             f"got {self.adaptive_element!r}")


@dataclass(frozen=True)
class FlightPathParams:
    """Flight-path PI loop (6.3.2): ``omega_gamma`` is its crossover frequency (rad/s), at
    least ``separation`` times below omega_sp,d ([103]'s rule: five)."""

    omega_gamma: float = 3.0
    separation: float = 3.0

    def __post_init__(self) -> None:
        _positive("omega_gamma", self.omega_gamma)
        if _finite("separation (flight path)", self.separation) < MIN_SEPARATION:
            raise ValueError(f"separation (flight path) must be >= {MIN_SEPARATION}, "
                             f"got {self.separation}")


@dataclass(frozen=True)
class EnergyParams:
    """Outer energy loop (6.3.3): reference bandwidths omega_H, omega_L (Eq 6.17), integral
    weight K_z (diagonal, Eq 6.18), Q_out, the outer adaptation gain Gamma_o and nu (6.19).

    omega_H and omega_L must be equal for coordinated control (Remark 6.3) unless
    ``unequal_bandwidth_reason`` says why they differ (the text allows it to compensate loops of
    different speed).

    Outer adaptation gains (6.19; the text gives no values). The element's bias weight alone
    is a first-order lag on the error, u_ad' = gamma_o b^T P e - gamma_o nu_o |M| u_ad
    (b = B_out's throttle column, M = b^T P_out A_r^-1 b), so two airframe-free figures
    describe a choice (``energy.outer_adaptation_figures``): the rate gamma_o b^T P_out b (1/s)
    and the OCM corner gamma_o nu_o |M| (rad/s). Rule: corner about ten times omega_H, rate as
    high as the throttle path allows: a corner far below omega_H leaves the element an
    undamped integrator (a throttle/airspeed oscillation), a corner near omega_H a limit cycle
    once a thrust lag is hidden from the controller; at ten times (these defaults, 1.0 / 0.05:
    rate 196 /s, corner 9.8 rad/s on the 6.4 UAV) the bias weight settles fast enough to act
    as a proportional term. The price of a high corner is the modification's pull toward zero:
    a small speed bias that the integrator z removes slowly. ``outer_gains_for`` turns a
    (rate, corner) into (gamma_o, nu_o) for another airframe; an engine lag outside the model
    caps the rate far lower (c172p: 0.6 /s at a 3 rad/s corner, ``mission.design``). The
    measurements behind the rule: the README's results.
    """

    omega_H: float = 1.0
    omega_L: float = 1.0
    unequal_bandwidth_reason: str | None = None
    K_z: tuple[float, float] = (0.05, 0.05)
    Q_out_scale: float = 1.0
    gamma_o: float = 1.0
    nu_o: float = 0.05
    # typical size of each entry of sigma = [1, q, x_out/E, r_out/E] (E = V0^2/g);
    # Gamma_o = diag(gamma_o / scale^2)
    basis_scales: tuple[float, ...] = (1.0, 0.1, 0.1, 0.1, 0.1, 0.1)
    separation: float = 3.0
    weight_bound: float = 10.0
    outer_adaptive_channels: str = "throttle"
    max_climb_rate_mps: float = 1.5
    max_airspeed_rate_mps2: float = 0.3

    def __post_init__(self) -> None:
        _positive("omega_H", self.omega_H)
        _positive("omega_L", self.omega_L)
        if not math.isclose(self.omega_H, self.omega_L, rel_tol=1e-9) and not (
                self.unequal_bandwidth_reason and self.unequal_bandwidth_reason.strip()):
            raise ValueError(
                f"omega_L ({self.omega_L}) differs from omega_H ({self.omega_H}): equal "
                "bandwidths coordinate throttle and elevator (Remark 6.3); give "
                "unequal_bandwidth_reason to set them apart on purpose")
        kz = tuple(self.K_z)
        if len(kz) != 2:
            raise ValueError(f"K_z must have 2 diagonal entries, got {kz}")
        for i, k in enumerate(kz):
            _positive(f"K_z[{i}]", k)
        object.__setattr__(self, "K_z", kz)
        _positive("Q_out_scale", self.Q_out_scale)
        _positive("gamma_o (outer adaptation gain)", self.gamma_o)
        _positive("nu_o (outer optimal control modification)", self.nu_o)
        if _finite("separation (energy)", self.separation) < MIN_SEPARATION:
            raise ValueError(f"separation (energy) must be >= {MIN_SEPARATION}, "
                             f"got {self.separation}")
        scales = tuple(float(v) for v in self.basis_scales)
        if len(scales) != 6:
            raise ValueError(f"basis_scales (outer) must have 6 entries, got {len(scales)}")
        for i, v in enumerate(scales):
            _positive(f"basis_scales (outer)[{i}]", v)
        object.__setattr__(self, "basis_scales", scales)
        if self.outer_adaptive_channels not in ("throttle", "both"):
            raise ValueError(f"outer_adaptive_channels must be 'throttle' or 'both', "
                             f"got {self.outer_adaptive_channels!r}")
        _positive("max_climb_rate_mps", self.max_climb_rate_mps)
        _positive("max_airspeed_rate_mps2", self.max_airspeed_rate_mps2)
        _positive("weight_bound (outer)", self.weight_bound)


@dataclass(frozen=True)
class ControllerSwitches:
    """Which adaptive elements run (the four cases of 6.4 are the two booleans)."""

    inner_adaptation: bool = True
    outer_adaptation: bool = True


@dataclass(frozen=True)
class ControllerParams:
    """Everything tunable, one object."""

    sas: PitchSASParams = field(default_factory=PitchSASParams)
    flight_path: FlightPathParams = field(default_factory=FlightPathParams)
    energy: EnergyParams = field(default_factory=EnergyParams)
    switches: ControllerSwitches = field(default_factory=ControllerSwitches)
    dt: float = 0.01

    def __post_init__(self) -> None:
        _positive("dt", self.dt)
        if self.flight_path.omega_gamma * self.flight_path.separation > self.sas.omega_sp_d:
            raise ValueError(
                f"omega_gamma ({self.flight_path.omega_gamma}) must be at least "
                f"{self.flight_path.separation} times below omega_sp_d ({self.sas.omega_sp_d})")
        fastest = max(self.energy.omega_H, self.energy.omega_L)
        if fastest * self.energy.separation > self.flight_path.omega_gamma:
            raise ValueError(
                f"omega_H/omega_L ({fastest}) must be at least {self.energy.separation} times "
                f"below omega_gamma ({self.flight_path.omega_gamma}) (6.3.3.1)")
        if self.sas.omega_sp_d * self.dt > 0.5:
            raise ValueError(f"dt ({self.dt}) too coarse for omega_sp_d ({self.sas.omega_sp_d})")


__all__ = [
    "STANDARD_GRAVITY", "AirframeModel", "Limits", "PitchSASParams", "FlightPathParams",
    "EnergyParams", "ControllerSwitches", "ControllerParams",
]
