"""The chapter 6 UAV's unknown physical parameters fitted to the linear model printed in 6.4
(``uav_longitudinal`` holds the model, its decisions, and the stored ``FITTED_PARAMETERS``
this fit produced): every entry printed against fitted, both modes, the entries that do not fit
and why."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np
from scipy.optimize import least_squares

from plant_bridge.thesis_plants.uav_longitudinal import (
    FITTED_PARAMETERS,
    INPUT_NAMES,
    OSWALD_EFFICIENCY,
    PRINTED_A,
    PRINTED_B,
    PRINTED_CD_COEFFICIENTS,
    PRINTED_CL_COEFFICIENTS,
    PRINTED_CM_COEFFICIENTS,
    PRINTED_STATE_NAMES,
    TRIM_AIRSPEED_MPS,
    TRIM_ALTITUDE_M,
    G,
    Trim,
    TrimError,
    UAVLongitudinal,
    UAVParameters,
    isa_density,
)

FIT_FLOOR = 0.05  # entries smaller than this are weighted as if they were this large


def induced_drag_aspect_ratio(oswald: float = OSWALD_EFFICIENCY) -> float:
    """Aspect ratio implied by the printed polynomials: C_D(alpha) fitted as
    k0 + k1 C_L + K C_L^2 over alpha in [-0.05, 0.25] rad, AR = 1 / (pi e K)."""
    alpha = np.linspace(-0.05, 0.25, 61)
    a, b = PRINTED_CL_COEFFICIENTS, PRINTED_CD_COEFFICIENTS
    cl = a[0] + a[1] * alpha + a[2] * alpha**2 + a[3] * alpha**3
    cd = b[0] + b[1] * alpha + b[2] * alpha**2
    k = np.polyfit(cl, cd, 2)[0]
    return float(1.0 / (math.pi * oswald * k))


@dataclass(frozen=True)
class EntryFit:
    """One entry of the printed A or B against the fitted model's linearization."""

    matrix: str  # "A" or "B"
    row: str
    column: str
    printed: float
    fitted: float

    @property
    def error(self) -> float:
        return self.fitted - self.printed


@dataclass(frozen=True)
class ModeFit:
    """Natural frequency and damping ratio of one mode, printed A vs fitted linearization."""

    name: str  # "short period" or "phugoid"
    printed_frequency_rps: float
    fitted_frequency_rps: float
    printed_damping: float
    fitted_damping: float


@dataclass(frozen=True)
class FitReport:
    """What ``fit_parameters`` found: parameters, trim, every entry, both modes, the misfits
    with their cause (``to_markdown`` for a report section, ``to_dict`` for results.json)."""

    parameters: UAVParameters
    trim: Trim
    entries: tuple[EntryFit, ...]
    modes: tuple[ModeFit, ...]
    cost: float
    aspect_ratio: float
    # printed (dw'/dq - u0) over the fitted model's: near 1 says q in C_L is in rad/s
    q_scale_lift: float
    # printed dq'/dq over the fitted model's (c3 = -0.17): near 1; with the printed +0.17 it
    # would be near -1, the sign defect
    q_scale_moment: float
    misfits: tuple[str, ...] = field(default_factory=tuple)

    def to_dict(self) -> dict:
        p = asdict(self.parameters)
        p.update(span_m=self.parameters.span_m, aspect_ratio=self.parameters.aspect_ratio)
        return {
            "parameters": p,
            "trim": {"alpha_rad": self.trim.alpha_trim, "T_trim_n": self.trim.T_trim,
                     "delta_e_trim_rad": self.trim.delta_e_trim,
                     "airspeed_mps": self.trim.airspeed_mps, "altitude_m": self.trim.altitude_m,
                     "rho_kgm3": self.trim.rho_kgm3},
            "entries": [{"matrix": e.matrix, "row": e.row, "column": e.column,
                         "printed": e.printed, "fitted": e.fitted} for e in self.entries],
            "modes": [asdict(m) for m in self.modes],
            "cost": self.cost,
            "q_scale_lift": self.q_scale_lift,
            "q_scale_moment": self.q_scale_moment,
            "misfits": list(self.misfits),
            "misfit_causes": {c: t for c, t in MISFIT_CAUSES.items()
                              if any(f"[{c}]" in m for m in self.misfits)},
        }

    def to_markdown(self) -> str:
        p, t = self.parameters, self.trim
        lines = [
            "### UAV parameters fitted to the printed linear model (6.4)",
            "",
            f"mass {p.mass_kg:.1f} kg, wing area {p.wing_area_m2:.3f} m^2, chord "
            f"{p.chord_m:.3f} m (span {p.span_m:.2f} m, AR {p.aspect_ratio:.1f} from the drag "
            f"polar with e = {OSWALD_EFFICIENCY}), I_yy {p.iyy_kgm2:.1f} kg m^2, "
            f"Cm_de {p.cm_delta_e:.3f}/rad, CL_de {p.cl_delta_e:.4f}/rad, "
            f"CD_de2 {p.cd_delta_e2:.3f}/rad^2, thrust line {abs(p.thrust_offset_z_m):.3f} m "
            f"{'above' if p.thrust_offset_z_m < 0 else 'below'} the CG.",
            "",
            f"Trim at {t.airspeed_mps:g} m/s, {t.altitude_m:g} m (rho {t.rho_kgm3:.4f}): alpha "
            f"{math.degrees(t.alpha_trim):.2f} deg, thrust {t.T_trim:.1f} N, elevator "
            f"{math.degrees(t.delta_e_trim):.2f} deg.",
            "",
            f"q-scale implied by the printed A: lift {self.q_scale_lift:.3f}, moment "
            f"{self.q_scale_moment:.3f} (1 = q in rad/s with the model's signs).",
            "",
            "| matrix | row | column | printed | fitted | error |",
            "| --- | --- | --- | ---: | ---: | ---: |",
        ]
        for e in self.entries:
            lines.append(f"| {e.matrix} | {e.row}' | {e.column} | {e.printed:.3f} | "
                         f"{e.fitted:.3f} | {e.error:+.3f} |")
        lines += ["", "| mode | printed omega (rad/s) | fitted omega | printed zeta | "
                  "fitted zeta |", "| --- | ---: | ---: | ---: | ---: |"]
        for m in self.modes:
            lines.append(f"| {m.name} | {m.printed_frequency_rps:.3f} | "
                         f"{m.fitted_frequency_rps:.3f} | {m.printed_damping:.3f} | "
                         f"{m.fitted_damping:.3f} |")
        if self.misfits:
            lines += ["", f"Entries that do not fit (error beyond {MISFIT_RELATIVE:.0%} of the "
                      "printed value and 3 units of its last digit):"]
            lines += [f"- {m}" for m in self.misfits]
            used = [c for c in MISFIT_CAUSES if any(f"[{c}]" in m for m in self.misfits)]
            lines += [""] + [f"- [{c}]: {MISFIT_CAUSES[c]}." for c in used]
        return "\n".join(lines) + "\n"


