"""Reading a flight log into time series on the vehicle's clock.

Four inputs: this project's .tlog (the companion logs every frame in and out) and any ArduPilot
or MAVProxy .tlog, decoded by pymavlink; an ArduPilot DataFlash .bin, read by ``dataflash``
(ATT, IMU, AOA, CTUN, TECS, ARSP, BARO, POS, GPS, RCOU, MODE, MSG, ARM, EV, PARM); a PX4 .ulg,
read by ``ulog`` (pyulog). Before a decoder sees a file its framing is walked here, so that an
empty file and a file that is not a log each give one clear line (``ReviewError``) instead of a
silent half-review. A truncated log (a crash, a pulled battery) is reviewed up to its last
complete frame, with a warning saying how many bytes were cut (refused with
``refuse_truncated``). Every message type's numeric fields are kept, decimated to
BROWSER_POINTS samples, for the report's message browser; parameters (PARM, PARAM_VALUE) with
their defaults where the log holds them (PARM.Default).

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
from collections import Counter, defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import ReviewError
from .dataflash import DataFlash, read_dataflash
from .decimate import BROWSER_POINTS, decimate

SURFACES = ("aileron", "elevator", "throttle", "rudder")
# ArduPilot SERVOn_FUNCTION numbers of the four surfaces
SERVO_FUNCTIONS = {4: "aileron", 19: "elevator", 70: "throttle", 21: "rudder"}
DEFAULT_FUNCTIONS = {1: 4, 2: 19, 3: 70, 4: 21}
MAV_AUTOPILOT_INVALID = 8
MAV_MODE_FLAG_SAFETY_ARMED = 128
UNCHANGED = 65535
BROWSER_STRIDE_RESYNC = 20  # a resynchronised tlog keeps every 20th message for the browser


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
    sysid: int | None = None  # the vehicle's MAVLink system id (tlog)
    warnings: list[str] = field(default_factory=list)
    params: dict[str, float] = field(default_factory=dict)  # PARM / PARAM_VALUE, last value
    param_defaults: dict[str, float] = field(default_factory=dict)  # where the log says
    messages: dict[str, dict[str, Series]] = field(default_factory=dict)  # browser fields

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

def _tlog_frames(path: Path, data: bytes, refuse_truncated: bool
                 ) -> tuple[list[tuple[float, int, bytes]], list[str], bool]:
    """Walk the tlog records (8-byte big-endian stamp in us, then a MAVLink 1 (0xFE) or 2 (0xFD)
    frame): (stamp s, msgid, frame) each, the warnings, and whether the whole file was clean."""
    o, size = 0, len(data)
    frames: list[tuple[float, int, bytes]] = []
    while o < size:
        if size - o < 11:
            return frames, _truncated(path, o, len(frames), refuse_truncated, size), True
        magic = data[o + 8]
        if magic == 0xFD:
            length = 12 + data[o + 9] + (13 if data[o + 10] & 1 else 0)
            msgid = int.from_bytes(data[o + 15:o + 18], "little")
        elif magic == 0xFE:
            if size - o < 14:
                return frames, _truncated(path, o, len(frames), refuse_truncated, size), True
            length = 8 + data[o + 9]
            msgid = data[o + 13]
        elif not frames:
            raise ReviewError(f"{path}: not a telemetry log (no MAVLink frame after the first "
                              "8-byte timestamp)")
        else:
            return frames, [f"unexpected bytes at offset {o} after {len(frames)} frames: the "
                            "log was read by pymavlink's resynchronizing parser"], False
        if o + 8 + length > size:
            return frames, _truncated(path, o, len(frames), refuse_truncated, size), True
        stamp = int.from_bytes(data[o:o + 8], "big") / 1e6
        frames.append((stamp, msgid, data[o + 8:o + 8 + length]))
        o += 8 + length
    return frames, [], True


def _truncated(path: Path, offset: int, n: int, refuse: bool, size: int) -> list[str]:
    what = (f"the log ends inside a frame at byte {offset} of {size}: the last "
            f"{size - offset} bytes were cut")
    if refuse:
        raise ReviewError(f"{path}: truncated: {what} (without --refuse-truncated the "
                          f"{n} complete frames are reviewed)")
    return [f"truncated: {what}; the {n} complete frames before them are reviewed"]


def _kind(path: Path, head: bytes) -> str:
    """"bin", "ulog" or "tlog": by the file's suffix, else by its first bytes."""
    suffix = path.suffix.lower()
    by_suffix = {".bin": "bin", ".ulg": "ulog", ".ulog": "ulog", ".tlog": "tlog"}
    if suffix in by_suffix:
        return by_suffix[suffix]
    if head[:3] == b"\xa3\x95\x80":
        return "bin"
    if head[:7] == b"ULog\x01\x12\x35":
        return "ulog"
    return "tlog"


