"""The sample gate on real pymavlink frames (issue 11 items 2 and 6): bounds, change against
the model's prediction, the vehicle's clock; and that the default flight's genuine telemetry
(the baseline tlog of every law, when present) passes untouched."""

import itertools
import math
import os
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.controller_config import load_controller  # noqa: E402
from companion.gate import JUMP_S, SampleGate  # noqa: E402

C172P = Path(__file__).resolve().parents[2] / "companion" / "designs" / "c172p.toml"


def att(t_ms, roll=0.0, p=0.0, pitch=0.01, q=0.0, r=0.0):
    return mavlink.MAVLink_attitude_message(t_ms, roll, pitch, 0.0, p, q, r)


@pytest.fixture
def gate():
    cfg = load_controller(C172P)
    return SampleGate(cfg.lateral.A_p, cfg.lateral.B_p, cfg.trim.aileron, cfg.trim.rudder)


def steady(gate, n=5, t0=0):
    for k in range(n):
        assert gate.attitude(att(t0 + 20 * k), 0.0, (0.03, 0.005)).ok


@pytest.mark.parametrize("p", [10.0, 1e3, 1e6, math.nan, 3.0, -1.0])
def test_one_outlier_is_rejected_and_the_next_genuine_sample_passes(gate, p):
    steady(gate)
    v = gate.attitude(att(90, p=p), 0.0, (0.03, 0.005))
    assert not v.ok and v.reason and gate.consecutive == 1
    assert gate.attitude(att(100), 0.0, (0.03, 0.005)).ok and gate.consecutive == 0


def test_a_full_aileron_roll_acceleration_is_plausible(gate):
    """Full aileron on the c172p: p grows by B_p[1, 0] * (1 - trim) * dt per frame; the
    model predicts it, so a real roll entry is never rejected."""
    steady(gate)
    p, t = 0.0, 80
    for _ in range(20):
        t += 20
        p += 0.02 * 7.8 * (1.0 - 0.03)
        assert gate.attitude(att(t, p=p), 0.0, (1.0, 0.005)).ok, gate.last_reason


def test_clock_jumps_are_rejected_unless_confirmed(gate):
    steady(gate)
    v = gate.attitude(att(0xFFFFFF00), 0.0, (0.03, 0.005))
    assert not v.ok and "clock jump" in v.reason
    assert gate.attitude(att(100), 0.0, (0.03, 0.005)).ok  # the genuine clock goes on
    # a restart: back to 0, confirmed by the next frame of the new clock
    assert not gate.attitude(att(0), 0.0, (0.03, 0.005)).ok
    v = gate.attitude(att(20), 0.0, (0.03, 0.005))
    assert v.ok and v.clock_event == "restart"
    assert gate.attitude(att(20), 0.0, (0.03, 0.005)).repeat
    assert JUMP_S == 1.0


def test_the_baseline_flights_pass_untouched(gate):
    """Every ATTITUDE/VFR_HUD/AOA_SSA of the default flight's tlogs passes (skipped if the
    baseline runs are not on this machine)."""
    from pymavlink import mavutil

    from companion.actuators import ChannelMap
    from companion.telemetry import VehicleState

    logs = sorted(Path("/work/baseline/default").glob("*/companion.tlog"))
    if not logs:
        pytest.skip("no baseline flights here")
    for tlog in logs[:2]:
        cfg = load_controller(C172P)
        g = SampleGate(cfg.lateral.A_p, cfg.lateral.B_p, cfg.trim.aileron, cfg.trim.rudder)
        f = mavutil.mavlink_connection(str(tlog), dialect="ardupilotmega")
        state, params, channels = VehicleState(), {}, ChannelMap.from_params({})
        while (m := f.recv_match(type=["PARAM_VALUE", "ATTITUDE", "AOA_SSA", "VFR_HUD",
                                       "SERVO_OUTPUT_RAW"])) is not None:
            if m.get_srcSystem() != 1:
                continue
            kind = m.get_type()
            if kind == "PARAM_VALUE":
                params[m.param_id] = m.param_value
                channels = ChannelMap.from_params(params)
            elif kind == "ATTITUDE":
                a = channels.applied(state.servo_pwm)
                v = g.attitude(m, state.beta, (a["aileron"], a["rudder"]))
                assert v.ok or v.repeat, (tlog, m.time_boot_ms, v.reason)
                state.update(m, 0.0)
            else:
                if kind != "SERVO_OUTPUT_RAW":
                    v = g.air_data(kind, m, state.vehicle_time_ms)
                    assert v.ok, (tlog, v.reason)
                state.update(m, 0.0)
        assert g.rejected == 0 and np.isfinite(state.roll)


