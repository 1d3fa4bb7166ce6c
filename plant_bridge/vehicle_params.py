"""The ArduPlane parameters the fake vehicle offers (names, defaults, ranges, what they drive)."""

from __future__ import annotations

import math
from collections.abc import Callable

from plant_bridge.aircraft import AircraftPlant
from plant_bridge.modes import MODE_MANUAL
from plant_bridge.params import ParamTable
from plant_bridge.rc import RcRange
from plant_bridge.stabilizer import Stabilizer

RC_FUNCTIONS = ("ROLL", "PITCH", "THROTTLE", "YAW")
"""The RCMAP_* functions, in the order of their default channels 1-4."""
SERVO_FUNCTIONS = ((1, 4), (2, 19), (3, 70), (4, 21), (5, 0), (6, 0), (7, 0), (8, 0))
"""SERVOn_FUNCTION: 4 aileron, 19 elevator, 70 throttle, 21 rudder; outputs 5-8 disabled (0), as
on an ArduPlane using four: a ground station or companion reading SERVO1..8 gets an answer."""


def build_vehicle_params(p: ParamTable, cruise_mps: float, sysid: int,
                         set_sysid: Callable[[float], None], st: Stabilizer) -> None:
    """Add the autopilot's own parameters (not the SRn_* stream rates nor the faults); the
    pitch limits and trim airspeed drive the stabilizer ``st``."""
    p.add("SYSID_THISMAV", sysid, 1, 255, "MAVLink system id of the vehicle", on_set=set_sysid)
    p.add("SYSID_MYGCS", 255, 1, 255, "only this sysid may send RC_CHANNELS_OVERRIDE")
    p.add("RC_OVERRIDE_TIME", 3.0, -1.0, 120.0, "s an override lasts; 0 off, <0 forever")
    for i, fn in enumerate(RC_FUNCTIONS, start=1):
        p.add(f"RCMAP_{fn}", i, 1, 8, f"RC channel of {fn.lower()}")
    for n in range(1, 9):
        trim = 1100 if n == 3 else 1500
        p.add(f"RC{n}_MIN", 1100, 800, 2200, "PWM us")
        p.add(f"RC{n}_TRIM", trim, 800, 2200, "PWM us")
        p.add(f"RC{n}_MAX", 1900, 800, 2200, "PWM us")
        p.add(f"RC{n}_REVERSED", 0, 0, 1, "0 normal, 1 reversed")
    for n, fn in SERVO_FUNCTIONS:
        trim = 1100 if n == 3 else 1500
        p.add(f"SERVO{n}_FUNCTION", fn, fn, fn,
              "fixed: 4 aileron 19 elevator 70 thr 21 rudder, 0 disabled")
        p.add(f"SERVO{n}_MIN", 1100, 800, 2200, "PWM us")
        p.add(f"SERVO{n}_TRIM", trim, 800, 2200, "PWM us")
        p.add(f"SERVO{n}_MAX", 1900, 800, 2200, "PWM us")
        p.add(f"SERVO{n}_REVERSED", 0, 0, 1, "0 normal, 1 reversed")

    def pitch_limits(min_cd: float | None = None, max_cd: float | None = None) -> None:
        lo = p["LIM_PITCH_MIN"] if min_cd is None else min_cd
        hi = p["LIM_PITCH_MAX"] if max_cd is None else max_cd
        st.pitch_limits_rad = (math.radians(lo / 100.0), math.radians(hi / 100.0))

    p.add("LIM_ROLL_CD", 4500, 0, 9000, "FBWA bank limit, centidegrees")
    p.add("LIM_PITCH_MAX", 2000, 0, 9000, "FBWA max pitch, centidegrees",
          on_set=lambda v: pitch_limits(max_cd=v))
    p.add("LIM_PITCH_MIN", -2500, -9000, 0, "FBWA min pitch, centidegrees",
          on_set=lambda v: pitch_limits(min_cd=v))
    p.add("TRIM_ARSPD_CM", round(cruise_mps * 100), 100, 50000,
          "airspeed the stabilizer holds, cm/s",
          on_set=lambda v: setattr(st, "airspeed_ref_mps", v / 100.0))
    p.add("INITIAL_MODE", MODE_MANUAL, 0, 25, "mode at boot (informational)")
    pitch_limits()


def add_fault_params(p: ParamTable, plant: AircraftPlant) -> None:
    """The plant's faults as SIM_* parameters (the table's last entries)."""
    for name, spec in plant.faults().items():
        p.add(name[:16], spec.default, spec.minimum, spec.maximum, spec.doc,
              on_set=lambda v, n=name: plant.set_fault(n, v))


def rc_range(p: ParamTable, ch: int) -> RcRange:
    """RCn_MIN/TRIM/MAX/REVERSED of input channel ``ch``."""
    return RcRange(p[f"RC{ch}_MIN"], p[f"RC{ch}_TRIM"], p[f"RC{ch}_MAX"],
                   p[f"RC{ch}_REVERSED"] >= 0.5)


def servo_range(p: ParamTable, n: int) -> RcRange:
    """SERVOn_MIN/TRIM/MAX/REVERSED of output ``n``."""
    return RcRange(p[f"SERVO{n}_MIN"], p[f"SERVO{n}_TRIM"], p[f"SERVO{n}_MAX"],
                   p[f"SERVO{n}_REVERSED"] >= 0.5)


class ChannelRanges:
    """The RCMAP_* channels and the RCn_* and SERVOn_* ranges of outputs and channels 1-8 of a
    parameter table, built again when the table changed (``ParamTable.version``)."""

    def __init__(self, p: ParamTable) -> None:
        self.p = p
        self._version = -1
        self.rc_channels: tuple[int, ...] = ()
        """The RC channel of each of ``RC_FUNCTIONS``."""
        self.rc: dict[int, RcRange] = {}
        self.servo: dict[int, RcRange] = {}
        """SERVO1..8 by output number."""

    def current(self) -> ChannelRanges:
        """These ranges, up to date."""
        p = self.p
        if self._version != p.version:
            self.rc_channels = tuple(int(p[f"RCMAP_{fn}"]) for fn in RC_FUNCTIONS)
            self.rc = {ch: rc_range(p, ch) for ch in range(1, 9)}
            self.servo = {n: servo_range(p, n) for n in range(1, 9)}
            self._version = p.version
        return self
