"""The kernel's arrival stamp of a datagram (SO_TIMESTAMPNS on the ``udpin`` socket): a
datagram that waited before it was read carries its arrival, not its read; and the tlog's
disk writes held to the loop's safe points (none while a frame is read)."""

import os
import socket
import sys
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.link import Link  # noqa: E402
from companion.tlog import BUFFER_BYTES, TlogWriter  # noqa: E402

WAIT_S = 0.05


def _heartbeat() -> bytes:
    mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
    return mav.heartbeat_encode(mavlink.MAV_TYPE_FIXED_WING,
                                mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4).pack(mav)


@pytest.mark.skipif(sys.platform != "linux", reason="SO_TIMESTAMPNS: Linux")
def test_a_datagram_read_late_carries_its_arrival(udp_port):
    link = Link(f"udpin:127.0.0.1:{udp_port}")
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        assert link.arrival_stamps
        before = time.monotonic()
        sender.sendto(_heartbeat(), ("127.0.0.1", udp_port))
        sent = time.monotonic()
        time.sleep(WAIT_S)  # the companion busy elsewhere: the datagram waits in the socket
        (msg,) = link.poll(1.0)
        assert before - 1e-3 <= msg.t_arrival <= sent + 1e-3
        assert msg.t_rx - msg.t_arrival >= WAIT_S - 1e-3  # the wait is seen
    finally:
        sender.close()
        link.close()


def test_no_stamp_off_a_udpin_socket(udp_port):
    link = Link(f"udpout:127.0.0.1:{udp_port}")
    try:
        assert not link.arrival_stamps
    finally:
        link.close()


def test_the_tlog_is_written_only_at_its_flush_points(tmp_path):
    log = TlogWriter(tmp_path / "c.tlog", flush_s=0.0)
    frame = _heartbeat()
    n = 2 * BUFFER_BYTES // (len(frame) + 8)
    for _ in range(n):  # more than a block: a buffered file would have written some
        log.write(frame)
    log.write_frames([frame, frame])
    assert (tmp_path / "c.tlog").stat().st_size == 0
    log.flush_if_due()
    assert (tmp_path / "c.tlog").stat().st_size == (n + 2) * (len(frame) + 8)
    log.close()


def test_a_flying_loop_s_reads_leave_the_tlog_file_alone(tmp_path, udp_port):
    tlog = tmp_path / "c.tlog"
    link = Link(f"udpin:127.0.0.1:{udp_port}", tlog_path=tlog)
    link.tlog._flush_s = 0.0  # due at every flush point
    sender = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        link.log_at_safe_points = True
        sender.sendto(_heartbeat(), ("127.0.0.1", udp_port))
        assert len(link.poll(1.0)) == 1
        assert tlog.stat().st_size == 0
        link.flush_log_if_due()
        assert tlog.stat().st_size == len(_heartbeat()) + 8
        link.log_at_safe_points = False
        sender.sendto(_heartbeat(), ("127.0.0.1", udp_port))
        assert len(link.poll(1.0)) == 1
        assert tlog.stat().st_size == 2 * (len(_heartbeat()) + 8)  # poll writes it itself
    finally:
        sender.close()
        link.close()
