"""An impaired downlink sends what is due at one frame boundary as one datagram (a reader gets
frames the jitter bunched in one read, whatever its wall timing), split at BURST_BYTES; over
real UDP on 127.0.0.1."""

from __future__ import annotations

import os
import socket

os.environ["MAVLINK20"] = "1"
from conftest import free_udp_port  # noqa: E402
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from plant_bridge.link_counters import Counters  # noqa: E402
from plant_bridge.link_impairment import ImpairedDirection, Impairment  # noqa: E402
from plant_bridge.mavlink_wire import BURST_BYTES, open_link  # noqa: E402


def impaired_link(port: int):
    link = open_link(f"udpout:127.0.0.1:{port}", 0, 1, Counters())
    link.downlink = ImpairedDirection(Impairment(latency_s=0.04), "0/0/down")
    return link


def datagrams(sock: socket.socket) -> list[bytes]:
    out = []
    sock.settimeout(0.2)
    try:
        while True:
            out.append(sock.recv(65535))
    except TimeoutError:
        return out


def attitudes(link, frames: int) -> None:
    """``frames`` frames' ATTITUDE, 20 ms apart, into the impaired downlink."""
    for k in range(frames):
        link.clock_s = k * 0.02
        link.send(mavlink.MAVLink_attitude_message(k * 20, 0.1, 0.2, 0.3, 0.4, 0.5, 0.6))


def test_what_is_due_at_once_leaves_as_one_datagram():
    port = free_udp_port()
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    sock.bind(("127.0.0.1", port))
    link = impaired_link(port)
    try:
        attitudes(link, 3)  # due at 0.04, 0.06, 0.08
        assert link.flush(0.039) == [] and datagrams(sock) == []
        assert link.flush(0.07) == [mavlink.MAVLINK_MSG_ID_ATTITUDE] * 2
        got = datagrams(sock)
        assert len(got) == 1
        parser = mavlink.MAVLink(None)
        assert [m.time_boot_ms for m in parser.parse_buffer(got[0])] == [0, 20]
        attitudes(link, 1000)
        link.flush(100.0)
        got = datagrams(sock)
        assert len(got) > 1 and all(len(d) <= BURST_BYTES for d in got)
        assert sum(len(parser.parse_buffer(d)) for d in got) == 1001
    finally:
        link.close()
        sock.close()
