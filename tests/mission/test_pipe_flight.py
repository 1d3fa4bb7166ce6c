"""The in-memory byte pipe (``mission.pipe``) and flights over it (``mission.pipe_flight``):
bad datagrams and failing sides handled. That a lockstep flight over the pipe is the flight
over UDP is tested in test_fly.py, beside the UDP flight it compares with."""

from __future__ import annotations

import os
import threading
import time

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega  # noqa: E402
from test_fly import needs_companion, write_scenario  # noqa: E402

from companion.link import Link  # noqa: E402
from mission.fly import FlyError  # noqa: E402
from mission.fly.pipe_flight import PipeFlight  # noqa: E402
from mission.pipe import MAX_QUEUED, pipe_pair  # noqa: E402
from mission.scenario import load_scenario  # noqa: E402


def test_each_write_arrives_as_one_datagram_in_order():
    a, b = pipe_pair()
    a.write(b"one")
    a.write(bytearray(b"two"))
    b.write(b"back")
    assert (b.pending(), a.pending()) == (2, 1)
    assert b.recv() == b"one" and b.recv() == b"two" and b.recv() == b""
    assert a.recv() == b"back"


def test_select_waits_for_a_datagram_and_times_out_without_one():
    a, b = pipe_pair()
    t0 = time.monotonic()
    assert b.select(0.05) is False
    assert time.monotonic() - t0 >= 0.04  # it waited (not a busy return)
    threading.Timer(0.05, a.write, args=(b"late",)).start()
    t0 = time.monotonic()
    assert b.select(5.0) is True
    assert time.monotonic() - t0 < 2.0  # woken by the write, not by the timeout
    assert b.recv() == b"late"


def test_after_a_close_the_peer_loses_its_writes_and_this_end_refuses():
    a, b = pipe_pair()
    a.write(b"before")
    b.close()
    a.write(b"after")  # as over UDP to a closed port: lost, counted
    assert a.dropped == 1 and b.recv() == b""
    with pytest.raises(BrokenPipeError):
        b.write(b"x")


def test_a_reader_that_stopped_reading_does_not_eat_the_writers_memory(monkeypatch):
    monkeypatch.setattr("mission.pipe.MAX_QUEUED", 3)
    a, _b = pipe_pair()
    for _ in range(3):
        a.write(b"x")
    with pytest.raises(BlockingIOError, match="3 datagrams"):
        a.write(b"x")
    assert MAX_QUEUED >= 10_000  # the shipped bound: a minute of 50 Hz frames and more


def test_the_companion_link_parses_pipe_datagrams_and_drops_garbage():
    vehicle, companion = pipe_pair()
    link = Link("pipe", sysid=255, compid=191, conn=companion)
    mav = ardupilotmega.MAVLink(vehicle, srcSystem=1, srcComponent=1)
    good = mav.heartbeat_encode(1, 3, 0, 0, 4).pack(mav)
    vehicle.write(b"\xfd\x09garbage")  # a truncated frame: dropped with its datagram
    vehicle.write(good)
    vehicle.write(b"\x00" * 40)
    vehicle.write(good[:-3])
    vehicle.write(good)
    msgs = []
    for _ in range(5):  # a datagram without a message ends one poll's batch: poll again
        msgs += link.poll(0.05)
    assert [m.get_type() for m in msgs] == ["HEARTBEAT", "HEARTBEAT"]
    assert link.bad_frames >= 2 and link.target_system == 1
    link.rc_override([1500] * 8)  # and it sends through the pipe as its own sysid
    out = ardupilotmega.MAVLink(None).parse_buffer(vehicle.recv())
    assert out[0].get_type() == "RC_CHANNELS_OVERRIDE" and out[0].get_srcSystem() == 255
    link.close()


@needs_companion
def test_a_side_that_fails_is_one_line_and_nothing_is_left_running(tmp_path):
    before = threading.active_count()
    # the aircraft is checked by the bridge only (JSBSim)
    scn = load_scenario(write_scenario(tmp_path, edit={"aircraft": '"no_such_plane"'}))
    with pytest.raises(FlyError, match="plant-bridge: aircraft: .*no_such_plane") as err:
        with PipeFlight(scn, "ir_mrac", tmp_path / "out") as flight:
            flight.wait(timeout_s=60)
    assert "\n" not in str(err.value)
    assert threading.active_count() == before
    # a bridge that dies mid-flight: the companion is told (FlyError) and stopped
    scn = load_scenario(write_scenario(tmp_path, duration_s=30.0))
    flight = PipeFlight(scn, "ir_mrac", tmp_path / "dies")
    with flight:
        end = time.monotonic() + 60
        while flight._bridge.frame < 100 and time.monotonic() < end:
            time.sleep(0.01)

        def explode(n: int) -> None:
            raise RuntimeError("JSBSim stopped")

        flight._bridge.plant.step = explode
        with pytest.raises(FlyError, match="plant-bridge failed: RuntimeError: JSBSim stopped"):
            flight.wait(timeout_s=60)
    assert threading.active_count() == before
    assert "Traceback" in (tmp_path / "dies" / "bridge.log").read_text()
    assert (tmp_path / "dies" / "companion.tlog").stat().st_size > 0  # what was written stays
