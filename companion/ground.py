"""Commands from the ground, and the companion's rate-limited notices.

Commands come addressed to our sysid/compid: SET_ATTITUDE_TARGET (bank = the quaternion's
roll; sideslip = its yaw angle, a convention of this companion, since the message has no
sideslip field), MAV_CMD_DO_CHANGE_SPEED (airspeed, param2 m/s) and MAV_CMD_DO_CHANGE_ALTITUDE
(param1 m), each checked against the controller file's [commands] limits.
"""

from __future__ import annotations

import math
from dataclasses import replace

from .core import Commands

NOTICE_EVERY_S = 1.0
# MAVLink enum values (this module does no I/O, so it does not import pymavlink)
MAV_RESULT_ACCEPTED, MAV_RESULT_DENIED, MAV_RESULT_UNSUPPORTED = 0, 2, 3
MAV_CMD_DO_CHANGE_SPEED, MAV_CMD_DO_CHANGE_ALTITUDE = 178, 186


class Notices:
    """At most one line per kind every ``NOTICE_EVERY_S`` (wall), with the count since."""

    def __init__(self) -> None:
        self._last: dict[str, float] = {}
        self._count: dict[str, int] = {}

    def due(self, kind: str, now: float) -> int:
        """0 if this one is to be counted only; else the number of them the line covers."""
        self._count[kind] = self._count.get(kind, 0) + 1
        if now - self._last.get(kind, -math.inf) < NOTICE_EVERY_S:
            return 0
        self._last[kind] = now
        return self._count.pop(kind)


def ground_command(msg, ground: Commands, lim) -> tuple[Commands, int | None, str | None]:
    """The commands after ``msg`` (``lim``: ``controller_config.CommandLimits``), the
    COMMAND_ACK result to send (None for SET_ATTITUDE_TARGET, which has none) and the
    refusal to say, if any."""
    if msg.get_type() == "SET_ATTITUDE_TARGET":
        w, x, y, z = msg.q
        bank = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
        slip = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
        if not (abs(bank) <= math.radians(lim.max_bank_deg)
                and abs(slip) <= math.radians(lim.max_sideslip_deg)):
            return ground, None, (f"refused bank {math.degrees(bank):.0f} / sideslip "
                                  f"{math.degrees(slip):.0f} deg")
        return replace(ground, bank_rad=bank, sideslip_rad=slip), None, None
    cmd = msg.command
    if cmd == MAV_CMD_DO_CHANGE_SPEED:
        speed = msg.param2
        if msg.param1 in (0, 1) and lim.min_airspeed_mps <= speed <= lim.max_airspeed_mps:
            return replace(ground, airspeed_mps=float(speed)), MAV_RESULT_ACCEPTED, None
        return ground, MAV_RESULT_DENIED, None
    if cmd == MAV_CMD_DO_CHANGE_ALTITUDE:
        if lim.min_altitude_m <= msg.param1 <= lim.max_altitude_m:
            return replace(ground, altitude_m=float(msg.param1)), MAV_RESULT_ACCEPTED, None
        return ground, MAV_RESULT_DENIED, None
    return ground, MAV_RESULT_UNSUPPORTED, None
