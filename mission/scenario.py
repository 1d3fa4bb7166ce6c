"""A scenario: what to fly, checked on load (one line naming file, key and expectation).

Tables: ``name``, ``duration_s``; ``[aircraft]`` (name, airspeed_mps, altitude_m, heading_deg);
``[controller]`` (file: a controller TOML, looked up beside the scenario and then among the
designs shipped in ``companion/designs``; law; longitudinal); ``[metrics]`` (fault_t_s and the
windows of the airspeed-only and altitude-only steps); ``[[command]]`` (the schedule the
companion reads, ``companion.schedule``); ``[[fault]]`` (the schedule the plant reads,
``plant_bridge.fault_schedule``). The same file is handed to both processes.
"""

from __future__ import annotations

from dataclasses import dataclass
from importlib import resources
from pathlib import Path

from companion.config import ConfigError, Table, load_toml
from companion.lateral import LAWS
from companion.schedule import CommandSchedule
from plant_bridge.fault_schedule import FaultSchedule

DEFAULT_SCENARIO = Path(str(resources.files("mission") / "scenarios" / "default.toml"))
DESIGNS = Path(str(resources.files("companion") / "designs"))


@dataclass(frozen=True)
class Scenario:
    path: Path
    name: str
    duration_s: float
    aircraft: str
    airspeed_mps: float
    altitude_m: float
    heading_deg: float
    controller_file: Path
    law: str
    longitudinal: bool
    fault_t_s: float
    airspeed_step: tuple[float, float]
    altitude_step: tuple[float, float]
    commands: CommandSchedule
    faults: FaultSchedule


def _window(table: Table, name: str, duration: float) -> tuple[float, float]:
    lo, hi = table.vector(name, 2)
    if not 0 <= lo < hi <= duration:
        raise ConfigError(table.file, table.key(name),
                          f"[start, end] with 0 <= start < end <= duration_s ({duration})",
                          [lo, hi])
    return lo, hi


def _controller_path(path: Path, table: Table) -> Path:
    name = table.string("file")
    for candidate in (path.parent / name, DESIGNS / name):
        if candidate.is_file():
            return candidate
    raise ConfigError(path, table.key("file"),
                      f"a controller file beside the scenario or in {DESIGNS}", name)


def load_scenario(path: str | Path | None = None) -> Scenario:
    """Read and check a scenario (the shipped default if ``path`` is None)."""
    path = Path(path) if path is not None else DEFAULT_SCENARIO
    root = Table(load_toml(path), path)
    name = root.string("name")
    duration = root.number("duration_s", positive=True)
    ac = root.table("aircraft")
    aircraft = ac.string("name")
    airspeed = ac.number("airspeed_mps", positive=True)
    altitude = ac.number("altitude_m", minimum=0.0)
    heading = ac.number("heading_deg", 0.0, minimum=0.0, maximum=360.0)
    ac.done()
    ctl = root.table("controller")
    controller_file = _controller_path(path, ctl)
    law = ctl.string("law", choices=LAWS)
    longitudinal = ctl.boolean("longitudinal", True)
    ctl.done()
    met = root.table("metrics")
    fault_t = met.number("fault_t_s", minimum=0.0, maximum=duration)
    airspeed_step = _window(met, "airspeed_step", duration)
    altitude_step = _window(met, "altitude_step", duration)
    met.done()
    root.tables("command")  # read by the schedule below, checked there
    root.tables("fault")
    root.done()
    try:
        faults = FaultSchedule.from_toml(path)
    except ValueError as exc:
        raise ConfigError(path, "fault", f"valid fault entries ({exc})") from None
    return Scenario(path, name, duration, aircraft, airspeed, altitude, heading,
                    controller_file, law, longitudinal, fault_t, airspeed_step, altitude_step,
                    CommandSchedule.from_file(path), faults)
