"""The loop delay measured in flight (``companion.loop_delay``): the link part from overrides to
the servo reports that show them, an "auto" delay line following the estimate, and a closed-loop
lockstep flight over the in-memory pipe with an actuator delay and a jittered link the
companion is not told, its estimate read back from the tlog."""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

from companion.actuators import ChannelMap
from companion.input_delay import InputDelayLine
from companion.loop_delay import LinkDelayMeter

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "mission"))
from flight_harness import WINGS_LEVEL  # noqa: E402
from test_fly import needs_companion  # noqa: E402

from mission import cli as mission_cli  # noqa: E402
from mission.fly import fly  # noqa: E402
from mission.fly.tlog import tlog_messages  # noqa: E402

CHANNELS = ChannelMap.from_params({})
FRAME_S = 0.02


def _override(aileron_pwm: int) -> list[int]:
    return [aileron_pwm, 1500, 65535, 1500, 65535, 65535, 65535, 65535]


def _servo(aileron_pwm: int) -> list[int]:
    return [aileron_pwm, 1500, 1500, 1500] + [0] * 12


def _fly_meter(uplink_frames: list[int], pwms: list[int], clock_offset_s: float = 100.0,
               downlink_s: float = 0.004) -> LinkDelayMeter:
    """Frames k = 0, 1, ...: the vehicle publishes at t_k (received downlink_s later on a clock
    ``clock_offset_s`` ahead), the companion answers at once with ``pwms[k]``, which is in
    force ``uplink_frames[k]`` frames later and reported at the end of that frame."""
    meter = LinkDelayMeter(1.0 / FRAME_S)
    in_force: dict[int, int] = {}
    current = 1500
    for k, pwm in enumerate(pwms):
        t = k * FRAME_S
        current = in_force.get(k - 1, current)  # what the frame just ended flew
        meter.servo(t, _servo(current))
        meter.received(t, t + clock_offset_s + downlink_s)
        meter.sent(t + clock_offset_s + downlink_s + 0.001, _override(pwm), CHANNELS)
        in_force[k + uplink_frames[k]] = pwm
    return meter


def test_link_part_is_the_time_to_the_frame_a_command_went_into_force():
    n = 200
    pwms = [1500 + 5 * (k % 40) for k in range(n)]  # every override distinct from its window
    # the clock alignment takes out the downlink's 4 ms (the least latency, all of it here):
    # the companion's 1 ms of compute is what remains, making the link look 1 ms shorter
    for frames in (0, 1, 2):
        meter = _fly_meter([frames] * n, pwms)
        assert meter.estimate_s == pytest.approx(max(0.0, frames * FRAME_S - 0.001),
                                                 abs=1e-6), frames
    # half of them a frame late, at random: a late one overtaken by the next never flies, so
    # what flew (and what the meter sees) is between the two
    rng = np.random.default_rng(0)
    meter = _fly_meter([int(rng.random() < 0.5) for _ in range(n)], pwms)
    assert 0.0 <= meter.estimate_s < FRAME_S and len(set(np.round(meter.samples, 4))) == 2


def test_repeated_pwms_are_not_used_and_too_few_samples_give_no_estimate():
    meter = _fly_meter([1] * 100, [1510] * 100)  # the same PWM every frame: ambiguous
    assert meter.estimate_s is None and len(meter.samples) == 1  # only the first is a probe
    meter = _fly_meter([1] * 100, [1500 + (k % 2) for k in range(100)])  # 1 PWM apart
    assert meter.estimate_s is None


def test_an_auto_line_follows_the_estimate_with_the_interval_mean_of_its_history():
    auto, fixed = InputDelayLine("auto", 50.0), InputDelayLine(0.05, 50.0)
    out = [float(auto.push(np.array([float(k)]))[0]) for k in range(30)]
    assert out == [float(k) for k in range(30)]  # the prior, 0: passed through
    auto.set_delay(0.05)  # 2.5 frames: at once the mean of the samples 2 and 3 frames back
    assert float(auto.push(np.array([30.0]))[0]) == pytest.approx(27.5)
    auto.set_delay(0.3)  # 15 frames back, from the history kept
    assert float(auto.push(np.array([31.0]))[0]) == pytest.approx(16.0)
    with pytest.raises(ValueError, match="fixed by the controller file"):
        fixed.set_delay(0.02)
    with pytest.raises(ValueError, match='"auto" or a number of seconds in 0..0.5'):
        auto.set_delay(0.6)


