"""The link talks to one vehicle (issue 11 items 1, 9, 13): a flood of senders does not become
destinations nor slow the loop, another system's heartbeat is not taken for the vehicle, and
a second companion cannot share the port. Real plant-bridge and companion processes; judged on
the plant's truth log."""

import socket
import subprocess
import sys
import time

from flight_harness import fly

from companion.link import Link


def test_a_flood_of_senders_gets_nothing_and_the_bank_stays_level(tmp_path):
    attackers = []

    def flood(relay, companion):
        # once the companion flies, 300 one-byte datagrams from 300 source ports
        deadline = time.monotonic() + 60
        while "ENGAGED" not in "".join(_peek(relay)) and time.monotonic() < deadline:
            time.sleep(0.05)
        for _ in range(300):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            s.setblocking(False)
            s.sendto(b"\0", relay.companion)
            attackers.append(s)

    f = fly(tmp_path, duration_s=8.0, during=flood, clock="realtime",
            companion_args=["--engage-now"])
    received = 0
    for s in attackers:
        try:
            while s.recv(65535):
                received += 1
        except BlockingIOError:
            pass
        s.close()
    assert received == 0  # none of the companion's stream went to a third party
    assert f.returncode == 0, f.text
    assert "DISENGAGED" not in f.text.replace("DISENGAGED: stop requested", "")
    assert f.max_bank_deg() < 5.0  # wings level, commanded 0 deg


def _peek(relay):
    """STATUSTEXT the companion has sent so far (through the relay)."""
    return [m.text for m in list(relay.from_companion) if m.get_type() == "STATUSTEXT"]


def test_another_systems_heartbeat_is_not_the_vehicle(tmp_path):
    """A fixed-wing ArduPilot heartbeat of sysid 7 from another address before the vehicle,
    and a ground station's from the vehicle's address: the companion locks onto sysid 1."""

    def intruders(relay, companion):
        mav7 = mavlink_of(7)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for _ in range(20):
            s.sendto(mav7.heartbeat_encode(1, 3, 129, 0, 4).pack(mav7), relay.companion)
            gcs = mavlink_of(9)
            relay.inject(gcs.heartbeat_encode(6, 8, 0, 0, 4).pack(gcs))
            time.sleep(0.05)
        s.close()

    f = fly(tmp_path, duration_s=4.0, during=intruders, companion_args=["--engage-now"])
    assert "locked onto vehicle sysid 1 compid 1" in f.text
    assert f.returncode == 0, f.text
    assert f.counters["overrides_accepted"] > 150  # it flew the frames (4 s at 50 Hz)


def mavlink_of(sysid):
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    return mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)


def test_target_system_selects_the_vehicle(tmp_path):
    def other_vehicle(relay, companion):
        mav7 = mavlink_of(7)
        for _ in range(30):
            relay.inject(mav7.heartbeat_encode(1, 3, 129, 0, 4).pack(mav7))
            time.sleep(0.03)

    f = fly(tmp_path, duration_s=3.0, during=other_vehicle,
            companion_args=["--engage-now", "--target-system", "1"])
    assert "locked onto vehicle sysid 1" in f.text and f.returncode == 0, f.text


def test_a_second_companion_on_the_same_port_is_refused(udp_port):
    first = Link(f"udpin:127.0.0.1:{udp_port}")
    try:
        proc = subprocess.run([sys.executable, "-m", "companion.cli", "--connect",
                               f"udpin:127.0.0.1:{udp_port}", "--connect-timeout-s", "2"],
                              capture_output=True, text=True, timeout=60)
    finally:
        first.close()
    assert proc.returncode == 2
    assert "cannot listen on" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1

