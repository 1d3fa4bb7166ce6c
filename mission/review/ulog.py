"""PX4 ULog (.ulg) read by pyulog, the reference reader, into the review's ``FlightLog``.

Topics: ``vehicle_attitude`` (quaternion q, to roll and pitch) for the frames,
``vehicle_angular_velocity`` (xyz) for p, q, r, ``airspeed_validated`` (calibrated airspeed),
``vehicle_global_position`` (lat, lon, alt) for the track and altitude, ``vehicle_status``
(nav_state, arming_state) for the modes and arming, ``vehicle_attitude_setpoint`` (q_d) for
the bank demand, ``logged_messages`` for the texts; every topic's numeric fields go to the
message browser. Parameters are the initial ones with later changes; defaults where the log
holds them (PX4 logs the system defaults when SDLOG_PROFILE asks for them).
"""

from __future__ import annotations

import contextlib
import io
import math
import mmap
import os
from pathlib import Path

import numpy as np

from . import ReviewError
from .decimate import BROWSER_POINTS, decimate
from .flightlog import Event, FlightLog, Series

NAV_STATES = {0: "MANUAL", 1: "ALTCTL", 2: "POSCTL", 3: "AUTO_MISSION", 4: "AUTO_LOITER",
              5: "AUTO_RTL", 10: "ACRO", 12: "DESCEND", 13: "TERMINATION", 14: "OFFBOARD",
              15: "STAB", 17: "AUTO_TAKEOFF", 18: "AUTO_LAND", 19: "AUTO_FOLLOW",
              20: "AUTO_PRECLAND", 21: "ORBIT", 22: "AUTO_VTOL_TAKEOFF"}
ARMING_STATE_ARMED = 2


def _euler(q0, q1, q2, q3) -> tuple[np.ndarray, np.ndarray]:
    roll = np.arctan2(2 * (q0 * q1 + q2 * q3), 1 - 2 * (q1 * q1 + q2 * q2))
    pitch = np.arcsin(np.clip(2 * (q0 * q2 - q3 * q1), -1.0, 1.0))
    return roll, pitch


def complete_end(path: Path) -> tuple[int, int]:
    """(end of the last complete message, file size): ULog messages are (uint16 size, uint8
    type, payload) after the 16-byte header."""
    with open(path, "rb") as fh:
        size = os.fstat(fh.fileno()).st_size
        if size < 16:
            return 0, size
        buf = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            o = 16
            while o + 3 <= size:
                n = buf[o] | buf[o + 1] << 8
                if o + 3 + n > size:
                    break
                o += 3 + n
        finally:
            buf.close()
    return o, size


