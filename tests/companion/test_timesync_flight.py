"""The loop delay's clocks in closed loop: a real ``plant-bridge`` and a real ``companion`` over
loopback UDP in lockstep, through a relay, on a symmetric impaired link (20 +- 5 ms each way,
1 % loss: every datagram one frame late, each way) with 30 ms of actuator delay the companion
is not told. With TIMESYNC answered the link part is the truth log's; with the answers dropped
(a vehicle, or a router, that answers none) the companion falls back to the receipt offset,
which cannot see the downlink's latency and reads it as link delay. Judged on the plant's truth
log and the companion's tlog."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from flight_harness import WINGS_LEVEL, Flight, fly

import companion.controller_config
from mission.fly.tlog import tlog_messages

RATE_HZ = 50.0
DESIGN = Path(companion.controller_config.__file__).parent / "designs" / "c172p.toml"
LINK_FAULTS = (("SIM_LINK_LAT_MS", 20.0), ("SIM_LINK_JIT_MS", 5.0), ("SIM_LINK_LOSS", 0.01),
               ("SIM_ACT_DELAY", 0.03))
DURATION_S = 20.0
EFFECTIVE_ACTUATOR_S = 5 / 120
"""30 ms is 4 whole 1/120 s steps of the plant, and JSBSim's forces follow a surface one step
later: 41.7 ms from the servo command to the aircraft's response."""


def _scenario() -> str:
    steps = "".join(f"[[command]]\nt_s = {t:.1f}\nbank_deg = {b:.1f}\n"
                    for t, b in ((2, 20), (6, -20), (10, 20), (14, -20), (18, 0)))
    faults = "".join(f'[[fault]]\nt_s = 0.0\nname = "{n}"\nvalue = {v}\n'
                     for n, v in LINK_FAULTS)
    return WINGS_LEVEL.format(duration=DURATION_S) + steps + faults


def _file_gains(folder: Path) -> Path:
    """The shipped c172p design flying its file's gains from the start (``delay_prior =
    "file"``): the shipped band prior's cautious gains (and the nominal law) move the aileron
    too little in these 20 s for the actuator part's acceptance (unexplained fraction 0.08-0.10
    against 0.08, confidence 0.02-0.04 against 0.05), and the test is of the clocks."""
    text = DESIGN.read_text()
    assert 'delay_prior = "band"' in text
    path = folder / "c172p_file_gains.toml"
    path.write_text(text.replace('delay_prior = "band"', 'delay_prior = "file"'))
    return path


def _flown(tmp_path, drop_timesync: bool, told_lockstep: bool = True,
           ) -> tuple[dict[str, float], float, Flight]:
    """The companion's last ``dly_*`` values (``told_lockstep``: the companion is told
    ``--lockstep``), the truth's link part (s) and the flight: per override, the
    frame the truth log first shows its PWM in force, less the vehicle's time at its sending.
    That time: each datagram of this link is one frame late (15..25 ms, served at the next
    frame boundary), so the ATTITUDE of frame j leaves the vehicle at frame j + 1, and the
    lockstep vehicle holds there until it hears the answer: the stamp answered plus a frame."""
    def hook(msg):
        return not (drop_timesync and msg.get_type() == "TIMESYNC"), []

    f = fly(tmp_path, duration_s=DURATION_S, scenario=_scenario(), hook=hook,
            companion_args=["--engage-now", *(["--lockstep"] if told_lockstep else []),
                            "--controller", str(_file_gains(tmp_path))])
    assert f.returncode == 0, f.text[-2000:]
    answered, sends, last = -1.0, [], {}
    for _, m in tlog_messages(tmp_path / "c.tlog", None):
        kind = m.get_type()
        if m.get_srcSystem() == 1 and kind == "ATTITUDE":
            answered = max(answered, m.time_boot_ms / 1000.0)
        elif kind == "RC_CHANNELS_OVERRIDE" and 0 < m.chan1_raw < 65535:
            sends.append((answered + 1 / RATE_HZ, (m.chan1_raw, m.chan2_raw, m.chan4_raw)))
        elif kind == "NAMED_VALUE_FLOAT" and m.name.startswith("dly_"):
            last[m.name] = m.value
    t_row = np.array([r["t_s"] for r in f.truth])
    in_force = [(int(r["rc_roll_pwm"]), int(r["rc_pitch_pwm"]), int(r["rc_yaw_pwm"]))
                for r in f.truth]
    links, recent = [], []
    for t_sent, pwm in sends:
        recent = [(t, p) for t, p in recent if t >= t_sent - 0.5]
        distinct = all(any(abs(a - b) > 2 for a, b in zip(p, pwm, strict=True))
                       for _, p in recent)
        recent.append((t_sent, pwm))
        if not distinct:
            continue
        k = int(np.searchsorted(t_row - 1 / RATE_HZ, t_sent - 1e-9))
        for r in range(k, min(k + 25, len(t_row))):
            if in_force[r] == pwm:
                links.append(t_row[r] - 1 / RATE_HZ - t_sent)
                break
    assert len(links) > 100, len(links)
    return last, float(np.mean(links)), f


@pytest.mark.slow
def test_timesync_aligns_the_clocks_and_the_link_part_is_the_truths(tmp_path):
    last, true_link, _ = _flown(tmp_path, drop_timesync=False)
    assert last["dly_ready"] == 1.0 and last["dly_sync"] == 1.0, last
    # the truth: one frame up (20 ms), a few overrides more around the lost datagrams; within
    # 3 ms (the receipts' alignment reads 20 ms more: the next test)
    assert last["dly_link"] == pytest.approx(true_link, abs=0.003), (last, true_link)
    assert last["dly_act"] == pytest.approx(EFFECTIVE_ACTUATOR_S, abs=0.003), last
    assert last["dly_down"] == pytest.approx(1 / RATE_HZ, abs=0.003), last  # its frame


@pytest.mark.slow
def test_without_timesync_answers_the_receipt_offset_is_used(tmp_path):
    last, true_link, _ = _flown(tmp_path, drop_timesync=True)
    assert last["dly_ready"] == 1.0 and last["dly_sync"] == 0.0, last
    assert math.isnan(last["dly_down"]), last  # the receipts cannot see it
    # the downlink's frame, invisible to the receipts, reads as link delay
    assert last["dly_link"] - true_link == pytest.approx(0.020, abs=0.004), (last, true_link)
