"""Two loops in one thread over the pipe (``mission.fly.turns``): each side's wait hands the
thread to the other, so every datagram arrives, in order, without a wait running out; a wait
with nothing to come runs out as a blocking one would; a side that ends leaves the other its
thread."""

from __future__ import annotations

import threading
import time

from mission.fly.turns import Turns
from mission.pipe import pipe_pair

ROUND_TRIPS = 2000
WAIT_S = 10.0
"""Each select's timeout: one wait that ran out instead of being handed the turn costs this."""


def test_a_relay_in_one_thread_delivers_every_datagram_without_a_timeout():
    vehicle, companion = pipe_pair("turns")
    got: list[bytes] = []
    threads: set[int] = set()

    def vehicle_loop() -> None:
        threads.add(threading.get_ident())
        for i in range(ROUND_TRIPS):
            for k in range(3):  # a frame is a few datagrams
                vehicle.write(f"{i}:{k}".encode())
            for _ in range(3):
                assert vehicle.select(WAIT_S)
                got.append(vehicle.recv())

    def companion_loop() -> None:
        threads.add(threading.get_ident())
        for _ in range(3 * ROUND_TRIPS):
            assert companion.select(WAIT_S)
            companion.write(b"re:" + companion.recv())

    turns = Turns()
    turns.add(companion_loop, companion)
    turns.add(vehicle_loop, vehicle)
    t0 = time.monotonic()
    turns.run()
    assert time.monotonic() - t0 < WAIT_S / 2  # no wait ran out
    assert got == [f"re:{i}:{k}".encode() for i in range(ROUND_TRIPS) for k in range(3)]
    assert threads == {threading.get_ident()}  # both sides in the calling thread
    assert vehicle.pending() == companion.pending() == 0


def test_a_wait_with_nothing_to_come_runs_out_and_an_ended_side_leaves_the_thread():
    a, b = pipe_pair("alone")
    waited: list[tuple[bool, float]] = []

    def quiet() -> None:  # ends at once, sending nothing
        pass

    def waiting() -> None:
        for _ in range(3):
            t0 = time.monotonic()
            waited.append((b.select(0.05), time.monotonic() - t0))

    turns = Turns()
    turns.add(quiet, a)
    turns.add(waiting, b)
    turns.run()
    assert [ok for ok, _ in waited] == [False] * 3
    assert all(s >= 0.045 for _, s in waited), waited  # each waited its timeout out


def test_outside_its_side_an_end_waits_on_its_condition():
    a, b = pipe_pair("outside")
    Turns().add(lambda: None, b)  # turns set up but not running: this thread's wait is its own
    threading.Timer(0.05, a.write, args=(b"late",)).start()
    assert b.select(5.0) is True and b.recv() == b"late"
