"""The JSBSim plant: trim, sign conventions, determinism, no files, actuator delay and rate."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant_bridge.aircraft import Controls
from plant_bridge.airdata import calibrated_from_true
from plant_bridge.jsbsim_aircraft import JsbsimAircraft, TrimError

F4N_ALT_M = 24000 * 0.3048
F4N_CAS_MPS = calibrated_from_true(186.0, F4N_ALT_M)  # the thesis F-4 case: 186 m/s TAS

TRIM_CASES = [
    ("c172p", 50.0, 1000.0),
    ("J3Cub", 30.0, 300.0),
    ("F4N", F4N_CAS_MPS, F4N_ALT_M),
]


def offset(plant: JsbsimAircraft, **deltas: float) -> Controls:
    """Trim plus the given increments."""
    return plant.trim._replace(
        **{k: getattr(plant.trim, k) + v for k, v in deltas.items()})


def response(aircraft: str, airspeed: float, altitude: float, key: str, seconds: float,
             **deltas: float) -> np.ndarray:
    """Truth ``key`` after each step with trim + ``deltas`` held, minus the same with trim.

    Subtracting the trimmed run leaves the response to the command alone.
    """
    runs = []
    for commanded in (deltas, {}):
        plant = JsbsimAircraft(aircraft, airspeed_mps=airspeed, altitude_m=altitude)
        plant.set_controls(offset(plant, **commanded))
        values = []
        for _ in range(round(seconds / plant.dt_s)):
            plant.step()
            values.append(plant.truth()[key])
        runs.append(np.array(values))
    return runs[0] - runs[1]


@pytest.mark.parametrize(("aircraft", "airspeed", "altitude"), TRIM_CASES)
def test_trim_holds_straight_and_level_for_10_s(aircraft, airspeed, altitude):
    plant = JsbsimAircraft(aircraft, airspeed_mps=airspeed, altitude_m=altitude)
    start = plant.state()
    assert start.airspeed_mps == pytest.approx(airspeed, abs=0.1)
    assert start.alt_msl_m == pytest.approx(altitude, abs=0.01)
    assert all(abs(s) < 1.0 for s in (plant.trim.aileron, plant.trim.elevator,
                                       plant.trim.rudder)) and 0 < plant.trim.throttle < 1
    plant.set_controls(plant.trim)
    plant.step(round(10.0 / plant.dt_s))
    end = plant.state()
    assert end.t_s == pytest.approx(10.0)
    # Measured drifts after 10 s: c172p 0.02 m, J3Cub 0.00 m, F4N 0.30 m; 1 m leaves margin for
    # a trim residual but catches any real divergence (a 0.01 rad pitch error gives ~5 m).
    assert abs(end.alt_msl_m - start.alt_msl_m) < 1.0
    assert abs(end.airspeed_mps - start.airspeed_mps) < 0.2
    assert abs(end.roll_rad) < math.radians(0.5)


def test_heading_and_position_are_honoured():
    plant = JsbsimAircraft(heading_deg=90.0, lat_deg=47.0, lon_deg=8.0)
    state = plant.state()
    assert math.degrees(state.yaw_rad) == pytest.approx(90.0, abs=0.1)
    assert state.v_east_mps == pytest.approx(state.groundspeed_mps, rel=1e-3)
    assert (state.lat_deg, state.lon_deg) == pytest.approx((47.0, 8.0), abs=1e-9)
    assert state.az_mps2 == pytest.approx(-9.81, abs=0.05)  # level flight: lift carries weight


def test_f4n_thesis_case_is_186_mps_true():
    plant = JsbsimAircraft("F4N", airspeed_mps=F4N_CAS_MPS, altitude_m=F4N_ALT_M)
    # The ISA conversion and JSBSim's atmosphere agree to a fraction of a percent.
    assert plant.truth()["airspeed_tas_mps"] == pytest.approx(186.0, rel=0.005)


def test_failed_trim_names_the_condition():
    with pytest.raises(TrimError, match=r"c172p at 70 m/s calibrated, 1000 m") as error:
        JsbsimAircraft("c172p", airspeed_mps=70.0, altitude_m=1000.0)
    assert isinstance(error.value, ValueError)
    assert "trimmable" in str(error.value)  # JSBSim's own reason is kept


@pytest.mark.parametrize("name", ["c172q", "no/such/folder", "/tmp/nothing.xml"])
def test_bad_aircraft_name_is_a_clear_error(name):
    with pytest.raises(ValueError, match=r"unknown JSBSim aircraft"):
        JsbsimAircraft(name)


def test_aircraft_by_folder_path():
    import jsbsim

    folder = f"{jsbsim.get_default_root_dir()}/aircraft/J3Cub"
    plant = JsbsimAircraft(folder, airspeed_mps=30.0, altitude_m=300.0)
    assert plant.model_name == "J3Cub"


@pytest.mark.parametrize(("aircraft", "airspeed", "altitude"), TRIM_CASES)
@pytest.mark.parametrize(("surface", "rate"), [("aileron", "p_rps"), ("elevator", "q_rps"),
                                               ("rudder", "r_rps")])
def test_positive_surface_command_gives_positive_rate(aircraft, airspeed, altitude, surface,
                                                      rate):
    delta = response(aircraft, airspeed, altitude, rate, 0.5, **{surface: 0.1})
    # aircraft.py signs: + aileron rolls right, + elevator nose up, + rudder nose right. The
    # smallest response measured at 0.5 s is 0.02 rad/s (F4N rudder); 0.005 is far above noise.
    assert delta[-1] > 0.005
    assert delta.min() > -1e-6


def test_more_throttle_accelerates():
    delta = response("c172p", 50.0, 1000.0, "airspeed_tas_mps", 2.0, throttle=0.2)
    assert delta[-1] > 0.3  # measured 0.9 m/s after 2 s


def test_commands_are_clipped_and_surfaces_reported_in_aircraft_signs():
    plant = JsbsimAircraft()
    plant.set_controls(Controls(aileron=3.0, elevator=-3.0, rudder=0.5, throttle=2.0))
    plant.step(60)
    surfaces = plant.state().surfaces
    # The c172p FCS converts deg -> rad with a gain of 0.01745 (not pi/180) and back, so its
    # normalized positions read up to 2e-4 short of the command.
    assert surfaces.aileron == pytest.approx(1.0, abs=1e-3)
    assert surfaces.elevator == pytest.approx(-1.0, abs=1e-3)
    assert surfaces.rudder == pytest.approx(0.5, abs=1e-3)
    assert surfaces.throttle == pytest.approx(1.0, abs=1e-6)
    with pytest.raises(ValueError, match="non-finite"):
        plant.set_controls(Controls(aileron=math.nan))


def test_no_file_appears_and_no_banner(tmp_path, monkeypatch, capfd):
    monkeypatch.chdir(tmp_path)
    for aircraft in ("c172p", "c172x"):  # c172x declares a CSV file and two sockets
        plant = JsbsimAircraft(aircraft)
        plant.set_controls(plant.trim)
        plant.step(240)
    assert list(tmp_path.iterdir()) == []
    assert capfd.readouterr().out == ""


def _flight(seed: int) -> list:
    plant = JsbsimAircraft(seed=seed)
    for name, value in (("SIM_TURB", 4), ("SIM_GYR_NOISE", 0.01), ("SIM_ASPD_NOISE", 0.5),
                        ("SIM_BARO_NOISE", 1.0), ("SIM_WIND_SPD", 5.0), ("SIM_WIND_DIR", 45)):
        plant.set_fault(name, value)
    states = []
    for k in range(240):
        plant.set_controls(offset(plant, aileron=0.1 * math.sin(k / 20)))
        plant.step()
        states.append((plant.state(), plant.truth()))
    return states


def test_same_seed_is_bit_identical_with_turbulence_and_noise():
    first, second = _flight(seed=7), _flight(seed=7)
    assert first == second
    other = _flight(seed=8)
    assert other[-1][1]["p_rps"] != first[-1][1]["p_rps"]  # the seed does reach turbulence
    assert other[-1][0].airspeed_mps != first[-1][0].airspeed_mps  # and the sensor noise


def test_interleaved_instances_do_not_share_randomness():
    def rough() -> JsbsimAircraft:
        plant = JsbsimAircraft(seed=5)
        plant.set_fault("SIM_TURB", 5)
        plant.set_fault("SIM_GYR_NOISE", 0.01)
        plant.set_controls(plant.trim)
        return plant

    alone = rough()
    alone.step(240)
    first, second = rough(), rough()
    for _ in range(240):  # stepped in turn, as two plants in one process would be
        first.step()
        second.step()
    assert first.truth() == second.truth() == alone.truth()
    assert first.state() == alone.state()


def _step_response(**faults: float) -> tuple[JsbsimAircraft, np.ndarray, np.ndarray]:
    plant = JsbsimAircraft()
    for name, value in faults.items():
        plant.set_fault(name, value)
    plant.set_controls(offset(plant, aileron=0.3))
    surfaces, rates = [], []
    start = plant.truth()["surface_aileron"]
    for _ in range(120):
        plant.step()
        truth = plant.truth()
        surfaces.append(truth["surface_aileron"] - start)
        rates.append(truth["p_rps"])
    return plant, np.array(surfaces), np.array(rates)


def test_actuator_delay_delays_the_response_by_the_set_time():
    plant, _, healthy = _step_response()
    _, surface, delayed = _step_response(SIM_ACT_DELAY=0.25)
    onset = [int(np.argmax(np.abs(p) > 1e-3)) * plant.dt_s for p in (healthy, delayed)]
    # The roll-rate onset moves by the delay, to within one integration step.
    assert onset[1] - onset[0] == pytest.approx(0.25, abs=plant.dt_s + 1e-9)
    # The surface itself holds still for exactly 30 steps (0.25 s at 120 Hz), then jumps; the
    # c172p deg/rad gain (see the clipping test) makes the jump read 2e-4 short.
    assert np.all(surface[:29] == 0.0) and surface[30] == pytest.approx(0.3, abs=1e-3)


def test_rate_limit_limits_surface_rate():
    plant, surface, _ = _step_response(SIM_ACT_RATE=0.5)
    rate = np.diff(surface) / plant.dt_s
    # Normalized surface positions, which read 2e-4 short of the command (clipping test).
    assert rate.max() <= 0.5 * (1 + 1e-3)
    assert surface[29] == pytest.approx(0.5 * 30 * plant.dt_s, rel=1e-3)  # ramping at the limit
    assert surface[-1] == pytest.approx(0.3, rel=1e-3)  # and then holding the command


def test_sensor_bias_and_noise_in_state_not_truth():
    plant = JsbsimAircraft(seed=3)
    plant.set_fault("SIM_GYR_BIAS_Y", 0.02)
    plant.set_fault("SIM_ASPD_NOISE", 0.5)
    plant.set_controls(plant.trim)
    q_error, v_error = [], []
    for _ in range(600):
        plant.step()
        state, truth = plant.state(), plant.truth()
        assert plant.state() == state  # one sensor sample per step
        q_error.append(state.q_rps - truth["q_rps"])
        v_error.append(state.airspeed_mps - truth["airspeed_cas_mps"])
    assert np.allclose(q_error, 0.02, atol=1e-12)
    # 600 samples: the sample std of N(0, 0.5) lies within 10 % with >99 % probability.
    assert np.std(v_error) == pytest.approx(0.5, rel=0.1)
    assert abs(np.mean(v_error)) < 0.1


def test_truth_reports_every_fault_and_true_state():
    plant = JsbsimAircraft()
    plant.set_fault("SIM_ROLL_MOM", 100.0)
    truth = plant.truth()
    assert set(plant.faults()) <= set(truth)
    assert truth["SIM_ROLL_MOM"] == 100.0
    for key in ("roll_rad", "alpha_rad", "beta_rad", "airspeed_tas_mps", "wind_north_mps",
                "surface_aileron", "mass_kg"):
        assert math.isfinite(truth[key])


def test_linearize_at_trim():
    plant = JsbsimAircraft()
    A, B, states, inputs = plant.linearize()
    assert A.shape == (len(states), len(states)) and B.shape == (len(states), len(inputs))
    assert inputs == ["throttle", "aileron", "elevator", "rudder"]
    row = {name: i for i, name in enumerate(states)}
    col = {name: i for i, name in enumerate(inputs)}
    # aircraft.py signs carry through: each surface accelerates its own axis positively.
    assert B[row["p_rps"], col["aileron"]] > 0
    assert B[row["q_rps"], col["elevator"]] > 0
    assert B[row["r_rps"], col["rudder"]] > 0
    assert B[row["vt_mps"], col["throttle"]] > 0
    # The short-period and roll modes are stable at trim (Mq < 0, Lp < 0).
    assert A[row["q_rps"], row["q_rps"]] < 0 and A[row["p_rps"], row["p_rps"]] < 0
    before = plant.state().t_s
    plant.step()
    assert plant.state().t_s == pytest.approx(before + plant.dt_s)  # dt restored after
