"""The ArduPlane-like MAVLink face of the fake vehicle: what a companion can see and do.

It follows ArduPlane (sources: ArduPilot ``libraries/GCS_MAVLink/GCS_Common.cpp``, ``GCS.cpp``,
``ArduPlane/GCS_Plane.cpp``, ``ArduPlane/GCS_Mavlink.cpp``, ``ArduPlane/mode_fbwa.cpp``,
``libraries/RC_Channel``) and is split as GCS_MAVLINK is:

- ``mavlink_wire``: the dialect, endpoints, transport, parsing and signing (the only pymavlink
  module of plant_bridge); ``link_counters``: what came in and what was refused;
- ``params`` / ``vehicle_params``: the parameter table and the ArduPlane parameters;
- ``modes``: modes and arming; ``handlers``: what each received message does (``handle_*``);
- ``streams``: SR groups and message intervals; ``telemetry``: the encoder (``send_*``);
- ``rc`` and ``mode_outputs``: PWM scaling, RC overrides, and the commands of a frame.

This class ties them together. Input handling per frame has a wall-time budget
(``input_budget_s``, 40% of a frame by default) so that floods never stall the frame loop.
"""

from __future__ import annotations

import math
import select
import socket
import time
from collections.abc import Iterable

from plant_bridge.aircraft import AircraftPlant, AircraftState, Controls
from plant_bridge.handlers import MessageHandlers
from plant_bridge.link_counters import Counters
from plant_bridge.link_impairment import (
    GCS_REQUEST_PERIOD_S,
    LINK_PARAMS,
    ImpairedDirection,
    Impairment,
)
from plant_bridge.mavlink_wire import Link, mavlink, open_link
from plant_bridge.mode_outputs import mode_controls
from plant_bridge.modes import MODE_MANUAL, ModesAndArming
from plant_bridge.params import ParamTable
from plant_bridge.rc import RcOverrides, RcRange, pwm_to_angle, pwm_to_range
from plant_bridge.stabilizer import Stabilizer
from plant_bridge.streams import StreamScheduler
from plant_bridge.telemetry import fields, truth_values
from plant_bridge.vehicle_params import (
    RC_FUNCTIONS,
    ChannelRanges,
    add_fault_params,
    build_vehicle_params,
)


