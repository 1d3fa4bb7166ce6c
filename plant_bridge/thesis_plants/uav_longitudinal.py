"""The chapter 6 UAV: nonlinear longitudinal equations (Eq 6.1) with the coefficients of 6.4,
and its unknown physical parameters fitted to the linear model printed in 6.4.

State ``x = [u, w, theta, q, h]`` (body axes, m/s, m/s, rad, rad/s, m), absolute. Inputs
``[delta_th, delta_e]`` are perturbations from trim: thrust ``T = T_trim + 500 N * delta_th``
(6.4), elevator ``delta_e = delta_e_trim + delta_e`` in radians, positive nose-up.
``linearize`` returns the printed ordering ``[u, theta, w, q, h]``.

The thesis gives the aerodynamic polynomials, the trim point (28 m/s, 15000 ft) and the
linearization, but not the mass, wing area, chord, pitch inertia or elevator power. Those (and
the terms the printed B needs that Eq 6.1 does not write) are fitted by
``uav_fit.fit_parameters`` and stored in ``FITTED_PARAMETERS`` (``uav_fit.fitted_report()``
describes them without re-fitting: every entry printed vs fitted, both modes, the entries that
do not fit and why). Decisions where the text is defective or silent:

- Eq 6.1 writes ``I_xx`` for the pitch inertia; it is ``I_yy``. ``W`` in Eq 6.1 is the weight.
- ``q`` in ``C_L`` and ``C_m`` is the dimensional pitch rate in rad/s, not ``q c/(2V)``: the
  printed ``dw'/dq - u0`` and the fitted ``q_bar S/m`` give a q-scale of about 1.0 (a
  non-dimensional ``q c/(2V)`` would need a 57 m chord). ``FitReport.q_scale_*`` shows it.
- The printed ``c3 = +0.17`` (pitch damping) has the wrong sign for the printed A: the printed
  ``dq'/dq = -1.329`` is stable damping, and with the pitch stiffness of the same row it needs
  ``C_m = ... - 0.17 q``. The model uses ``c3 = -0.17`` (``PRINTED_CM_COEFFICIENTS`` keeps the
  text's value). ``a4 = -0.18`` enters as printed (the printed ``dw'/dq`` needs that sign).
- The printed B has ``dq'/d delta_th = -0.64``: thrust acts on a line ``thrust_offset_z_m`` below
  the centre of gravity (negative: above, a high-mounted engine gives a nose-down moment). The
  same offset explains the printed ``dq'/du = 0.071`` (0.064 from the aerodynamics alone: at
  trim the wing balances the thrust moment, and that moment grows with airspeed). The printed
  ``dw'/d delta_th = 0`` means the thrust is along the body x axis (no thrust angle).
- The printed elevator column has ``du'/d delta_e : dw'/d delta_e = -0.33 : -0.05``, in the
  ratio ``tan(alpha0)``: a force along the drag axis. The elevator therefore carries drag,
  ``C_D += cd_delta_e2 * delta_e**2`` (absolute deflection; at the trim deflection its slope is
  the printed entry), and the fitted elevator lift ``cl_delta_e`` comes out close to zero.
- The density is the ISA density at the trim altitude, held constant (the printed A has a zero
  h column); ``density_varies_with_altitude=True`` makes it follow h.
- Eq 6.20 uncertainty, added to the inputs (matched, ``u + Delta(x)``), uses the perturbations
  from trim of u, theta and alpha (6.4 works "as the difference between trim values"; in
  absolute values ``beta6 * u`` alone would be 3.3 throttle units, 1660 N at trim).
- Thrust and elevator are not limited here (the thesis gives no limits); saturation, rate
  limits and delays belong to the actuator and fault models around the plant.
- The chord (with the inertia) only enters through ``q_bar S c / I_yy`` once q is dimensional,
  so it is not identifiable from A and B: it follows from the wing area and the aspect ratio
  implied by the printed drag polar's induced-drag factor with an Oswald factor of 0.8.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq, root

from plant_bridge.thesis_plants.sim import SampledPlant

G = 9.80665
STATE_NAMES = ("u", "w", "theta", "q", "h")
PRINTED_STATE_NAMES = ("u", "theta", "w", "q", "h")
INPUT_NAMES = ("delta_th", "delta_e")
# index into [u, w, theta, q, h] of each printed state [u, theta, w, q, h]
PRINTED_ORDER = (0, 2, 1, 3, 4)

# 6.4 as printed
PRINTED_CL_COEFFICIENTS = (0.65, 6.03, -0.56, -20.9, -0.18)
PRINTED_CD_COEFFICIENTS = (0.05, 0.13, 1.42)
PRINTED_CM_COEFFICIENTS = (-0.07, -1.18, -1.32, 0.17)
PRINTED_A = np.array([
    [-0.005, -9.696, 0.378, -4.384, 0.0],
    [0.0, 0.0, 0.0, 1.000, 0.0],
    [-0.531, -1.471, -1.120, 28.884, 0.0],
    [0.071, 0.0, -0.418, -1.329, 0.0],
    [0.150, 28.000, -0.989, 0.0, 0.0],
])
PRINTED_B = np.array([
    [4.91, -0.33],
    [0.0, 0.0],
    [0.0, -0.05],
    [-0.64, 14.41],
    [0.0, 0.0],
])
# Eq 6.20, beta_0 .. beta_6
UNCERTAINTY_BETA = (0.016, 1.3, -1.2, 1.3, 4.1, -0.08, 0.12)
TRIM_AIRSPEED_MPS = 28.0
TRIM_ALTITUDE_M = 4572.0  # 15000 ft
OSWALD_EFFICIENCY = 0.8
_ALPHA_MIN = -0.3  # rad, lowest trim alpha searched
_DELTA_E_MAX = math.radians(45.0)  # a trim needing more elevator than this is no trim


def isa_density(altitude_m: float) -> float:
    """ISA air density (kg/m^3), troposphere and lower stratosphere (0..20 km)."""
    h = float(altitude_m)
    if not math.isfinite(h) or not -500.0 <= h <= 20000.0:
        raise ValueError(f"altitude_m must be within -500..20000 m for the ISA, got {altitude_m}")
    r_air, t0, p0, lapse = 287.05287, 288.15, 101325.0, 0.0065
    if h <= 11000.0:
        t = t0 - lapse * h
        p = p0 * (t / t0) ** (G / (r_air * lapse))
    else:
        t = t0 - lapse * 11000.0
        p11 = p0 * (t / t0) ** (G / (r_air * lapse))
        p = p11 * math.exp(-G * (h - 11000.0) / (r_air * t))
    return p / (r_air * t)


def _finite(name: str, value: object) -> float:
    try:
        v = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a number, got {value!r}") from None
    if not math.isfinite(v):
        raise ValueError(f"{name} must be finite, got {value}")
    return v


def _positive(name: str, value: object) -> float:
    v = _finite(name, value)
    if v <= 0:
        raise ValueError(f"{name} must be positive, got {value}")
    return v


@dataclass(frozen=True)
class UAVParameters:
    """Physical parameters of the chapter 6 UAV (SI units, angles in rad, q in rad/s)."""

    mass_kg: float
    wing_area_m2: float
    chord_m: float
    iyy_kgm2: float
    cm_delta_e: float  # per rad, positive: nose-up elevator is positive
    cl_delta_e: float = 0.0  # per rad
    cd_delta_e2: float = 0.0  # per rad^2, C_D += cd_delta_e2 * delta_e^2 (absolute delta_e)
    thrust_offset_z_m: float = 0.0  # thrust line below the CG (body z), negative = above
    thrust_per_throttle_n: float = 500.0
    cl_coefficients: tuple[float, ...] = PRINTED_CL_COEFFICIENTS  # a0..a4
    cd_coefficients: tuple[float, ...] = PRINTED_CD_COEFFICIENTS  # b0..b2
    # c0..c3, c3 sign corrected (module docstring)
    cm_coefficients: tuple[float, ...] = (-0.07, -1.18, -1.32, -0.17)
    density_varies_with_altitude: bool = False

    def __post_init__(self) -> None:
        for name in ("mass_kg", "wing_area_m2", "chord_m", "iyy_kgm2", "thrust_per_throttle_n"):
            object.__setattr__(self, name, _positive(name, getattr(self, name)))
        for name in ("cm_delta_e", "cl_delta_e", "cd_delta_e2", "thrust_offset_z_m"):
            object.__setattr__(self, name, _finite(name, getattr(self, name)))
        if self.cm_delta_e == 0:
            raise ValueError("cm_delta_e must be non-zero (the elevator must move the aircraft)")
        if self.cd_delta_e2 < 0:
            raise ValueError(f"cd_delta_e2 must be >= 0 (elevator drag), got {self.cd_delta_e2}")
        for name, n in (("cl_coefficients", 5), ("cd_coefficients", 3), ("cm_coefficients", 4)):
            raw = getattr(self, name)
            try:
                coeffs = tuple(_finite(name, c) for c in raw)
            except TypeError:
                raise ValueError(f"{name} must be {n} finite numbers, got {raw!r}") from None
            if len(coeffs) != n:
                raise ValueError(f"{name} must be {n} finite numbers, got {raw!r}")
            object.__setattr__(self, name, coeffs)
        object.__setattr__(self, "density_varies_with_altitude",
                           bool(self.density_varies_with_altitude))

    @property
    def span_m(self) -> float:
        """Span of a rectangular-equivalent wing, S / c."""
        return self.wing_area_m2 / self.chord_m

    @property
    def aspect_ratio(self) -> float:
        return self.wing_area_m2 / self.chord_m**2

    @staticmethod
    def rho_at(altitude_m: float) -> float:
        """ISA density at an altitude (the model uses the trim altitude's)."""
        return isa_density(altitude_m)


class TrimError(ValueError):
    """No steady, straight, level flight exists at the requested condition."""


@dataclass(frozen=True, eq=False)
class Trim:
    """Steady straight level flight: absolute state, thrust and elevator."""

    x_trim: np.ndarray  # [u, w, theta, q, h]
    T_trim: float  # N
    delta_e_trim: float  # rad
    alpha_trim: float  # rad
    airspeed_mps: float
    altitude_m: float
    rho_kgm3: float


@dataclass(frozen=True)
class _Coefficients:
    cl: float
    cd: float
    cm: float


class UAVLongitudinal:
    """Eq 6.1 in body axes with the 6.4 coefficients, referenced to one trim point."""

    def __init__(self, params: UAVParameters | None = None, trim_point: Trim | None = None,
                 airspeed_mps: float = TRIM_AIRSPEED_MPS,
                 altitude_m: float = TRIM_ALTITUDE_M) -> None:
        self.params = params if params is not None else FITTED_PARAMETERS
        self.trim_point = trim_point if trim_point is not None else self.trim(
            airspeed_mps, altitude_m)

    # -- aerodynamics -------------------------------------------------------------------
    def _coefficients(self, alpha: float, q: float, delta_e: float) -> _Coefficients:
        p = self.params
        a, b, c = p.cl_coefficients, p.cd_coefficients, p.cm_coefficients
        cl = (a[0] + a[1] * alpha + a[2] * alpha**2 + a[3] * alpha**3 + a[4] * q
              + p.cl_delta_e * delta_e)
        cd = b[0] + b[1] * alpha + b[2] * alpha**2 + p.cd_delta_e2 * delta_e**2
        cm = c[0] + c[1] * alpha + c[2] * alpha**2 + c[3] * q + p.cm_delta_e * delta_e
        return _Coefficients(cl, cd, cm)

    def _absolute_derivatives(self, x: np.ndarray, thrust: float, delta_e: float,
                              rho: float) -> np.ndarray:
        """Eq 6.1 with absolute thrust (N) and elevator (rad)."""
        p = self.params
        u, w, theta, q = float(x[0]), float(x[1]), float(x[2]), float(x[3])
        if not all(math.isfinite(v) for v in (u, w, theta, q, float(x[4]), thrust, delta_e)):
            raise FloatingPointError(f"UAV state or input is not finite: x={list(x)}, "
                                     f"T={thrust}, delta_e={delta_e}")
        if p.density_varies_with_altitude:
            rho = isa_density(float(x[4]))
        v2 = u * u + w * w
        alpha = math.atan2(w, u)
        k = self._coefficients(alpha, q, delta_e)
        qbar_s = 0.5 * rho * v2 * p.wing_area_m2
        lift, drag = qbar_s * k.cl, qbar_s * k.cd
        ca, sa = math.cos(alpha), math.sin(alpha)
        ct, st = math.cos(theta), math.sin(theta)
        weight = p.mass_kg * G
        u_dot = (thrust - drag * ca + lift * sa - weight * st) / p.mass_kg - q * w
        w_dot = (-drag * sa - lift * ca + weight * ct) / p.mass_kg + q * u
        moment = qbar_s * p.chord_m * k.cm + p.thrust_offset_z_m * thrust
        return np.array([u_dot, w_dot, q, moment / p.iyy_kgm2, u * st - w * ct])

    # -- trim ---------------------------------------------------------------------------
    def trim(self, airspeed_mps: float = TRIM_AIRSPEED_MPS,
             altitude_m: float = TRIM_ALTITUDE_M) -> Trim:
        """Steady straight level flight (gamma = 0, q = 0) on the low-alpha branch of C_L.

        Raises TrimError when the lift needed exceeds the polynomial's maximum C_L (too slow
        for the weight), or when no thrust/elevator balances the aircraft.
        """
        v = _finite("airspeed_mps", airspeed_mps)
        if v <= 0:
            raise TrimError(f"airspeed_mps must be positive, got {airspeed_mps}")
        rho = isa_density(altitude_m)
        p = self.params
        a = p.cl_coefficients
        qbar_s = 0.5 * rho * v * v * p.wing_area_m2
        # alpha of maximum lift (first zero of dC_L/dalpha above 0)
        roots = np.roots([3 * a[3], 2 * a[2], a[1]]) if a[3] != 0 else np.array([np.inf])
        pos = [r.real for r in np.atleast_1d(roots) if abs(r.imag) < 1e-12 and r.real > 0]
        alpha_max = min(pos) if pos else 0.5
        alpha_max = min(alpha_max, 0.5)

        def vertical_residual(alpha: float) -> float:
            k = self._coefficients(alpha, 0.0, 0.0)
            return qbar_s * (k.cd * math.sin(alpha) + k.cl * math.cos(alpha)) \
                - p.mass_kg * G * math.cos(alpha)

        where = f"no level trim at airspeed_mps={v:g}, altitude_m={altitude_m:g}"
        if vertical_residual(alpha_max) < 0:
            cl_max = self._coefficients(alpha_max, 0.0, 0.0).cl
            raise TrimError(f"{where}: the weight needs more lift than C_L max {cl_max:.3f} "
                            "gives (below stall speed)")
        if vertical_residual(_ALPHA_MIN) > 0:
            raise TrimError(f"{where}: too fast, the lift exceeds the weight even at "
                            f"alpha = {_ALPHA_MIN} rad")
        alpha0 = brentq(vertical_residual, _ALPHA_MIN, alpha_max)
        k0 = self._coefficients(alpha0, 0.0, 0.0)
        de0 = -k0.cm / p.cm_delta_e
        t0 = qbar_s * k0.cd / math.cos(alpha0)

        def residual(z: np.ndarray) -> np.ndarray:
            alpha, de, thrust = z
            x = np.array([v * math.cos(alpha), v * math.sin(alpha), alpha, 0.0, altitude_m])
            f = self._absolute_derivatives(x, thrust, de, rho)
            return np.array([f[0], f[1], f[3] * p.iyy_kgm2 / (qbar_s * p.chord_m)])

        sol = root(residual, np.array([alpha0, de0, t0]), method="hybr", tol=1e-13)
        alpha, de, thrust = (float(z) for z in sol.x)
        if np.max(np.abs(residual(sol.x))) > 1e-9 or not _ALPHA_MIN < alpha < alpha_max:
            raise TrimError(f"{where}: the solver ended at alpha={alpha:.4f} rad, elevator "
                            f"{de:.4f} rad ({sol.message})")
        if abs(de) > _DELTA_E_MAX:
            raise TrimError(f"{where}: the elevator would need {math.degrees(de):.1f} deg")
        x_trim = np.array([v * math.cos(alpha), v * math.sin(alpha), alpha, 0.0, altitude_m])
        x_trim.flags.writeable = False  # a trim is shared by plants and laws: copy to change
        return Trim(x_trim=x_trim, T_trim=thrust, delta_e_trim=de, alpha_trim=alpha,
                    airspeed_mps=v, altitude_m=float(altitude_m), rho_kgm3=rho)

    # -- perturbation model ---------------------------------------------------------------
    def uncertainty_inputs(self, x: np.ndarray) -> np.ndarray:
        """Eq 6.20 Delta(x) = [b5 q + b6 du ; b0 + b1 q + b2 dtheta + b3 dalpha + b4 dalpha^2],
        with du, dtheta, dalpha the perturbations from trim (module docstring)."""
        b = UNCERTAINTY_BETA
        xt = self.trim_point.x_trim
        du = float(x[0]) - xt[0]
        dtheta = float(x[2]) - xt[2]
        dalpha = math.atan2(float(x[1]), float(x[0])) - self.trim_point.alpha_trim
        q = float(x[3])
        return np.array([b[5] * q + b[6] * du,
                         b[0] + b[1] * q + b[2] * dtheta + b[3] * dalpha + b[4] * dalpha**2])

    def derivatives(self, x: np.ndarray, u: np.ndarray, uncertainty: bool = False) -> np.ndarray:
        """x_dot of the absolute state for input perturbations u = [delta_th, delta_e]."""
        d_th, d_e = float(u[0]), float(u[1])
        if uncertainty:
            delta = self.uncertainty_inputs(x)
            d_th, d_e = d_th + delta[0], d_e + delta[1]
        tp = self.trim_point
        thrust = tp.T_trim + self.params.thrust_per_throttle_n * d_th
        return self._absolute_derivatives(np.asarray(x, dtype=float), thrust,
                                          tp.delta_e_trim + d_e, tp.rho_kgm3)

    def linearize(self) -> tuple[np.ndarray, np.ndarray]:
        """(A, B) at the trim point by central differences, printed ordering [u, theta, w, q, h]
        and inputs [delta_th, delta_e] (no uncertainty)."""
        x0 = self.trim_point.x_trim
        u0 = np.zeros(2)
        a_body = np.zeros((5, 5))
        b_mat = np.zeros((5, 2))
        for j in range(5):
            h = 1e-5 * max(1.0, abs(x0[j]))
            dx = np.zeros(5)
            dx[j] = h
            a_body[:, j] = (self.derivatives(x0 + dx, u0) - self.derivatives(x0 - dx, u0)) / (2 * h)
        for j in range(2):
            du = np.zeros(2)
            du[j] = 1e-6
            b_mat[:, j] = (self.derivatives(x0, du) - self.derivatives(x0, -du)) / 2e-6
        order = list(PRINTED_ORDER)
        return a_body[np.ix_(order, order)], b_mat[order, :]

    def measurements(self, x: np.ndarray) -> dict[str, float]:
        """What the companion has from telemetry (absolute values)."""
        u, w, theta, q, h = (float(v) for v in x)
        alpha = math.atan2(w, u)
        return {
            "airspeed_mps": math.hypot(u, w),
            "altitude_m": h,
            "climb_mps": u * math.sin(theta) - w * math.cos(theta),
            "pitch_rad": theta,
            "pitch_rate_rps": q,
            "alpha_rad": alpha,
            "flight_path_rad": theta - alpha,
        }


class UAVSampledPlant(SampledPlant):
    """A SampledPlant that keeps its UAV model, for ``measurements()`` of the current state."""

    def __init__(self, model: UAVLongitudinal, uncertainty: bool, dt: float, substeps: int,
                 delay_s: float) -> None:
        self.model = model
        self.uncertainty = bool(uncertainty)
        super().__init__(self._f, model.trim_point.x_trim, 2, dt=dt, substeps=substeps,
                         delay_s=delay_s)

    def _f(self, _t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return self.model.derivatives(x, u, self.uncertainty)

    def measurements(self) -> dict[str, float]:
        return self.model.measurements(self.x)


def make_sampled_plant(params: UAVParameters, trim: Trim, dt: float = 0.01,
                       uncertainty: bool = False, substeps: int = 2,
                       delay_s: float = 0.0) -> UAVSampledPlant:
    """The UAV as a SampledPlant: input [delta_th, delta_e] perturbations held between samples,
    state the absolute body state [u, w, theta, q, h], starting at ``trim``. Two RK4 sub-steps
    at dt = 0.01 s keep |lambda| h below 0.1 for the fastest open-loop mode (a real root at
    +16.8 rad/s with Eq 6.20: beta_1 q removes the pitch damping); a 1000-step run agrees with
    ten sub-steps to 1e-8."""
    return UAVSampledPlant(UAVLongitudinal(params, trim), uncertainty, dt, substeps, delay_s)


# Result of uav_fit.fit_parameters() (run offline; tests re-run the fit and compare).
FITTED_PARAMETERS = UAVParameters(
    mass_kg=101.90679724193653,
    wing_area_m2=2.2310260827326793,
    chord_m=0.6664195873292924,
    iyy_kgm2=58.36050029169695,
    cm_delta_e=1.8681269616319376,
    cl_delta_e=5.603867834652965e-05,
    cd_delta_e2=0.1645700026403863,
    thrust_offset_z_m=-0.07474514393352615,
)

__all__ = ["FITTED_PARAMETERS", "Trim", "TrimError", "UAVLongitudinal", "UAVParameters",
           "UAVSampledPlant", "isa_density", "make_sampled_plant"]