# --- reading ------------------------------------------------------------------------------

def read_log(path: str | Path, refuse_truncated: bool = False) -> FlightLog:
    """Read and check one log (``ReviewError`` naming the file if it cannot be reviewed)."""
    path = Path(path)
    if not path.exists() or path.is_dir():
        raise ReviewError(f"{path}: {'a folder' if path.is_dir() else 'no such file'}, not a log")
    try:
        with open(path, "rb") as fh:
            head = fh.read(16)
    except OSError as exc:
        raise ReviewError(f"{path}: {exc.strerror or exc}") from None
    if not head:
        raise ReviewError(f"{path}: empty file, not a log")
    kind = _kind(path, head)
    if kind == "bin":
        return _bin_log(read_dataflash(path, refuse_truncated))
    if kind == "ulog":
        from .ulog import read_ulog

        return read_ulog(path, refuse_truncated)
    data = path.read_bytes()
    frames, warnings, clean = _tlog_frames(path, data, refuse_truncated)
    from pymavlink import mavutil

    sink = io.StringIO()  # pymavlink prints its own complaints; they go into the warnings
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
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
        self.arrays: dict[str, list[tuple[np.ndarray, np.ndarray]]] = defaultdict(list)

    def add(self, name: str, t: float, v: float) -> None:
        if v is not None and math.isfinite(v):
            self.data[name].append((t, float(v)))

    def add_array(self, name: str, t: np.ndarray, v: np.ndarray) -> None:
        t, v = np.asarray(t, float), np.asarray(v, float)
        ok = np.isfinite(v)
        self.arrays[name].append((t[ok], v[ok]))

    def series(self) -> dict[str, Series]:
        out = {}
        for name in set(self.data) | set(self.arrays):
            a = np.asarray(self.data.get(name, []), float).reshape(-1, 2)
            chunks = self.arrays.get(name, [])
            t = np.concatenate([a[:, 0]] + [ct for ct, _ in chunks])
            v = np.concatenate([a[:, 1]] + [cv for _, cv in chunks])
            if t.size == 0:
                continue
            order = np.argsort(t, kind="stable")
            t, v = t[order], v[order]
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


def _browser_fields(t: np.ndarray, columns: dict[str, np.ndarray]) -> dict[str, Series]:
    """Every numeric column of one message type on its time axis, decimated for the
    browser."""
    out = {}
    for name, col in columns.items():
        if name == "TimeUS" or col.dtype == object:
            continue
        tt, vv = decimate(t, col.astype(float), BROWSER_POINTS)
        out[name] = Series(tt, vv)
    return out


def _instance0(table: dict[str, np.ndarray]) -> np.ndarray:
    inst = table.get("I", table.get("C"))
    n = len(table["TimeUS"])
    return np.ones(n, bool) if inst is None else np.asarray(inst) == 0


