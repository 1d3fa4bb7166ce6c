"""Reading a flight log into time series on the vehicle's clock.

Three inputs, all read by pymavlink (``mavutil.mavlink_connection``): this project's .tlog (the
companion logs every frame in and out), any ArduPilot or MAVProxy .tlog, and an ArduPilot
DataFlash .bin (other message names: ATT, IMU, AOA, CTUN, TECS, ARSP, BARO, POS, RCOU, MODE, MSG,
ARM, EV, PARM). Before pymavlink sees a file its framing is walked here, so that an empty file, a
file that is not a log and a log whose last frame is cut off each give one clear line
(``ReviewError``) instead of a silent half-review. A truncated log (a crash, a pulled battery)
is reviewed up to its last complete frame only when asked (``allow_truncated``).

Time axis: the vehicle's boot clock, seconds. In a tlog, messages carrying ``time_boot_ms`` from
the vehicle (ATTITUDE, GLOBAL_POSITION_INT) and the companion's NAMED_VALUE_FLOAT (stamped with
vehicle time) and DEBUG_FLOAT_ARRAY (vehicle time in us) keep their own time; every other message
(HEARTBEAT, VFR_HUD, SERVO_OUTPUT_RAW, STATUSTEXT, RC_CHANNELS_OVERRIDE, ...) is placed by
interpolating its tlog wall-clock stamp between ATTITUDE frames. This is the only clock that is
right in lockstep, where wall time and vehicle time run at different rates. In a .bin every
record has TimeUS.

Series (SI, radians): roll, pitch, p, q, r, alpha, beta, airspeed, altitude, pwm_<surface>
(surface = aileron, elevator, throttle, rudder by SERVOn_FUNCTION), the commands bank_cmd,
beta_cmd, airspeed_cmd, altitude_cmd, the reference model bank_ref, beta_ref, every
NAMED_VALUE_FLOAT as ``nv.<name>`` and the weight norm ``W_norm`` (Frobenius norm of every
DEBUG_FLOAT_ARRAY ``lat_W`` column of one instant).
"""

from __future__ import annotations

import contextlib
import io
import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import ReviewError

SURFACES = ("aileron", "elevator", "throttle", "rudder")
# ArduPilot SERVOn_FUNCTION numbers of the four surfaces
SERVO_FUNCTIONS = {4: "aileron", 19: "elevator", 70: "throttle", 21: "rudder"}
DEFAULT_FUNCTIONS = {1: 4, 2: 19, 3: 70, 4: 21}
MAV_AUTOPILOT_INVALID = 8
MAV_MODE_FLAG_SAFETY_ARMED = 128
UNCHANGED = 65535


@dataclass(frozen=True)
class Series:
    t: np.ndarray
    v: np.ndarray

    def at(self, t: np.ndarray) -> np.ndarray:
        """Sample-and-hold onto other times (NaN before the first sample)."""
        i = np.searchsorted(self.t, t, side="right") - 1
        out = self.v[np.clip(i, 0, None)].astype(float)
        out[i < 0] = math.nan
        return out


@dataclass(frozen=True)
class Event:
    t_s: float
    kind: str  # "text", "mode", "armed"
    text: str


@dataclass
class ServoChannel:
    channel: int
    min_pwm: float = 1100.0
    trim_pwm: float = 1500.0
    max_pwm: float = 1900.0
    reversed: bool = False


@dataclass
class FlightLog:
    path: Path
    kind: str  # "tlog" or "bin"
    series: dict[str, Series]
    events: list[Event]
    modes: list[tuple[float, str]]  # (t, mode name) at each change
    armed: list[tuple[float, bool]]  # (t, armed) at each change
    frame_t: np.ndarray  # vehicle attitude frames (unique times)
    frame_answered: np.ndarray | None  # an override in the same frame (tlog with a companion)
    servos: dict[str, ServoChannel]
    counts: dict[str, int]
    vehicle: str = ""
    warnings: list[str] = field(default_factory=list)

    @property
    def t_start(self) -> float:
        return float(self.frame_t[0])

    @property
    def t_end(self) -> float:
        return float(self.frame_t[-1])

    def has(self, name: str) -> bool:
        s = self.series.get(name)
        return s is not None and s.t.size > 0

    def get(self, name: str) -> Series | None:
        return self.series.get(name) if self.has(name) else None


# --- framing checks -----------------------------------------------------------------------

