"""Clock alignment from TIMESYNC round trips (``companion.timesync``) and its use by the loop
delay's link part (``companion.loop_delay.LinkDelayMeter``): the offset recovered through a
jittered, queuing link, the rate of a vehicle clock running 2x, 5x or 100 ppm fast, a rate
outside the flown range refused, what an asymmetric link leaves, answers that are not ours
ignored, and the receipt offset kept while the vehicle answers none."""

from __future__ import annotations

import random

import pytest

from companion.actuators import ChannelMap
from companion.loop_delay import LinkDelayMeter
from companion.timesync import KEEP, MIN_ROUND_TRIPS, RATE_RANGE, ClockSync

OFFSET_S = 1234.5678  # our clock minus the vehicle's at our clock's T0_S
T0_S = 100.0


def _vehicle(t: float, rate: float = 1.0) -> float:
    """The vehicle's clock at our ``t``."""
    return T0_S - OFFSET_S + rate * (t - T0_S)


def _round_trips(sync: ClockSync, n: int, up_s, down_s, seed: int = 1,
                 rate: float = 1.0) -> list[float]:
    """``n`` frames 0.5 s of vehicle time apart (its clock ``_vehicle``), each heard
    ``down_s(rng)`` later (s of ours), a request sent 1 ms after, ``up_s(rng)`` on its way,
    stamped at its arrival and answered ``down_s(rng)`` later. The error of each send mapped
    onto the vehicle's clock once ``ready`` (vehicle s)."""
    rng = random.Random(seed)
    errors = []
    for k in range(n):
        published = T0_S + 0.5 * k / rate
        t_a = published + down_s(rng)
        sync.heard(_vehicle(published, rate), t_a)
        s = t_a + 0.001
        if sync.ready:
            errors.append(sync.vehicle_s(s) - _vehicle(s, rate))
        ts1 = sync.sent(s)
        arrive = s + up_s(rng)
        tc1 = int(round(_vehicle(arrive, rate) * 1e9))
        sync.answered(tc1, ts1, arrive + down_s(rng))
    return errors


def test_a_symmetric_jittered_and_queuing_link_maps_sends_within_2_ms_on_average():
    # 10 +- 5 ms each way, and one datagram in five queued 0..40 ms more; a send is mapped from
    # the frame heard before it, off by that frame's latency less the mean, which the link
    # part's mean of 100 samples takes out: the mean error of the last 60 sends within 2 ms
    def way(rng):
        return 0.010 + rng.uniform(-0.005, 0.005) + (rng.uniform(0, 0.04) if rng.random() < 0.2
                                                     else 0.0)
    sync = ClockSync()
    errors = _round_trips(sync, 3 * KEEP, way, way)
    assert abs(sum(errors[-KEEP:]) / KEEP) < 0.002
    assert sync.downlink_s == pytest.approx(0.014, abs=0.002)  # 10 ms + a fifth of 20 ms


@pytest.mark.parametrize("rate", [2.0, 5.0, 1 + 100e-6, 1 - 50e-6])
def test_the_vehicle_clocks_rate_is_estimated_from_jittered_round_trips(rate):
    # SITL at --speedup 2 and 5, a crystal 100 ppm fast and one 50 ppm slow, on a 2 +- 1 ms
    # link each way with one datagram in five queued 0..20 ms more: the rate within 2e-5 rate^2
    # (the vehicle's stamps' noise grows with the rate, the window's span on our clock shrinks
    # with it: 30 s at 1x, 6 s at 5x): 100 ppm told from 1 within 20 ppm; the sends' mean error
    # within 1 ms of vehicle time per unit of rate (a latency of ours is rate times longer)
    def way(rng):
        return 0.002 + rng.uniform(-0.001, 0.001) + (rng.uniform(0, 0.02) if rng.random() < 0.2
                                                     else 0.0)
    sync = ClockSync()
    errors = _round_trips(sync, 2 * KEEP, way, way, rate=rate)
    assert sync.ready and sync.refusal is None
    assert sync.rate == pytest.approx(rate, abs=2e-5 * rate ** 2)
    assert abs(sum(errors[-KEEP:]) / KEEP) < 0.001 * rate
    d = 0.050  # an interval of ours, converted with the rate
    assert sync.vehicle_s(T0_S + d) - sync.vehicle_s(T0_S) == pytest.approx(d * rate, rel=1e-4)