class AutopilotFace:
    """ArduPlane-like MAVLink autopilot around an ``AircraftPlant``.

    The bridge calls, per frame: ``poll`` (via the clock) to take input, ``controls`` to get the
    commands for the next frame, then ``publish`` after the plant advanced.
    """

    def __init__(
        self,
        plant: AircraftPlant,
        endpoints: Iterable[str],
        *,
        rate_hz: float = 50.0,
        signing_key: bytes | None = None,
        sysid: int = 1,
        start_armed: bool = False,
        start_mode: int = MODE_MANUAL,
        input_budget_s: float | None = None,
        cruise_airspeed_mps: float | None = None,
        seed: int = 0,
    ) -> None:
        """``cruise_airspeed_mps``: the airspeed the stabilizer holds (TRIM_ARSPD_CM); default
        the plant's airspeed at the start (a start on the ground needs one). ``seed`` seeds the
        link impairments."""
        self.plant = plant
        self.rate_hz = float(rate_hz)
        self.frame_us = int(round(1e6 / self.rate_hz))
        self.input_budget_s = (0.4 / self.rate_hz) if input_budget_s is None else input_budget_s
        self.counters = Counters()
        self.sysid = sysid
        self.modes = ModesAndArming(start_mode, start_armed, self.statustext,
                                    on_mode_change=self._reset_stabilizer,
                                    is_airborne=self._airborne)
        self.t_s = 0.0
        self.answers_since_publish = 0
        self.answers = 0
        """RC overrides heard from our ground station (before any uplink impairment)."""
        self.impairment = Impairment()
        self._uplinks: dict[int, ImpairedDirection] = {}
        self._awaiting_answer = False
        self._gcs_next_s: float | None = None
        self.last_rc_s = -math.inf
        self.overrides = RcOverrides()
        self.rc_overrides: tuple[int | None, ...] = (None,) * len(RC_FUNCTIONS)
        """The PWM override in force on the channel of each of ``RC_FUNCTIONS`` (or None) in
        the last ``controls``."""
        self.applied = plant.trim
        self._statustexts: list[tuple[int, str]] = []
        self._signing_key = signing_key
        self._last_state: AircraftState | None = None
        self._truth_second = -1
        self._truth_faults: tuple[float | None, ...] = ()

        s0 = plant.state()
        self.home = (s0.lat_deg, s0.lon_deg, s0.alt_msl_m - s0.alt_agl_m)
        cruise = s0.airspeed_mps if cruise_airspeed_mps is None else cruise_airspeed_mps
        self.stabilizer = Stabilizer(plant.trim, cruise, s0.pitch_rad)
        self.params = ParamTable()
        self._ranges = ChannelRanges(self.params)
        self.links: list[Link] = []
        self.streams = StreamScheduler(self.params, self.links, lambda: self.t_s)
        build_vehicle_params(self.params, cruise, sysid, self._set_sysid, self.stabilizer)
        for i in range(2):  # SR0_* and SR1_* always; SRn_* for the n-th endpoint if more
            self.streams.add_sr_params(i)
        add_fault_params(self.params, plant)
        self._fault_names = tuple(plant.faults())
        for name, spec in LINK_PARAMS.items():
            self.params.add(name, spec.default, spec.minimum, spec.maximum, spec.doc,
                            on_set=lambda v, n=name: self._set_link_param(n, v))
        self.handlers = MessageHandlers(self)
        try:
            for i, spec in enumerate(endpoints):
                link = open_link(spec, i, sysid, self.counters)
                link.downlink = ImpairedDirection(self.impairment, f"{seed}/{i}/down")
                self._uplinks[i] = ImpairedDirection(self.impairment, f"{seed}/{i}/up")
                self.links.append(link)
                self.streams.init_link(link)
                if signing_key is not None:
                    link.setup_signing(signing_key)
        except ValueError:
            self.close()
            raise
        if not self.links:
            raise ValueError("at least one --out endpoint is needed")

    # ----------------------------------------------------------------- state
    @property
    def mode(self) -> int:
        return self.modes.mode

    @property
    def armed(self) -> bool:
        return self.modes.armed

    def set_mode(self, mode: int) -> None:
        """Enter MANUAL or FBWA (ValueError for any other number)."""
        self.modes.set_mode(mode)

    def is_flying(self) -> bool:
        """Armed and airborne."""
        return self.modes.is_flying()

    def _airborne(self) -> bool:
        s = self._last_state or self.plant.state()
        return s.alt_agl_m > 5.0 and s.airspeed_mps > 5.0

    def _reset_stabilizer(self) -> None:
        self.stabilizer.reset()

    def _set_sysid(self, v: float) -> None:
        self.sysid = int(v)
        for link in self.links:
            link.mav.srcSystem = self.sysid

    def _set_link_param(self, name: str, v: float) -> None:
        if name == "SIM_GCS_STRMRATE":
            self._gcs_next_s = self.t_s if v > 0 else None
        else:
            self.impairment.set(name, v)

    def set_link_param(self, name: str, value: float) -> None:
        """Set a ``LINK_PARAMS`` parameter (ValueError, one line, for a bad value)."""
        spec = LINK_PARAMS[name]
        if not self.params.set(name, value):
            raise ValueError(f"{name} = {value:g} is outside {spec.minimum:g}..{spec.maximum:g}")

    def answered(self) -> bool:
        """The companion has answered the last frame it could see (lockstep pacing): an
        override since the last publish; on an impaired link, since the last ATTITUDE that
        left the vehicle (or none left since)."""
        if self.impairment.active:
            return not self._awaiting_answer
        return self.answers_since_publish > 0

    def heard_override(self, m: object) -> bool:
        """``m`` is an RC override from our ground station, for us."""
        return (m.get_type() == "RC_CHANNELS_OVERRIDE"
                and m.get_srcSystem() == int(self.params["SYSID_MYGCS"])
                and m.target_system in (0, self.sysid))

    def truth(self) -> dict[str, float]:
        return self.plant.truth()

    def servo_ranges(self) -> dict[int, RcRange]:
        """SERVOn_* of outputs 1-8, by output number."""
        return self._ranges.current().servo

    def rc_in(self, ch: int) -> int | None:
        """The PWM override in force on RC channel ``ch`` (1-based), or None."""
        return self.overrides.active(ch, self.t_s, self.params["RC_OVERRIDE_TIME"])

    def rc_in_all(self) -> list[int]:
        """The PWM override in force on RC channels 1-18, 0 where none."""
        return self.overrides.all_active(self.t_s, self.params["RC_OVERRIDE_TIME"])

    def overridden(self, fn: str) -> int | None:
        """The PWM override in force on the channel RCMAP_<fn> names, or None."""
        return self.rc_in(int(self.params[f"RCMAP_{fn}"]))

    def statustext(self, severity: int, text: str) -> None:
        """Queue a STATUSTEXT to all links (sent at the next publish)."""
        self._statustexts.append((severity, text[:50]))

    def send_message(self, link: Link, msgid: int, addr: tuple | None = None) -> None:
        """Send message ``msgid`` on ``link`` (to ``addr``) as it is now."""
        link.send_fields(msgid, fields(msgid, self, self._last_state or self.plant.state()), addr)

    # ----------------------------------------------------------------- receiving
    def poll(self, timeout_s: float) -> None:
        """Wait up to ``timeout_s`` for input, then handle what arrived within the budget."""
        socks: dict[socket.socket, Link] = {}
        for link in self.links:
            if link.alive:
                for s in link.sockets():
                    socks[s] = link
        pipes = [link for link in self.links if link.alive and link.kind == "pipe"]
        if pipes:
            # an in-memory pipe has no socket to select on: wait on the first pipe, then take
            # whatever the sockets hold without waiting
            pipes[0].conn.select(max(0.0, timeout_s))
            timeout_s = 0.0
        elif not socks:
            if timeout_s > 0:
                time.sleep(timeout_s)
            return
        try:
            ready, _, _ = select.select(list(socks), [], [], max(0.0, timeout_s)) if socks \
                else ([], [], [])
        except (OSError, ValueError):
            return
        deadline = time.monotonic() + self.input_budget_s
        for link in pipes:
            self._drain(link, deadline)
        for s in ready:
            self._drain(socks[s], deadline)

    def _drain(self, link: Link, deadline: float) -> None:
        while True:
            if time.monotonic() > deadline:
                self.counters.budget_exhausted += 1
                return
            data, addr = link.recv()
            if data is None:
                return
            self.counters.datagrams += 1
            for m in link.parse(data):
                if self.impairment.active and m.get_type() != "HEARTBEAT":
                    if self.heard_override(m):
                        self.answers += 1
                        self._awaiting_answer = False
                    self._uplinks[link.index].submit(self.t_s, len(m.get_msgbuf()),
                                                     m.get_msgId(), (link, m, addr))
                else:
                    self._handle(link, m, addr)
            if link.kind in ("tcp", "tcpin") and len(data) < 4096:
                return

    def _handle(self, link: Link, m: object, addr: tuple | None) -> None:
        try:
            self.handlers.handle(link, m, addr)
        except Exception:  # noqa: BLE001 - malformed field values must never stop the vehicle
            self.counters.parser_exceptions += 1

    # ----------------------------------------------------------------- control
    def controls(self, state: AircraftState, dt_s: float) -> Controls:
        """Commands for the next frame from mode, overrides and the stabilizer (after the
        impaired uplink delivered what is due)."""
        self._last_state = state
        due_by = self.t_s + self.frame_us / 2e6
        for uplink in self._uplinks.values():
            for link, m, addr in uplink.due(due_by):
                self._handle(link, m, addr)
        ranges = self._ranges.current()
        t_s, timeout_s, active = self.t_s, self.params["RC_OVERRIDE_TIME"], self.overrides.active
        self.rc_overrides = tuple(active(ch, t_s, timeout_s) for ch in ranges.rc_channels)
        norm = {}
        for fn, ch, pwm in zip(RC_FUNCTIONS, ranges.rc_channels, self.rc_overrides, strict=True):
            if pwm is None:
                norm[fn] = None
            else:
                r = ranges.rc[ch]
                norm[fn] = pwm_to_range(pwm, r) if fn == "THROTTLE" else pwm_to_angle(pwm, r)
        self.applied = mode_controls(self.mode, self.armed, norm, self.params, self.stabilizer,
                                     state, dt_s)
        return self.applied

    # ----------------------------------------------------------------- publishing
    def publish(self, state: AircraftState, t_s: float) -> None:
        """Send what is due at sim time ``t_s`` on every link (and queued replies)."""
        self.t_s = t_s
        self._last_state = state
        self.answers_since_publish = 0
        t_us = int(round(t_s * 1e6))
        half = self.frame_us // 2
        if self._gcs_next_s is not None and t_s >= self._gcs_next_s:
            self._gcs_next_s = t_s + GCS_REQUEST_PERIOD_S
            rate = int(self.params["SIM_GCS_STRMRATE"])
            for link in self.links:
                self.streams.request_data_stream(link, mavlink.MAV_DATA_STREAM_ALL, rate, 1)
        texts, self._statustexts = self._statustexts, []
        for link in self.links:
            link.clock_s = t_s
            if not link.alive:
                continue
            for sev, text in texts:
                link.send_fields(mavlink.MAVLINK_MSG_ID_STATUSTEXT, (sev, text.encode()))
            for msgid in self.streams.due(link, t_us, half):
                link.send_fields(msgid, fields(msgid, self, state))
            for _ in range(min(len(link.param_queue), 25)):
                i = link.param_queue.pop(0)
                name = self.params.name_at(i)
                if name is not None:
                    link.send(self.handlers.param_value(link, name, i))
        self._publish_truth(t_s)
        for link in self.links:
            if mavlink.MAVLINK_MSG_ID_ATTITUDE in link.flush(t_s + half / 1e6):
                self._awaiting_answer = True

    def _publish_truth(self, t_s: float) -> None:
        """The plant's truth for reviews as NAMED_VALUE_FLOAT (``telemetry.truth_values``),
        once a second of sim time and at once when a fault changes."""
        truth = self.plant.truth()
        faults = tuple(map(truth.get, self._fault_names))
        if int(t_s) == self._truth_second and faults == self._truth_faults:
            return
        self._truth_second, self._truth_faults = int(t_s), faults
        boot_ms = int(round(t_s * 1000)) & 0xFFFFFFFF
        values = truth_values(truth, self._fault_names)
        for link in self.links:
            if link.alive:
                for name, v in values.items():
                    link.send_fields(mavlink.MAVLINK_MSG_ID_NAMED_VALUE_FLOAT,
                                     (boot_ms, name.encode(), float(v)))

    # ----------------------------------------------------------------- shutdown
    def close(self) -> None:
        """Close every endpoint (idempotent)."""
        for link in self.links:
            link.close()

