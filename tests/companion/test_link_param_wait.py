"""Reading parameters while other telemetry waits: the link waits for the answers (its polls
block on the transport) instead of spinning on the messages it keeps for later."""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")
from pymavlink.dialects.v20 import ardupilotmega  # noqa: E402

from companion.link import Link  # noqa: E402
from companion.param_read import read_params  # noqa: E402
from mission.pipe import pipe_pair  # noqa: E402


def test_read_params_waits_on_the_transport_and_keeps_the_other_messages():
    vehicle, end = pipe_pair("params")
    link = Link("pipe", sysid=255, compid=191, conn=end)
    mav = ardupilotmega.MAVLink(vehicle, srcSystem=1, srcComponent=1)
    vehicle.write(mav.heartbeat_encode(1, 3, 0, 0, 4).pack(mav))  # fixed wing, ArduPilot
    vehicle.write(mav.attitude_encode(1000, 0.1, 0.0, 0.0, 0.0, 0.0, 0.0).pack(mav))
    waits = []
    select = end.select
    end.select = lambda timeout: waits.append(timeout) or select(timeout)
    # nobody answers: the read ends after its retries, having waited on the pipe throughout
    assert read_params(link, ["SYSID_MYGCS"], timeout_s=0.3, retry_s=0.1, retries=2) == {}
    assert sum(waits) >= 0.05  # it waited till the retry (a spin returns at once, never waits)
    assert len(waits) < 200, len(waits)
    kept = link.poll(0.0)  # the messages that came meanwhile are there, in order
    assert [m.get_type() for m in kept] == ["HEARTBEAT", "ATTITUDE"]
    link.close()
