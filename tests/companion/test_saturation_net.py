"""The supervisor's saturation net: a surface held at a limit of its range for more than
``max_saturated_fraction`` of the last ``saturation_window_s`` of engaged flight hands back.
Unit checks of ``SaturationWatch``, then a closed loop (plant-bridge and companion over
loopback UDP, lockstep) flying the pitch loop's limit cycle: 0.1 s of actuator delay the
companion is not told and the pitch SAS's OCM element at nu = 5 (its delay margin is ~0.02 s),
judged on the plant's truth log."""

import re
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from companion.controller_config import load_controller, save_controller
from companion.supervisor import SafetyLimits, SaturationWatch, Supervisor, limit_ranges
from companion.telemetry import VehicleState
from mission.fly.udp import Flight
from mission.scenario import load_scenario

DESIGNS = Path(__file__).resolve().parents[2] / "companion" / "designs"
RANGES = {"aileron": (-1.0, 1.0), "elevator": (-0.5, 0.2), "rudder": (-1.0, 1.0)}
LEVEL = {"aileron": 0.0, "elevator": -0.1, "rudder": 0.0}


def fed(watch: SaturationWatch, seconds: float, at_limit_every: int, t0: float = 0.0,
        dt: float = 0.02) -> float:
    """Feed 50 Hz frames, the elevator at its upper limit on every ``at_limit_every``-th."""
    n = int(round(seconds / dt))
    for k in range(n):
        held = at_limit_every and k % at_limit_every == 0
        watch.observe(t0 + k * dt, {**LEVEL, "elevator": 0.2 if held else -0.1})
    return t0 + n * dt


def test_watch_names_the_surface_beyond_the_fraction():
    watch = SaturationWatch(RANGES, 2.0, 0.5)
    fed(watch, 4.0, 1)
    assert watch.failure() == "elevator at its limit 100%"


def test_the_longest_reason_fits_one_statustext():
    watch = SaturationWatch(RANGES, 2.0, 0.5)
    fed(watch, 4.0, 1)
    assert len(("companion: DISENGAGED: " + watch.failure()).encode()) <= 50  # Announcer.announce


def test_watch_judges_only_a_whole_window():
    watch = SaturationWatch(RANGES, 2.0, 0.5)
    fed(watch, 1.9, 1)
    assert watch.failure() is None  # not yet 2 s of engaged flight
    watch.reset()
    fed(watch, 2.5, 1)
    assert watch.failure() is not None


def test_watch_below_the_fraction_and_after_it_passes():
    watch = SaturationWatch(RANGES, 2.0, 0.5)
    t = fed(watch, 4.0, 3)  # a third of the frames at the limit
    assert watch.failure() is None
    t = fed(watch, 1.0, 1, t)  # the newest second all at the limit: ~2/3 of the window
    assert watch.failure().startswith("elevator at its limit 6")
    fed(watch, 2.0, 0, t)  # the window slides past it
    assert watch.failure() is None


def test_limit_ranges_are_the_clipped_ranges():
    cfg = load_controller(DESIGNS / "c172p.toml")
    model = cfg.longitudinal.model
    ranges = limit_ranges(cfg, longitudinal=True)
    assert ranges["elevator"] == pytest.approx((model.elevator_trim + model.limits.delta_e_min,
                                                model.elevator_trim + model.limits.delta_e_max))
    assert ranges["aileron"] == (-1.0, 1.0)
    assert limit_ranges(cfg, longitudinal=False)["elevator"] == (-1.0, 1.0)


def test_supervisor_hands_back_once_and_rearms_at_engagement():
    sup = Supervisor(SafetyLimits(min_alt_rel_m=0.0), required=(), engage_now=True,
                     surface_ranges=RANGES)
    state = VehicleState()
    state.armed, state.custom_mode, state.airspeed = True, 0, 50.0
    assert sup.update(state, 0.0) == "ENGAGED"
    fed(sup.saturation, 3.0, 1)
    assert sup.update(state, 3.0) == "DISENGAGED: elevator at its limit 100%"
    assert sup.update(state, 3.02) is None
    sup._act = True  # a new pilot's act
    assert sup.update(state, 4.0) == "ENGAGED"
    assert sup.saturation.failure() is None  # the new engagement starts a new window


