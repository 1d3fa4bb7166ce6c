"""The stream-rate measure on an impaired link (issue 12 item 1): the link's losses, shown by
the vehicle's MAVLink sequence numbers, are not a rate cut; a cut at the source still is, at
its first late arrival."""

import random

import pytest

from companion.streams import MAX_LOSS_FRACTION, N_ARRIVALS, LinkLoss, StreamRates

NAMES = ("SERVO_OUTPUT_RAW", "GLOBAL_POSITION_INT", "ATTITUDE", "AOA_SSA", "VFR_HUD")
"""In the fake vehicle's order within a frame."""


class Wire:
    """The vehicle's frames at ``hz``: every stream once a frame, one datagram (one sequence
    number) each, each lost with probability ``loss``; what arrives is measured, stamped as
    the companion stamps it: with the time of the last ATTITUDE that arrived."""

    def __init__(self, loss: float, seed: int = 1, hz: float = 50.0) -> None:
        self.rates = StreamRates(dict.fromkeys(NAMES, 50.0))
        self.link = LinkLoss()
        self.rng = random.Random(seed)
        self.loss, self.hz = loss, hz
        self.seq, self.t, self.in_force = 0, 0.0, 0.0

    def frames(self, n: int, names=NAMES) -> list[float]:
        """Fly ``n`` frames; the smallest rate measured at any arrival (Hz)."""
        low = []
        for _ in range(n):
            for name in names:
                self.seq = (self.seq + 1) % 256
                if self.rng.random() < self.loss:
                    continue
                if name == "ATTITUDE":
                    self.in_force = self.t
                lost = self.link.lost
                self.link.seen(self.seq)
                self.rates.arrived(name, self.in_force, lost)
                r = self.rates.rate(name)
                if r is not None:
                    low.append(r)
            self.t = round(self.t + 1.0 / self.hz, 6)
        return low


@pytest.mark.parametrize("loss", [0.01, 0.02])
def test_a_lossy_link_reads_as_rate_fine(loss):
    """240 s at 50 Hz with each datagram lost at random: no stream ever reads below 90 %
    (without the sequence numbers, one loss among 10 arrivals read 45.0 Hz)."""
    wire = Wire(loss)
    low = wire.frames(12000)
    assert wire.link.lost > 0.5 * loss * 12000 * len(NAMES)
    assert min(low) >= 0.9 * 50.0


def test_a_cut_at_the_source_on_a_lossy_link_is_caught_at_its_first_late_arrival():
    """A router's 4 Hz after 10 s of 2 % loss: the vehicle sends less (its sequence numbers
    do not skip), so the first arrival after the cut reads it."""
    wire = Wire(0.02)
    wire.frames(500)
    t_cut = wire.t
    wire.hz = 4.0
    wire.frames(1, names=("ATTITUDE",))
    wire.frames(1, names=("ATTITUDE",))
    assert wire.t - t_cut == pytest.approx(0.25 + 0.25)
    assert wire.rates.below()["ATTITUDE"] < 0.9 * 50.0


def test_more_loss_than_tolerated_is_below_the_rate():
    """Losses are credited up to MAX_LOSS_FRACTION of the expected arrivals: a link losing
    every other datagram reads below its rate."""
    wire = Wire(0.0)
    wire.frames(N_ARRIVALS)
    for _ in range(2 * N_ARRIVALS):  # every other frame of ATTITUDE lost on the link
        wire.frames(1, names=("ATTITUDE",))
        wire.seq = (wire.seq + 1) % 256
        wire.t = round(wire.t + 0.02, 6)
    assert MAX_LOSS_FRACTION < 0.5
    assert wire.rates.below()["ATTITUDE"] < 0.9 * 50.0


def test_a_sequence_skip_beyond_a_restart_or_reorder_is_no_loss():
    link = LinkLoss()
    for seq in (10, 11, 13, 12, 14):
        link.seen(seq)
    assert link.lost == 1 + 1  # 12 was skipped at 13, 13 at 14 (12 came late: 255 skipped, none)
