"""A telemetry log (.tlog) read into a ``FlightLog``: from walked frames (fast) or through
pymavlink's resynchronizing reader; the time axis as ``logs`` describes it."""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from pathlib import Path

import numpy as np

from . import ReviewError
from .decimate import BROWSER_POINTS
from .flightlog import (
    Collector,
    Event,
    FlightLog,
    Series,
    commands_from_companion,
    mode_name,
    servos_from_params,
)

MAV_AUTOPILOT_INVALID = 8
MAV_MODE_FLAG_SAFETY_ARMED = 128
UNCHANGED = 65535
BROWSER_STRIDE_RESYNC = 20  # a resynchronised tlog keeps every 20th message for the browser


class TlogReader:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.c = Collector()
        self.counts: dict[str, int] = defaultdict(int)
        self.params: dict[str, float] = {}
        self.vehicle_id: tuple[int, int] | None = None
        self.clock: list[tuple[float, float]] = []  # (tlog stamp, vehicle time)
        self.stamped: list[tuple[str, float, float]] = []  # (name, stamp, value) to place
        self.texts: list[tuple[float, str, bool]] = []  # (stamp, text, from the vehicle)
        self.heartbeats: list[tuple[float, int, bool, int]] = []
        self.frames: list[float] = []
        self.answered: list[bool] = []
        self.any_override = False
        self.weights: dict[int, dict[int, float]] = defaultdict(dict)
        self.vehicle = ""
        self.browse: dict[str, list[tuple[float, dict]]] = defaultdict(list)

    def read(self, conn) -> FlightLog:
        """Through pymavlink's file reader (resynchronizes after garbage; slower)."""
        while True:
            msg = conn.recv_match()
            if msg is None:
                break
            mtype = msg.get_type()
            if mtype == "BAD_DATA":
                continue
            self.counts[mtype] += 1
            if self.counts[mtype] % BROWSER_STRIDE_RESYNC == 1:
                self.browse[mtype].append((float(msg._timestamp), msg.to_dict()))
            handler = getattr(self, f"_on_{mtype}", None)
            if handler is not None:
                handler(msg, float(msg._timestamp))
        return self._checked()

    def read_frames(self, frames: list[tuple[float, int, bytes]]) -> FlightLog:
        """From well-framed records: only the messages reviewed are decoded (pymavlink's
        decoder, CRC checked); the others are only counted."""
        from pymavlink.dialects.v20 import ardupilotmega as dialect

        mav = dialect.MAVLink(None)
        handlers = {}
        for msgid, cls in dialect.mavlink_map.items():
            handler = getattr(self, f"_on_{cls.msgname}", None)
            handlers[msgid] = (cls.msgname, handler)
        per_id = Counter(msgid for _, msgid, _ in frames)
        stride = {i: max(1, -(-n // BROWSER_POINTS)) for i, n in per_id.items()}
        seen: dict[int, int] = defaultdict(int)
        for stamp, msgid, frame in frames:
            name, handler = handlers.get(msgid, (f"MSGID_{msgid}", None))
            k = seen[msgid]
            seen[msgid] = k + 1
            browse = k % stride[msgid] == 0 and msgid in dialect.mavlink_map
            if handler is None and not browse:
                self.counts[name] += 1
                continue
            try:
                msg = mav.decode(bytearray(frame))
            except dialect.MAVError:
                self.counts["BAD_DATA"] += 1
                continue
            self.counts[name] += 1
            if browse:
                self.browse[name].append((stamp, msg.to_dict()))
            if handler is not None:
                handler(msg, stamp)
        self.counts.pop("BAD_DATA", None)
        return self._checked()

    def _checked(self) -> FlightLog:
        if not self.counts:
            raise ReviewError(f"{self.path}: no MAVLink messages (empty or not a log)")
        if not self.clock:
            raise ReviewError(f"{self.path}: no ATTITUDE from a vehicle: nothing to review")
        return self._finish()

    # vehicle clock
    def _is_vehicle(self, msg) -> bool:
        if self.vehicle_id is None:
            return msg.get_srcComponent() != 191  # before a heartbeat: anything but a companion
        return (msg.get_srcSystem(), msg.get_srcComponent()) == self.vehicle_id

    def _on_HEARTBEAT(self, msg, stamp: float) -> None:
        if msg.autopilot == MAV_AUTOPILOT_INVALID or msg.type in (6, 18, 26):  # GCS, onboard
            return
        if self.vehicle_id is None:
            self.vehicle_id = (msg.get_srcSystem(), msg.get_srcComponent())
            self.vehicle = {1: "fixed wing", 2: "quadrotor"}.get(msg.type, f"type {msg.type}")
            if msg.type in (2, 3, 4, 13, 14, 15):
                self.vehicle = "copter"
        if self._is_vehicle(msg):
            armed = bool(msg.base_mode & MAV_MODE_FLAG_SAFETY_ARMED)
            self.heartbeats.append((stamp, int(msg.custom_mode), armed, int(msg.type)))

    def _on_ATTITUDE(self, msg, stamp: float) -> None:
        if not self._is_vehicle(msg):
            return
        t = msg.time_boot_ms / 1000.0
        if self.clock and t < self.clock[-1][1]:
            return  # a reboot or a stale resend: keep one monotone clock
        if not self.frames or t > self.frames[-1]:
            self.frames.append(t)
            self.answered.append(False)
        self.clock.append((stamp, t))
        for name, v in (("roll", msg.roll), ("pitch", msg.pitch), ("p", msg.rollspeed),
                        ("q", msg.pitchspeed), ("r", msg.yawspeed)):
            self.c.add(name, t, v)

    def _on_GLOBAL_POSITION_INT(self, msg, stamp: float) -> None:
        if self._is_vehicle(msg):
            self.c.add("altitude_gpi", msg.time_boot_ms / 1000.0, msg.alt / 1000.0)

    def _on_VFR_HUD(self, msg, stamp: float) -> None:
        if self._is_vehicle(msg):
            self.stamped += [("airspeed", stamp, msg.airspeed), ("altitude", stamp, msg.alt)]

    def _on_AOA_SSA(self, msg, stamp: float) -> None:
        if self._is_vehicle(msg):
            self.stamped += [("alpha", stamp, math.radians(msg.AOA)),
                             ("beta", stamp, math.radians(msg.SSA))]

    def _on_NAV_CONTROLLER_OUTPUT(self, msg, stamp: float) -> None:
        if self._is_vehicle(msg):
            self.stamped.append(("nav_roll", stamp, math.radians(msg.nav_roll)))

    def _on_SERVO_OUTPUT_RAW(self, msg, stamp: float) -> None:
        if self._is_vehicle(msg) and msg.port == 0:
            for n in range(1, 17):
                pwm = getattr(msg, f"servo{n}_raw", 0)
                if pwm:
                    self.stamped.append((f"servo{n}", stamp, float(pwm)))

    def _on_PARAM_VALUE(self, msg, stamp: float) -> None:
        name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode()
        self.params[name.rstrip("\x00")] = float(msg.param_value)

    def _on_STATUSTEXT(self, msg, stamp: float) -> None:
        text = msg.text if isinstance(msg.text, str) else msg.text.decode(errors="replace")
        text = text.rstrip("\x00")
        chunk = getattr(msg, "chunk_seq", 0)
        if chunk and self.texts:  # a MAVLink 2 long text continues the previous one
            self.texts[-1] = (self.texts[-1][0], self.texts[-1][1] + text, self.texts[-1][2])
        else:
            self.texts.append((stamp, text, self._is_vehicle(msg)))

    def _on_NAMED_VALUE_FLOAT(self, msg, stamp: float) -> None:
        name = msg.name if isinstance(msg.name, str) else msg.name.decode()
        self.c.add(f"nv.{name.rstrip(chr(0))}", msg.time_boot_ms / 1000.0, msg.value)

    def _on_DEBUG_FLOAT_ARRAY(self, msg, stamp: float) -> None:
        name = msg.name if isinstance(msg.name, str) else msg.name.decode()
        if name.rstrip("\x00") == "lat_W":
            self.weights[int(msg.time_usec)][int(msg.array_id)] = float(
                np.sum(np.square(np.asarray(msg.data, float))))

    def _on_RC_CHANNELS_OVERRIDE(self, msg, stamp: float) -> None:
        if self.vehicle_id is not None and msg.target_system != self.vehicle_id[0]:
            return
        values = [getattr(msg, f"chan{n}_raw") for n in range(1, 9)]
        if any(v not in (0, UNCHANGED) for v in values):  # a release (0) is not control
            self.any_override = True
            if self.answered:
                self.answered[-1] = True

    def _finish(self) -> FlightLog:
        clock = np.asarray(self.clock, float)
        stamps, vt = clock[:, 0], clock[:, 1]
        keep = np.append(True, np.diff(stamps) > 0)
        stamps, vt = stamps[keep], vt[keep]

        frames = np.asarray(self.frames, float)

        def place(s: float, answer: bool = False) -> float:
            """Vehicle messages: the nearest frame to the interpolated time (a frame's
            telemetry leaves together); the companion's: the frame it answers (the last
            ATTITUDE before it). Outside the frames: the wall-clock offset."""
            if s <= stamps[0]:
                return float(vt[0] - (stamps[0] - s))
            if s >= stamps[-1]:
                return float(vt[-1] + (s - stamps[-1]))
            t = float(np.interp(s, stamps, vt))
            i = int(np.searchsorted(frames, t, side="right")) - 1
            if answer or i + 1 >= frames.size:
                return float(frames[max(i, 0)])
            return float(frames[i] if t - frames[i] <= frames[i + 1] - t else frames[i + 1])

        for name, s, v in self.stamped:
            self.c.add(name, place(s), v)
        for t_us, cols in self.weights.items():
            self.c.add("W_norm", t_us / 1e6, math.sqrt(sum(cols.values())))
        series = self.c.series()
        events = [Event(place(s, answer=not vehicle), "text", text)
                  for s, text, vehicle in self.texts]
        modes: list[tuple[float, str]] = []
        armed: list[tuple[float, bool]] = []
        for s, custom_mode, is_armed, _ in self.heartbeats:
            t = place(s)
            name = mode_name(custom_mode, self.vehicle)
            if not modes or modes[-1][1] != name:
                modes.append((t, name))
                if len(modes) > 1:
                    events.append(Event(t, "mode", f"mode {name}"))
            if not armed or armed[-1][1] != is_armed:
                armed.append((t, is_armed))
                if len(armed) > 1:
                    events.append(Event(t, "armed", "armed" if is_armed else "disarmed"))
        servos = servos_from_params(self.params)
        for surface, ch in servos.items():
            s = series.pop(f"servo{ch.channel}", None)
            if s is not None:
                series[f"pwm_{surface}"] = s
        commands_from_companion(series)
        answered = np.asarray(self.answered, bool) if self.any_override else None
        messages = {}
        for name, rows in self.browse.items():
            t = np.asarray([place(st) for st, _ in rows])
            fields = {k for k, v in rows[0][1].items() if isinstance(v, int | float)
                      and not isinstance(v, bool)}
            messages[name] = {
                f: Series(t, np.asarray([float(r.get(f, math.nan)) for _, r in rows]))
                for f in sorted(fields)}
        return FlightLog(self.path, "tlog", series, sorted(events, key=lambda e: e.t_s), modes,
                         armed, frames, answered, servos, dict(self.counts), self.vehicle,
                         self.vehicle_id[0] if self.vehicle_id else None,
                         params=dict(self.params), messages=messages)

