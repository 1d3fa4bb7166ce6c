"""The companion's link against a separate pymavlink process over loopback UDP: heartbeat,
parameters, overrides, the tlog (readable by pymavlink's mavlogdump.py), bad strings."""

import os
import subprocess
import sys
import textwrap
import time

import pytest

from companion.link import Link, LinkError, load_signing_key, parse_connection
from companion.param_read import read_params

PEER = textwrap.dedent("""
    import os, sys, time
    os.environ['MAVLINK20'] = '1'
    from pymavlink import mavutil
    port = int(sys.argv[1])
    m = mavutil.mavlink_connection(f'udpout:127.0.0.1:{port}', source_system=1,
                                   source_component=1, dialect='ardupilotmega')
    t_end = time.monotonic() + 6.0
    last_hb = 0.0
    overrides = 0
    while time.monotonic() < t_end:
        if time.monotonic() - last_hb > 0.2:
            last_hb = time.monotonic()
            m.mav.heartbeat_send(1, 3, 0, 0, 0)   # fixed wing, ArduPilot
            m.write(b'\\x00garbage\\xfd\\x01')    # a garbage datagram among the frames
        msg = m.recv_match(blocking=True, timeout=0.05)
        if msg is None:
            continue
        if msg.get_type() == 'PARAM_REQUEST_READ':
            name = msg.param_id
            value = {'SYSID_MYGCS': 255.0, 'RC_OVERRIDE_TIME': 3.0}.get(name)
            if value is not None:
                m.mav.param_value_send(name.encode(), value, 9, 2, 0)
        elif msg.get_type() == 'RC_CHANNELS_OVERRIDE':
            overrides += 1
            if overrides == 3:
                m.mav.statustext_send(6, f'got {msg.chan1_raw}'.encode())
""")


def test_link_talks_to_a_separate_process(tmp_path, udp_port):
    tlog = tmp_path / "flight.tlog"
    link = Link(f"udpin:127.0.0.1:{udp_port}", tlog_path=tlog)
    peer = subprocess.Popen([sys.executable, "-c", PEER, str(udp_port)])
    try:
        link.wait_vehicle(5.0)
        assert (link.target_system, link.target_component) == (1, 1)
        params = read_params(link, ["SYSID_MYGCS", "RC_OVERRIDE_TIME", "NO_SUCH_PARAM"], 1.5)
        assert params == {"SYSID_MYGCS": 255.0, "RC_OVERRIDE_TIME": 3.0}
        got = None
        t_end = time.monotonic() + 3.0
        while got is None and time.monotonic() < t_end:
            link.heartbeat_if_due()
            link.rc_override([1600, 1500, 1000, 1500])
            for msg in link.poll(0.02):
                if msg.get_type() == "STATUSTEXT":
                    got = msg.text
        assert got == "got 1600"
        assert link.bad_frames > 0  # the peer's garbage was counted, not fatal
    finally:
        link.close()
        peer.wait(10)
    dump = subprocess.run(
        [sys.executable, os.path.join(os.path.dirname(sys.executable), "mavlogdump.py"),
         "--types", "HEARTBEAT,RC_CHANNELS_OVERRIDE,PARAM_VALUE", str(tlog)],
        capture_output=True, text=True, timeout=60)
    assert dump.returncode == 0, dump.stderr
    assert "RC_CHANNELS_OVERRIDE" in dump.stdout and "PARAM_VALUE" in dump.stdout
    assert "MAV_TYPE_ONBOARD_CONTROLLER" in dump.stdout or "type : 18" in dump.stdout


@pytest.mark.parametrize("bad", ["udp:localhost", "udpin:0.0.0.0:99999", "http://x:1",
                                 "serial", "tcp::14550"])
def test_bad_connection_strings_are_explained(bad):
    with pytest.raises(LinkError, match="connection string|bad port"):
        parse_connection(bad)


def test_good_connection_strings():
    assert parse_connection("udpin:0.0.0.0:14550") == ("udpin:0.0.0.0:14550", None)
    assert parse_connection("/dev/ttyACM0,115200") == ("/dev/ttyACM0", 115200)
    assert parse_connection("tcp:127.0.0.1:5760")[0] == "tcp:127.0.0.1:5760"


def test_signing_key_from_passphrase_or_raw(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(bytes(range(32)))
    assert load_signing_key(raw) == bytes(range(32))
    text = tmp_path / "pass.key"
    text.write_text("correct horse\n")
    import hashlib

    assert load_signing_key(text) == hashlib.sha256(b"correct horse").digest()
    empty = tmp_path / "empty.key"
    empty.write_text("")
    with pytest.raises(LinkError, match="empty"):
        load_signing_key(empty)
