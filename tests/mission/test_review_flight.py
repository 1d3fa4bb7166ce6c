"""``mission review`` on a tlog written by this project's companion flying the fake vehicle
(lockstep, two processes over UDP), with the plant's truth log; the report checked in headless
Chromium as a person would open it; bad inputs leave the previous report intact."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest
from conftest import free_udp_port
from review_helpers import browser_page, mission_main

from mission.review.logs import read_log

FAULT_T = 6.0
SCENARIO = f"""
name = "review-test"
duration_s = 12.0
[aircraft]
name = "c172p"
airspeed_mps = 50.0
altitude_m = 1000.0
[controller]
file = "c172p.toml"
law = "ir_mrac"
longitudinal = true
[metrics]
fault_t_s = {FAULT_T}
airspeed_step = [9.0, 12.0]
altitude_step = [1.0, 2.0]
[[command]]
t_s = 0.0
bank_deg = 0.0
sideslip_deg = 0.0
airspeed_mps = 50.0
altitude_m = 1000.0
[[command]]
t_s = 1.5
bank_deg = 20.0
[[command]]
t_s = 6.5
bank_deg = -20.0
[[command]]
t_s = 9.0
airspeed_mps = 52.0
[[fault]]
t_s = {FAULT_T}
name = "SIM_AIL_LOSS"
value = 0.6
"""


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> dict[str, Path]:
    """One 12 s lockstep flight: companion tlog + plant truth log (the companion told it is
    lockstep, as ``mission fly`` tells it: its delay meter then keeps the vehicle's clock,
    which runs faster than the wall clock here; not told, it measured a link delay of 158 ms
    and the margin gate refused the flight at 6 s)."""
    d = tmp_path_factory.mktemp("review_flight")
    scen = d / "scenario.toml"
    scen.write_text(SCENARIO)
    port = free_udp_port()
    bridge = subprocess.Popen(
        [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{port}",
         "--clock", "lockstep", "--armed", "--wait-for-companion-s", "20", "--duration-s", "12",
         "--scenario", str(scen), "--truth-log", str(d / "truth.csv")],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    comp = subprocess.run(
        [sys.executable, "-m", "companion.cli", "--connect", f"udpin:127.0.0.1:{port}",
         "--controller", "c172p", "--schedule", str(scen), "--tlog", str(d / "flight.tlog"),
         "--duration-s", "11.5", "--engage-now", "--lockstep"], capture_output=True, text=True,
        timeout=120)
    _, bridge_err = bridge.communicate(timeout=60)
    assert comp.returncode == 0, comp.stderr
    assert bridge.returncode == 0, bridge_err
    return {"dir": d, "tlog": d / "flight.tlog", "truth": d / "truth.csv"}


@pytest.fixture(scope="module")
def reviewed(flight) -> dict:
    out = flight["dir"] / "review"
    assert mission_main(["review", str(flight["tlog"]), "--truth", str(flight["truth"]),
                         "--out", str(out)]) == 0
    return {"out": out, "results": json.loads((out / "results.json").read_text())}


def test_segments_and_tracking_of_a_companion_flight(reviewed):
    log = reviewed["results"]["logs"][0]
    segs = log["segments"]
    # engaged from the first frame; the plant's fault splits the flight in two segments
    assert [s["engaged"] for s in segs] == [True, True]
    assert segs[1]["faults"] == {"SIM_AIL_LOSS": 0.6}
    assert abs(segs[1]["t0_s"] - FAULT_T) < 0.05  # the fault lands on the first frame >= 6 s
    assert all(s["reference"]["bank"] == "reference model (lat_phi_r)" for s in segs)
    before, after = (s["tracking"] for s in segs)
    # IR-MRAC on the c172p tracks its reference model within a degree before the fault (0.1
    # deg measured on a 20 s flight); losing 60 % of the aileron makes the error grow
    assert before["bank_rms_deg"] < 1.0
    assert after["bank_rms_deg"] > before["bank_rms_deg"]
    # the airspeed step at 9 s is found in the commands: altitude moved less than 10 m
    assert log["flight"]["airspeed_step"][0][0] == pytest.approx(9.0, abs=0.05)
    assert 0.0 <= log["flight"]["alt_excursion_m"] < 10.0
    assert log["flight"]["bank_rms_before_deg"] == pytest.approx(
        before["bank_rms_deg"], rel=0.5)  # the summary starts 2 s later, same order


def test_loop_frames_adaptation_and_truth(reviewed):
    segs = reviewed["results"]["logs"][0]["segments"]
    frames = [s["frames"] for s in segs]
    assert all(f["rate_hz"] == pytest.approx(50.0, rel=0.01) for f in frames)
    # lockstep: the vehicle waits for every answer, so (almost) no frame goes unanswered
    assert sum(f["dropped_frames"] for f in frames) <= 0.02 * sum(f["frames"] for f in frames)
    assert all(f["loop_us"]["median"] > 0 for f in frames)
    a0, a1 = segs[0]["adaptation"], segs[1]["adaptation"]
    # the weights answer the aileron loss: their norm grows (0.03 -> 1.8 on a 20 s flight)
    assert a1["W_norm_final"] > 2 * a0["W_norm_final"]
    # the estimate follows the filtered uncertainty once there is one to follow
    assert a1["uncertainty_a"]["correlation"] > 0.5
    t0, t1 = segs[0]["truth"], segs[1]["truth"]
    assert t0["true_effectiveness_aileron"] == 1.0
    assert t1["true_effectiveness_aileron"] == pytest.approx(0.4)
    assert t1["faults_in_force"] == {"SIM_AIL_LOSS": 0.6}
    # no sensor fault: AOA_SSA carries the true sideslip (float32 degrees)
    assert t1["sideslip_measured_minus_true_rms_deg"] < 0.01


def test_report_in_headless_chromium(reviewed):
    page = reviewed["out"] / "report.html"
    figures = reviewed["results"]["logs"][0]["figures"]
    with browser_page(page) as (tab, errors, requests):
        # self-contained: nothing fetched from anywhere, nothing failing
        assert errors == [] and [u for u in requests if not u.startswith("file:")] == []
        drawn = tab.evaluate("() => document.querySelectorAll('div.plot[data-fig] .main-svg')"
                             ".length > 0 && Array.from(document.querySelectorAll("
                             "'div.plot[data-fig]')).filter(d => d._fullLayout).length")
        assert len(figures) >= 7 and drawn == len(figures), figures
        body = tab.inner_text("body")
    for needle in ("Segments", "Tracking and coupling", "Surfaces and oscillation",
                   "Loop and frames", "Adaptation", "Against the plant", "Parameters",
                   "Messages"):
        assert needle in body


def _one_error_line(capsys, *needles: str) -> None:
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and all(n in err[0] for n in needles), err
    assert "Traceback" not in err[0]


def _cut_inside_a_frame(data: bytes) -> int:
    """A length near the middle of a tlog that ends inside a frame, never on a record
    boundary (records: 8-byte time stamp + one MAVLink frame)."""
    i = 0
    while True:
        frame = data[i + 8:]
        size = (12 + frame[1] + (13 if frame[2] & 1 else 0)) if frame[0] == 0xFD \
            else 8 + frame[1]
        if i + 8 + size > len(data) // 2:
            return i + 8 + size // 2
        i += 8 + size


def test_bad_logs_exit_2_and_keep_the_previous_report(flight, tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("previous report")
    (out / "results.json").write_text("{}")
    cases = {"empty.tlog": (b"", "empty"),
             "notes.tlog": (b"this is a text file, not a log\n" * 20, "not a telemetry log"),
             "cut.bin": (b"\xa3\x95\x80" + bytes(40), "truncated"),
             "photo.bin": (b"\x89PNG\r\n\x1a\n" + bytes(100), "not a DataFlash log")}
    for name, (content, needle) in cases.items():
        bad = tmp_path / name
        bad.write_bytes(content)
        # a good log first: nothing is written unless every log can be read
        assert mission_main(["review", str(flight["tlog"]), str(bad), "--out", str(out)]) == 2
        _one_error_line(capsys, name, needle)
    assert mission_main(["review", str(tmp_path / "missing.tlog"), "--out", str(out)]) == 2
    _one_error_line(capsys, "missing.tlog")
    assert (out / "report.html").read_text() == "previous report"
    assert (out / "results.json").read_text() == "{}"
    assert sorted(p.name for p in out.iterdir()) == ["report.html", "results.json"]


def test_truncated_log_reviewed_by_default(flight, tmp_path, capsys):
    data = flight["tlog"].read_bytes()
    cut = tmp_path / "crash.tlog"
    cut.write_bytes(data[:_cut_inside_a_frame(data)])
    full, part = read_log(flight["tlog"]), read_log(cut)
    assert any("truncated" in w and "bytes were cut" in w for w in part.warnings)
    # about half the flight survives, on the same clock
    assert 0.3 < part.t_end / full.t_end < 0.7 and part.t_start == full.t_start
    assert mission_main(["review", str(cut), "--out", str(tmp_path / "o")]) == 0
    res = json.loads((tmp_path / "o" / "results.json").read_text())
    assert any("bytes were cut" in w for w in res["logs"][0]["warnings"])
    capsys.readouterr()
    assert mission_main(["review", str(cut), "--refuse-truncated", "--out",
                         str(tmp_path / "p")]) == 2
    _one_error_line(capsys, "mission review:", "crash.tlog", "truncated")
    assert not (tmp_path / "p").exists()


def test_truth_of_the_wrong_columns_is_one_line_exit_2(flight, tmp_path, capsys):
    wrong = tmp_path / "wrong.csv"
    wrong.write_text("t_s,x,y\n0.0,1,2\n0.02,1,2\n")  # a time column, nothing to compare
    assert mission_main(["review", str(flight["tlog"]), "--truth", str(wrong), "--out",
                         str(tmp_path / "o")]) == 2
    _one_error_line(capsys, "mission review:", "wrong.csv", "t_s", "roll_rad")
    assert not (tmp_path / "o").exists()


def test_help_shows_every_default(capsys):
    with pytest.raises(SystemExit):
        mission_main(["review", "--help"])
    text = " ".join(capsys.readouterr().out.split())
    assert "(default: runs/review)" in text and "(default: False)" in text
    assert "default: the scenario named in the results.json" in text
