"""A companion NOT told ``--lockstep`` flying the lockstep fake vehicle, whose clock then runs
as fast as the companion answers (5-15x the wall clock here, unevenly): a real
``plant-bridge`` and a real ``companion`` over loopback UDP through a relay, on the symmetric
impaired link of ``test_timesync_flight`` (20 +- 5 ms each way, 1 % loss: every datagram one
frame late; 30 ms of actuator delay the companion is not told). The clocks by TIMESYNC with
the fitted rate (``companion.timesync``): the link part is the truth log's within 5 ms (one
frame is 20 ms: the lockstep vehicle, held while we compute, is mapped a little ahead, the
rate times our compute time), the downlink within a frame of its one frame, and nothing
refused (a constant offset read 158 ms there and the margin gate refused the flight)."""

from __future__ import annotations

import time

import pytest
from test_timesync_flight import EFFECTIVE_ACTUATOR_S, RATE_HZ, _flown


@pytest.mark.slow
def test_a_companion_not_told_lockstep_measures_the_link_and_is_not_refused(tmp_path):
    t0 = time.monotonic()
    last, true_link, flight = _flown(tmp_path, drop_timesync=False, told_lockstep=False)
    wall_s = time.monotonic() - t0
    assert wall_s < 40.0, wall_s  # 20 s of vehicle time: the vehicle ran faster than real time
    assert last["dly_ready"] == 1.0 and last["dly_sync"] == 1.0, last
    assert last["dly_link"] == pytest.approx(true_link, abs=0.005), (last, true_link)
    assert 0.0 <= last["dly_down"] <= 1 / RATE_HZ + 0.003, last
    assert last["dly_act"] == pytest.approx(EFFECTIVE_ACTUATOR_S, abs=0.005), last
    handbacks = [line for line in flight.text.splitlines() if "DISENGAGED" in line]
    assert handbacks == [] or all("stop requested" in line for line in handbacks), flight.text
    assert "refused" not in flight.text and "clocks:" not in flight.text, flight.text
