"""A vehicle restart (issue 11 item 6): plant-bridge stops and a new one starts behind the same
router address, its clock back at 0. The companion says so, asks for its parameters and
streams again, and engages again only on the pilot's act (never by itself)."""

import signal
import subprocess
import sys
import time

from conftest import free_udp_port
from flight_harness import WINGS_LEVEL, Relay
from test_engage import set_mode, statustexts, wait_for


def bridge(relay, scn, truth, duration_s):
    return subprocess.Popen(
        [sys.executable, "-m", "plant_bridge.cli", "--out", f"udpout:127.0.0.1:{relay.port}",
         "--aircraft", "c172p", "--scenario", str(scn), "--truth-log", str(truth),
         "--duration-s", str(duration_s), "--armed", "--mode", "MANUAL", "--clock",
         "realtime", "--wait-for-companion-s", "0"],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def test_a_restart_hands_back_asks_again_and_waits_for_the_pilot(tmp_path):
    port = free_udp_port()
    relay = Relay(port)
    scn = tmp_path / "scn.toml"
    scn.write_text(WINGS_LEVEL.format(duration=10.0))
    companion = subprocess.Popen(
        [sys.executable, "-m", "companion.cli", "--connect", f"udpin:127.0.0.1:{port}",
         "--controller", "c172p", "--schedule", str(scn), "--engage-now"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    procs = [companion]
    try:
        first = bridge(relay, scn, tmp_path / "t1.csv", 4.0)
        procs.append(first)
        wait_for(relay, "ENGAGED")
        first.wait(60)
        n = len(relay.from_companion)
        second = bridge(relay, scn, tmp_path / "t2.csv", 10.0)
        procs.append(second)
        wait_for(relay, "vehicle restarted")
        time.sleep(1.5)
        after = list(relay.from_companion)[n:]
        asked = {m.get_type() for m in after}
        assert {"PARAM_REQUEST_READ", "COMMAND_LONG"} <= asked
        assert any(m.get_type() == "COMMAND_LONG" and m.command == 511 for m in after)
        flying = [m for m in after if m.get_type() == "RC_CHANNELS_OVERRIDE"
                  and 0 < m.chan1_raw < 65535]
        assert flying == []  # not re-engaged by itself, --engage-now notwithstanding
        set_mode(relay, 5)
        time.sleep(1.5)
        set_mode(relay, 0)
        deadline = time.monotonic() + 20
        while sum(t.endswith("companion: ENGAGED") for t in statustexts(relay)) < 2:
            assert time.monotonic() < deadline, statustexts(relay)
            time.sleep(0.05)
    finally:
        companion.send_signal(signal.SIGINT)
        text, _ = companion.communicate(timeout=30)
        for p in procs[1:]:
            if p.poll() is None:
                p.kill()
            p.wait(10)
        relay.close()
    assert "Traceback" not in text
