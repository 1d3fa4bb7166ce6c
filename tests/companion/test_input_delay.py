"""The applied-input delay line (``companion.input_delay``) and its use in ``FlightController``:
exact frames and fractions, start-up, bit-identical behaviour at 0, the controller-file key,
and the closed-loop effect on IR-MRAC against a plant with an actuator delay."""

from __future__ import annotations

import math
import tomllib
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import companion.controller_config
from companion.controller_config import Actuators, ConfigError, load_controller
from companion.core import Commands, FlightController, Measurement
from companion.dataclass_toml import dumps
from companion.input_delay import InputDelayLine

# the module's own file, not mission.scenario.DESIGNS (see tests/mission/test_design.py)
DESIGN = Path(companion.controller_config.__file__).parent / "designs" / "c172p.toml"


@pytest.fixture(scope="module")
def config():
    return load_controller(DESIGN)


def test_whole_frames_return_the_sample_from_n_frames_ago():
    line = InputDelayLine(0.06, 50.0)  # 3 frames
    assert (line.frames, line.fraction) == (3, 0.0)
    out = [line.push(np.array([float(k), -float(k)]))[0] for k in range(10)]
    # start-up: the oldest sample (the first one) until 3 frames of history exist
    assert out == [0.0, 0.0, 0.0, 0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0]


def test_fractional_delay_gives_the_interval_mean():
    # 0.05 s at 50 Hz = 2.5 frames: half of the frame 2 back, half of the frame 3 back
    line = InputDelayLine(0.05, 50.0)
    assert line.frames == 2 and line.fraction == pytest.approx(0.5)
    out = [float(line.push(np.array([10.0 * k]))[0]) for k in range(8)]
    assert out[:3] == [0.0, 0.0, 0.0]
    assert out[3] == pytest.approx(5.0)  # 0.5 * R_1 + 0.5 * R_0
    assert out[7] == pytest.approx(45.0)  # 0.5 * R_5 + 0.5 * R_4


def test_zero_delay_passes_every_sample_through_bit_for_bit():
    rng = np.random.default_rng(1)
    line = InputDelayLine(0.0, 50.0)
    for _ in range(50):
        u = rng.normal(size=4)
        assert np.array_equal(line.push(u.copy()), u)


@pytest.mark.parametrize("delay", [-0.01, 0.51, math.nan, math.inf])
def test_out_of_range_delay_is_refused(delay):
    with pytest.raises(ValueError, match="input delay"):
        InputDelayLine(delay, 50.0)
    with pytest.raises(ValueError, match="input_delay_s"):
        Actuators(input_delay_s=delay)


def test_controller_file_key_is_read_and_checked(tmp_path):
    doc = tomllib.loads(DESIGN.read_text())
    doc.pop("actuators", None)
    text = dumps(doc)
    plain = tmp_path / "plain.toml"
    plain.write_text(text)  # a file from before the table: still valid, the default "auto"
    assert load_controller(plain).actuators.auto
    good = tmp_path / "good.toml"
    good.write_text(text + "\n[actuators]\ninput_delay_s = 0.025\n")
    assert load_controller(good).actuators.input_delay_s == 0.025
    assert not load_controller(good).actuators.auto
    auto = tmp_path / "auto.toml"
    auto.write_text(text + '\n[actuators]\ninput_delay_s = "auto"\n')
    assert load_controller(auto).actuators.input_delay_s == "auto"
    range_ = 'input_delay_s must be "auto" or a number of seconds in 0..0.5'
    for bad_value, why in (("0.6", range_), ("-0.01", range_), ('"fast"', range_),
                           ('"aut"', f"{range_}, got 'aut'"), ("true", "a finite number")):
        bad = tmp_path / "bad.toml"
        bad.write_text(text + f"\n[actuators]\ninput_delay_s = {bad_value}\n")
        with pytest.raises(ConfigError) as err:
            load_controller(bad)
        # one line naming the file, the table (or the key) and the reason
        assert str(bad) in str(err.value) and "actuators" in str(err.value)
        assert why in str(err.value)
    misspelt = tmp_path / "misspelt.toml"
    misspelt.write_text(text + "\n[actuators]\ninput_delay = 0.02\n")
    with pytest.raises(ConfigError, match="actuators.input_delay"):
        load_controller(misspelt)


def _stream(config, n: int, seed: int = 0):
    """n frames of plausible telemetry near the design's trim, applied inputs varying."""
    rng = np.random.default_rng(seed)
    trim, model = config.trim, config.longitudinal.model
    cas = config.longitudinal.trim_airspeed_cas_mps  # what the autopilot reports
    out = []
    for k in range(n):
        t = 0.02 * k
        applied = {"aileron": trim.aileron + 0.05 * math.sin(1.3 * t) + 0.01 * rng.normal(),
                   "elevator": trim.elevator + 0.02 * math.sin(0.7 * t),
                   "rudder": trim.rudder + 0.02 * math.cos(0.9 * t),
                   "throttle": trim.throttle + 0.05 * math.sin(0.4 * t)}
        m = Measurement(roll=0.1 * math.sin(0.5 * t), p=0.05 * math.cos(0.5 * t),
                        r=0.01 * math.sin(0.3 * t), beta=0.005 * rng.normal(),
                        pitch=model.theta_rad + 0.01 * math.sin(0.6 * t),
                        q=0.006 * math.cos(0.6 * t), alpha=model.alpha_rad + 0.003 * math.sin(t),
                        airspeed=cas + 0.5 * math.sin(0.3 * t),
                        altitude=model.altitude_m + 0.5 * math.sin(0.2 * t),
                        climb=0.1 * math.cos(0.2 * t), applied=applied)
        out.append((m, Commands(bank_rad=math.radians(10.0), airspeed_mps=cas,
                                altitude_m=model.altitude_m)))
    return out


