"""``mission review`` on a PX4 ULog read by pyulog: a log written by the test as the ULog
specification lays it out (attitude quaternion, rates, airspeed, global position, vehicle
status with a mode change, a log text, parameters with system defaults)."""

from __future__ import annotations

import json
import math

import pytest
from review_helpers import ULogWriter, mission_main

from mission.review.logs import read_log
from mission.review.plots import local_track

RATE, T_END, T_MODE = 50.0, 20.0, 8.0
BANK_DEG, NORTH_MPS, LAT0, LON0 = 15.0, 20.0, 47.3977, 8.5456


def write_ulog(path):
    w = ULogWriter()
    w.info("ver_hw", "PX4_SITL")
    w.fmt("vehicle_attitude", "uint64_t timestamp;float[4] q;")
    w.fmt("vehicle_angular_velocity", "uint64_t timestamp;float[3] xyz;")
    w.fmt("airspeed_validated", "uint64_t timestamp;float calibrated_airspeed_m_s;")
    w.fmt("vehicle_global_position", "uint64_t timestamp;double lat;double lon;float alt;")
    w.fmt("vehicle_status", "uint64_t timestamp;uint8_t nav_state;uint8_t arming_state;")
    w.param("FW_AIRSPD_TRIM", 18.0, 15.0)
    w.param("FW_R_TC", 0.4, 0.4)
    for name in w.formats:
        w.subscribe(name)
    half = math.radians(BANK_DEG) / 2
    for k in range(int(T_END * RATE)):
        t = k / RATE
        us = int(t * 1e6) + 1000
        w.write("vehicle_attitude", timestamp=us, q=[math.cos(half), math.sin(half), 0.0, 0.0])
        w.write("vehicle_angular_velocity", timestamp=us, xyz=[0.01, 0.0, 0.0])
        w.write("airspeed_validated", timestamp=us, calibrated_airspeed_m_s=18.0)
        if k % 10 == 0:
            w.write("vehicle_global_position", timestamp=us, alt=500.0 + t,
                    lat=LAT0 + math.degrees(NORTH_MPS * t / 6371008.8), lon=LON0)
            w.write("vehicle_status", timestamp=us, nav_state=0 if t < T_MODE else 3,
                    arming_state=2)
        if k == int(T_MODE * RATE):
            w.text(us, "mission started")
    return w.save(path)


def test_ulog_is_reviewed(tmp_path):
    path = write_ulog(tmp_path / "px4.ulg")
    log = read_log(path)
    assert log.kind == "ulog"
    assert math.degrees(log.get("roll").v[0]) == pytest.approx(BANK_DEG, abs=1e-4)
    assert [m for _, m in log.modes] == ["MANUAL", "AUTO_MISSION"]
    assert log.params["FW_AIRSPD_TRIM"] == 18.0 and log.param_defaults["FW_AIRSPD_TRIM"] == 15.0
    t, north, east = local_track(log)
    assert north[-1] == pytest.approx(NORTH_MPS * (t[-1] - t[0]), rel=1e-4)
    assert abs(east[-1]) < 1e-6
    out = tmp_path / "o"
    assert mission_main(["review", str(path), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())["logs"][0]
    assert [s["mode"] for s in res["segments"]] == ["MANUAL", "AUTO_MISSION"]
    assert res["segments"][1]["t0_s"] == pytest.approx(T_MODE + 0.001, abs=1e-3)
    assert any(e["text"] == "mission started" for e in res["events"])
    assert res["messages"]["vehicle_attitude"] == int(T_END * RATE)
    assert "differs" in (out / "report.html").read_text()


def test_cut_ulog_reviewed_up_to_the_cut(tmp_path):
    data = write_ulog(tmp_path / "full.ulg").read_bytes()
    cut = tmp_path / "cut.ulg"
    cut.write_bytes(data[: len(data) // 2 + 3])
    log = read_log(cut)
    assert 0.3 * T_END < log.t_end < 0.7 * T_END
    assert any(w.startswith("truncated") and "bytes were cut" in w for w in log.warnings)
