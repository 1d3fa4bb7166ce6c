"""What the fake vehicle does with each message it receives (ArduPilot's ``handle_*``).

- RC_CHANNELS_OVERRIDE only from sysid == SYSID_MYGCS (semantics in ``plant_bridge.rc``).
- COMMAND_LONG / COMMAND_INT with COMMAND_ACK: ARM_DISARM, DO_SET_MODE, SET_MESSAGE_INTERVAL
  (unknown message: DENIED), REQUEST_MESSAGE (unknown: FAILED), REQUEST_AUTOPILOT_CAPABILITIES;
  anything else UNSUPPORTED. SET_MODE is acked with command = 11 (the message id), as ArduPilot.
- Parameters: PARAM_REQUEST_LIST queues the whole table; PARAM_REQUEST_READ of an unknown
  name is not answered (as ArduPilot); PARAM_SET replies go to all links with param_index = -1
  (65535), as ``GCS::send_parameter_value``, with the unchanged value if the set was refused.
- REQUEST_DATA_STREAM sets the SR parameters of the link it came on.
- TIMESYNC with tc1 = 0 (a request) is answered at once on the link and address it came
  from, as ``GCS_MAVLINK::handle_timesync``: tc1 = the vehicle's clock when it handled the
  request (ArduPilot: the request's receipt time, ``AP_HAL::micros64()``, the clock of
  ATTITUDE.time_boot_ms), in ns; ts1 = the request's ts1. Here that clock is the sim time of
  the frame, the clock of every stamp the vehicle sends: it advances in whole frames (within a
  frame it stands still, and in lockstep it waits for the companion). A request comes through
  the uplink impairment and its answer through the downlink's, as every other message. An
  answer (tc1 != 0) is ignored (the vehicle sends no requests).
- The mission protocol, for every mission type (mission, fence, rally): the vehicle stores no
  items. MISSION_REQUEST_LIST -> MISSION_COUNT 0; an upload (MISSION_COUNT) of 0 items or a
  MISSION_CLEAR_ALL -> MISSION_ACK ACCEPTED; an upload of items -> MISSION_ACK NO_SPACE (refused:
  ArduPilot's answer when a mission exceeds its storage); MISSION_REQUEST(_INT) for an item ->
  MISSION_ACK INVALID_SEQUENCE.
"""

from __future__ import annotations

import math
from operator import attrgetter
from typing import Protocol

from plant_bridge.link_counters import Counters
from plant_bridge.link_impairment import Impairment
from plant_bridge.mavlink_wire import Link, mavlink
from plant_bridge.modes import ModesAndArming
from plant_bridge.params import ParamTable
from plant_bridge.rc import UINT16_MAX, RcOverrides
from plant_bridge.streams import SENDABLE, StreamScheduler

_CHANNELS = attrgetter(*(f"chan{i}_raw" for i in range(1, 19)))
"""An RC_CHANNELS_OVERRIDE's chan1_raw..chan18_raw (pymavlink sets every one)."""


class Vehicle(Protocol):
    """What the handlers read and change of the vehicle (the autopilot face)."""

    params: ParamTable
    counters: Counters
    modes: ModesAndArming
    streams: StreamScheduler
    overrides: RcOverrides
    impairment: Impairment
    links: list[Link]
    sysid: int
    t_s: float
    last_rc_s: float
    answers: int
    answers_since_publish: int

    def send_message(self, link: Link, msgid: int, addr: tuple | None = None) -> None: ...
    def statustext(self, severity: int, text: str) -> None: ...


def _param_name(m: object) -> str:
    pid = m.param_id.decode("ascii", "replace") if isinstance(m.param_id, bytes) else m.param_id
    return pid.rstrip("\x00")