@pytest.mark.parametrize(("name", "value"), [("max_saturated_fraction", 0.1),
                                             ("saturation_window_s", 0.0)])
def test_safety_values_out_of_range_are_refused(name, value):
    with pytest.raises(ValueError, match=name):
        SafetyLimits(**{name: value})


SCENARIOS = Path(__file__).resolve().parents[2] / "mission" / "scenarios"


def limit_cycle_scenario(tmp_path: Path, duration_s: float = 45.0) -> Path:
    """The default flight, ``duration_s`` long, nominal lateral law, 0.1 s of actuator delay
    from t = 0 the companion is not told, beside a copy of c172p.toml with the pitch SAS's
    OCM at nu = 5 (a delay margin of ~0.02 s)."""
    text = (SCENARIOS / "default.toml").read_text()
    for old, new in (("duration_s = 240.0", f"duration_s = {duration_s}"),
                     ('law = "ir_mrac"', 'law = "nominal"'),
                     ("fault_t_s = 90.0", "fault_t_s = 40.0"),
                     ("airspeed_step = [45.0, 75.0]", "airspeed_step = [0.0, 1.0]"),
                     ("altitude_step = [165.0, 195.0]", "altitude_step = [1.0, 2.0]")):
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / "limit_cycle.toml"
    path.write_text(text + '\n[[fault]]\nt_s = 0.0\nname = "SIM_ACT_DELAY"\nvalue = 0.1\n')
    shipped = load_controller(DESIGNS / "c172p.toml")
    lon = shipped.longitudinal
    sas = replace(lon.params.sas, nu=5.0)
    save_controller(replace(shipped, longitudinal=replace(
        lon, params=replace(lon.params, sas=sas))), tmp_path / "c172p.toml")
    return path


def held_fraction(t: np.ndarray, elevator: np.ndarray, lo: float, hi: float,
                  window_s: float = 2.0) -> np.ndarray:
    """Per truth row, the fraction of the last ``window_s`` whose servo elevator command sat at
    a limit (within one PWM step, 1/400)."""
    held = ((elevator <= lo + 2.5e-3) | (elevator >= hi - 2.5e-3)).astype(float)
    n = int(round(window_s / np.median(np.diff(t))))
    return np.convolve(held, np.ones(n), "full")[:len(held)] / n


@pytest.mark.slow
def test_elevator_limit_cycle_is_handed_back(tmp_path):
    scn = load_scenario(limit_cycle_scenario(tmp_path))
    cfg = load_controller(scn.controller_file)
    assert cfg.longitudinal.params.sas.nu == 5.0
    lo, hi = limit_ranges(cfg, longitudinal=True)["elevator"]
    with Flight(scn, "nominal", tmp_path / "flight") as f:
        f.wait(300)
    log = f.companion_log.read_text()
    data = np.genfromtxt(f.truth_log, delimiter=",", names=True)
    t, engaged = data["t_s"], data["rc_pitch_pwm"] > 0
    frac = held_fraction(t, data["surface_elevator"], lo, hi)
    handed = [h for h in re.findall(r"\[\s*([\d.]+) s\] companion: DISENGAGED: (.*)", log)
              if h[1] != "stop requested"]  # the flight's end, if still engaged
    assert len(handed) == 1, (frac.max(), log[-3000:])
    released_at, reason = float(handed[0][0]), handed[0][1]
    percent = re.fullmatch(r"elevator at its limit (\d+)%", reason)
    assert percent and 50 < int(percent[1]) <= 100, reason
    # the plant's servo elevator while our override is in force: at its limit up to half of a
    # 2 s window (the companion counts its commands; the plant gets them a frame later), never
    # beyond it (without the net: 90 % and more)
    assert 0.45 <= frac[engaged].max() <= 0.55, frac[engaged].max()
    after = t > released_at + 0.1
    assert after.any() and not engaged[after].any()  # released, for good
    assert np.degrees(np.abs(data["roll_rad"])).max() < 36.0  # 30 deg commanded
