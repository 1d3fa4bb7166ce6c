"""Where a frame's TIMESYNC request goes out: in lockstep at the ATTITUDE, before the
override (the vehicle waits for the override and must have the request first); free-running
after the override (``LoopDelay.frame``), so that its send is not part of the frame's
latency."""

import os

import pytest

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega as mavlink  # noqa: E402

from companion.actuators import ChannelMap  # noqa: E402
from companion.cli import controller_path  # noqa: E402
from companion.controller_config import load_controller  # noqa: E402
from companion.link import Link  # noqa: E402
from companion.loop_delay import LoopDelay  # noqa: E402
from mission.pipe import pipe_pair  # noqa: E402


def _sent_types(vehicle) -> list[str]:
    mav = mavlink.MAVLink(None)
    out = []
    while data := vehicle.recv():
        out += [m.get_type() for m in mav.parse_buffer(data) or []]
    return out


@pytest.mark.parametrize("lockstep", [True, False])
def test_the_request_goes_before_the_override_only_in_lockstep(lockstep):
    vehicle, end = pipe_pair("ts")
    link = Link("pipe", sysid=255, compid=191, conn=end)
    delay = LoopDelay(load_controller(controller_path("c172p")), lockstep=lockstep, link=link)
    attitude = mavlink.MAVLink_attitude_message(1000, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    delay.message(attitude, 5.0, ChannelMap.from_params({}))
    before_override = _sent_types(vehicle)
    delay.frame(link, 1000, None, lambda _: None)  # after the override
    after_override = _sent_types(vehicle)
    link.close()
    assert (before_override, after_override) == (
        (["TIMESYNC"], []) if lockstep else ([], ["TIMESYNC"]))