class MessageHandlers:
    """Dispatches each decoded message to its handler on the face ``v``."""

    def __init__(self, v: Vehicle) -> None:
        self.v = v
        self._by_type = {
            "RC_CHANNELS_OVERRIDE": self.handle_rc_override,
            "COMMAND_LONG": self.handle_command_long,
            "COMMAND_INT": self.handle_command_int,
            "SET_MODE": self.handle_set_mode,
            "PARAM_REQUEST_LIST": self.handle_param_request_list,
            "PARAM_REQUEST_READ": self.handle_param_request_read,
            "PARAM_SET": self.handle_param_set,
            "REQUEST_DATA_STREAM": self.handle_request_data_stream,
            "TIMESYNC": self.handle_timesync,
            "MISSION_REQUEST_LIST": self.handle_mission_request_list,
            "MISSION_COUNT": self.handle_mission_count,
            "MISSION_CLEAR_ALL": self.handle_mission_clear_all,
            "MISSION_REQUEST_INT": self.handle_mission_request,
            "MISSION_REQUEST": self.handle_mission_request,
        }

    def handle(self, link: Link, m: object, addr: tuple | None) -> None:
        handler = self._by_type.get(m.get_type())
        if handler is not None:
            handler(link, m, addr)

    def _for_us(self, target_system: int, target_component: int | None = None) -> bool:
        ok = target_system in (0, self.v.sysid) and (
            target_component is None or target_component in (0, mavlink.MAV_COMP_ID_AUTOPILOT1))
        if not ok:
            self.v.counters.not_for_us += 1
        return ok

    def _ack(self, link: Link, addr: tuple | None, m: object, command: int, result: int) -> None:
        link.send(link.mav.command_ack_encode(command, result, 0, 0, m.get_srcSystem(),
                                              m.get_srcComponent()), addr)

    # ------------------------------------------------------------------ RC
    def handle_rc_override(self, link: Link, m: object, addr: tuple | None) -> None:
        v = self.v
        if m.get_srcSystem() != int(v.params["SYSID_MYGCS"]):
            v.counters.overrides_wrong_sysid += 1
            return
        if not self._for_us(m.target_system, m.target_component):
            return
        v.overrides.apply(_CHANNELS(m), v.t_s)
        v.last_rc_s = v.t_s
        v.counters.overrides_accepted += 1
        v.answers_since_publish += 1
        if not v.impairment.active:
            v.answers += 1

    # ------------------------------------------------------------------ commands
    def handle_command_long(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system, m.target_component):
            params = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)
            self._command(link, addr, m, m.command, params)

    def handle_command_int(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system, m.target_component):
            params = (m.param1, m.param2, m.param3, m.param4, m.x, m.y, m.z)
            self._command(link, addr, m, m.command, params)

    def handle_set_mode(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system):
            res = self.v.modes.set_mode_common(m.base_mode, m.custom_mode)
            self._ack(link, addr, m, mavlink.MAVLINK_MSG_ID_SET_MODE, res)

    def _command(self, link: Link, addr: tuple | None, m: object, cmd: int,
                 p: tuple[float, ...]) -> None:
        v = self.v
        if cmd == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            res = v.modes.arm_disarm(p[0], p[1])
        elif cmd == mavlink.MAV_CMD_DO_SET_MODE:
            res = v.modes.set_mode_common(int(p[0]) if math.isfinite(p[0]) else 0,
                                          int(p[1]) if math.isfinite(p[1]) else -1)
        elif cmd == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            res = v.streams.message_interval(link, p[0], p[1])
        elif cmd == mavlink.MAV_CMD_REQUEST_MESSAGE:
            res = self._request_message(link, addr, p[0])
        elif cmd == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            res = self._request_message(link, addr, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
        else:
            res = mavlink.MAV_RESULT_UNSUPPORTED
        self._ack(link, addr, m, cmd, res)

    def _request_message(self, link: Link, addr: tuple | None, msgid_f: float) -> int:
        if not math.isfinite(msgid_f) or int(msgid_f) not in SENDABLE:
            return mavlink.MAV_RESULT_FAILED
        self.v.send_message(link, int(msgid_f), addr)
        return mavlink.MAV_RESULT_ACCEPTED

    # ------------------------------------------------------------------ parameters
    def param_value(self, link: Link, name: str, index: int) -> object:
        """PARAM_VALUE of ``name`` (``index`` -1: sent as 65535, an answer to a set)."""
        params = self.v.params
        return link.mav.param_value_encode(name.encode(), params[name],
                                           mavlink.MAV_PARAM_TYPE_REAL32, len(params),
                                           index if index >= 0 else UINT16_MAX)

    def handle_param_request_list(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system, m.target_component):
            link.param_queue = list(range(len(self.v.params)))

    def handle_param_request_read(self, link: Link, m: object, addr: tuple | None) -> None:
        if not self._for_us(m.target_system, m.target_component):
            return
        params = self.v.params
        name = params.name_at(m.param_index) if m.param_index >= 0 else _param_name(m)
        if name is None or name not in params:
            return  # ArduPilot stays silent for unknown parameters
        link.send(self.param_value(link, name, params.index(name)), addr)

    def handle_param_set(self, link: Link, m: object, addr: tuple | None) -> None:
        if not self._for_us(m.target_system, m.target_component):
            return
        v = self.v
        name = _param_name(m)
        if name not in v.params:
            return
        v.params.set(name, float(m.param_value))  # refused: the unchanged value goes back
        for out in v.links:  # GCS::send_parameter_value: all links, index -1
            out.send(self.param_value(out, name, -1))

    def handle_request_data_stream(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system, m.target_component):
            self.v.streams.request_data_stream(link, m.req_stream_id, m.req_message_rate,
                                               m.start_stop)

    def handle_timesync(self, link: Link, m: object, addr: tuple | None) -> None:
        if m.tc1 == 0:
            link.send(link.mav.timesync_encode(int(round(self.v.t_s * 1e6)) * 1000, m.ts1), addr)

    # ------------------------------------------------------------------ missions
    def _mission_ack(self, link: Link, addr: tuple | None, m: object, result: int) -> None:
        link.send(link.mav.mission_ack_encode(m.get_srcSystem(), m.get_srcComponent(), result,
                                              getattr(m, "mission_type", 0)), addr)

    def handle_mission_request_list(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system, m.target_component):
            link.send(link.mav.mission_count_encode(m.get_srcSystem(), m.get_srcComponent(), 0,
                                                    getattr(m, "mission_type", 0)), addr)

    def handle_mission_count(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system, m.target_component):
            if m.count == 0:
                self._mission_ack(link, addr, m, mavlink.MAV_MISSION_ACCEPTED)
            else:
                self.v.statustext(mavlink.MAV_SEVERITY_WARNING,
                                  f"Mission of {m.count} items refused: no storage")
                self._mission_ack(link, addr, m, mavlink.MAV_MISSION_NO_SPACE)

    def handle_mission_clear_all(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system, m.target_component):
            self._mission_ack(link, addr, m, mavlink.MAV_MISSION_ACCEPTED)

    def handle_mission_request(self, link: Link, m: object, addr: tuple | None) -> None:
        if self._for_us(m.target_system, m.target_component):
            self._mission_ack(link, addr, m, mavlink.MAV_MISSION_INVALID_SEQUENCE)
