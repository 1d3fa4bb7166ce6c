"""Lockstep flights on a loaded machine (issue 12): the fake vehicle starved of the CPU for
longer than ``stale_s`` must not make the companion hand back, and the flight stays the same
flight. Emulated without loading the machine: the plant-bridge process is stopped (SIGSTOP)
for 0.6 s, five times, during a 120 s `mission fly` lockstep flight over UDP (long enough in
wall time for the pauses)."""

import os
import signal
import time

import pytest
from flight_harness import WINGS_LEVEL

from mission.fly.results import flight_results
from mission.fly.tlog import read_tlog
from mission.fly.udp import Flight
from mission.scenario import load_scenario

SCENARIO = WINGS_LEVEL.format(duration=120.0) + """
[metrics]
fault_t_s = 15.0
airspeed_step = [0.0, 1.0]
altitude_step = [1.0, 2.0]
[[command]]
t_s = 5.0
bank_deg = 20.0
"""


def fly(tmp_path, name, pause_s, pauses=5):
    scn_path = tmp_path / "paused.toml"
    scn_path.write_text(SCENARIO)
    scn = load_scenario(scn_path)
    stopped = {"pid": None, "until": 0.0, "next": time.monotonic() + 2.0, "n": 0}
    with Flight(scn, "ir_mrac", tmp_path / name) as f:
        def tick():
            now = time.monotonic()
            if stopped["pid"] is not None and now >= stopped["until"]:
                os.kill(stopped["pid"], signal.SIGCONT)
                stopped["pid"] = None
            elif stopped["pid"] is None and stopped["n"] < pauses and now >= stopped["next"]:
                os.kill(f.bridge.pid, signal.SIGSTOP)
                stopped.update(pid=f.bridge.pid, until=now + pause_s, next=now + pause_s + 1.0,
                               n=stopped["n"] + 1)
        try:
            f.wait(240, tick=tick)
        finally:
            if stopped["pid"] is not None:
                os.kill(stopped["pid"], signal.SIGCONT)
    return flight_results(scn, "ir_mrac", read_tlog(f.tlog)), stopped["n"], f


@pytest.mark.slow
def test_a_starved_vehicle_does_not_make_a_lockstep_flight_hand_back(tmp_path):
    paused, n, f = fly(tmp_path, "paused", 0.6)
    assert n >= 3, "the flight ended before the vehicle was paused"
    assert paused["disengagements"] == [], f.companion_log.read_text()[-2000:]
    assert paused["engaged_fraction"] == 1.0
    calm, _, _ = fly(tmp_path, "calm", 0.0, pauses=0)
    assert paused["bank_rms_before_deg"] == calm["bank_rms_before_deg"]  # the same flight
