"""Garbage collection while a loop flies: frozen after the warm-up, off in the frames, run at
the loop's safe points by CPython's rule, everything back as it was when the last loop ends."""

import gc
import weakref

from companion import frame_gc


class _Cycle:
    def __init__(self) -> None:
        self.me = self


def test_frozen_and_off_while_flying_back_after_the_last_loop():
    before = (gc.isenabled(), gc.get_freeze_count() == 0)
    assert before == (True, True) or frame_gc._flying  # no loop flying: the default
    frame_gc.start()
    try:
        assert not gc.isenabled() and gc.get_freeze_count() > 0
        frame_gc.start()  # a pipe flight's second loop in the same process
        frame_gc.stop()
        assert not gc.isenabled() and gc.get_freeze_count() > 0
    finally:
        frame_gc.stop()
    assert (gc.isenabled(), gc.get_freeze_count() == 0) == before


def test_young_garbage_is_freed_at_the_freeze_old_garbage_after_the_last_loop():
    old = _Cycle()
    gc.collect()  # survives into the oldest generation (referenced)
    old_gone = weakref.ref(old)
    del old
    young = _Cycle()
    young_gone = weakref.ref(young)
    del young
    frame_gc.start()
    try:
        assert young_gone() is None
        frame_gc.safe_point()
        assert old_gone() is not None  # frozen: no collection in the flight walks it
    finally:
        frame_gc.stop()
    gc.collect()
    assert old_gone() is None  # unfrozen: the next collection frees it


def test_the_safe_point_collects_what_the_frames_leave():
    frame_gc.start()
    try:
        frame_gc.safe_point()
        cycles = [_Cycle() for _ in range(gc.get_threshold()[0] + 10)]
        refs = [weakref.ref(c) for c in cycles[:5]]
        del cycles
        assert all(r() is not None for r in refs)  # no automatic collection in the frame
        assert frame_gc.safe_point() == 0
        assert all(r() is None for r in refs)
        assert frame_gc.safe_point() is None  # nothing due
    finally:
        frame_gc.stop()
