"""Garbage collection kept out of the frames. Python's collector runs whenever allocations
pass a threshold, in the middle of whatever is computing, and a full collection walks every
object of the process (pymavlink's dialect alone is some 10^5): pauses of milliseconds in the
frame. So, while a loop flies (``flying()``):

- what exists after the warm-up (modules, the controller, the link) is frozen (``gc.freeze``,
  after a collection of the young generations only: a full one takes 50-160 ms here, which
  would delay the first frame): no later collection walks it;
- the automatic collector is off; the loop calls ``safe_point()`` after each frame's override
  is sent, which collects by CPython's own rule (the oldest generation whose count passed its
  threshold), on the objects made since the freeze only.

Process-wide (the collector is one per process; a pipe flight's two sides share it): the first
loop to start freezes and disables, the last to end unfreezes (what was frozen can be freed
again, old garbage frozen with it included: a campaign worker flies flight after flight) and
enables the collector again.
"""

from __future__ import annotations

import gc
import threading

_lock = threading.Lock()
_flying = 0


def start() -> None:
    """A loop starts flying (its warm-up done): the first one freezes and disables."""
    global _flying
    with _lock:
        if _flying == 0:
            gc.collect(1)
            gc.freeze()
            gc.disable()
        _flying += 1


def stop() -> None:
    """A loop that started has ended: the last one unfreezes and enables."""
    global _flying
    with _lock:
        _flying -= 1
        if _flying == 0:
            gc.unfreeze()
            gc.enable()


def safe_point() -> int | None:
    """Collect the oldest generation whose count passed its threshold, if any (the rule the
    automatic collector follows); returns the generation collected, or None."""
    counts, thresholds = gc.get_count(), gc.get_threshold()
    for generation in (2, 1, 0):
        if counts[generation] > thresholds[generation]:
            gc.collect(generation)
            return generation
    return None
