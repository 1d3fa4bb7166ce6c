"""The link impairment's keyed draws: a datagram's fate is a function of its own key (seed,
direction, the sim time it entered, its message id, its number among those), so a datagram
added at another time (a re-send, a request timed by a wall clock) changes no other's."""

from __future__ import annotations

from plant_bridge.link_impairment import ImpairedDirection, Impairment, KeyedDraws

ATTITUDE, VFR_HUD, COMMAND_LONG, PARAM_VALUE = 30, 74, 76, 22


def frames(n: int) -> list[tuple[float, int]]:
    """(sim time, message id) of ``n`` frames' traffic at 50 Hz: ATTITUDE, then VFR_HUD."""
    return [(k * 0.02, msgid) for k in range(n) for msgid in (ATTITUDE, VFR_HUD)]


def draws_of(seed: str, traffic: list[tuple[float, int]]) -> list[tuple[float, float]]:
    d = KeyedDraws(seed)
    return [d.draw(t, msgid) for t, msgid in traffic]


def test_same_key_same_draw_other_seed_other_draw():
    traffic = frames(50)
    a, b, c = draws_of("0/0/down", traffic), draws_of("0/0/down", traffic), draws_of(
        "0/0/up", traffic)
    assert a == b
    assert all(x != y for x, y in zip(a, c, strict=True))
    assert len(set(a)) == len(a)  # every datagram its own draw, two of one id at one time too
    d = KeyedDraws("0/0/down")
    assert d.draw(0.0, PARAM_VALUE) != d.draw(0.0, PARAM_VALUE)


def test_an_extra_datagram_leaves_the_others_draws_unchanged():
    traffic = frames(50)
    extra = [*traffic[:31], (0.3, COMMAND_LONG), (0.3, PARAM_VALUE), *traffic[31:]]
    base = dict(zip(traffic, draws_of("7/0/up", traffic), strict=True))
    with_extra = dict(zip(extra, draws_of("7/0/up", extra), strict=True))
    assert all(with_extra[k] == v for k, v in base.items())


def test_the_draws_are_uniform():
    d = KeyedDraws("1/0/down")
    u = [x for k in range(5000) for x in d.draw(k * 0.02, ATTITUDE)]
    assert all(0.0 <= x < 1.0 for x in u)
    assert abs(sum(u) / len(u) - 0.5) < 0.01
    assert abs(sum(x < 0.02 for x in u) / len(u) - 0.02) < 0.004


def fates(direction: ImpairedDirection, traffic: list[tuple[float, int, str]],
          until_s: float) -> dict[str, float]:
    """Each datagram's name -> the frame time it left at (lost ones absent)."""
    out: dict[str, float] = {}
    t = 0.0
    for t_in, msgid, name in traffic:
        while t < t_in:
            out.update((item, t) for item in direction.due(t))
            t = round(t + 0.02, 6)
        direction.submit(t_in, 20, msgid, name)
    while t <= until_s:
        out.update((item, t) for item in direction.due(t))
        t = round(t + 0.02, 6)
    return out


def test_an_extra_datagram_changes_no_other_datagrams_fate():
    """Loss and jitter (reordering allowed, so no datagram waits behind another): the frames'
    datagrams leave at the same times, or are lost, with or without requests in between."""
    settings = Impairment(latency_s=0.04, jitter_s=0.02, loss=0.1, reorder=True)
    traffic = [(t, msgid, f"{msgid}@{t:.2f}") for t, msgid in frames(200)]
    extra = list(traffic)
    for k in (7, 40, 41, 133):
        extra.insert(2 * k + 1, (k * 0.02, COMMAND_LONG, f"request {k}"))
    base = fates(ImpairedDirection(settings, "3/0/up"), traffic, 5.0)
    mixed = fates(ImpairedDirection(settings, "3/0/up"), extra, 5.0)
    assert 0.8 * len(traffic) < len(base) < len(traffic)  # about a tenth lost
    assert {k: v for k, v in mixed.items() if not k.startswith("request")} == base