def _tlog_frames(path: Path, data: bytes, allow_truncated: bool
                 ) -> tuple[list[tuple[float, int, bytes]], list[str], bool]:
    """Walk the tlog records (8-byte big-endian stamp in us, then a MAVLink 1 (0xFE) or 2 (0xFD)
    frame): (stamp s, msgid, frame) each, the warnings, and whether the whole file was clean."""
    o, size = 0, len(data)
    frames: list[tuple[float, int, bytes]] = []
    while o < size:
        if size - o < 11:
            return frames, _truncated(path, o, len(frames), allow_truncated), True
        magic = data[o + 8]
        if magic == 0xFD:
            length = 12 + data[o + 9] + (13 if data[o + 10] & 1 else 0)
            msgid = int.from_bytes(data[o + 15:o + 18], "little")
        elif magic == 0xFE:
            length = 8 + data[o + 9]
            msgid = data[o + 13]
        elif not frames:
            raise ReviewError(f"{path}: not a telemetry log (no MAVLink frame after the first "
                              "8-byte timestamp)")
        else:
            return frames, [f"unexpected bytes at offset {o} after {len(frames)} frames: the "
                            "log was read by pymavlink's resynchronizing parser"], False
        if o + 8 + length > size:
            return frames, _truncated(path, o, len(frames), allow_truncated), True
        stamp = int.from_bytes(data[o:o + 8], "big") / 1e6
        frames.append((stamp, msgid, data[o + 8:o + 8 + length]))
        o += 8 + length
    return frames, [], True


def _check_bin_framing(path: Path, data: bytes, allow_truncated: bool) -> list[str]:
    """Walk DataFlash records: 0xA3 0x95, type, body; lengths come from the FMT records."""
    size = len(data)
    if size < 3 or data[0] != 0xA3 or data[1] != 0x95 or data[2] != 0x80:
        raise ReviewError(f"{path}: not a DataFlash log (it does not start with an FMT record)")
    lengths = {0x80: 89}
    o, n = 0, 0
    while o + 3 <= size:
        if data[o] != 0xA3 or data[o + 1] != 0x95:
            rest = data[o:]
            if rest.strip(b"\x00") == b"" or rest.strip(b"\xff") == b"":
                return []  # block-log padding
            return [f"unexpected bytes at offset {o} after {n} records: the rest was "
                    "resynchronized by pymavlink"]
        mtype = data[o + 2]
        length = lengths.get(mtype)
        if length is None:
            return [f"record of undeclared type {mtype} at offset {o}: the rest was skipped"]
        if o + length > size:
            return _truncated(path, o, n, allow_truncated)
        if mtype == 0x80:
            lengths[data[o + 3]] = data[o + 4]
        o += length
        n += 1
    if o < size:
        return _truncated(path, o, n, allow_truncated)
    return []


def _truncated(path: Path, offset: int, n: int, allow: bool) -> list[str]:
    what = f"the log ends inside a frame at byte {offset} (after {n} complete frames)"
    if not allow:
        raise ReviewError(f"{path}: truncated: {what}; pass --allow-truncated to review the "
                          "complete part")
    return [f"truncated: {what}; reviewed up to the last complete frame"]


def _kind(path: Path, data: bytes) -> str:
    suffix = path.suffix.lower()
    if suffix == ".bin":
        return "bin"
    if suffix == ".tlog":
        return "tlog"
    if data[:3] == b"\xa3\x95\x80":
        return "bin"
    return "tlog"


# --- reading ------------------------------------------------------------------------------

