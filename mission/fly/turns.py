"""The two sides of a pipe flight in one thread, taking turns where they wait.

A lockstep flight is a relay: the vehicle publishes a frame and waits for the answer, the
companion answers and waits for the next frame. With a thread per side every turn is a thread
hand-off (a futex wake, the woken thread scheduled by the OS, the GIL passed, the writer often
descheduled on the spot): on this 2-core machine the hand-offs cost more wall per frame than
either side's own work. Here each side is a greenlet of one thread, and a side's wait on its
pipe end (``mission.pipe.PipeEnd.select``) switches to the other side when that one can go on
(a datagram waits for it, or its own wait has run out), and sleeps only when neither can: a
turn costs a greenlet switch. The loops are the ones that fly over UDP, unchanged: they wait
on the pipe as they would on a socket, and each side still sees its datagrams whole and in
order.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field

from greenlet import getcurrent, greenlet

from ..pipe import PipeEnd


@dataclass
class _Turn:
    """One side: its loop, its pipe end, and until when it waits."""

    run: Callable[[], None]
    end: PipeEnd
    deadline: float = -math.inf
    glet: greenlet | None = field(default=None, repr=False)

    def ready(self, now: float) -> bool:
        return self.end.readable or now >= self.deadline


class Turns:
    """Sides added with ``add``, run in turns by ``run`` (in the calling thread) until each
    loop has returned."""

    def __init__(self) -> None:
        self._sides: list[_Turn] = []
        self._hub: greenlet | None = None

    def add(self, run: Callable[[], None], end: PipeEnd) -> None:
        """A side: ``run`` (its loop; it must not raise) waits on ``end``."""
        self._sides.append(_Turn(run, end))
        end.take_turns = self._wait

    def run(self) -> None:
        """Every side to its end: the next side that can go on runs until it waits."""
        self._hub = getcurrent()
        for side in self._sides:
            side.glet = greenlet(side.run, parent=self._hub)
        last = -1
        while True:
            live = [s for s in self._sides if not s.glet.dead]
            if not live:
                return
            now = time.monotonic()
            n = len(self._sides)
            side = next((s for s in (self._sides[(last + 1 + i) % n] for i in range(n))
                         if not s.glet.dead and s.ready(now)), None)
            if side is None:
                time.sleep(max(0.0, min(s.deadline for s in live) - now))
                continue
            last = self._sides.index(side)
            side.glet.switch()

    def _wait(self, end: PipeEnd, timeout_s: float) -> bool:
        """``end``'s select: back to the hub until ``end`` can be read or ``timeout_s`` has
        passed; False (not waited) when called outside its side's greenlet."""
        current = getcurrent()
        side = next((s for s in self._sides if s.glet is current), None)
        if side is None or side.end is not end:
            return False
        side.deadline = time.monotonic() + timeout_s
        self._hub.switch()
        return True
