"""The good and the poor link of issue 12, flown in CI: the shipped scenarios
(mission/scenarios/good_link.toml, poor_link.toml: latency, jitter and loss each way, 30 ms of
actuator delay the companion is not told) shortened to 40 s, `mission fly`'s two processes
over loopback UDP in lockstep; and on the poor link, a stream that falls below its rate and an
override the servos do not follow, each handed back. Judged on the plant's truth log."""

import math
import re
from pathlib import Path

import numpy as np
import pytest
from flight_harness import fly, vehicle_mav

from companion.supervisor import SafetyLimits
from mission.fly.results import flight_results
from mission.fly.tlog import read_tlog
from mission.fly.udp import Flight
from mission.scenario import load_scenario

SCENARIOS = Path(__file__).resolve().parents[2] / "mission" / "scenarios"
ENVELOPE_DEG = math.degrees(SafetyLimits().max_bank_rad)
ROUND_TRIP_S = 2 * (0.040 + 0.020) + 0.02
"""The poor link's longest way from a frame to the plant: its ATTITUDE down, our answer up
(latency + jitter each way), and the frame boundary the vehicle serves it at."""


def shortened(name: str, tmp_path: Path, duration_s: float = 40.0) -> Path:
    """The shipped scenario, ``duration_s`` long, the aileron fault at 24 s (the default's
    first +-30 deg steps at 15 and 30 s stay)."""
    text = (SCENARIOS / f"{name}.toml").read_text()
    for old, new in (("duration_s = 240.0", f"duration_s = {duration_s}"),
                     ("fault_t_s = 90.0", "fault_t_s = 24.0"),
                     ("airspeed_step = [45.0, 75.0]", "airspeed_step = [0.0, 1.0]"),
                     ("altitude_step = [165.0, 195.0]", "altitude_step = [1.0, 2.0]"),
                     ('t_s = 90.0\nname = "SIM_AIL_LOSS"', 't_s = 24.0\nname = "SIM_AIL_LOSS"')):
        assert old in text, old
        text = text.replace(old, new)
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    return path


def truth(path: Path) -> dict[str, np.ndarray]:
    data = np.genfromtxt(path, delimiter=",", names=True)
    return {k: data[k] for k in data.dtype.names}


@pytest.mark.slow
@pytest.mark.parametrize("name", ["good_link", "poor_link"])
def test_flies_the_impaired_link_untold_delay(tmp_path, name):
    scn = load_scenario(shortened(name, tmp_path))
    with Flight(scn, "ir_mrac", tmp_path / "flight") as f:
        f.wait(300)
    rec = read_tlog(f.tlog)
    res = flight_results(scn, "ir_mrac", rec)
    log = f.companion_log.read_text()
    assert res["disengagements"] == [], log[-2000:]
    assert res["engaged_fraction"] >= 0.99, res  # frames not sent (a newer one came) count
    assert "asked again" not in log, log[-2000:]  # the link's losses are not rate cuts
    assert "companion: rejected" not in log, log[-2000:]
    t = truth(f.truth_log)
    bank = np.degrees(np.abs(t["roll_rad"]))
    assert bank.max() < min(ENVELOPE_DEG, 36.0)  # 30 deg commanded
    if name == "good_link":  # ~55 ms in all; the poor link's ~115 ms is beyond IR-MRAC's
        assert res["bank_rms_before_deg"] <= 0.5, res  # margin (the delay-aware parts' job)
    # engaged only while in control: at every frame the tlog calls engaged (after the first
    # 0.5 s: the first override is on its way), the plant has our override in force
    engaged_t = rec.t_s[rec.engaged & (rec.t_s >= 0.5)]
    in_force = dict(zip(np.round(t["t_s"], 3), t["rc_roll_pwm"], strict=True))
    assert engaged_t.size >= 0.99 * np.sum(rec.t_s >= 0.5)
    assert all(in_force[round(x, 3)] > 0 for x in engaged_t)


def poor_link_flight(tmp_path, hook):
    """12 s on the poor link (lockstep), wings level then 20 deg at 4 s, through a relay that
    applies ``hook`` to the vehicle's messages from 8 s of its clock on."""
    text = shortened("poor_link", tmp_path, 12.0).read_text().replace(
        "[[command]]\nt_s = 15.0\nbank_deg = 30.0",
        "[[command]]\nt_s = 4.0\nbank_deg = 20.0")
    clock = {"t_ms": 0}

    def relay_hook(msg):
        if msg.get_type() == "ATTITUDE":
            clock["t_ms"] = msg.time_boot_ms
        if clock["t_ms"] < 8000:
            return True, []
        return hook(msg)

    return fly(tmp_path, duration_s=12.0, scenario=text, hook=relay_hook,
               companion_args=["--engage-now", "--lockstep"])


def released_at(f, after_s: float) -> float:
    """Vehicle time from which no override of ours is in force (the truth log)."""
    rows = [r for r in f.truth if r["t_s"] >= after_s]
    held = [r["t_s"] for r in rows if r["rc_roll_pwm"] > 0]
    return max(held, default=after_s)


def one_disengagement(f) -> tuple[float, str]:
    lines = re.findall(r"\[\s*([\d.]+) s\] companion: DISENGAGED: (.*)", f.text)
    lines = [(float(t), why) for t, why in lines if why != "stop requested"]
    assert len(lines) == 1, f.text
    return lines[0]


@pytest.mark.slow
def test_a_stream_that_stays_below_its_rate_is_handed_back_on_the_poor_link(tmp_path):
    """From 8 s the relay passes one VFR_HUD in five (10 Hz): asked again within 0.5 s, not
    back, handed back 0.5 s later with one STATUSTEXT, the overrides released on the plant."""
    count = {"n": 0}

    def cut(msg):
        if msg.get_type() != "VFR_HUD":
            return True, []
        count["n"] += 1
        return count["n"] % 5 == 0, []

    f = poor_link_flight(tmp_path, cut)
    asked = f.event_times("VFR_HUD at")
    t_back, why = one_disengagement(f)
    assert asked and 8.0 < asked[0] <= 8.5, f.text
    assert why.startswith("VFR_HUD at") and "below the design's 50 Hz" in why, why
    assert t_back - asked[0] <= 0.5 + 0.03, f.text
    assert released_at(f, t_back) <= t_back + ROUND_TRIP_S
    assert f.max_bank_deg() < ENVELOPE_DEG
    statustexts = [m for m in f.relay_messages if m.get_type() == "STATUSTEXT"
                   and m.text.startswith("companion: DISENGAGED")]
    assert len(statustexts) == 1


@pytest.mark.slow
def test_an_override_the_servos_do_not_follow_is_handed_back_on_the_poor_link(tmp_path):
    """From 8 s the relay rewrites SERVO_OUTPUT_RAW to full left aileron (a vehicle driving
    its servos otherwise: RC failsafe, another source): handed back within 0.5 s of the last
    report that followed us, plus the link's latency, naming the servos."""
    mav = vehicle_mav()

    def lie(msg):
        if msg.get_type() != "SERVO_OUTPUT_RAW":
            return True, []
        msg.servo1_raw = 1100
        mav.seq = msg.get_seq()  # the vehicle's numbering: no loss to credit
        return False, [msg.pack(mav)]

    f = poor_link_flight(tmp_path, lie)
    t_back, why = one_disengagement(f)
    assert why.startswith("servos not following our overrides"), why
    assert 8.0 < t_back <= 8.0 + 0.5 + 0.1, f.text
    assert released_at(f, t_back) <= t_back + ROUND_TRIP_S
    assert f.max_bank_deg() < ENVELOPE_DEG
