"""A command schedule by vehicle time, from the ``[[command]]`` tables of a scenario file.

Each entry holds from its ``t_s`` until the next one; keys (all optional but ``t_s``):
``bank_deg``, ``sideslip_deg``, ``airspeed_mps``, ``altitude_m``. A key left out keeps its
previous value; before the first entry (and for keys never given) the initial commands hold
(the trim airspeed and altitude, wings level, zero sideslip). Only ``[[command]]`` is read
here: the rest of a scenario file belongs to ``mission``. ``check`` holds every command to the
controller's ``[commands]`` limits at load, so a schedule never flies into a refusal.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

from .config import ConfigError, Table, load_toml
from .core import Commands

KEYS = ("bank_deg", "sideslip_deg", "airspeed_mps", "altitude_m")


@dataclass(frozen=True)
class ScheduleEntry:
    t_s: float
    values: dict[str, float]
    key: str = "command"  # where it was read, for errors


class CommandSchedule:
    """Commands as a function of vehicle time."""

    def __init__(self, entries: list[ScheduleEntry], path: str | Path = "(schedule)") -> None:
        self.entries = sorted(entries, key=lambda e: e.t_s)
        self.path = path

    def check(self, limits) -> None:
        """ConfigError (file, key, allowed range) for a command outside ``limits``
        (``controller_config.CommandLimits``)."""
        ranges = {
            "bank_deg": (-limits.max_bank_deg, limits.max_bank_deg, "max_bank_deg"),
            "sideslip_deg": (-limits.max_sideslip_deg, limits.max_sideslip_deg,
                             "max_sideslip_deg"),
            "airspeed_mps": (limits.min_airspeed_mps, limits.max_airspeed_mps,
                             "min/max_airspeed_mps"),
            "altitude_m": (limits.min_altitude_m, limits.max_altitude_m, "min/max_altitude_m"),
        }
        for entry in self.entries:
            for name, value in entry.values.items():
                lo, hi, limit = ranges[name]
                if not lo <= value <= hi:
                    raise ConfigError(self.path, f"{entry.key}.{name}",
                                      f"{lo:g}..{hi:g} (the controller's [commands] {limit})",
                                      value)

    @classmethod
    def from_file(cls, path: str | Path) -> CommandSchedule:
        root = Table(load_toml(path), path)
        entries = []
        for table in root.tables("command"):
            t_s = table.number("t_s", minimum=0.0)
            values = {k: table.number(k) for k in KEYS if table.has(k)}
            table.done()
            entries.append(ScheduleEntry(t_s, values, table.prefix))
        if not entries:
            raise ConfigError(path, "command", "at least one [[command]] entry")
        return cls(entries, path)

    def at(self, t_s: float, initial: Commands) -> Commands:
        """The commands in force at vehicle time ``t_s``."""
        c = initial
        for entry in self.entries:
            if entry.t_s > t_s + 1e-9:
                break
            v = entry.values
            c = replace(
                c,
                bank_rad=math.radians(v["bank_deg"]) if "bank_deg" in v else c.bank_rad,
                sideslip_rad=(math.radians(v["sideslip_deg"]) if "sideslip_deg" in v
                              else c.sideslip_rad),
                airspeed_mps=v.get("airspeed_mps", c.airspeed_mps),
                altitude_m=v.get("altitude_m", c.altitude_m))
        return c
