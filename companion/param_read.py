"""Reading the vehicle's parameters by name over a ``companion.link.Link`` (PARAM_REQUEST_READ,
answered by PARAM_VALUE)."""

from __future__ import annotations

import time

from .link import Link


def read_params(link: Link, names: list[str], timeout_s: float = 3.0, retry_s: float = 0.5,
                retries: int = 3) -> dict[str, float]:
    """Read parameters by name; names the vehicle never answered (after ``retries`` requests
    each, or by ``timeout_s``) are missing from the result. Other messages received meanwhile
    are kept for the link's next ``poll`` after this wait (not spun on here)."""
    wanted = set(names)
    values: dict[str, float] = {}
    others: list = []
    deadline = time.monotonic() + timeout_s
    asked = 0
    last_ask = -1e9
    answered_before = -1
    mav = link.conn.mav
    while wanted - values.keys() and time.monotonic() < deadline and not link.stopped():
        if time.monotonic() - last_ask > retry_s:
            # stop after ``retries`` rounds, or once a round brought nothing new: the vehicle
            # does not have the rest (ArduPilot answers unknown names with silence)
            if asked == retries or (asked and len(values) == answered_before):
                break
            answered_before = len(values)
            asked += 1
            last_ask = time.monotonic()
            for name in sorted(wanted - values.keys()):
                link.send(mav.param_request_read_encode(
                    link.target_system, link.target_component, name.encode(), -1))
        for msg in link.poll(0.05):
            if msg.get_type() == "PARAM_VALUE" and msg.param_id in wanted:
                values[msg.param_id] = float(msg.param_value)
            else:
                others.append(msg)
    link.keep(others)
    return values
