"""The fault set: validation, aerodynamic loss of effectiveness, moments, forces, mass, wind,
and the time schedule."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plant_bridge.airdata import calibrated_from_true
from plant_bridge.fault_schedule import FaultEvent, FaultSchedule
from plant_bridge.faults import FAULTS, check_fault
from plant_bridge.jsbsim_aircraft import JsbsimAircraft

F4N_ALT_M = 24000 * 0.3048
F4N_CAS_MPS = calibrated_from_true(186.0, F4N_ALT_M)


# --- validation ---------------------------------------------------------------------------------

def test_fault_set_is_documented_and_defaults_are_in_range():
    for name, spec in FAULTS.items():
        assert name == spec.name and name.startswith("SIM_") and spec.doc
        assert spec.minimum <= spec.default <= spec.maximum
        assert check_fault(name, spec.default) == spec.default


def test_misspelt_fault_name_raises_and_creates_nothing():
    plant = JsbsimAircraft()
    with pytest.raises(ValueError, match=r"unknown fault parameter 'SIM_AIL_LOS'.*SIM_AIL_LOSS"):
        plant.set_fault("SIM_AIL_LOS", 0.5)
    assert "SIM_AIL_LOS" not in plant.truth()


@pytest.mark.parametrize(("name", "value", "message"), [
    ("SIM_AIL_LOSS", math.nan, "finite"),
    ("SIM_ROLL_MOM", math.inf, "finite"),
    ("SIM_AIL_LOSS", 1.5, "out of range"),
    ("SIM_ACT_DELAY", -0.1, "out of range"),
    ("SIM_TURB", 2.5, "whole number"),
    ("SIM_WIND_SPD", "fast", "a number"),
])
def test_bad_fault_value_raises(name, value, message):
    plant = JsbsimAircraft()
    with pytest.raises(ValueError, match=f"{name}.*{message}"):
        plant.set_fault(name, value)
    assert plant.truth()[name] == FAULTS[name].default  # nothing was applied


# --- loss of effectiveness, aerodynamic -------------------------------------------------------

def _increment(aircraft: str, airspeed: float, altitude: float, surface: str, rate: str,
               faults: dict[str, float]) -> np.ndarray:
    """Rate response to a 0.1 pulse of 0.5 s (1 s of flight) minus the unpulsed flight.

    Both runs carry the same faults, so the loss of the *trim* deflection's moment (which makes
    a faulted aircraft drift on its own) cancels and the pulse response remains.
    """
    runs = []
    for amplitude in (0.1, 0.0):
        plant = JsbsimAircraft(aircraft, airspeed_mps=airspeed, altitude_m=altitude)
        for name, value in faults.items():
            plant.set_fault(name, value)
        pulsed = plant.trim._replace(
            **{surface: getattr(plant.trim, surface) + amplitude})
        plant.set_controls(pulsed)
        values = []
        for k in range(120):
            if k == 60:
                plant.set_controls(plant.trim)
            plant.step()
            values.append(plant.truth()[rate])
        runs.append(np.array(values))
    return runs[0] - runs[1]


@pytest.mark.parametrize(("aircraft", "airspeed", "altitude", "surface", "rate", "fault"), [
    ("c172p", 50.0, 1000.0, "aileron", "p_rps", "SIM_AIL_LOSS"),
    ("c172p", 50.0, 1000.0, "elevator", "q_rps", "SIM_ELEV_LOSS"),
    ("c172p", 50.0, 1000.0, "rudder", "r_rps", "SIM_RUD_LOSS"),
    ("F4N", F4N_CAS_MPS, F4N_ALT_M, "aileron", "p_rps", "SIM_AIL_LOSS"),
    ("J3Cub", 30.0, 300.0, "aileron", "p_rps", "SIM_AIL_LOSS"),
])
def test_loss_of_effectiveness_scales_the_response(aircraft, airspeed, altitude, surface, rate,
                                                   fault):
    healthy = _increment(aircraft, airspeed, altitude, surface, rate, {})
    faulty = _increment(aircraft, airspeed, altitude, surface, rate, {fault: 0.8})
    ratio = np.max(np.abs(faulty)) / np.max(np.abs(healthy))
    # The surface moments are scaled by exactly 0.2; the peak response ratio measured is
    # 0.199-0.200 (c172p, F4N, J3Cub aileron). 0.02 allows for the small coupling with the
    # drift of the faulted trim, and fails on any non-aerodynamic or missing scaling.
    assert ratio == pytest.approx(0.2, abs=0.02)


def test_total_loss_removes_the_surface():
    faulty = _increment("c172p", 50.0, 1000.0, "aileron", "p_rps", {"SIM_AIL_LOSS": 1.0})
    assert np.max(np.abs(faulty)) < 1e-6


# --- moments, forces, mass ---------------------------------------------------------------------

def _after(seconds: float, **faults: float) -> JsbsimAircraft:
    plant = JsbsimAircraft()
    for name, value in faults.items():
        plant.set_fault(name, value)
    plant.set_controls(plant.trim)
    plant.step(round(seconds / plant.dt_s))
    return plant


@pytest.mark.parametrize(("fault", "rate"), [
    ("SIM_ROLL_MOM", "p_rps"), ("SIM_PITCH_MOM", "q_rps"), ("SIM_YAW_MOM", "r_rps")])
def test_added_moment_turns_the_right_way(fault, rate):
    base = _after(0.3).truth()
    moved = _after(0.3, **{fault: 500.0}).truth()
    # 500 N m on the c172p gives 0.02-0.05 rad/s after 0.3 s (measured); 0.005 is well clear.
    assert moved[rate] - base[rate] > 0.005


@pytest.mark.parametrize(("fault", "axis"), [
    ("SIM_FRC_X", "ax_mps2"), ("SIM_FRC_Y", "ay_mps2"), ("SIM_FRC_Z", "az_mps2")])
def test_added_force_accelerates_by_f_over_m(fault, axis):
    base = _after(1 / 120)
    pushed = _after(1 / 120, **{fault: 500.0})
    delta = getattr(pushed.state(), axis) - getattr(base.state(), axis)
    # One step in, the aerodynamics has barely changed: the specific force moves by F/m (1 %).
    assert delta == pytest.approx(500.0 / base.truth()["mass_kg"], rel=0.01)


def test_mass_and_cg_shift():
    plant = JsbsimAircraft()
    mass = plant.truth()["mass_kg"]
    # JSBSim recomputes the mass properties when it runs: step once after each change. Fuel
    # burnt in a step is ~1e-5 kg, hence the 1e-3 kg tolerance.
    plant.set_fault("SIM_MASS_ADD", 100.0)
    plant.step()
    assert plant.truth()["mass_kg"] == pytest.approx(mass + 100.0, abs=1e-3)
    assert plant.truth()["cg_x_shift_m"] == pytest.approx(0.0, abs=1e-9)
    plant.set_fault("SIM_CG_X", 0.1)
    plant.step()
    truth = plant.truth()
    assert truth["cg_x_shift_m"] == pytest.approx(0.1, abs=1e-6)
    assert truth["mass_kg"] == pytest.approx(mass + 100.0, abs=1e-3)  # the pair adds nothing
    heavy = _after(1.0, SIM_MASS_ADD=100.0).state()
    nose_heavy = _after(1.0, SIM_CG_X=0.1).state()
    tail_heavy = _after(1.0, SIM_CG_X=-0.1).state()
    assert heavy.climb_mps < -0.1  # extra weight sinks the trimmed aircraft
    assert nose_heavy.q_rps < 0 < tail_heavy.q_rps  # CG forward pitches the nose down


def test_wind_blows_from_the_set_direction():
    plant = _after(0.1, SIM_WIND_SPD=10.0, SIM_WIND_DIR=90.0)
    truth = plant.truth()
    assert truth["wind_east_mps"] == pytest.approx(-10.0, abs=1e-9)  # from the east, to the west
    assert truth["wind_north_mps"] == pytest.approx(0.0, abs=1e-9)


def test_turbulence_moves_the_air():
    calm = _after(2.0).truth()
    rough = _after(2.0, SIM_TURB=4).truth()
    assert abs(calm["wind_north_mps"]) < 1e-9 and abs(calm["wind_east_mps"]) < 1e-9
    gust = math.hypot(rough["wind_north_mps"], rough["wind_east_mps"], rough["wind_down_mps"])
    assert 0.01 < gust < 30.0  # moderate turbulence: some m/s, finite


# --- schedule ----------------------------------------------------------------------------------

class Recorder:
    def __init__(self) -> None:
        self.calls: list[tuple[str, float]] = []

    def set_fault(self, name: str, value: float) -> None:
        self.calls.append((name, value))


def _write(tmp_path, text: str):
    path = tmp_path / "faults.toml"
    path.write_text(text)
    return path


def test_schedule_applies_events_as_time_passes(tmp_path):
    path = _write(tmp_path, """
