"""The chapter 6 UAV (Eq 6.1, coefficients of 6.4) and its parameters fitted to the printed
linear model."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from plant_bridge.thesis_plants.uav_fit import (
    FIT_FLOOR,
    FitReport,
    _entries_residual,
    _with_fitted,
    fit_parameters,
    fitted_report,
    modes_of,
)
from plant_bridge.thesis_plants.uav_longitudinal import (
    FITTED_PARAMETERS,
    PRINTED_A,
    PRINTED_B,
    UNCERTAINTY_BETA,
    TrimError,
    UAVLongitudinal,
    UAVParameters,
    make_sampled_plant,
)


@pytest.fixture(scope="module")
def model() -> UAVLongitudinal:
    return UAVLongitudinal(FITTED_PARAMETERS)


@pytest.fixture(scope="module")
def report() -> FitReport:
    return fit_parameters()


def run_open_loop(plant, inputs, seconds: float) -> np.ndarray:
    """States after each step with the inputs held at ``inputs``."""
    return np.array([plant.step(inputs) for _ in range(round(seconds / plant.dt))])


def test_trim_is_an_equilibrium(model):
    t = model.trim()
    x_dot = model.derivatives(t.x_trim, np.zeros(2))
    # 1e-9 (m/s^2, rad/s^2, m/s): the trim solver converges to 1e-13 in force and moment
    # coefficients; anything bigger would be a drifting "trim"
    assert np.max(np.abs(x_dot)) < 1e-9
    meas = model.measurements(t.x_trim)
    assert meas["airspeed_mps"] == pytest.approx(28.0, abs=1e-12)
    assert meas["altitude_m"] == 4572.0
    assert meas["flight_path_rad"] == pytest.approx(0.0, abs=1e-12)  # level
    assert meas["climb_mps"] == pytest.approx(0.0, abs=1e-12)
    assert meas["alpha_rad"] == pytest.approx(meas["pitch_rad"], abs=1e-12)
    # the printed A implies sin(theta0) = 0.150 (h' row), theta0 = 8.63 deg; within 0.2 deg
    assert math.degrees(t.alpha_trim) == pytest.approx(math.degrees(math.asin(0.15)), abs=0.2)
    assert t.T_trim > 0
    assert t.rho_kgm3 == pytest.approx(0.7708, abs=1e-4)  # ISA at 15000 ft


def test_trim_at_another_speed_and_no_trim_below_stall(model):
    fast = model.trim(airspeed_mps=35.0)
    assert fast.alpha_trim < model.trim_point.alpha_trim  # less lift coefficient needed
    fast_model = UAVLongitudinal(FITTED_PARAMETERS, fast)
    assert np.max(np.abs(fast_model.derivatives(fast.x_trim, np.zeros(2)))) < 1e-9
    with pytest.raises(TrimError, match="airspeed_mps=15"):
        model.trim(airspeed_mps=15.0)


def test_sampled_plant_holds_trim_and_measures(model):
    plant = make_sampled_plant(FITTED_PARAMETERS, model.trim_point)
    states = run_open_loop(plant, [0.0, 0.0], 2.0)
    # 1e-8: an equilibrium to 1e-9 in x_dot, integrated for 2 s
    assert np.max(np.abs(states - model.trim_point.x_trim)) < 1e-8
    assert plant.measurements()["airspeed_mps"] == pytest.approx(28.0, abs=1e-8)


def test_linearization_matches_the_printed_entries(model):
    A, B = model.linearize()
    # A: within 2.5% of the printed value or 0.004 absolute (the printed -0.005 for u'/u has one
    # significant digit, and Eq 6.1's speed damping is a small difference of large terms). The
    # worst fitted entry is q'/w at 2.2% (the printed pitch row is not consistent with the
    # printed C_m; see FitReport.misfits). B: within 1% or 0.005 (its rounding).
    tol_a = np.maximum(0.025 * np.abs(PRINTED_A), 0.004)
    tol_b = np.maximum(0.01 * np.abs(PRINTED_B), 0.005)
    assert np.all(np.abs(A - PRINTED_A) <= tol_a), np.round(A - PRINTED_A, 4)
    assert np.all(np.abs(B - PRINTED_B) <= tol_b), np.round(B - PRINTED_B, 4)


def test_short_period_and_phugoid_match_the_printed_model(model):
    A, _ = model.linearize()
    printed, fitted = modes_of(PRINTED_A), modes_of(A)
    # frequencies within 2% and damping ratios within 0.01 (printed: short period 3.71 rad/s,
    # zeta 0.33; phugoid 0.463 rad/s, zeta 0.034; the fit gives 0.8% and 0.004 off at worst)
    for mode in ("short period", "phugoid"):
        assert fitted[mode][0] == pytest.approx(printed[mode][0], rel=0.02), mode
        assert fitted[mode][1] == pytest.approx(printed[mode][1], abs=0.01), mode


# The refit on another CPU stops elsewhere in the flat bottom of the cost: least_squares'
# own finite-difference Jacobian of a residual that is itself central differences (linearize)
# lands, with the round-off of each OpenBLAS kernel, up to 1.6e-4 (in relative entry units)
# from the stored solution, which moves the mass by up to 1.5e-4 relative. What repeats on every
# CPU is the fit: the entries it reproduces, the cost it reaches, and the parameters within what
# those entries determine.
ENTRY_REPEAT = 1e-3  # relative to each printed entry (floored at FIT_FLOOR), as the fit weighs it


def fit_vector(p: UAVParameters) -> np.ndarray:
    """The fit's coordinates [ln m, ln S, ln I_yy, Cm_de, CL_de, CD_de2, z_T]."""
    return np.array([math.log(p.mass_kg), math.log(p.wing_area_m2), math.log(p.iyy_kgm2),
                     p.cm_delta_e, p.cl_delta_e, p.cd_delta_e2, p.thrust_offset_z_m])


