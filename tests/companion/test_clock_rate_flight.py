"""A companion NOT told ``--lockstep`` flying the lockstep fake vehicle, whose clock then runs
as fast as the companion answers (5-15x the wall clock here, unevenly): a real
``plant-bridge`` and a real ``companion`` over loopback UDP through a relay, on the symmetric
impaired link of ``test_timesync_flight`` (20 +- 5 ms each way, 1 % loss: every datagram one
frame late; 30 ms of actuator delay the companion is not told). The clocks by TIMESYNC with
the fitted rate (``companion.timesync``): the link part is the truth log's within a frame
(this vehicle's clock runs only as we answer, so no line fits it within a frame: held while
we compute, it is mapped a little ahead of its stamp, 1.4 ms short on a quiet machine; under
CI's load the uneven clock read 19 ms long), the downlink within a frame of its one frame,
and nothing refused (a constant offset, drifting seconds, matched no servo report: the
link part was never measured). A clock rate outside the flown range (a router rewriting
TIMESYNC answers) is refused in one line."""

from __future__ import annotations

import time

import pytest
from flight_harness import fly, vehicle_mav
from test_timesync_flight import EFFECTIVE_ACTUATOR_S, RATE_HZ, _flown


@pytest.mark.slow
def test_a_companion_not_told_lockstep_measures_the_link_and_is_not_refused(tmp_path):
    t0 = time.monotonic()
    last, true_link, flight = _flown(tmp_path, drop_timesync=False, told_lockstep=False)
    wall_s = time.monotonic() - t0
    assert wall_s < 40.0, wall_s  # 20 s of vehicle time: the vehicle ran faster than real time
    assert last["dly_ready"] == 1.0 and last["dly_sync"] == 1.0, last
    assert abs(last["dly_link"] - true_link) <= 1 / RATE_HZ + 0.003, (last, true_link)
    assert 0.0 <= last["dly_down"] <= 1 / RATE_HZ + 0.003, last
    assert last["dly_act"] == pytest.approx(EFFECTIVE_ACTUATOR_S, abs=0.005), last
    handbacks = [line for line in flight.text.splitlines() if "DISENGAGED" in line]
    assert handbacks == [] or all("stop requested" in line for line in handbacks), flight.text
    assert "refused" not in flight.text and "clocks:" not in flight.text, flight.text


@pytest.mark.slow
def test_a_vehicle_clock_outside_the_flown_rates_is_refused_in_one_line(tmp_path):
    # a vehicle (here: a router rewriting its TIMESYNC answers) whose clock runs 1000x ours:
    # the rate is refused, said once, and the companion hands back within 0.5 s of the
    # refusal and does not engage again
    mav = vehicle_mav()

    def hook(msg):
        if msg.get_type() == "TIMESYNC" and msg.tc1 != 0:
            return False, [mav.timesync_encode(msg.tc1 * 1000, msg.ts1).pack(mav)]
        return True, []

    flight = fly(tmp_path, duration_s=6.0, hook=hook, companion_args=["--engage-now"])
    said = flight.event_times("clocks: the vehicle's clock runs")
    assert len(said) == 1, flight.text
    assert "outside 0.1..100x: no loop delay can be measured: not engaging" in flight.text
    handed_back = flight.event_times("DISENGAGED: the vehicle's clock runs")
    assert len(handed_back) == 1 and 0 <= handed_back[0] - said[0] <= 0.5, flight.text
    assert flight.text.count("ENGAGED") - flight.text.count("DISENGAGED") == 1, flight.text