def read_log(path: str | Path, allow_truncated: bool = False) -> FlightLog:
    """Read and check one log (``ReviewError`` naming the file if it cannot be reviewed)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise ReviewError(f"{path}: {exc.strerror or exc}") from None
    if not data:
        raise ReviewError(f"{path}: empty file, not a log")
    kind = _kind(path, data)
    if kind == "bin":
        warnings, frames, clean = _check_bin_framing(path, data, allow_truncated), [], True
    else:
        frames, warnings, clean = _tlog_frames(path, data, allow_truncated)
    from pymavlink import DFReader, mavutil

    sink = io.StringIO()  # pymavlink prints its own complaints; they go into the warnings
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            if kind == "bin":
                conn = DFReader.DFReader_binary(str(path))
                log = _BinReader(path).read(conn)
            else:
                reader = _TlogReader(path)
                if clean:
                    log = reader.read_frames(frames)
                else:
                    log = reader.read(mavutil.mavlink_connection(
                        str(path), dialect="ardupilotmega", notimestamps=False))
    except ReviewError:
        raise
    except Exception as exc:  # noqa: BLE001 - pymavlink's failures on bad bytes vary
        raise ReviewError(f"{path}: cannot be read as a {kind} log ({exc})") from None
    log.warnings = warnings + [w for w in sink.getvalue().splitlines() if w.strip()][:5]
    return log


class _Collector:
    """Lists of (time, value) per series name, turned into sorted Series at the end."""

    def __init__(self) -> None:
        self.data: dict[str, list[tuple[float, float]]] = defaultdict(list)

    def add(self, name: str, t: float, v: float) -> None:
        if v is not None and math.isfinite(v):
            self.data[name].append((t, float(v)))

    def series(self) -> dict[str, Series]:
        out = {}
        for name, pairs in self.data.items():
            a = np.asarray(pairs, float)
            order = np.argsort(a[:, 0], kind="stable")
            t, v = a[order, 0], a[order, 1]
            keep = np.append(t[1:] != t[:-1], True)  # one value per instant: the last
            out[name] = Series(t[keep], v[keep])
        return out


def _servos_from_params(params: dict[str, float]) -> dict[str, ServoChannel]:
    servos: dict[str, ServoChannel] = {}
    for n in range(1, 17):
        function = params.get(f"SERVO{n}_FUNCTION", DEFAULT_FUNCTIONS.get(n))
        surface = SERVO_FUNCTIONS.get(int(function)) if function is not None else None
        if surface is None or surface in servos:
            continue
        ch = ServoChannel(n)
        ch.min_pwm = params.get(f"SERVO{n}_MIN", ch.min_pwm)
        ch.max_pwm = params.get(f"SERVO{n}_MAX", ch.max_pwm)
        ch.trim_pwm = params.get(f"SERVO{n}_TRIM", ch.min_pwm if surface == "throttle"
                                 else ch.trim_pwm)
        ch.reversed = bool(params.get(f"SERVO{n}_REVERSED", 0))
        servos[surface] = ch
    return servos


def _mode_name(number: int, vehicle: str) -> str:
    from pymavlink import mavutil

    table = mavutil.mode_mapping_acm if "copter" in vehicle.lower() else mavutil.mode_mapping_apm
    return table.get(int(number), f"MODE{int(number)}")


class _TlogReader:
    def __init__(self, path: Path) -> None:
        self.path = path
        self.c = _Collector()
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
        for stamp, msgid, frame in frames:
            name, handler = handlers.get(msgid, (f"MSGID_{msgid}", None))
            if handler is None:
                self.counts[name] += 1
                continue
            try:
                msg = mav.decode(bytearray(frame))
            except dialect.MAVError:
                self.counts["BAD_DATA"] += 1
                continue
            self.counts[name] += 1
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
            name = _mode_name(custom_mode, self.vehicle)
            if not modes or modes[-1][1] != name:
                modes.append((t, name))
                if len(modes) > 1:
                    events.append(Event(t, "mode", f"mode {name}"))
            if not armed or armed[-1][1] != is_armed:
                armed.append((t, is_armed))
                if len(armed) > 1:
                    events.append(Event(t, "armed", "armed" if is_armed else "disarmed"))
        servos = _servos_from_params(self.params)
        for surface, ch in servos.items():
            s = series.pop(f"servo{ch.channel}", None)
            if s is not None:
                series[f"pwm_{surface}"] = s
        _commands_from_companion(series)
        answered = np.asarray(self.answered, bool) if self.any_override else None
        return FlightLog(self.path, "tlog", series, sorted(events, key=lambda e: e.t_s), modes,
                         armed, frames, answered, servos, dict(self.counts), self.vehicle)


def _commands_from_companion(series: dict[str, Series]) -> None:
    """Commands and reference model from the companion's NAMED_VALUE_FLOAT when present,
    else from the autopilot's own demands (TECS); the autopilot's bank demand stays
    ``nav_roll`` (NAV_CONTROLLER_OUTPUT / CTUN.NavRoll / ATT.DesRoll), named so in the report."""
    for target, names in (("bank_cmd", ("nv.lat_phi_c",)),
                          ("beta_cmd", ("nv.lat_bet_c",)),
                          ("airspeed_cmd", ("nv.lon_V_c", "spdem")),
                          ("altitude_cmd", ("nv.lon_h_c", "hdem")),
                          ("bank_ref", ("nv.lat_phi_r",)), ("beta_ref", ("nv.lat_bet_r",))):
        for name in names:
            if name in series and target not in series:
                series[target] = series[name]
    if "altitude" not in series and "altitude_gpi" in series:
        series["altitude"] = series["altitude_gpi"]


class _BinReader:
    """ArduPilot DataFlash: names as in ArduPlane's LogStructure (degrees where it logs them)."""

    def __init__(self, path: Path) -> None:
        self.path = path

    def read(self, conn) -> FlightLog:
        c = _Collector()
        counts: dict[str, int] = defaultdict(int)
        params: dict[str, float] = {}
        texts: list[tuple[float, str]] = []
        mode_nums: list[tuple[float, int]] = []
        armed: list[tuple[float, bool]] = []
        frames: list[float] = []
        vehicle = ""
        tecs = False
        while True:
            m = conn.recv_match()
            if m is None:
                break
            mtype = m.get_type()
            counts[mtype] += 1
            if mtype in ("FMT", "FMTU", "UNIT", "MULT"):
                continue
            t_us = getattr(m, "TimeUS", None)
            if t_us is None:
                continue
            t = t_us / 1e6
            g = m.to_dict().get
            if mtype == "ATT":
                frames.append(t)
                c.add("roll", t, math.radians(g("Roll")))
                c.add("pitch", t, math.radians(g("Pitch")))
                if g("DesRoll") is not None:
                    c.add("att_des_roll", t, math.radians(g("DesRoll")))
            elif mtype == "IMU" and g("I", 0) == 0:
                for name, key in (("p", "GyrX"), ("q", "GyrY"), ("r", "GyrZ")):
                    c.add(name, t, g(key))
            elif mtype == "AOA":
                c.add("alpha", t, math.radians(g("AOA")))
                c.add("beta", t, math.radians(g("SSA")))
            elif mtype == "CTUN":
                if g("NavRoll") is not None:
                    c.add("nav_roll", t, math.radians(g("NavRoll")))
                if g("As") is not None:
                    c.add("airspeed_ctun", t, g("As"))
            elif mtype == "ARSP" and g("I", 0) == 0:
                c.add("airspeed_arsp", t, g("Airspeed"))
            elif mtype == "TECS":
                tecs = True
                for name, key in (("altitude_tecs", "h"), ("hdem", "hdem"), ("spdem", "spdem")):
                    if g(key) is not None:
                        c.add(name, t, g(key))
            elif mtype == "BARO" and g("I", 0) == 0:
                c.add("altitude_baro", t, g("Alt"))
            elif mtype == "POS":
                c.add("altitude_pos", t, g("Alt"))
            elif mtype == "RCOU":
                for n in range(1, 17):
                    pwm = g(f"C{n}")
                    if pwm:
                        c.add(f"servo{n}", t, float(pwm))
            elif mtype == "MODE":
                mode_nums.append((t, int(g("ModeNum", g("Mode")))))
            elif mtype == "MSG":
                text = str(g("Message", ""))
                texts.append((t, text))
                if not vehicle and text.startswith(("ArduPlane", "ArduCopter", "ArduRover")):
                    vehicle = text.split()[0]
            elif mtype == "ARM":
                armed.append((t, bool(g("ArmState"))))
            elif mtype == "EV" and g("Id") in (10, 11):
                armed.append((t, g("Id") == 10))
            elif mtype == "PARM":
                params[str(g("Name"))] = float(g("Value"))
        if not counts:
            raise ReviewError(f"{self.path}: no DataFlash records (empty or not a log)")
        if not frames:
            raise ReviewError(f"{self.path}: no ATT records: nothing to review")
        series = c.series()
        for target, names in (("airspeed", ("airspeed_ctun", "airspeed_arsp")),
                              ("altitude", (("altitude_tecs",) if tecs else ())
                               + ("altitude_pos", "altitude_baro")),
                              ("nav_roll", ("att_des_roll",))):
            for name in names:
                if name in series and target not in series:
                    series[target] = series[name]
        if "hdem" in series and series.get("altitude") is not series.get("altitude_tecs"):
            del series["hdem"]  # a height demand is only comparable with TECS's own height
        servos = _servos_from_params(params)
        for surface, ch in servos.items():
            s = series.pop(f"servo{ch.channel}", None)
            if s is not None:
                series[f"pwm_{surface}"] = s
        _commands_from_companion(series)
        events = [Event(t, "text", text) for t, text in texts]
        modes: list[tuple[float, str]] = []
        for t, num in mode_nums:
            name = _mode_name(num, vehicle)
            if not modes or modes[-1][1] != name:
                modes.append((t, name))
                events.append(Event(t, "mode", f"mode {name}"))
        arm_changes: list[tuple[float, bool]] = []
        for t, a in sorted(armed):
            if not arm_changes or arm_changes[-1][1] != a:
                arm_changes.append((t, a))
                events.append(Event(t, "armed", "armed" if a else "disarmed"))
        frame_t = np.unique(np.asarray(frames, float))
        return FlightLog(self.path, "bin", series, sorted(events, key=lambda e: e.t_s), modes,
                         arm_changes, frame_t, None, servos, dict(counts), vehicle)