def fit_residual(values: np.ndarray, aspect_ratio: float) -> np.ndarray:
    return _entries_residual(*UAVLongitudinal(_with_fitted(values, aspect_ratio)).linearize())


def test_fit_reproduces_the_stored_constants(report):
    stored = fitted_report()
    # the same minimum: the kernels' stopping points differ in cost by 4e-6 relative
    assert report.cost == pytest.approx(stored.cost, rel=1e-4)
    # every entry as the stored constants give it, to 0.1% of the printed value (10 times finer
    # than the 1% that makes an entry a misfit); the same entries are misfits
    for e, s in zip(report.entries, stored.entries, strict=True):
        scale = max(abs(s.printed), FIT_FLOOR)
        assert abs(e.fitted - s.fitted) <= ENTRY_REPEAT * scale, (e.matrix, e.row, e.column)
    assert [m.split(":")[0] for m in report.misfits] == [m.split(":")[0]
                                                         for m in stored.misfits]
    # the parameters within what entries repeating to ENTRY_REPEAT determine: a step dv in the
    # fit's coordinates moves the residual by J dv, so |dv_i| <= ENTRY_REPEAT sqrt((J'J)^-1_ii)
    # (J by central differences at the stored constants: condition number 301; 1e-3 in the
    # mass, 1.6e-3 in ln I_yy, 2.2e-3 in Cm_de)
    v_stored, v_refit = fit_vector(FITTED_PARAMETERS), fit_vector(report.parameters)
    h = 1e-5
    J = np.column_stack([(fit_residual(v_stored + d, stored.aspect_ratio)
                          - fit_residual(v_stored - d, stored.aspect_ratio)) / (2 * h)
                         for d in np.eye(v_stored.size) * h])
    tolerance = ENTRY_REPEAT * np.sqrt(np.diag(np.linalg.inv(J.T @ J)))
    assert np.all(np.abs(v_refit - v_stored) <= tolerance), (v_refit - v_stored) / tolerance
    fitted = {"mass_kg", "wing_area_m2", "chord_m", "iyy_kgm2", "cm_delta_e", "cl_delta_e",
              "cd_delta_e2", "thrust_offset_z_m"}  # the chord follows the wing area
    for f in dataclasses.fields(UAVParameters):
        if f.name not in fitted:
            assert getattr(report.parameters, f.name) == getattr(FITTED_PARAMETERS, f.name)
    # the evidence for q in rad/s: the printed q-columns are within 5% of what the fitted
    # model's dimensional q-terms give (q c/(2V) would make them ~50 times smaller)
    assert 0.95 < report.q_scale_lift < 1.05
    assert 0.95 < report.q_scale_moment < 1.05
    # every entry that does not fit carries its own explanation
    assert report.misfits
    assert all("[unexplained]" not in m for m in report.misfits)


def test_fitted_parameters_are_physical():
    p = FITTED_PARAMETERS
    # a ~100 kg UAV: thrust 500 N per unit throttle is half its weight; a span of a few metres
    assert 80 < p.mass_kg < 130
    assert 2.0 < p.span_m < 6.0
    wing_loading = p.mass_kg * 9.80665 / p.wing_area_m2
    assert 200 < wing_loading < 800  # N/m^2, a slow high-altitude UAV
    radius_of_gyration = math.sqrt(p.iyy_kgm2 / p.mass_kg)
    assert 0.3 < radius_of_gyration < 1.5  # m, for a 2-4 m long airframe


