"""A datagram's arrival time from the kernel's receive stamp (SO_TIMESTAMPNS on a UDP socket:
the time the datagram reached the socket, before any reader looked), on ``time.monotonic``'s
clock. Where the OS gives no such stamp, ``enable_arrival_stamps`` says so (False)."""

from __future__ import annotations

import platform
import socket
import struct
import sys
import time

_TIMESPEC = struct.Struct("@ll")
"""The kernel's receive stamp (SO_TIMESTAMPNS: a struct timespec on CLOCK_REALTIME)."""
ANCILLARY_BYTES = socket.CMSG_SPACE(_TIMESPEC.size) if hasattr(socket, "CMSG_SPACE") else 0
"""The room ``recvmsg`` needs for the stamp."""
_LINUX_GENERIC = ("x86_64", "i386", "i686", "aarch64", "armv6l", "armv7l", "riscv64",
                  "ppc64le", "s390x")
SO_TIMESTAMPNS = getattr(socket, "SO_TIMESTAMPNS", 35 if sys.platform == "linux"
                         and platform.machine() in _LINUX_GENERIC else None)
"""Python's socket module does not name it; Linux's asm-generic value (SO_TIMESTAMPNS_OLD,
also SCM_TIMESTAMPNS) on the machines that use those numbers, else None: no stamp."""

def enable_arrival_stamps(sock: socket.socket) -> bool:
    """Ask the kernel to stamp each datagram at its arrival (SO_TIMESTAMPNS); False where the
    OS gives no such stamp."""
    if SO_TIMESTAMPNS is None or not hasattr(sock, "recvmsg"):
        return False
    try:
        sock.setsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS, 1)
        return sock.getsockopt(socket.SOL_SOCKET, SO_TIMESTAMPNS) == 1
    except OSError:
        return False


def arrival_time(ancillary: list[tuple[int, int, bytes]]) -> float | None:
    """A datagram's arrival on ``time.monotonic``'s clock from its SO_TIMESTAMPNS stamp (None
    without one): now less the stamp's age on the real-time clock."""
    for level, kind, data in ancillary:
        if level == socket.SOL_SOCKET and kind == SO_TIMESTAMPNS \
                and len(data) >= _TIMESPEC.size:
            sec, nsec = _TIMESPEC.unpack_from(data)
            age_ns = time.time_ns() - (sec * 1_000_000_000 + nsec)
            return time.monotonic() - age_ns / 1e9
    return None


def read_datagram(sock: socket.socket, stamped: bool
                  ) -> tuple[bytes, tuple, float | None] | None:
    """One datagram waiting on ``sock``: (its bytes, its sender, its arrival stamp if
    ``stamped`` and the kernel gave one), or None if none waits."""
    try:
        if stamped:
            data, ancillary, _, address = sock.recvmsg(65535, ANCILLARY_BYTES)
            return data, address, arrival_time(ancillary)
        data, address = sock.recvfrom(65535)
    except BlockingIOError:
        return None
    return data, address, None