def _bin_log(df: DataFlash) -> FlightLog:
    """ArduPilot DataFlash: names as in ArduPlane's LogStructure (degrees where it logs them).
    """
    path = df.path
    c = _Collector()
    tab = df.tables
    counts = dict(df.counts)
    if not any(k != "FMT" for k in counts):
        raise ReviewError(f"{path}: no DataFlash records (empty or not a log)")
    if not len(tab.get("ATT", {}).get("TimeUS", ())):
        raise ReviewError(f"{path}: no ATT records: nothing to review")

    def cols(name: str, *wanted: str, instance0: bool = False):
        table = tab.get(name)
        if table is None or "TimeUS" not in table or any(w not in table for w in wanted):
            return None
        sel = _instance0(table) if instance0 else slice(None)
        return table["TimeUS"][sel] / 1e6, [np.asarray(table[w][sel], float) for w in wanted]

    def add(series: str, got, k: int = 0, scale: float = 1.0) -> None:
        if got is not None:
            c.add_array(series, got[0], got[1][k] * scale)

    rad = math.radians(1.0)
    att = cols("ATT", "Roll", "Pitch")
    add("roll", att, 0, rad)
    add("pitch", att, 1, rad)
    add("att_des_roll", cols("ATT", "DesRoll"), 0, rad)
    imu = cols("IMU", "GyrX", "GyrY", "GyrZ", instance0=True)
    for k, name in enumerate(("p", "q", "r")):
        add(name, imu, k)
    aoa = cols("AOA", "AOA", "SSA")
    add("alpha", aoa, 0, rad)
    add("beta", aoa, 1, rad)
    add("nav_roll", cols("CTUN", "NavRoll"), 0, rad)
    add("airspeed_ctun", cols("CTUN", "As"))
    add("airspeed_arsp", cols("ARSP", "Airspeed", instance0=True))
    for name, key in (("altitude_tecs", "h"), ("hdem", "hdem"), ("spdem", "spdem")):
        add(name, cols("TECS", key))
    add("altitude_baro", cols("BARO", "Alt", instance0=True))
    add("altitude_pos", cols("POS", "Alt"))
    gps = cols("GPS", "Lat", "Lng", "Status", instance0=True)
    if gps is not None:
        fix = gps[1][2] >= 3
        c.add_array("lat", gps[0][fix], gps[1][0][fix])
        c.add_array("lon", gps[0][fix], gps[1][1][fix])
    elif (pos := cols("POS", "Lat", "Lng")) is not None:
        c.add_array("lat", pos[0], pos[1][0])
        c.add_array("lon", pos[0], pos[1][1])
    rcou = tab.get("RCOU", {})
    for n in range(1, 17):
        got = cols("RCOU", f"C{n}") if f"C{n}" in rcou else None
        if got is not None:  # 0: a channel without output
            c.add_array(f"servo{n}", got[0], np.where(got[1][0] > 0, got[1][0], np.nan))
    params: dict[str, float] = {}
    defaults: dict[str, float] = {}
    parm = tab.get("PARM")
    if parm is not None:
        for k, name in enumerate(parm["Name"]):
            params[str(name)] = float(parm["Value"][k])
            if "Default" in parm and math.isfinite(float(parm["Default"][k])):
                defaults[str(name)] = float(parm["Default"][k])
    texts = []
    vehicle = ""
    msg = tab.get("MSG")
    if msg is not None:
        for t_us, text in zip(msg["TimeUS"], msg["Message"], strict=True):
            texts.append((t_us / 1e6, str(text)))
            if not vehicle and str(text).startswith(("ArduPlane", "ArduCopter", "ArduRover")):
                vehicle = str(text).split()[0]
    mode_nums: list[tuple[float, int]] = []
    mode = tab.get("MODE")
    if mode is not None:
        nums = mode.get("ModeNum", mode.get("Mode"))
        mode_nums = [(t / 1e6, int(m)) for t, m in zip(mode["TimeUS"], nums, strict=True)]
    armed: list[tuple[float, bool]] = []
    arm = tab.get("ARM")
    if arm is not None and "ArmState" in arm:
        armed += [(t / 1e6, bool(a)) for t, a in zip(arm["TimeUS"], arm["ArmState"],
                                                     strict=True)]
    ev = tab.get("EV")
    if ev is not None:
        armed += [(t / 1e6, int(i) == 10) for t, i in zip(ev["TimeUS"], ev["Id"], strict=True)
                  if int(i) in (10, 11)]
    series = c.series()
    tecs = "TECS" in tab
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
    frame_t = np.unique(att[0])
    messages = {name: _browser_fields(table["TimeUS"] / 1e6, table)
                for name, table in tab.items() if "TimeUS" in table}
    return FlightLog(path, "bin", series, sorted(events, key=lambda e: e.t_s), modes,
                     arm_changes, frame_t, None, servos, counts, vehicle,
                     warnings=list(df.warnings), params=params, param_defaults=defaults,
                     messages=messages)
