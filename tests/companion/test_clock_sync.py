"""Clock alignment from TIMESYNC round trips (``companion.timesync``) and its use by the loop
delay's link part (``companion.loop_delay.LinkDelayMeter``): the offset recovered through a
jittered, queuing link, what an asymmetric link leaves, answers that are not ours ignored,
and the receipt offset kept while the vehicle answers none."""

from __future__ import annotations

import random

import pytest

from companion.actuators import ChannelMap
from companion.loop_delay import LinkDelayMeter
from companion.timesync import KEEP, MIN_ROUND_TRIPS, ClockSync

OFFSET_S = 1234.5678  # our clock minus the vehicle's


def _round_trips(sync: ClockSync, n: int, up_s, down_s, seed: int = 1) -> None:
    """``n`` requests 0.5 s apart; the vehicle stamps each at its arrival (its clock is ours
    minus OFFSET_S); ``up_s(rng)`` / ``down_s(rng)`` draw the one-way latencies."""
    rng = random.Random(seed)
    for k in range(n):
        s = 100.0 + 0.5 * k
        ts1 = sync.sent(s)
        arrive = s + up_s(rng)
        tc1 = int(round((arrive - OFFSET_S) * 1e9))
        sync.answered(tc1, ts1, arrive + down_s(rng))


def test_a_symmetric_jittered_and_queuing_link_gives_the_offset_within_2_ms():
    # 10 +- 5 ms each way, and one round trip in five queued 0..40 ms more on either side; the
    # offset is the mean of the 15 fastest of 60 round trips, each off by (d - u) / 2 (2 ms
    # standard deviation for two uniform +-5 ms draws): 2 ms is four of the mean's
    def way(rng):
        return 0.010 + rng.uniform(-0.005, 0.005) + (rng.uniform(0, 0.04) if rng.random() < 0.2
                                                     else 0.0)
    sync = ClockSync()
    _round_trips(sync, 3 * KEEP, way, way)
    assert sync.offset_s == pytest.approx(OFFSET_S, abs=0.002)


def test_an_asymmetric_link_leaves_half_the_difference_of_its_one_way_latencies():
    sync = ClockSync()
    _round_trips(sync, KEEP, lambda rng: 0.030, lambda rng: 0.010)
    # sample = offset + (down - up) / 2: vehicle times of our sends read 10 ms late
    assert sync.offset_s == pytest.approx(OFFSET_S - 0.010, abs=1e-6)


def test_lockstep_counts_every_round_trip():
    # lockstep: our clock is the newest frame's stamp t; the vehicle, held until we answer, is
    # at t + d (that frame's downlink latency: 0 or 20 ms, served at frames) when we send; it
    # handles the request u later and its answer comes with the frame of that time
    def fly(sync: ClockSync) -> list[float]:
        rng, ahead = random.Random(3), []
        for k in range(2 * KEEP):
            t = 10.0 + 0.5 * k
            d, u = rng.choice((0.0, 0.02)), rng.choice((0.0, 0.02))
            ahead.append(d)
            tc1 = t + d + u
            sync.answered(int(round(tc1 * 1e9)), sync.sent(t), tc1)
        return ahead

    sync, fastest = ClockSync(lockstep=True), ClockSync()
    ahead = fly(sync)
    fly(fastest)
    mean_ahead = sum(ahead[-KEEP:]) / KEEP
    assert sync.offset_s == pytest.approx(-mean_ahead, abs=0.004)
    assert fastest.offset_s > -0.003  # the fastest round trips: the frames not delayed


def test_answers_not_ours_and_requests_are_ignored_and_too_few_give_none():
    sync = ClockSync()
    ts1 = sync.sent(10.0)
    sync.answered(int(5e9), ts1 + 1, 10.01)  # another station's request, answered to all
    sync.answered(0, ts1, 10.01)  # a request, not an answer
    assert sync.answers == 0
    for k in range(MIN_ROUND_TRIPS - 1):
        ts1 = sync.sent(20.0 + k)
        sync.answered(int((20.0 + k) * 1e9), ts1, 20.0 + k)
        sync.answered(int((20.0 + k) * 1e9), ts1, 20.0 + k)  # the same answer again: once
    assert sync.answers == MIN_ROUND_TRIPS - 1 and sync.offset_s is None


def test_the_link_meter_maps_sends_by_timesync_once_answered_else_by_receipts():
    meter = LinkDelayMeter(50.0)
    meter.received(5.0, 5.0 + OFFSET_S + 0.015)  # an ATTITUDE 15 ms on its way
    assert meter.clock == "receipt" and meter.downlink_s is None
    assert meter.vehicle_time(6.0 + OFFSET_S) == pytest.approx(5.985)  # 15 ms early
    _round_trips(meter.sync, MIN_ROUND_TRIPS, lambda rng: 0.015, lambda rng: 0.015)
    assert meter.clock == "timesync" and meter.downlink_s is None
    meter.samples.append(0.015)  # one taken with the receipts' alignment
    meter.sent(6.0 + OFFSET_S, [1600, 1500, 65535, 1500, 65535, 65535, 65535, 65535],
               ChannelMap.from_params({}))
    assert not meter.samples  # dropped: a mix of alignments is neither
    assert meter.vehicle_time(6.0 + OFFSET_S) == pytest.approx(6.0)
    meter.received(6.0, 6.0 + OFFSET_S + 0.015)  # the downlink part: seen now
    assert meter.downlink_s == pytest.approx(0.015)
    meter.received(0.02, 0.02 + OFFSET_S)  # the vehicle restarted: a new clock
    assert meter.clock == "receipt"


def test_requests_are_due_every_half_second_of_vehicle_time_and_after_a_restart():
    sync = ClockSync()
    due = [t / 50 for t in range(100) if sync.request_due(t / 50)]
    assert due == [0.0, 0.5, 1.0, 1.5]
    assert sync.request_due(0.1)  # the vehicle's clock went back