def modes_of(A: np.ndarray) -> dict[str, tuple[float, float]]:
    """Short-period and phugoid (frequency rad/s, damping) of a printed-order A (the u, theta,
    w, q block; h is a pure integrator). Modes are sorted by natural frequency."""
    lam = np.linalg.eigvals(np.asarray(A)[:4, :4])
    upper = sorted((x for x in lam if x.imag > 1e-9), key=abs)
    if len(upper) != 2:
        raise ValueError(f"expected two oscillatory modes, eigenvalues {lam}")
    out = {}
    for name, x in (("phugoid", upper[0]), ("short period", upper[1])):
        out[name] = (float(abs(x)), float(-x.real / abs(x)))
    return out


def _with_fitted(values: np.ndarray, aspect_ratio: float) -> UAVParameters:
    """Parameters from the fit vector [ln m, ln S, ln I_yy, Cm_de, CL_de, CD_de2, z_T] (logs
    keep them positive; elevator drag enters as |CD_de2|); chord from S and the aspect ratio."""
    m, s, iyy = np.exp(values[:3])
    return UAVParameters(mass_kg=float(m), wing_area_m2=float(s),
                         chord_m=float(math.sqrt(s / aspect_ratio)), iyy_kgm2=float(iyy),
                         cm_delta_e=float(values[3]), cl_delta_e=float(values[4]),
                         cd_delta_e2=float(abs(values[5])), thrust_offset_z_m=float(values[6]))


def _initial_guess(aspect_ratio: float) -> np.ndarray:
    """Closed-form estimates from single entries: m from du'/d delta_th, q_bar S / m from the
    trim alpha (the printed sin(theta0) = 0.150), q_bar S c / I_yy from dq'/dw."""
    rho = isa_density(TRIM_ALTITUDE_M)
    qbar = 0.5 * rho * TRIM_AIRSPEED_MPS**2
    mass = 500.0 / PRINTED_B[0, 0]
    alpha = math.asin(PRINTED_A[4, 0])
    a, b, c = PRINTED_CL_COEFFICIENTS, PRINTED_CD_COEFFICIENTS, PRINTED_CM_COEFFICIENTS
    cl = a[0] + a[1] * alpha + a[2] * alpha**2 + a[3] * alpha**3
    cd = b[0] + b[1] * alpha + b[2] * alpha**2
    area = G / (cl + cd * math.tan(alpha)) * mass / qbar
    cm_alpha = c[1] + 2 * c[2] * alpha
    r = PRINTED_A[3, 2] / (cm_alpha * math.cos(alpha) / TRIM_AIRSPEED_MPS)
    chord = math.sqrt(area / aspect_ratio)
    iyy = qbar * area * chord / r
    cm_de = PRINTED_B[3, 1] / r
    qs_m = qbar * area / mass
    de_trim = -(c[0] + c[1] * alpha + c[2] * alpha**2) / cm_de
    cd_de2 = -PRINTED_B[0, 1] / (qs_m * math.cos(alpha)) / (2 * de_trim)
    z_t = PRINTED_B[3, 0] * iyy / 500.0
    return np.array([math.log(mass), math.log(area), math.log(iyy), cm_de, 0.0, cd_de2, z_t])


