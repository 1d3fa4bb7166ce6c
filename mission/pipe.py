"""An in-memory MAVLink byte pipe: both ends of one link inside one process.

``pipe_pair()`` gives two pymavlink connections (``mavutil.mavfile`` subclasses) joined back to
back: the bytes one end's codec writes arrive, as the same datagram, at the other end's
``recv``. The companion's ``Link`` and the vehicle's ``AutopilotFace`` take such an end instead of
a connection string and treat it as they treat UDP: one write is one datagram, parsed on its
own. Everything above the bytes (encoding, signing, CRC, parsing, the tlog) is the same code as
over a socket, so a lockstep flight over the pipe flies the same frames as over UDP
(``tests/mission/test_pipe_flight.py`` compares them), without a socket, a second process or
the kernel in between.

Thread-safe, one reader and one writer per direction: a direction is a deque (whose append and
popleft are atomic), written and read without a lock; a reader waiting in ``select`` registers
under the direction's condition and re-checks the deque before it waits, and a writer notifies
(taking the condition) only when a reader is registered, so no datagram is missed and a write
costs an append when nobody waits. The waiting thread gives up the GIL, as a blocked
``select.select`` would.

An end may instead wait by taking turns (``take_turns``): both sides in one thread, its
``select`` hands the thread to the other side until a datagram is there or the timeout passed
(``mission.fly.turns``), and no thread is woken.
"""

from __future__ import annotations

import os
import threading
from collections import deque
from collections.abc import Callable

os.environ.setdefault("MAVLINK20", "1")

from pymavlink import mavutil  # noqa: E402  (MAVLINK20 must be set first)

MAX_QUEUED = 100_000
"""Datagrams one direction holds before writes fail, as a full socket buffer would (a reader
that stopped reading must not make the writer eat the memory)."""


class _Direction:
    """The datagrams in flight one way."""

    def __init__(self) -> None:
        self.queue: deque[bytes] = deque()
        self.ready = threading.Condition(threading.Lock())
        self.waiting = 0  # readers registered in select
        self.closed = False  # its reader (the end it goes to) has closed


class PipeEnd(mavutil.mavfile):
    """One end of the pipe: a pymavlink connection whose transport is memory."""

    datagrams = True
    """One write is one datagram (the link layers parse each on its own, as on UDP)."""

    def __init__(self, name: str, inbox: _Direction, outbox: _Direction) -> None:
        mavutil.mavfile.__init__(self, None, f"pipe:{name}", input=False)
        self._inbox = inbox
        self._outbox = outbox
        self._closed = False
        self.dropped = 0
        self.take_turns: Callable[[PipeEnd, float], bool] | None = None
        """Set by ``mission.fly.turns``: wait by running the other side; False when called
        from outside the side's turns (then this end waits on its condition)."""

    def recv(self, n: int | None = None) -> bytes:
        """The next datagram, or b"" when none is waiting."""
        try:
            return self._inbox.queue.popleft()
        except IndexError:
            return b""

    def write(self, buf: bytes | bytearray) -> None:
        """Queue one datagram for the other end. Once the other end is closed the datagram is
        lost, as one sent over UDP to a closed port (counted in ``dropped``); OSError if this
        end is closed or the other end has stopped reading (``MAX_QUEUED`` waiting)."""
        box = self._outbox
        if self._closed:
            raise BrokenPipeError(f"{self.address}: this end is closed")
        if box.closed:
            self.dropped += 1
            return
        if len(box.queue) >= MAX_QUEUED:
            raise BlockingIOError(f"{self.address}: {MAX_QUEUED} datagrams not read")
        box.queue.append(bytes(buf))
        if box.waiting:
            with box.ready:
                box.ready.notify_all()

    def select(self, timeout: float) -> bool:
        """Wait up to ``timeout`` seconds for a datagram; True if one is waiting."""
        box = self._inbox
        if box.queue or box.closed or timeout <= 0:
            return bool(box.queue)
        if self.take_turns is not None and self.take_turns(self, timeout):
            return bool(box.queue)
        with box.ready:
            box.waiting += 1
            try:
                if not box.queue and not box.closed:
                    box.ready.wait(timeout)
            finally:
                box.waiting -= 1
        return bool(box.queue)

    def pending(self) -> int:
        """Datagrams waiting to be read at this end."""
        return len(self._inbox.queue)

    @property
    def readable(self) -> bool:
        """A datagram is waiting, or the end is closed (a read returns at once)."""
        return bool(self._inbox.queue) or self._inbox.closed

    def close(self) -> None:
        """Close this end: what the other end writes from now on is lost; it still reads what
        was sent before."""
        self._closed = True
        with self._inbox.ready:
            self._inbox.closed = True
            self._inbox.queue.clear()
            self._inbox.ready.notify_all()


def pipe_pair(name: str = "mavlink") -> tuple[PipeEnd, PipeEnd]:
    """Two connected ends (``name:a``, ``name:b``)."""
    a_to_b, b_to_a = _Direction(), _Direction()
    return PipeEnd(f"{name}:a", b_to_a, a_to_b), PipeEnd(f"{name}:b", a_to_b, b_to_a)
