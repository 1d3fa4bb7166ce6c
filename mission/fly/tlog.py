"""The flight as the companion's tlog holds it (see ``mission.fly``): the tlog walked frame by
frame and the time series the metrics need, at the vehicle's frames."""

from __future__ import annotations

import math
import os
import struct
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from companion.internals_wire import NAMED_VALUE_FLOAT, crc_x25

from .flight import COMPANION_SYSID, VEHICLE_SYSID, FlyError


@dataclass
class FlightRecord:
    """Time series of a flight at the vehicle's frames, and the companion's events."""

    t_s: np.ndarray
    bank_deg: np.ndarray
    bank_ref_deg: np.ndarray
    sideslip_deg: np.ndarray
    airspeed_mps: np.ndarray
    altitude_m: np.ndarray
    engaged: np.ndarray
    events: list[tuple[float, str]]  # (vehicle time, STATUSTEXT of the companion)
    loop_us: np.ndarray
    messages: int  # decoded (the kinds above)


_WANTED_IDS = (30, 74, 11020, 251, 253)
"""ATTITUDE, VFR_HUD, AOA_SSA, NAMED_VALUE_FLOAT, STATUSTEXT: the messages the metrics need."""
_NVF_ID, _NVF_CRC_EXTRA = NAMED_VALUE_FLOAT
_NVF = struct.Struct("<If10s")


class NamedValue:
    """A NAMED_VALUE_FLOAT as the metrics read it (pymavlink's message's fields and
    accessors), decoded by ``named_value_float``."""

    __slots__ = ("_src", "time_boot_ms", "name", "value")

    def __init__(self, src: int, time_boot_ms: int, name: str, value: float) -> None:
        self._src, self.time_boot_ms, self.name, self.value = src, time_boot_ms, name, value

    def get_type(self) -> str:
        return "NAMED_VALUE_FLOAT"

    def get_srcSystem(self) -> int:  # noqa: N802 - pymavlink's name
        return self._src


def named_value_float(data: bytes, j: int, end: int) -> NamedValue | None:
    """The unsigned MAVLink 2 NAMED_VALUE_FLOAT frame at ``data[j:end]`` as pymavlink decodes
    it, or None if it is not one or fails its CRC (then pymavlink decides). A flight's tlog
    holds some 25 a frame, and pymavlink's decoder took most of the reading."""
    length = end - j - 12
    if data[j] != 0xFD or data[j + 2] & 1 or length != data[j + 1] or length > _NVF.size:
        return None
    crc = crc_x25(data[j + 1:end - 2] + bytes((_NVF_CRC_EXTRA,)))
    if crc != data[end - 2] | data[end - 1] << 8:
        return None
    t_ms, value, name = _NVF.unpack(data[j + 10:end - 2].ljust(_NVF.size, b"\x00"))
    return NamedValue(data[j + 5], t_ms, name.split(b"\x00", 1)[0].decode("utf-8", "replace"),
                      value)


def tlog_messages(path: str | Path, wanted: tuple[int, ...] | None = _WANTED_IDS,
                  fast_named: bool = False):
    """(unix time s, message) of a .tlog, decoded by pymavlink (CRC checked); only the
    message ids in ``wanted`` are decoded (all if None), the rest are skipped by their length.
    ``fast_named``: NAMED_VALUE_FLOAT frames as ``NamedValue`` (``named_value_float``).

    The tlog framing (8-byte big-endian microseconds, then one MAVLink 1 or 2 frame) is walked
    here rather than by ``mavutil.mavlink_connection(tlog)``, which decodes and post-processes
    every frame: 6-7x slower (5.1 s against 0.76 s for a 30 s flight's 49 k messages). A frame
    cut short at the end (a killed writer) ends the log; a frame failing its CRC is skipped."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink.dialects.v20 import ardupilotmega

    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise FlyError(f"{path}: cannot read the tlog ({exc.strerror})") from None
    mav = ardupilotmega.MAVLink(None)
    try:
        for j, end, msgid in tlog_frames(data):
            if wanted is None or msgid in wanted:
                t_s = int.from_bytes(data[j - 8:j], "big") / 1e6
                fast = named_value_float(data, j, end) if fast_named and msgid == _NVF_ID \
                    else None
                if fast is not None:
                    yield t_s, fast
                    continue
                try:
                    yield t_s, mav.decode(bytearray(data[j:end]))
                except ardupilotmega.MAVError:
                    pass
    except ValueError as exc:
        raise FlyError(f"{path}: not a tlog ({exc})") from None


def tlog_frames(data: bytes, start: int = 0) -> Iterator[tuple[int, int, int]]:
    """(start, end, message id) of each MAVLink frame in tlog bytes, from the record at
    ``start`` on (a record: 8-byte big-endian microseconds, then one MAVLink 1 or 2 frame);
    a record cut short ends the walk, bytes that are not a record are a ValueError."""
    i, size = start, len(data)
    while i + 8 + 8 <= size:
        j = i + 8
        magic = data[j]
        if magic == 0xFD:
            if j + 10 > size:  # a header cut short
                return
            length, incompat = data[j + 1], data[j + 2]
            msgid = data[j + 7] | data[j + 8] << 8 | data[j + 9] << 16
            end = j + 12 + length + (13 if incompat & 1 else 0)
        elif magic == 0xFE:
            length, msgid = data[j + 1], data[j + 5]
            end = j + 8 + length
        else:
            raise ValueError(f"no MAVLink frame at byte {j}")
        if end > size:
            return
        yield j, end, msgid
        i = end


def read_tlog(path: str | Path, vehicle_sysid: int = VEHICLE_SYSID,
              companion_sysid: int = COMPANION_SYSID) -> FlightRecord:
    """The flight as the companion's tlog holds it (see the module docstring)."""
    path = Path(path)
    if not path.is_file():
        raise FlyError(f"{path}: no tlog (the companion wrote nothing)")
    frames: dict[int, list[float]] = {}  # time_boot_ms -> bank, sideslip, airspeed, alt
    named: dict[int, dict[str, float]] = {}
    events: list[tuple[float, str]] = []
    row = [math.nan] * 4
    t_ms = 0
    n = 0
    for _, m in tlog_messages(path, fast_named=True):
        n += 1
        kind, src = m.get_type(), m.get_srcSystem()
        if src == vehicle_sysid:
            # ATTITUDE opens a frame; the AOA_SSA and VFR_HUD that follow it belong to it
            if kind == "ATTITUDE":
                t_ms = m.time_boot_ms
                row = [math.degrees(m.roll), *row[1:]]
                frames[t_ms] = row
            elif kind == "AOA_SSA":
                row[1] = m.SSA
            elif kind == "VFR_HUD":
                row[2], row[3] = m.airspeed, m.alt
        elif src == companion_sysid:
            if kind == "NAMED_VALUE_FLOAT":
                named.setdefault(m.time_boot_ms, {})[m.name] = m.value
            elif kind == "STATUSTEXT":
                events.append((t_ms / 1000.0, m.text))
    times = sorted(frames)
    data = np.array([frames[k] for k in times], float).reshape(-1, 4)
    t = np.array(times, float) / 1000.0
    ref = np.array([named.get(k, {}).get("lat_phi_r", math.nan) for k in times])
    engaged = np.array([named.get(k, {}).get("engaged", 0.0) > 0.5 for k in times], bool) \
        & np.isfinite(ref)
    loop = np.array([v["loop_us"] for v in named.values() if "loop_us" in v])
    return FlightRecord(t, data[:, 0], np.degrees(ref), data[:, 1], data[:, 2], data[:, 3],
                        engaged, events, loop, n)