def pitch_gate(pitch=True):
    from companion.gate import PitchModel

    cfg = load_controller(C172P)
    lon = cfg.longitudinal
    model = PitchModel.from_design(lon.model, lon.trim_airspeed_cas_mps) if pitch else None
    return SampleGate(cfg.lateral.A_p, cfg.lateral.B_p, cfg.trim.aileron, cfg.trim.rudder,
                      model), model


def limit_cycle(model, delay_frames, frames=100):
    """A full-throw elevator limit cycle (the reported command flips every 5 frames, the
    surface follows ``delay_frames`` later), q integrated by the pitch model with 1.6x its
    elevator effectiveness (the c172p flown at 55 m/s reached 25-30 rad/s^2 where its model
    says 19): (t_ms, q, reported elevator) per frame."""
    from dataclasses import replace

    truth = replace(model, b_e=1.6 * model.b_e)
    air = (model.airspeed_mps, model.alpha_rad)
    reported = [1.0 if (k // 5) % 2 else -1.0 for k in range(frames)]
    q, out = 0.0, []
    for k in range(frames):
        surface = reported[max(0, k - 1 - delay_frames)]  # the report leads the frame by one
        q += 0.02 * truth.q_dot(q, *air, model.throttle, surface)
        out.append((20 * (k + 1), q, reported[k]))
    return out


@pytest.mark.parametrize("delay_frames", [0, 2, 4])
def test_a_real_full_elevator_reversal_is_plausible_with_an_untold_delay(delay_frames):
    """Full elevator each way, up to 80 ms of delay between the reported command and the
    surface: q changes by up to ~0.5 rad/s a frame (about 25 rad/s^2), all accepted. Holding
    q (the rule before) rejected these samples."""
    gate, model = pitch_gate()
    trajectory = limit_cycle(model, delay_frames)
    assert max(abs(b[1] - a[1]) for a, b in itertools.pairwise(trajectory)) > 0.4
    air = (model.airspeed_mps, model.alpha_rad)
    for t, q, elevator in trajectory:
        v = gate.attitude(att(t, q=q), 0.0, (0.03, 0.005, model.throttle, elevator), air)
        assert v.ok, v.reason
    held, _ = pitch_gate(pitch=False)
    assert not all(held.attitude(att(t, q=q), 0.0, (0.03, 0.005, model.throttle, e), air).ok
                   for t, q, e in trajectory)


@pytest.mark.parametrize("q", [1.0, -0.8, 3.0])
def test_a_pitch_rate_spike_is_still_rejected(q):
    """Steady inputs: q has nowhere to go but by the model, and a jump is one sample only."""
    gate, model = pitch_gate()
    air = (model.airspeed_mps, model.alpha_rad)
    u = (0.03, 0.005, model.throttle, model.elevator)
    for k in range(5):
        assert gate.attitude(att(20 * k), 0.0, u, air).ok
    v = gate.attitude(att(100, q=q), 0.0, u, air)
    assert not v.ok and "ATTITUDE q" in v.reason
    assert gate.attitude(att(120), 0.0, u, air).ok
