"""The fake vehicle answers TIMESYNC as ArduPilot's ``GCS_MAVLINK::handle_timesync`` does: a
request (tc1 = 0) gets tc1 = the vehicle's clock (the clock of its time stamps) when it handled
the request, in ns, and the request's ts1 back, on the link it came from; an answer (tc1 != 0)
gets nothing. Real pymavlink TIMESYNC over UDP on 127.0.0.1, the face driven frame by frame."""

from __future__ import annotations

from test_link_impairment import Rig


def _ask(r: Rig, ts1: int, tc1: int = 0) -> float:
    """Send a TIMESYNC; the vehicle time when it went."""
    sent_at = r.face.t_s
    r.client.mav.timesync_send(tc1, ts1)
    return sent_at


def test_a_request_gets_the_vehicle_clock_at_its_handling_in_ns_and_its_ts1_back():
    r = Rig()
    try:
        r.run(10)
        sent_at = _ask(r, 123_456_789)
        r.run(3)
        answers = r.of("TIMESYNC")
        assert len(answers) == 1
        t_rx, m = answers[0]
        assert m.ts1 == 123_456_789 and m.get_srcSystem() == 1
        assert m.tc1 == round(sent_at * 1e9)  # handled in the frame it arrived in
        assert round(t_rx - sent_at, 6) == 0.02  # answered at once (the rig reads after the frame)
        _ask(r, 5, tc1=77)  # an answer: not for the vehicle to answer
        r.run(3)
        assert len(r.of("TIMESYNC")) == 1
    finally:
        r.close()


def test_request_and_answer_each_take_the_impaired_links_latency():
    r = Rig(SIM_LINK_LAT_MS=40)
    try:
        r.run(10)
        sent_at = _ask(r, 42)
        r.run(8)
        (t_rx, m), = r.of("TIMESYNC")
        assert m.ts1 == 42
        assert round(m.tc1 / 1e9 - sent_at, 6) == 0.04  # the uplink's 2 frames, then handled
        assert round(t_rx - m.tc1 / 1e9, 6) == 0.04  # the downlink's 2 frames
    finally:
        r.close()
