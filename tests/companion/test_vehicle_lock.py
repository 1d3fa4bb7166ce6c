"""The link talks to one vehicle (issue 11 items 1, 9, 13): a flood of senders does not become
destinations nor slow the loop, another system's heartbeat is not taken for the vehicle, and
a second companion cannot share the port. Real plant-bridge and companion processes; judged on
the plant's truth log."""

import socket
import subprocess
import sys
import threading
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


def heartbeats_before_the_vehicle(mav_type, from_relay_address=False):
    """For 2 s before the vehicle starts, a sysid 7 autopilot's heartbeat (ArduPilot,
    component 1) every 50 ms, from another address (or the vehicle's)."""

    def send(relay):
        mav7 = mavlink_of(7)
        frame = mav7.heartbeat_encode(mav_type, 3, 129, 0, 4).pack(mav7)
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        for _ in range(40):
            if from_relay_address:
                relay.inject(frame)
            else:
                s.sendto(frame, relay.companion)
            time.sleep(0.05)
        s.close()
    return send


def test_another_systems_heartbeat_is_not_the_vehicle(tmp_path):
    """A quadrotor's heartbeat of sysid 7 before the vehicle took the companion (0 frames in
    the flight): the companion locks onto the fixed-wing vehicle, sysid 1, and flies."""
    f = fly(tmp_path, duration_s=4.0, companion_args=["--engage-now"],
            before=heartbeats_before_the_vehicle(2))
    assert f.counters["overrides_accepted"] > 150  # it flew the frames (4 s at 50 Hz)
    assert "locked onto vehicle sysid 1 compid 1" in f.text
    assert f.returncode == 0, f.text


def mavlink_of(sysid):
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    return mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)


def test_target_system_selects_the_vehicle(tmp_path):
    """Another fixed-wing ArduPilot (sysid 7) heard first, even from the vehicle's address:
    ``--target-system 1`` takes only sysid 1."""
    f = fly(tmp_path, duration_s=3.0, companion_args=["--engage-now", "--target-system", "1"],
            before=heartbeats_before_the_vehicle(1, from_relay_address=True))
    assert f.counters["overrides_accepted"] > 100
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



def test_internals_go_to_the_tlog_and_the_monitor_never_to_the_autopilot(tmp_path):
    """Issue 12 item 4: ~26 NAMED_VALUE_FLOAT and 2 DEBUG_FLOAT_ARRAY a frame went to the
    autopilot (which forwards them to every link, a 57600-baud radio among them): now none
    does; the tlog holds them every frame, and ``--monitor`` streams them to a ground tool."""
    from pymavlink import mavutil
    from pymavlink.dialects.v20 import ardupilotmega as mavlink

    monitor = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    monitor.bind(("127.0.0.1", 0))
    monitor.settimeout(0.2)
    port = monitor.getsockname()[1]
    parser, got, done = mavlink.MAVLink(None), [], threading.Event()

    def listen():  # as a ground tool would, while the flight runs
        while not done.is_set():
            try:
                got.extend(parser.parse_buffer(monitor.recv(65535)) or [])
            except TimeoutError:
                pass

    listener = threading.Thread(target=listen, daemon=True)
    listener.start()
    try:
        f = fly(tmp_path, duration_s=3.0, companion_args=[
            "--engage-now", "--monitor", f"udpout:127.0.0.1:{port}"])
    finally:
        done.set()
        listener.join(2)
        monitor.close()
    to_vehicle = {m.get_type() for m in f.relay_messages}
    assert "RC_CHANNELS_OVERRIDE" in to_vehicle
    assert not to_vehicle & {"NAMED_VALUE_FLOAT", "DEBUG_FLOAT_ARRAY"}
    assert sum(m.get_type() == "NAMED_VALUE_FLOAT" and m.name == "lat_phi_r" for m in got) > 100
    log = mavutil.mavlink_connection(str(tmp_path / "c.tlog"), dialect="ardupilotmega")
    names = []
    while (m := log.recv_match(type="NAMED_VALUE_FLOAT")) is not None:
        names.append(m.name)
    assert names.count("lat_phi_r") > 100 and "engaged" in names  # 3 s at 50 Hz


def test_a_link_that_cannot_carry_the_streams_is_refused():
    proc = subprocess.run([sys.executable, "-m", "companion.cli", "--link-baud", "57600"],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and "it does not fit" in proc.stderr
    assert "5,760 B/s each way" in proc.stderr and "Traceback" not in proc.stderr
