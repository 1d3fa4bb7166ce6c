"""Segments from every source of truth: a tlog (pymavlink's encoder, the project's
``TlogWriter``) in which the companion's "DISENGAGED" STATUSTEXT was lost on the link while its
per-frame ``engaged`` flag went to 0, and the telemetry fell to 4 Hz with the aileron on its
stop 55 % of the time (the case a MAVProxy flight showed)."""

from __future__ import annotations

import json

import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink
from review_helpers import TlogScript, mission_main

RATE, N = 50.0, 1500
ENGAGE_K, FLAG_OFF_K = 10, 600  # 0.2 s, 12 s: from there on, 4 Hz and the aileron at a stop
SLOW_EVERY = 12  # ATTITUDE at 50/12 = 4.2 Hz from FLAG_OFF_K
SATURATED = 0.55


def write_log(path) -> None:
    script = TlogScript(path)
    vehicle, comp, send = script.vehicle, script.comp, script.send

    slow = 0
    for k in range(N):
        t_ms = int(round(k / RATE * 1000))
        script.stamp += 0.02
        if k % 50 == 0:
            send(vehicle, mavlink.MAVLink_heartbeat_message(1, 3, 129, 0, 4, 3))
        if k >= FLAG_OFF_K and k % SLOW_EVERY:
            continue
        stop = k >= FLAG_OFF_K and (slow := slow + 1) % 20 < 20 * SATURATED
        send(vehicle, mavlink.MAVLink_attitude_message(t_ms, 0.05, 0.02, 0.0, 0.0, 0.0, 0.0))
        send(vehicle, mavlink.MAVLink_servo_output_raw_message(
            t_ms * 1000, 0, 1900 if stop else 1500, 1500, 1500, 1500, 0, 0, 0, 0))
        if k == ENGAGE_K:
            send(comp, mavlink.MAVLink_statustext_message(5, b"companion: ENGAGED"))
        if k >= ENGAGE_K:  # the companion keeps publishing its flag; the text saying it
            #               disengaged at FLAG_OFF_K never arrived
            send(comp, mavlink.MAVLink_named_value_float_message(
                t_ms, b"engaged", 1.0 if k < FLAG_OFF_K else 0.0))
    script.close()


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    d = tmp_path_factory.mktemp("review_sources")
    write_log(d / "lost.tlog")
    assert mission_main(["review", str(d / "lost.tlog"), "--out", str(d / "out")]) == 0
    return json.loads((d / "out" / "results.json").read_text())["logs"][0]


def test_segments_follow_the_per_frame_flag_and_say_where_the_text_disagrees(result):
    segs = result["segments"]
    engaged = [s for s in segs if s["engaged"]]
    assert [(s["t0_s"], s["t1_s"]) for s in engaged] == [(ENGAGE_K / RATE, FLAG_OFF_K / RATE)]
    assert result["flight"]["engaged_s"] == pytest.approx((FLAG_OFF_K - ENGAGE_K) / RATE)
    (d,) = result["disagreements"]
    assert d["t0_s"] == FLAG_OFF_K / RATE and d["t1_s"] >= (N - SLOW_EVERY) / RATE
    assert "STATUSTEXT says engaged" in d["text"]
    assert any("STATUSTEXT says engaged" in w for w in result["warnings"])


def test_slow_and_saturated_segment_is_flagged(result):
    slow = [w for w in result["warnings"] if "telemetry at 4.2 Hz" in w]
    sat = [w for w in result["warnings"] if "aileron saturated" in w]
    assert len(slow) == 1 and len(sat) == 1 and slow[0].split(":")[0] == sat[0].split(":")[0]
    pct = float(sat[0].split("aileron saturated ")[1].split("%")[0])
    assert 50 <= pct <= 60  # 11 of every 20 frames, over the segment's 74 frames
    # the fast part of the flight raises nothing
    assert len(result["warnings"]) == 3
