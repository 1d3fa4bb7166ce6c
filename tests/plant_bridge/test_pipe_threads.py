"""The in-memory pipe of pipe flights (``mission.pipe``) between two threads, as the vehicle and
the companion use it: no datagram lost, reordered or left unnoticed by a waiting reader."""

from __future__ import annotations

import threading
import time

from mission.pipe import pipe_pair

ROUND_TRIPS = 3000
WAIT_S = 10.0
"""Each select's timeout: a write that failed to wake its reader costs this much."""


def test_ping_pong_between_threads_wakes_every_reader():
    vehicle, companion = pipe_pair("threads")
    slowest = [0.0, 0.0]
    got: list[bytes] = []

    def wait(end, side: int) -> bytes:
        t0 = time.monotonic()
        assert end.select(WAIT_S)
        slowest[side] = max(slowest[side], time.monotonic() - t0)
        assert slowest[side] < WAIT_S / 2, slowest  # woken by the write, not the timeout
        return end.recv()

    def answer() -> None:
        for _ in range(3 * ROUND_TRIPS):
            companion.write(b"re:" + wait(companion, 1))

    peer = threading.Thread(target=answer, daemon=True)
    peer.start()
    for i in range(ROUND_TRIPS):
        frame = [f"{i}:{k}".encode() for k in range(3)]  # a frame is a few datagrams
        for datagram in frame:
            vehicle.write(datagram)
        for _ in frame:
            got.append(wait(vehicle, 0))
    peer.join(WAIT_S)
    assert got == [b"re:" + f"{i}:{k}".encode() for i in range(ROUND_TRIPS) for k in range(3)]
    assert max(slowest) < WAIT_S / 2, slowest
    assert vehicle.pending() == companion.pending() == 0