def _entries_residual(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    pa, pb = PRINTED_A.ravel(), PRINTED_B.ravel()
    ra = (A.ravel() - pa) / np.maximum(np.abs(pa), FIT_FLOOR)
    rb = (B.ravel() - pb) / np.maximum(np.abs(pb), FIT_FLOOR)
    return np.concatenate([ra, rb])


# why Eq 6.1 with the printed coefficients cannot reproduce an entry, by cause
MISFIT_CAUSES = {
    "speed damping": "u'/u is a small difference of large drag and lift terms, which Eq 6.1 "
                     "with a thrust independent of airspeed makes nearly zero",
    "trim alpha": "these entries are kinematic (-w0, -g sin(theta0), sin(theta0)) and fix the "
                  "trim alpha at asin(0.150) = 8.63 deg; the fit trims 0.1 deg lower because "
                  "w'/w, w'/q and w'/u, which grow with q_bar S/m, want about 0.5% more "
                  "q_bar S/m than that alpha allows: the printed rows are not consistent with "
                  "one trim to better than that",
    "pitch row": "with C_m_alpha and c3 fixed by the printed polynomials, the printed ratio "
                 "(q'/q)/(q'/w) = 3.18 needs |c3| 4% larger relative to C_m_alpha than the "
                 "printed 0.17; one q_bar S c/I_yy cannot give both entries, the fit splits "
                 "the difference",
    "unexplained": "no cause identified",
}
_MISFIT_CAUSE = {
    ("A", "u", "u"): "speed damping",
    ("A", "u", "q"): "trim alpha",
    ("A", "w", "theta"): "trim alpha",
    ("A", "h", "u"): "trim alpha",
    ("A", "q", "w"): "pitch row",
    ("A", "q", "q"): "pitch row",
}
MISFIT_RELATIVE = 0.01  # an entry "does not fit" beyond 1% of its printed value ...
MISFIT_ROUNDING = {"A": 0.0015, "B": 0.015}  # ... and beyond 3 units of its last printed digit


def fit_parameters() -> FitReport:
    """Least-squares fit of the unknown parameters so that the linearization at 28 m/s,
    15000 ft reproduces the printed A and B (relative entry errors, small entries floored at
    ``FIT_FLOOR``). Deterministic: closed-form start, trust-region least squares."""
    ar = induced_drag_aspect_ratio()

    def residual(values: np.ndarray) -> np.ndarray:
        try:
            model = UAVLongitudinal(_with_fitted(values, ar))
        except (TrimError, ValueError):
            return np.full(PRINTED_A.size + PRINTED_B.size, 1e3)
        return _entries_residual(*model.linearize())

    sol = least_squares(residual, _initial_guess(ar), method="trf", x_scale="jac",
                        xtol=1e-12, ftol=1e-12, gtol=1e-12)
    return _report(_with_fitted(sol.x, ar), ar)


def _report(params: UAVParameters, ar: float) -> FitReport:
    model = UAVLongitudinal(params)
    A, B = model.linearize()
    cost = 0.5 * float(np.sum(_entries_residual(A, B) ** 2))
    entries = []
    for mat, printed, fitted, cols in (("A", PRINTED_A, A, PRINTED_STATE_NAMES),
                                       ("B", PRINTED_B, B, INPUT_NAMES)):
        for i, row in enumerate(PRINTED_STATE_NAMES):
            for j, col in enumerate(cols):
                entries.append(EntryFit(mat, row, col, float(printed[i, j]), float(fitted[i, j])))
    pm, fm = modes_of(PRINTED_A), modes_of(A)
    modes = tuple(ModeFit(n, pm[n][0], fm[n][0], pm[n][1], fm[n][1])
                  for n in ("short period", "phugoid"))
    # q-scales: how far the printed q-column is from what the fitted model's q-terms give
    t = model.trim_point
    u0 = t.x_trim[0]
    lift_q_model = A[2, 3] - u0
    moment_q_model = A[3, 3]
    misfits = []
    for e in entries:
        limit = max(MISFIT_RELATIVE * abs(e.printed), MISFIT_ROUNDING[e.matrix])
        if abs(e.error) > limit:
            cause = _MISFIT_CAUSE.get((e.matrix, e.row, e.column), "unexplained")
            misfits.append(f"{e.matrix}[{e.row}', {e.column}]: printed {e.printed:.3f}, fitted "
                           f"{e.fitted:.3f} [{cause}]")
    return FitReport(parameters=params, trim=t, entries=tuple(entries), modes=modes, cost=cost,
                     aspect_ratio=ar, q_scale_lift=float((PRINTED_A[2, 3] - u0) / lift_q_model),
                     q_scale_moment=float(PRINTED_A[3, 3] / moment_q_model),
                     misfits=tuple(misfits))


def fitted_report() -> FitReport:
    """The report of the stored ``FITTED_PARAMETERS`` (no re-fit)."""
    return _report(FITTED_PARAMETERS, induced_drag_aspect_ratio())