def test_report_formats(report):
    md = report.to_markdown()
    assert "| A | q' | q | -1.329 |" in md
    assert "short period" in md and "phugoid" in md
    d = json.loads(json.dumps(report.to_dict()))  # plain numbers only
    assert len(d["entries"]) == PRINTED_A.size + PRINTED_B.size
    assert d["parameters"]["mass_kg"] == report.parameters.mass_kg  # JSON keeps every digit


@pytest.mark.parametrize(("name", "value"), [
    ("mass_kg", 0.0), ("mass_kg", -10.0), ("mass_kg", float("nan")),
    ("wing_area_m2", 0.0), ("chord_m", -0.5), ("iyy_kgm2", float("inf")),
    ("thrust_per_throttle_n", 0.0), ("cm_delta_e", float("nan")), ("cm_delta_e", 0.0),
    ("thrust_offset_z_m", float("inf")), ("cd_delta_e2", -0.1),
    ("cl_coefficients", (0.65, 6.03)), ("cm_coefficients", (0.0, 0.0, float("nan"), 0.0)),
    ("mass_kg", "heavy"),
])
def test_bad_parameters_raise_naming_the_parameter(name, value):
    with pytest.raises(ValueError, match=name):
        dataclasses.replace(FITTED_PARAMETERS, **{name: value})


def test_uncertainty_uses_perturbations_from_trim(model):
    # at trim every perturbation is zero, so only the bias beta_0 remains on the elevator
    delta = model.uncertainty_inputs(model.trim_point.x_trim)
    assert delta == pytest.approx([0.0, UNCERTAINTY_BETA[0]], abs=1e-12)


def test_uncertainty_makes_the_open_loop_depart(model):
    x0 = model.trim_point.x_trim
    # linearized with Eq 6.20: beta_1 q (1.3 rad of elevator per rad/s) cancels the pitch
    # damping, leaving a real root far in the right half plane (+16.8 rad/s)
    def f(x):
        return model.derivatives(x, np.zeros(2), uncertainty=True)

    jac = np.column_stack([(f(x0 + d) - f(x0 - d)) / 2e-6 for d in np.eye(5) * 1e-6])
    assert np.max(np.linalg.eigvals(jac[:4, :4]).real) > 10.0
    plant = make_sampled_plant(FITTED_PARAMETERS, model.trim_point, uncertainty=True)
    states = run_open_loop(plant, [0.0, 0.0], 1.0)
    # departs: pitch 20 deg off trim within a second (43 deg at 0.4 s in a real run)
    assert np.max(np.abs(states[:, 2] - x0[2])) > math.radians(20)


def test_nominal_open_loop_stays_bounded_after_a_gust(model):
    plant = make_sampled_plant(FITTED_PARAMETERS, model.trim_point)
    x0 = np.array(model.trim_point.x_trim)
    x0[1] += 1.0  # vertical gust of 1 m/s
    plant.x = x0
    states = run_open_loop(plant, [0.0, 0.0], 20.0)
    d = states - model.trim_point.x_trim
    # the printed model is open-loop stable (phugoid zeta 0.03): 20 s stay within 0.1 rad of
    # pitch and 2 m/s of u (a real run peaks at 0.057 rad and 0.64 m/s)
    assert np.max(np.abs(d[:, 2])) < 0.1
    assert np.max(np.abs(d[:, 0])) < 2.0


def test_elevator_up_pitches_up(model):
    plant = make_sampled_plant(FITTED_PARAMETERS, model.trim_point)
    states = run_open_loop(plant, [0.0, math.radians(1.0)], 0.5)
    # positive (nose-up) elevator: pitch rate and pitch rise within half a second
    assert np.all(states[5:, 3] > 0)
    assert states[-1, 2] - model.trim_point.x_trim[2] > math.radians(0.5)


@pytest.mark.parametrize("throttle", [0.1, -0.1])
def test_throttle_changes_airspeed(model, throttle):
    plant = make_sampled_plant(FITTED_PARAMETERS, model.trim_point)
    run_open_loop(plant, [throttle, 0.0], 1.0)
    dv = plant.measurements()["airspeed_mps"] - 28.0
    # u' = 500 N * 0.1 / 102 kg = 0.49 m/s^2 at first: more than 0.3 m/s after 1 s
    assert np.sign(dv) == np.sign(throttle)
    assert abs(dv) > 0.3


def test_density_may_follow_altitude():
    params = dataclasses.replace(FITTED_PARAMETERS, density_varies_with_altitude=True)
    m = UAVLongitudinal(params)
    assert np.max(np.abs(m.derivatives(m.trim_point.x_trim, np.zeros(2)))) < 1e-9
    A, _ = m.linearize()
    # lift falls with height: w' grows with h (about g / 10 km, 1e-3 per m), else no h column
    assert 1e-4 < A[2, 4] < 5e-3
    assert np.all(UAVLongitudinal(FITTED_PARAMETERS).linearize()[0][:, 4] == 0)