def _scenario(folder: Path) -> Path:
    """30 s of IR-MRAC: +-20 deg bank steps every 8 s, 50 ms actuator delay and a 10 +- 5 ms
    link each way, none told to the companion (input_delay_s "auto", the shipped design)."""
    steps = "".join(f"[[command]]\nt_s = {t:.1f}\nbank_deg = {b:.1f}\n"
                    for t, b in ((2, 20), (10, -20), (18, 20), (26, -20)))
    faults = "".join(f'[[fault]]\nt_s = 0.0\nname = "{n}"\nvalue = {v}\n' for n, v in (
        ("SIM_ACT_DELAY", 0.05), ("SIM_LINK_LAT_MS", 10.0), ("SIM_LINK_JIT_MS", 5.0)))
    path = folder / "delayed.toml"
    metrics = ("[metrics]\nfault_t_s = 30.0\nairspeed_step = [0.0, 30.0]\n"
               "altitude_step = [0.0, 30.0]\n")
    path.write_text(WINGS_LEVEL.format(duration=30.0) + metrics + steps + faults)
    return path


@needs_companion
def test_a_lockstep_flight_measures_the_delay_it_was_not_told(tmp_path):
    results = fly(_scenario(tmp_path), None, tmp_path / "run", echo=False, transport="pipe")
    # flew engaged (the lockstep end on an impaired link may read as a stale stream: not ours)
    assert results["engaged_at_s"] == [0.0] and results["engaged_fraction"] > 0.9, results
    last: dict[str, float] = {}
    texts = []
    for _, m in tlog_messages(tmp_path / "run" / "companion.tlog", (251, 253)):
        if m.get_type() == "NAMED_VALUE_FLOAT" and m.name.startswith("dly_"):
            last[m.name] = m.value
        elif m.get_type() == "STATUSTEXT" and m.get_srcSystem() == 255:
            texts.append(m.text)
    assert last["dly_ready"] == 1.0, last
    # the plant: 50 ms = 6 steps at 120 Hz, and JSBSim's forces follow a surface one step
    # (8.3 ms) later: 58.3 ms from the servo command to the aircraft's response (between the
    # 5 ms grid's points: 57.9 measured with the file's gains, 54.9 with the delay prior's)
    assert last["dly_act"] == pytest.approx(0.0583, abs=0.006), last
    # the uplink's 5..15 ms is served at a frame boundary: 0, 20 or 40 ms after the send (the
    # plant's truth log: 14 ms on average); the clocks aligned by TIMESYNC (9.6 ms measured;
    # by the receipts, which cannot see the downlink's latency, it read 22.5 ms)
    assert last["dly_sync"] == 1.0, last
    assert 0.004 <= last["dly_link"] <= 0.020, last
    assert last["dly_tot"] == pytest.approx(last["dly_link"] + last["dly_act"], abs=1e-6)
    assert last["dly_used"] == pytest.approx(last["dly_act"], abs=1e-6)  # "auto" followed it
    assert 0.0 < last["dly_conf"] <= 1.0 and math.isfinite(last["dly_conf"])
    assert any(t.startswith("companion: loop delay measured") for t in texts), texts
    # mission review reports it: the estimate at the end of the engaged segment, in ms
    assert mission_cli.main(["review", str(tmp_path / "run" / "companion.tlog"),
                             "--out", str(tmp_path / "review")]) == 0
    review = json.loads((tmp_path / "review" / "results.json").read_text())
    shown = [s["frames"]["loop_delay_ms"] for s in review["logs"][0]["segments"]
             if "tot" in s["frames"].get("loop_delay_ms", {})]
    assert shown and shown[-1]["act"] == pytest.approx(1e3 * last["dly_act"], abs=0.01)