def test_a_wire_link_gives_a_crystals_100_ppm_within_5_ppm():
    # a real autopilot on a serial line: 1 ms +- 50 us each way, 30 s of round trips
    def way(rng):
        return 0.001 + rng.uniform(-5e-5, 5e-5)
    sync = ClockSync()
    _round_trips(sync, KEEP, way, way, rate=1 + 100e-6)
    assert sync.rate == pytest.approx(1 + 100e-6, abs=5e-6)


@pytest.mark.parametrize("rate", [0.05, 250.0])
def test_a_rate_outside_the_flown_range_is_refused(rate):
    meter = LinkDelayMeter(50.0)
    _round_trips(meter.sync, MIN_ROUND_TRIPS, lambda rng: 0.001, lambda rng: 0.001, rate=rate)
    meter.received(_vehicle(T0_S + 2.0, rate), T0_S + 2.0)  # the receipts' fallback has a frame
    sync = meter.sync
    assert not sync.ready and sync.vehicle_s(T0_S) is None
    lo, hi = RATE_RANGE
    assert sync.refusal == (f"the vehicle's clock runs {rate:.3g}x ours, outside {lo:g}..{hi:g}x"
                            ": no loop delay can be measured")
    assert meter.vehicle_time(T0_S) is None  # and not the receipts' alignment instead


def test_an_asymmetric_link_leaves_half_the_difference_of_its_one_way_latencies():
    sync = ClockSync()
    errors = _round_trips(sync, KEEP, lambda rng: 0.030, lambda rng: 0.010)
    # sample = offset + (down - up) / 2: vehicle times of our sends read 10 ms late
    assert sync.rate == pytest.approx(1.0, abs=1e-9)
    assert errors[-1] == pytest.approx(0.010, abs=1e-6)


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

    sync = ClockSync(lockstep=True)
    ahead = fly(sync)
    mean_ahead = sum(ahead[-KEEP:]) / KEEP
    assert sync.vehicle_s(0.0) == pytest.approx(mean_ahead, abs=0.004)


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
    assert sync.answers == MIN_ROUND_TRIPS - 1 and not sync.ready


def test_the_link_meter_maps_sends_by_timesync_once_answered_else_by_receipts():
    meter = LinkDelayMeter(50.0)
    meter.received(5.0, 5.0 + OFFSET_S + 0.015)  # an ATTITUDE 15 ms on its way
    assert meter.clock == "receipt" and meter.downlink_s is None
    assert meter.vehicle_time(6.0 + OFFSET_S) == pytest.approx(5.985)  # 15 ms early
    _round_trips(meter.sync, MIN_ROUND_TRIPS, lambda rng: 0.015, lambda rng: 0.015)
    assert meter.clock == "timesync" and meter.downlink_s == pytest.approx(0.015)
    meter.samples.append(0.015)  # one taken with the receipts' alignment
    meter.received(6.0, 6.0 + OFFSET_S + 0.015)  # the frame the next override answers
    meter.sent(6.0 + OFFSET_S + 0.016, [1600, 1500, 65535, 1500, 65535, 65535, 65535, 65535],
               ChannelMap.from_params({}))
    assert not meter.samples  # dropped: a mix of alignments is neither
    assert meter.vehicle_time(6.0 + OFFSET_S + 0.016) == pytest.approx(6.016)
    meter.received(0.02, 0.02 + OFFSET_S)  # the vehicle restarted: a new clock
    assert meter.clock == "receipt"


def test_requests_are_due_every_half_second_of_vehicle_time_and_after_a_restart():
    sync = ClockSync()
    due = [t / 50 for t in range(100) if sync.request_due(t / 50)]
    assert due == [0.0, 0.5, 1.0, 1.5]
    assert sync.request_due(0.1)  # the vehicle's clock went back
