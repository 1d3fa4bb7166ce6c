"""Stream scheduling of the fake vehicle: ArduPlane's SR groups and per-message intervals.

Streams in ArduPlane's SR groups (SRn_RAW_SENS: SCALED_IMU, RAW_IMU; SRn_EXT_STAT: SYS_STATUS,
GPS_RAW_INT; SRn_POSITION: GLOBAL_POSITION_INT; SRn_RC_CHAN: SERVO_OUTPUT_RAW, RC_CHANNELS;
SRn_EXTRA1: ATTITUDE, AOA_SSA, SIMSTATE (true attitude and rates, as SITL); SRn_EXTRA2:
VFR_HUD), ArduPlane defaults 1 Hz each (PARAMS 10, ADSB 5); REQUEST_DATA_STREAM sets a
group's SR parameter of that link, MAV_CMD_SET_MESSAGE_INTERVAL one message (0 = default,
-1 = off). HOME_POSITION and AUTOPILOT_VERSION on MAV_CMD_REQUEST_MESSAGE (or by interval).
HEARTBEAT is always 1 Hz. Rates are in sim time and capped at the frame rate.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from plant_bridge.mavlink_wire import Link, mavlink
from plant_bridge.params import ParamTable

# SR stream groups (ArduPlane/GCS_Mavlink.cpp STREAM_*_msgs), only the messages this face makes.
STREAM_GROUPS: dict[str, tuple[int, tuple[int, ...]]] = {
    "RAW_SENS": (mavlink.MAV_DATA_STREAM_RAW_SENSORS,
                 (mavlink.MAVLINK_MSG_ID_RAW_IMU, mavlink.MAVLINK_MSG_ID_SCALED_IMU)),
    "EXT_STAT": (mavlink.MAV_DATA_STREAM_EXTENDED_STATUS,
                 (mavlink.MAVLINK_MSG_ID_SYS_STATUS, mavlink.MAVLINK_MSG_ID_GPS_RAW_INT)),
    "RC_CHAN": (mavlink.MAV_DATA_STREAM_RC_CHANNELS,
                (mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mavlink.MAVLINK_MSG_ID_RC_CHANNELS)),
    "RAW_CTRL": (mavlink.MAV_DATA_STREAM_RAW_CONTROLLER, ()),
    "POSITION": (mavlink.MAV_DATA_STREAM_POSITION, (mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,)),
    "EXTRA1": (mavlink.MAV_DATA_STREAM_EXTRA1,
               (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_AOA_SSA,
                mavlink.MAVLINK_MSG_ID_SIMSTATE)),
    "EXTRA2": (mavlink.MAV_DATA_STREAM_EXTRA2, (mavlink.MAVLINK_MSG_ID_VFR_HUD,)),
    "EXTRA3": (mavlink.MAV_DATA_STREAM_EXTRA3, ()),
    "PARAMS": (mavlink.MAV_DATA_STREAM_ALL + 100, ()),
    "ADSB": (mavlink.MAV_DATA_STREAM_ALL + 101, ()),
}
SR_DEFAULTS = {"RAW_SENS": 1, "EXT_STAT": 1, "RC_CHAN": 1, "RAW_CTRL": 1, "POSITION": 1,
               "EXTRA1": 1, "EXTRA2": 1, "EXTRA3": 1, "PARAMS": 10, "ADSB": 5}
ON_REQUEST_ONLY = (mavlink.MAVLINK_MSG_ID_HOME_POSITION, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
SENDABLE = tuple(m for _, (_, ms) in STREAM_GROUPS.items() for m in ms) + ON_REQUEST_ONLY + (
    mavlink.MAVLINK_MSG_ID_HEARTBEAT,
)


class StreamScheduler:
    """Which message is due on which link: SRn_* parameters, message intervals, due times."""

    def __init__(self, params: ParamTable, links: list[Link], now_s: Callable[[], float]) -> None:
        self.params = params
        self.links = links
        self._now_s = now_s

    def add_sr_params(self, i: int) -> None:
        """SRi_* parameters of link ``i`` (ArduPlane defaults), if not there yet."""
        if f"SR{i}_EXTRA1" in self.params:
            return
        for group, rate in SR_DEFAULTS.items():
            self.params.add(f"SR{i}_{group}", rate, 0, 50, "Hz (stream group rate)",
                            on_set=lambda v, i=i, g=group: self.sr_changed(i, g, v))

    def init_link(self, link: Link) -> None:
        """Schedule a new link's streams from its SR parameters, and the 1 Hz heartbeat."""
        self.add_sr_params(link.index)
        for group in STREAM_GROUPS:
            self.sr_changed(link.index, group, self.params[f"SR{link.index}_{group}"])
        self.set_interval(link, mavlink.MAVLINK_MSG_ID_HEARTBEAT, 1_000_000)

    def sr_changed(self, link_index: int, group: str, rate_hz: float) -> None:
        for link in self.links:
            if link.index != link_index:
                continue
            for msgid in STREAM_GROUPS[group][1]:
                self.set_interval(link, msgid, 0 if rate_hz <= 0 else int(1e6 / rate_hz))

    def set_interval(self, link: Link, msgid: int, interval_us: int) -> None:
        """Send ``msgid`` on ``link`` every ``interval_us`` from now (<= 0: never)."""
        if interval_us <= 0:
            link.intervals_us.pop(msgid, None)
            link.next_due_us.pop(msgid, None)
        else:
            link.intervals_us[msgid] = interval_us
            link.next_due_us[msgid] = int(self._now_s() * 1e6)

    def default_interval_us(self, link: Link, msgid: int) -> int:
        for group, (_, msgs) in STREAM_GROUPS.items():
            if msgid in msgs:
                rate = self.params[f"SR{link.index}_{group}"]
                return 0 if rate <= 0 else int(1e6 / rate)
        return 0

    def message_interval(self, link: Link, msgid_f: float, interval_f: float) -> int:
        """MAV_CMD_SET_MESSAGE_INTERVAL: the MAV_RESULT."""
        if not (math.isfinite(msgid_f) and math.isfinite(interval_f)):
            return mavlink.MAV_RESULT_DENIED
        msgid, interval_us = int(msgid_f), int(interval_f)
        if msgid not in SENDABLE or msgid == mavlink.MAVLINK_MSG_ID_HEARTBEAT:
            return mavlink.MAV_RESULT_DENIED
        if interval_us == 0:
            interval_us = self.default_interval_us(link, msgid)
        elif interval_us < 0:
            interval_us = 0
        self.set_interval(link, msgid, max(0, interval_us))
        return mavlink.MAV_RESULT_ACCEPTED

    def request_data_stream(self, link: Link, stream_id: int, rate_hz: int,
                            start_stop: int) -> None:
        """REQUEST_DATA_STREAM as ``GCS_MAVLINK::handle_request_data_stream``: start_stop 1
        sets the rate, 0 stops, anything else is ignored; MAV_DATA_STREAM_ALL sets every group
        but PARAMS. Setting a group's SR parameter re-initialises the interval of each of its
        messages (``initialise_message_intervals_for_stream``): a stream request overrides an
        earlier SET_MESSAGE_INTERVAL of a message in that group, and a later
        SET_MESSAGE_INTERVAL overrides the stream rate for its message."""
        if start_stop not in (0, 1):
            return
        rate = max(0, min(50, int(rate_hz))) if start_stop == 1 else 0
        for group, (group_id, _) in STREAM_GROUPS.items():
            if stream_id in (mavlink.MAV_DATA_STREAM_ALL, group_id) and group != "PARAMS":
                self.params.set(f"SR{link.index}_{group}", rate)

    @staticmethod
    def due(link: Link, t_us: int, half_frame_us: int) -> list[int]:
        """The messages due on ``link`` at ``t_us`` (their next due times advanced)."""
        out = []
        for msgid, interval in link.intervals_us.items():
            due = link.next_due_us.get(msgid, t_us)
            if t_us + half_frame_us >= due:
                out.append(msgid)
                due += interval
                if due + half_frame_us <= t_us:
                    due = t_us + interval
                link.next_due_us[msgid] = due
        return out