[[fault]]
t_s = 5.0
name = "SIM_AIL_LOSS"
value = 0.8
[[fault]]
t_s = 1
name = "SIM_ROLL_MOM"
value = 200
[[fault]]
t_s = 5.0
name = "SIM_AIL_LOSS"
value = 0.5
""")
    schedule = FaultSchedule.from_toml(path)
    plant = Recorder()
    assert schedule.apply_due(plant, 0.5) == []
    assert schedule.apply_due(plant, 1.0) == [FaultEvent(1.0, "SIM_ROLL_MOM", 200.0)]
    assert schedule.apply_due(plant, 4.99) == []
    schedule.apply_due(plant, 6.0)
    # same time: file order, so the later entry wins
    assert plant.calls == [("SIM_ROLL_MOM", 200.0), ("SIM_AIL_LOSS", 0.8), ("SIM_AIL_LOSS", 0.5)]
    assert schedule.pending == ()


def test_schedule_drives_a_jsbsim_plant(tmp_path):
    path = _write(tmp_path, '[[fault]]\nt_s = 0.25\nname = "SIM_AIL_LOSS"\nvalue = 0.8\n')
    schedule = FaultSchedule.from_toml(path)
    plant = JsbsimAircraft()
    plant.set_controls(plant.trim)
    while plant.state().t_s < 0.5:
        schedule.apply_due(plant, plant.state().t_s)
        plant.step()
    assert plant.truth()["SIM_AIL_LOSS"] == 0.8


@pytest.mark.parametrize(("entry", "message"), [
    ('t_s = 1.0\nname = "SIM_AIL_LOS"\nvalue = 0.5', r"entry 0, key name: expected one of"),
    ('t_s = 1.0\nname = "SIM_AIL_LOSS"\nvalue = nan', r"entry 0, key value: .*finite"),
    ('t_s = 1.0\nname = "SIM_AIL_LOSS"\nvalue = 2.0', r"entry 0, key value: .*out of range"),
    ('t_s = -1.0\nname = "SIM_AIL_LOSS"\nvalue = 0.5', r"entry 0, key t_s: expected a finite"),
    ('t_s = inf\nname = "SIM_AIL_LOSS"\nvalue = 0.5', r"entry 0, key t_s: expected a finite"),
    ('t_s = 1.0\nname = "SIM_AIL_LOSS"\nvalue = "big"', r"entry 0, key value: expected a num"),
    ('t_s = 1.0\nname = "SIM_AIL_LOSS"', r"entry 0: missing key value"),
    ('t_s = 1.0\nname = "SIM_AIL_LOSS"\nvalue = 0.5\nvalu = 1', r"entry 0: unknown key valu"),
])
def test_bad_schedule_entry_names_file_entry_and_key(tmp_path, entry, message):
    good = '[[fault]]\nt_s = 0.0\nname = "SIM_TURB"\nvalue = 1\n'
    path = _write(tmp_path, good + "[[fault]]\n" + entry + "\n")
    with pytest.raises(ValueError, match=message.replace("entry 0", "entry 1")) as error:
        FaultSchedule.from_toml(path)
    assert str(path) in str(error.value)


def test_unreadable_schedule_is_a_clear_error(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        FaultSchedule.from_toml(tmp_path / "missing.toml")
    with pytest.raises(ValueError, match="not valid TOML"):
        FaultSchedule.from_toml(_write(tmp_path, "[[fault]\n"))
    assert FaultSchedule.from_toml(_write(tmp_path, "title = 'no faults'\n")).events == ()


def test_every_scenario_parameter_is_checked_by_one_gate():
    """Campaign axes and mission margin check faults and link impairments alike: ranges, a
    close match for a misspelt name, a non-number refused."""
    from plant_bridge.fault_schedule import check_parameter

    assert check_parameter("SIM_LINK_LAT_MS", 20) == 20.0
    assert check_parameter("SIM_AIL_LOSS", 0.5) == 0.5
    with pytest.raises(ValueError, match=r"SIM_LINK_LOSS: expected a finite number in \[0, 1\]"):
        check_parameter("SIM_LINK_LOSS", 2)
    with pytest.raises(ValueError, match=r"SIM_LINK_LAT_MS: .*got 'x'"):
        check_parameter("SIM_LINK_LAT_MS", "x")
    with pytest.raises(ValueError, match=r"'SIM_LINK_LAT'.*did you mean SIM_LINK_LAT_MS"):
        check_parameter("SIM_LINK_LAT", 3)