def read_ulog(path: Path, refuse_truncated: bool = False) -> FlightLog:
    """One .ulg (``ReviewError`` naming it when pyulog cannot read it or it has no
    attitude)."""
    from pyulog import ULog

    sink = io.StringIO()
    try:
        with contextlib.redirect_stdout(sink), contextlib.redirect_stderr(sink):
            ulog = ULog(str(path))
    except Exception as exc:  # noqa: BLE001 - pyulog raises plain exceptions on bad bytes
        raise ReviewError(f"{path}: cannot be read as a ULog ({exc})") from None
    warnings = [w for w in sink.getvalue().splitlines() if w.strip()][:5]
    end, size = complete_end(path)
    if end < size:
        what = (f"the log ends inside a message at byte {end} of {size}: the last "
                f"{size - end} bytes were cut")
        if refuse_truncated:
            raise ReviewError(f"{path}: truncated: {what} (without --refuse-truncated the "
                              "complete part is reviewed)")
        warnings.append(f"truncated: {what}; the complete messages before them are reviewed")
    if ulog.file_corruption:
        if refuse_truncated:
            raise ReviewError(f"{path}: truncated or corrupt (pyulog: file corruption "
                              "detected); without --refuse-truncated its readable part is "
                              "reviewed")
        warnings.append("truncated or corrupt: pyulog read up to the damage; the readable "
                        "part is reviewed")
    topics = {}
    for d in ulog.data_list:
        if d.multi_id == 0:
            topics[d.name] = d.data
    att = topics.get("vehicle_attitude")
    if att is None or len(att["timestamp"]) == 0:
        raise ReviewError(f"{path}: no vehicle_attitude: nothing to review")
    series: dict[str, Series] = {}

    def put(name: str, t_us: np.ndarray, v: np.ndarray) -> None:
        t = np.asarray(t_us, float) / 1e6
        v = np.asarray(v, float)
        ok = np.isfinite(v)
        t, v = t[ok], v[ok]
        order = np.argsort(t, kind="stable")
        series[name] = Series(t[order], v[order])

    roll, pitch = _euler(*(att[f"q[{i}]"] for i in range(4)))
    put("roll", att["timestamp"], roll)
    put("pitch", att["timestamp"], pitch)
    if (rates := topics.get("vehicle_angular_velocity")) is not None:
        for name, key in (("p", "xyz[0]"), ("q", "xyz[1]"), ("r", "xyz[2]")):
            put(name, rates["timestamp"], rates[key])
    if (sp := topics.get("vehicle_attitude_setpoint")) is not None and "q_d[0]" in sp:
        put("nav_roll", sp["timestamp"], _euler(*(sp[f"q_d[{i}]"] for i in range(4)))[0])
    if (air := topics.get("airspeed_validated")) is not None:
        put("airspeed", air["timestamp"], air["calibrated_airspeed_m_s"])
    if (pos := topics.get("vehicle_global_position")) is not None:
        put("altitude", pos["timestamp"], pos["alt"])
        put("lat", pos["timestamp"], pos["lat"])
        put("lon", pos["timestamp"], pos["lon"])
    events: list[Event] = []
    modes: list[tuple[float, str]] = []
    armed: list[tuple[float, bool]] = []
    if (st := topics.get("vehicle_status")) is not None:
        for t_us, nav, arm in zip(st["timestamp"], st["nav_state"], st["arming_state"],
                                  strict=True):
            t = float(t_us) / 1e6
            name = NAV_STATES.get(int(nav), f"NAV{int(nav)}")
            if not modes or modes[-1][1] != name:
                modes.append((t, name))
                if len(modes) > 1:
                    events.append(Event(t, "mode", f"mode {name}"))
            a = int(arm) == ARMING_STATE_ARMED
            if not armed or armed[-1][1] != a:
                armed.append((t, a))
                if len(armed) > 1:
                    events.append(Event(t, "armed", "armed" if a else "disarmed"))
    events += [Event(m.timestamp / 1e6, "text", m.message) for m in ulog.logged_messages]
    params = {k: float(v) for k, v in ulog.initial_parameters.items()}
    for _, name, value in ulog.changed_parameters:
        params[name] = float(value)
    defaults = {k: float(v) for k, v in ulog.get_default_parameters(0).items()}
    messages = {}
    counts = {}
    for d in ulog.data_list:
        name = d.name if d.multi_id == 0 else f"{d.name}[{d.multi_id}]"
        t = np.asarray(d.data["timestamp"], float) / 1e6
        counts[name] = int(t.size)
        fields = {}
        for key, col in d.data.items():
            if key == "timestamp" or not np.issubdtype(col.dtype, np.number):
                continue
            tt, vv = decimate(t, col.astype(float), BROWSER_POINTS)
            fields[key] = Series(tt, vv)
        messages[name] = fields
    vehicle = str(ulog.msg_info_dict.get("ver_hw", "PX4"))
    frame_t = np.unique(series["roll"].t)
    if not math.isfinite(frame_t[0]):
        raise ReviewError(f"{path}: vehicle_attitude has no valid time")
    return FlightLog(path, "ulog", series, sorted(events, key=lambda e: e.t_s), modes, armed,
                     frame_t, None, {}, counts, f"PX4 {vehicle}", warnings=warnings,
                     params=params, param_defaults=defaults, messages=messages)
