"""``mission review`` on a tlog written by MAVProxy (the PyPI package, run as a daemon) connected
to the fake vehicle, which a second ground station switches from MANUAL to FBWA mid-flight; and
a side-by-side comparison of that log with a DataFlash log, checked in headless Chromium."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time

import pytest
from conftest import free_udp_port
from pymavlink import mavutil
from review_helpers import browser_page, mission_main
from test_review_bin import write_bin

from mission.review.logs import read_log
from mission.review.segments import segment_flight

SIM_S, SPEEDUP, MODE_AT_S = 16.0, 2, 8.0


@pytest.fixture(scope="module")
def mavproxy_tlog(tmp_path_factory, mavproxy):
    d = tmp_path_factory.mktemp("review_mavproxy")
    p_mavproxy, p_gcs = free_udp_port(), free_udp_port()
    mp = subprocess.Popen([mavproxy, "--master", f"udpin:127.0.0.1:{p_mavproxy}",
                           "--logfile", str(d / "mavproxy.tlog"), "--daemon", "--non-interactive",
                           "--state-basedir", str(d), "--streamrate", "10"], cwd=d,
                          stdin=subprocess.DEVNULL, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT, text=True)
    gcs = mavutil.mavlink_connection(f"udpin:127.0.0.1:{p_gcs}", source_system=250)
    bridge = None
    try:
        time.sleep(2.0)  # MAVProxy binds its port while it loads its modules
        bridge = subprocess.Popen(
            [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{p_mavproxy}",
             "--out", f"udpout:127.0.0.1:{p_gcs}", "--clock", f"speedup={SPEEDUP}", "--armed",
             "--duration-s", str(SIM_S)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
            text=True)
        assert gcs.wait_heartbeat(timeout=20) is not None, "no heartbeat from plant-bridge"
        deadline = time.monotonic() + SIM_S / SPEEDUP + 10
        switched = False
        while bridge.poll() is None and time.monotonic() < deadline:
            msg = gcs.recv_match(type=["ATTITUDE", "COMMAND_ACK"], blocking=True, timeout=0.5)
            if msg is None:
                continue
            if msg.get_type() == "COMMAND_ACK":
                assert msg.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
            elif not switched and msg.time_boot_ms >= MODE_AT_S * 1000:
                gcs.mav.command_long_send(1, 1, mavutil.mavlink.MAV_CMD_DO_SET_MODE, 0,
                                          mavutil.mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 5,
                                          0, 0, 0, 0, 0)
                switched = True
        assert switched and bridge.wait(timeout=20) == 0
    finally:
        gcs.close()
        if bridge is not None and bridge.poll() is None:
            bridge.kill()
            bridge.wait()
        mp.send_signal(signal.SIGINT)
        try:
            mp.communicate(timeout=15)
        except subprocess.TimeoutExpired:
            mp.kill()
            mp.communicate()
    path = d / "mavproxy.tlog"
    assert path.exists(), "MAVProxy wrote no tlog"
    return path


def test_mavproxy_tlog_is_reviewed_as_a_flight(mavproxy_tlog):
    log = read_log(mavproxy_tlog)
    segs = segment_flight(log)
    assert [s.mode for s in segs] == ["MANUAL", "FBWA"]
    # MAVProxy sees the mode in the next 1 Hz heartbeat after the command (2 Hz in sim time
    # here: a heartbeat per simulated second, speedup 2 does not change the vehicle's clock)
    assert MODE_AT_S <= segs[1].t0 <= MODE_AT_S + 1.5
    assert not any(s.engaged for s in segs) and log.frame_answered is None
    assert log.has("roll") and log.has("airspeed") and log.has("pwm_aileron")
    # MAVProxy started before the vehicle: the whole flight is in its log (one ATTITUDE per
    # simulated second at least: the stream rate it asked for, or ArduPlane's 1 Hz default)
    assert log.frame_t.size >= 0.8 * SIM_S and log.t_end >= SIM_S - 1.5


def test_comparison_of_two_logs_in_chromium(mavproxy_tlog, tmp_path):
    binlog = write_bin(tmp_path / "synthetic.bin")
    out = tmp_path / "cmp"
    assert mission_main(["review", str(mavproxy_tlog), str(binlog), "--out", str(out)]) == 0
    res = json.loads((out / "results.json").read_text())
    assert res["comparison"]["names"] == ["mavproxy.tlog", "synthetic.bin"]
    # the table puts both logs side by side: the FBWA oscillation of the .bin, none in the
    # MAVProxy log; no companion in either, so no engaged aggregates
    tlog_all, bin_all = (lg["summary"]["all"] for lg in res["logs"])
    assert "aileron 1.9 Hz" in bin_all["oscillations"] and tlog_all["oscillations"] == "none"
    assert all(lg["summary"]["engaged"] == {} for lg in res["logs"])
    with browser_page(out / "report.html") as (tab, errors, requests):
        assert errors == [] and [u for u in requests if not u.startswith("file:")] == []
        drawn = tab.evaluate("() => Array.from(document.querySelectorAll('div.plot[data-fig]'))"
                             ".filter(d => d._fullLayout).length")
        body = tab.inner_text("body")
        table = tab.inner_text("#compare + p + div table")
    n_figures = sum(len(lg["figures"]) for lg in res["logs"]) + 1  # + the overlay
    assert drawn == n_figures
    assert "Comparison" in body and "Overlay of all logs" in body
    assert "mavproxy.tlog" in table and "synthetic.bin" in table
