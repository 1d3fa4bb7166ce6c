"""The plant's truth over MAVLink, for reviews: faults in force as NAMED_VALUE_FLOAT (at once
when one changes) and SIMSTATE with the true attitude, from a separate plant-bridge process."""

import os
import subprocess
import sys
import time

os.environ.setdefault("MAVLINK20", "1")
from pymavlink import mavutil  # noqa: E402


def test_faults_and_true_state_are_reported(tmp_path, udp_port):
    scenario = tmp_path / "faults.toml"
    scenario.write_text('[[fault]]\nt_s = 2.0\nname = "SIM_AIL_LOSS"\nvalue = 0.6\n')
    client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{udp_port}", source_system=255,
                                        dialect="ardupilotmega")
    bridge = subprocess.Popen(
        [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{udp_port}",
         "--clock", "speedup=4", "--armed", "--duration-s", "4", "--scenario", str(scenario)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    loss: list[tuple[int, float]] = []
    simstate, attitude = [], {}
    try:
        end = time.monotonic() + 30
        while bridge.poll() is None and time.monotonic() < end:
            msg = client.recv_match(blocking=True, timeout=0.2)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "NAMED_VALUE_FLOAT" and msg.name == "AIL_LOSS":
                loss.append((msg.time_boot_ms, msg.value))
            elif kind == "SIMSTATE":
                simstate.append(msg.roll)
            elif kind == "ATTITUDE":
                attitude[msg.time_boot_ms] = msg.roll
    finally:
        bridge.terminate()
        bridge.wait(30)
        client.close()
    assert loss and loss[0][1] == 0.0
    changed = [t for t, v in loss if abs(v - 0.6) < 1e-6]
    assert changed and 2000 <= changed[0] <= 2040  # the frame the fault was set in
    assert simstate  # default SRn_EXTRA1 rate, 1 Hz
    assert max(abs(r) for r in simstate) < 0.2  # true roll of a wings-level aircraft
