"""The reviewed flight's data model: time series, events, servo channels, and the helpers every
log reader (``logs`` for .bin and framing, ``tlog_reader``, ``ulog``) fills it with."""

from __future__ import annotations

import math
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

SURFACES = ("aileron", "elevator", "throttle", "rudder")
# ArduPilot SERVOn_FUNCTION numbers of the four surfaces
SERVO_FUNCTIONS = {4: "aileron", 19: "elevator", 70: "throttle", 21: "rudder"}
DEFAULT_FUNCTIONS = {1: 4, 2: 19, 3: 70, 4: 21}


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


class Collector:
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


def servos_from_params(params: dict[str, float]) -> dict[str, ServoChannel]:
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


def mode_name(number: int, vehicle: str) -> str:
    from pymavlink import mavutil

    table = mavutil.mode_mapping_acm if "copter" in vehicle.lower() else mavutil.mode_mapping_apm
    return table.get(int(number), f"MODE{int(number)}")



def commands_from_companion(series: dict[str, Series]) -> None:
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

