"""``mission review`` on a tlog whose every number is known: written frame by frame with
pymavlink's encoder and the project's ``TlogWriter`` (``TlogScript``) as a vehicle (1/1) and a
companion (255/191) would exchange them, including what no flight here produces yet: Lambda_hat
(``lat_lam_a``), frames left without an override and a hole in the ATTITUDE stream."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from review_helpers import TlogScript, mission_main

RATE, N = 50.0, 500
ENGAGE_K, FAULT_K, DISENGAGE_K = 10, 250, 480
GAP = (300, 301, 302)  # ATTITUDE frames never sent
UNANSWERED = (100, 150, 200, 260, 350)  # engaged frames the companion did not answer
ERR_DEG = 0.5  # bank error amplitude: a 0.7 Hz sine, RMS 0.5/sqrt(2)
W_COLS = (0.3, 0.4)  # ||W|| = 0.5 once adapted
SSA_BIAS_DEG = 0.2
LOOP_US = 1500.0


def lam_a(t: float) -> float:
    t_f = FAULT_K / RATE
    return 1.0 if t < t_f else 0.4 + 0.6 * math.exp(-(t - t_f) / 0.5)


def write_log(path, truth_path) -> None:
    script = TlogScript(path)
    vehicle, comp, send = script.vehicle, script.comp, script.send

    rows = ["t_s,beta_rad,SIM_AIL_LOSS,SIM_RUD_LOSS"]
    for k in range(N):
        t = k / RATE
        t_ms = int(round(t * 1000))
        engaged = ENGAGE_K <= k < DISENGAGE_K
        if k % 50 == 0:
            send(vehicle, mavlink.MAVLink_heartbeat_message(1, 3, 129, 0, 4, 3))
        phi_r = math.radians(20.0) * (1 - math.exp(-t / 1.0))
        roll = phi_r + math.radians(ERR_DEG) * math.sin(2 * math.pi * 0.7 * t)
        beta = 0.01 * math.sin(0.5 * t)
        rows.append(f"{t},{beta},{0.6 if k >= FAULT_K else 0.0},0.0")
        if k in GAP:
            script.stamp += 0.02
            continue
        send(vehicle, mavlink.MAVLink_servo_output_raw_message(
            t_ms * 1000, 0, 1500 + int(100 * math.sin(t)), 1450, 1600, 1500, 0, 0, 0, 0), 0.005)
        send(vehicle, mavlink.MAVLink_attitude_message(t_ms, roll, 0.02, 0.0, 0.0, 0.0, 0.0))
        send(vehicle, mavlink.MAVLink_aoa_ssa_message(t_ms * 1000, 3.0,
                                                      math.degrees(beta) + SSA_BIAS_DEG))
        send(vehicle, mavlink.MAVLink_vfr_hud_message(50.0, 50.0, 0, 60, 1000.0, 0.0))
        if k == FAULT_K:
            send(vehicle, mavlink.MAVLink_statustext_message(6, b"SIM fault SIM_AIL_LOSS=0.6"))
        if k == ENGAGE_K:
            send(comp, mavlink.MAVLink_statustext_message(5, b"companion: ENGAGED"))
        if k == DISENGAGE_K:
            send(comp, mavlink.MAVLink_statustext_message(5, b"companion: DISENGAGED: envelope"))
        if not engaged:
            continue
        if k not in UNANSWERED:
            send(comp, mavlink.MAVLink_rc_channels_override_message(
                1, 1, 1520, 65535, 65535, 1500, 65535, 65535, 65535, 65535), 0.001)
        for name, v in (("lat_phi_r", phi_r), ("lat_lam_a", lam_a(t)), ("lat_lam_r", 1.0),
                        ("loop_us", LOOP_US), ("engaged", 1.0)):
            send(comp, mavlink.MAVLink_named_value_float_message(t_ms, name.encode(), v))
        for j, w in enumerate(W_COLS):
            scale = min(1.0, max(0.0, (k - ENGAGE_K) / 100))
            send(comp, mavlink.MAVLink_debug_float_array_message(
                t_ms * 1000, b"lat_W", j, [w * scale] + [0.0] * 57))
        script.stamp += 0.01
    script.close()
    truth_path.write_text("\n".join(rows) + "\n")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    d = tmp_path_factory.mktemp("review_synthetic")
    write_log(d / "known.tlog", d / "truth.csv")
    assert mission_main(["review", str(d / "known.tlog"), "--truth", str(d / "truth.csv"),
                         "--out", str(d / "out")]) == 0
    return json.loads((d / "out" / "results.json").read_text())["logs"][0]


def test_segments_frames_and_latency(result):
    segs = result["segments"]
    assert [(s["engaged"], s["start"]) for s in segs] == [
        (False, "log start"), (True, "engaged"), (True, "SIM_AIL_LOSS=0.6"),
        (False, "disengaged")]
    assert [s["t0_s"] for s in segs[1:]] == [ENGAGE_K / RATE, FAULT_K / RATE,
                                             DISENGAGE_K / RATE]
    frames = [s["frames"] for s in segs]
    assert sum(f.get("dropped_frames", 0) for f in frames) == len(UNANSWERED)
    assert frames[2]["gaps"] == 1 and frames[2]["missing_frames"] == len(GAP)
    assert frames[2]["longest_gap_s"] == pytest.approx((len(GAP) + 1) / RATE)
    assert frames[1]["loop_us"]["median"] == LOOP_US
    assert "loop_us" not in frames[0] and "dropped_frames" not in frames[3]


def test_tracking_adaptation_effectiveness_and_truth(result):
    _, before, after, _ = result["segments"]
    rms = ERR_DEG / math.sqrt(2)
    # a 0.7 Hz sine over 4.8 s: whole periods to within 2 %
    assert before["tracking"]["bank_rms_deg"] == pytest.approx(rms, rel=0.03)
    assert after["tracking"]["bank_rms_deg"] == pytest.approx(rms, rel=0.03)
    assert before["reference"]["bank"] == "reference model (lat_phi_r)"
    assert after["adaptation"]["W_norm_final"] == pytest.approx(np.hypot(*W_COLS), rel=1e-6)
    # Lambda_hat shown as effectiveness: 100 % before, 40 % at the end of the faulty segment
    assert before["adaptation"]["effectiveness_text"] == ["aileron at 100%", "rudder at 100%"]
    assert after["adaptation"]["effectiveness_text"][0] == "aileron at 40%"
    assert after["truth"]["true_effectiveness_aileron"] == pytest.approx(0.4)
    # the estimate's last fifth averages within 0.01 of 0.4 (exp(-3.8/0.5) * 0.6 < 1e-3)
    assert abs(after["truth"]["effectiveness_error_aileron"]) < 0.01
    assert after["truth"]["sideslip_measured_minus_true_rms_deg"] == pytest.approx(
        SSA_BIAS_DEG, abs=0.01)  # the AOA_SSA bias, float32 rounding aside
