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
import os
from pathlib import Path

import numpy as np

from . import ReviewError
from .dataflash import DataFlash, read_dataflash
from .decimate import BROWSER_POINTS, decimate
from .flightlog import (
    Collector,
    Event,
    FlightLog,
    Series,
    commands_from_companion,
    mode_name,
    servos_from_params,
)
from .tlog_reader import TlogReader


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
    os.environ.setdefault("MAVLINK20", "1")  # else mavutil picks MAVLink 1 for the process
    from pymavlink import mavutil

    sink = io.StringIO()  # pymavlink prints its own complaints; they go into the warnings
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            reader = TlogReader(path)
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
    c = Collector()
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
    servos = servos_from_params(params)
    for surface, ch in servos.items():
        s = series.pop(f"servo{ch.channel}", None)
        if s is not None:
            series[f"pwm_{surface}"] = s
    commands_from_companion(series)
    events = [Event(t, "text", text) for t, text in texts]
    modes: list[tuple[float, str]] = []
    for t, num in mode_nums:
        name = mode_name(num, vehicle)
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