def _step_as_before(fc: FlightController, m: Measurement, c: Commands) -> dict[str, float]:
    """``FlightController.step`` as it was before the delay line (the reported input fed to
    both controllers as it came), on ``fc``'s own parts: the reference for delay 0."""
    from companion.airdata import true_from_calibrated
    from companion.control.energy.longitudinal import LongitudinalInputs

    trim = fc.config.trim
    x_p = np.array([m.beta, m.p, m.r, m.roll])
    applied_lat = np.array([m.applied["aileron"] - trim.aileron,
                            m.applied["rudder"] - trim.rudder])
    u_lat = fc.lateral.step(x_p, np.array([c.sideslip_rad, c.bank_rad]), applied_lat,
                            hold_integrators=fc._lateral_limited)
    command = {"aileron": trim.aileron + float(u_lat[0]), "rudder": trim.rudder + float(u_lat[1])}
    out = fc.longitudinal.step(LongitudinalInputs(
        airspeed_mps=true_from_calibrated(m.airspeed, m.altitude), altitude_m=m.altitude,
        climb_mps=m.climb, pitch_rad=m.pitch, pitch_rate_rps=m.q, alpha_rad=m.alpha,
        throttle_applied=m.applied["throttle"], elevator_applied=m.applied["elevator"],
        airspeed_cmd_mps=true_from_calibrated(c.airspeed_mps, m.altitude),
        altitude_cmd_m=c.altitude_m))
    command["throttle"], command["elevator"] = out.throttle, out.elevator
    limited, _ = fc.limiter.apply(command, fc.dt)
    fc._lateral_limited = any(abs(limited[s] - command[s]) > 1e-12 for s in ("aileron", "rudder"))
    return limited


@pytest.mark.parametrize("law, delay", [("mrac", 0.0), ("ir_mrac", 0.0), ("ir_mrac", "auto")])
def test_zero_delay_is_bit_identical_to_the_undelayed_step(config, law, delay):
    # "auto" before its estimate is ready applies the prior, 0: today's behaviour
    cfg = replace(config.with_law(law), actuators=Actuators(input_delay_s=delay))
    new, old = FlightController(cfg), FlightController(cfg)
    for m, c in _stream(cfg, 150):
        a, b = new.step(m, c), _step_as_before(old, m, c)
        assert a == b  # exact float equality, every surface, every frame
    # not vacuous: the laws adapted and the commands moved
    assert np.abs(new.lateral.law.internals()["W_hat"]).max() > 0.0


def test_whole_frame_delay_equals_feeding_the_shifted_report(config):
    """Delay n frames = delay 0 fed aileron, elevator and rudder reported n frames earlier
    (the first report repeated at start-up) and the throttle as reported (``companion.core``:
    the energy controller compares it with its own last command). The pitch SAS flies its
    IR-MRAC element, the one that filters the applied elevator (the shipped OCM does not)."""
    lon = config.longitudinal
    sas = replace(lon.params.sas, adaptive_element="ir_mrac")
    cfg = replace(config.with_law("ir_mrac"), longitudinal=replace(
        lon, params=replace(lon.params, sas=sas)))
    delayed = FlightController(replace(cfg, actuators=Actuators(input_delay_s=0.04)))  # 2
    plain, undelayed = FlightController(cfg), FlightController(cfg)
    stream = _stream(cfg, 150, seed=2)
    changed = dict.fromkeys(("aileron", "rudder", "elevator", "throttle"), 0)
    for k, (m, c) in enumerate(stream):
        early = stream[max(k - 2, 0)][0].applied
        shifted = replace(m, applied={**early, "throttle": m.applied["throttle"]})
        a, b = delayed.step(m, c), plain.step(shifted, c)
        assert a == b
        u = undelayed.step(m, c)
        for s in changed:
            changed[s] += u[s] != a[s]
    # the delay changes what both controllers command (else the equality proves nothing): the
    # lateral law and the pitch SAS's IR-MRAC (elevator) filter the applied input
    assert changed["aileron"] and changed["rudder"] and changed["elevator"], changed


def test_compensation_restores_ir_mrac_against_a_delayed_plant(config, tmp_path):
    """The margin flight (``mission.margin``: bank steps 0 / +30 / -30 / 0 / +30 / 0 deg,
    compressed to 20 s) in process on JSBSim with 75 ms actuator delay (SIM_ACT_DELAY), past
    IR-MRAC's uncompensated margin (measured 0.044 s) and inside its compensated one (0.15 s).
    """
    from mission.inprocess import fly
    from mission.margin import margin_scenario
    from mission.scenario import load_scenario
    from plant_bridge.fault_schedule import FaultEvent, FaultSchedule

    delay = 0.075
    sc = load_scenario(margin_scenario("c172p", tmp_path, duration_s=20.0))
    sc = replace(sc, faults=FaultSchedule([FaultEvent(0.0, "SIM_ACT_DELAY", delay)]))
    rms = {}
    for comp in (0.0, delay):
        cfg = replace(config, actuators=Actuators(input_delay_s=comp))
        rms[comp] = fly(sc, law="ir_mrac", config=cfg).metrics["bank_rms_after_deg"]
    # measured: 21.6 deg uncompensated (a limit cycle: the filters see the commanded input),
    # 0.41 deg compensated. The bounds (> 5 deg: mission.margin's failure criterion; < 1.5 deg,
    # 3.5x the measured value for JSBSim and platform differences) fail if the delay line is not
    # in the laws' path (both flights then cycle) or if it delays the wrong way
    assert rms[0.0] > 5.0, rms
    assert rms[delay] < 1.5, rms
