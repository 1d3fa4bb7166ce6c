"""A campaign spec, read and checked (see ``mission.campaign``): its axes, metrics, laws."""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from companion.config import ConfigError, Table, load_toml

from ..fly import TRANSPORTS
from ..fly.results import RESULT_KEYS

AXES = ("law", "fault_value", "fault_t_s", "act_delay_s", "input_delay_s", "wind_mps",
        "wind_dir_deg", "turbulence", "seed", "airspeed_mps", "duration_s")
"""The axes a campaign may sweep or sample, in the order cases and draws use."""
INTEGER_AXES = frozenset({"turbulence", "seed"})
METRICS = (*RESULT_KEYS, "disengagements", "engaged_fraction", "vehicle_time_s", "frames")
"""Keys of results.json a campaign may collect (``disengagements`` as a count)."""
AT_START_FAULTS = {"act_delay_s": "SIM_ACT_DELAY", "wind_mps": "SIM_WIND_SPD",
                   "wind_dir_deg": "SIM_WIND_DIR", "turbulence": "SIM_TURB"}
SEED_LIMIT = 2**31 - 1


def is_plant_parameter(axis: str) -> bool:
    """An axis named as a plant parameter: any a scenario's ``[[fault]]`` sets
    (``plant_bridge.fault_schedule.DEFAULT_KNOWN``: the faults and the link impairments), set
    at t = 0 in each case."""
    from plant_bridge.fault_schedule import DEFAULT_KNOWN

    return axis in DEFAULT_KNOWN


def at_start_parameter(axis: str) -> str | None:
    """The plant parameter an axis sets at t = 0 (a named axis's or the axis itself), if any."""
    return AT_START_FAULTS.get(axis) or (axis if is_plant_parameter(axis) else None)


def is_integer_axis(axis: str) -> bool:
    from plant_bridge.faults import INTEGER_FAULTS

    return axis in INTEGER_AXES or axis in INTEGER_FAULTS


def axis_order(axes: Iterable[str]) -> list[str]:
    """The named axes in :data:`AXES` order, then the plant parameters by name: the order the
    grid, the draws and a case's values use."""
    axes = set(axes)
    return [a for a in AXES if a in axes] + sorted(axes - set(AXES))


class CampaignError(RuntimeError):
    """A campaign that cannot go on: ``str(err)`` is the one line to show."""


@dataclass(frozen=True)
class CampaignSpec:
    path: Path
    name: str
    scenario: Path
    seed: int
    metrics: tuple[str, ...]
    fault_entry: int
    sweep: dict[str, list[Any]]
    sample: dict[str, tuple[float, float]]
    count: int
    laws: tuple[str, ...]
    transport: str = "pipe"

    @property
    def axes(self) -> tuple[str, ...]:
        """The axes varied (not ``law``), in ``axis_order``."""
        return tuple(a for a in axis_order([*self.sweep, *self.sample]) if a != "law")


def _scenario_path(spec_path: Path, name: str | None) -> Path:
    from ..scenario import DEFAULT_SCENARIO

    if name is None:
        return DEFAULT_SCENARIO
    for candidate in (spec_path.parent / name, DEFAULT_SCENARIO.parent / name):
        if candidate.is_file() and not candidate.samefile(spec_path):
            return candidate
    raise ConfigError(spec_path, "scenario", "a scenario file (not the spec itself) beside the "
                      f"spec or in {DEFAULT_SCENARIO.parent}", name)


def _check_axis_value(spec_path: Path, key: str, axis: str, value: Any, laws: Iterable[str],
                      fault_name: str | None, duration_ok: Callable[[float], str | None]) -> Any:
    """One axis value, checked; the value (float, int or law name)."""
    if axis == "law":
        if value not in laws:
            raise ConfigError(spec_path, key, f"a law, one of {', '.join(laws)}", value)
        return value
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(spec_path, key, "finite numbers", value)
    if is_integer_axis(axis) and value != int(value):
        raise ConfigError(spec_path, key, "whole numbers", value)
    from plant_bridge.fault_schedule import check_parameter

    try:
        if param := at_start_parameter(axis):
            check_parameter(param, value)
        elif axis == "fault_value":
            check_parameter(fault_name, value)
    except ValueError as exc:
        raise ConfigError(spec_path, key, f"a valid value ({exc})", value) from None
    if axis == "input_delay_s":
        from companion.input_delay import MAX_DELAY_S

        if not 0.0 <= value <= MAX_DELAY_S:
            raise ConfigError(spec_path, key, f"a delay in 0..{MAX_DELAY_S:g} s", value)
    limits = {"fault_t_s": (0.0, "a time >= 0 s"), "seed": (0, f"a seed in 0..{SEED_LIMIT}"),
              "airspeed_mps": (1e-9, "an airspeed > 0"), "duration_s": (1e-9, "a duration > 0")}
    if axis in limits and value < limits[axis][0] or axis == "seed" and value > SEED_LIMIT:
        raise ConfigError(spec_path, key, limits[axis][1], value)
    if axis == "duration_s" and (why := duration_ok(float(value))):
        raise ConfigError(spec_path, key, why, value)
    return int(value) if is_integer_axis(axis) else float(value)


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and check a campaign spec (module docstring)."""
    from companion.lateral import LAWS

    from ..scenario import load_scenario

    path = Path(path)
    root = Table(load_toml(path), path)
    name = root.string("name")
    scenario = _scenario_path(path, root.string("scenario") if root.has("scenario") else None)
    base = load_scenario(scenario)
    seed = root.integer("seed", 0, minimum=0)
    metrics = root.check("metrics", lambda v: isinstance(v, list) and bool(v)
                         and all(m in METRICS for m in v),
                         f"a non-empty list of results.json keys: {', '.join(METRICS)}")
    entry = root.integer("fault_entry", 0, minimum=0)
    transport = root.string("transport", "pipe", choices=TRANSPORTS)
    sweep_t = root.table("sweep", required=False)
    sample_t = root.table("sample", required=False)
    root.done()

    raw_faults = tomllib.loads(scenario.read_text()).get("fault", [])
    fault_name = raw_faults[entry]["name"] if entry < len(raw_faults) else None

    def duration_ok(d: float) -> str | None:
        lo = max(base.airspeed_step[0], base.altitude_step[0], base.fault_t_s)
        return (f"a duration beyond the base scenario's metric windows and fault time "
                f"(> {lo:g} s)") if d <= lo else None

    def axis_key(table: Table, axis: str) -> str:
        if axis not in AXES and not is_plant_parameter(axis):
            from plant_bridge.fault_schedule import DEFAULT_KNOWN

            close = difflib.get_close_matches(axis, [*AXES, *DEFAULT_KNOWN], n=1)
            raise ConfigError(path, table.key(axis),
                              f"an axis, one of {', '.join(AXES)}, or a plant parameter "
                              f"(plant_bridge.fault_schedule, e.g. SIM_GYR_NOISE)"
                              + (f"; did you mean {close[0]}?" if close else ""))
        if axis.startswith("fault_") and fault_name is None:
            raise ConfigError(path, table.key(axis),
                              f"a [[fault]] entry {entry} in the base scenario {scenario}")
        return table.key(axis)

    sweep: dict[str, list[Any]] = {}
    for axis, values in sweep_t.data.items():
        key = axis_key(sweep_t, axis)
        if not isinstance(values, list) or not values:
            raise ConfigError(path, key, "a non-empty list of values", values)
        sweep[axis] = [_check_axis_value(path, key, axis, v, LAWS, fault_name, duration_ok)
                       for v in values]
        if len(set(sweep[axis])) != len(sweep[axis]):
            raise ConfigError(path, key, "distinct values", values)
    count = 0
    sample: dict[str, tuple[float, float]] = {}
    for axis, bounds in sample_t.data.items():
        if axis == "count":
            count = sample_t.integer("count", minimum=1)
            continue
        key = axis_key(sample_t, axis)
        if axis == "law":
            raise ConfigError(path, key, "law in [sweep] (a law cannot be drawn at random)")
        if axis in sweep:
            raise ConfigError(path, key, f"an axis in [sweep] or [sample], not both ({axis})")
        if not isinstance(bounds, list) or len(bounds) != 2:
            raise ConfigError(path, key, "[lo, hi] (a uniform range)", bounds)
        lo, hi = (_check_axis_value(path, key, axis, v, LAWS, fault_name, duration_ok)
                  for v in bounds)
        if not lo <= hi:
            raise ConfigError(path, key, "[lo, hi] with lo <= hi", bounds)
        sample[axis] = (lo, hi)
    if sample and not count:
        raise ConfigError(path, sample_t.key("count"), "the number of random draws (>= 1)")
    setters: dict[str, str] = {}
    for axis in axis_order([*sweep, *sample]):
        param = at_start_parameter(axis)
        if param in setters:
            table = sweep_t if axis in sweep else sample_t
            raise ConfigError(path, table.key(axis), f"one axis per plant parameter ({param} "
                                                     f"is set by {setters[param]} already)")
        if param:
            setters[param] = axis
    laws = tuple(sweep.pop("law", [base.law]))
    return CampaignSpec(path, name, scenario, seed, tuple(metrics), entry, sweep, sample,
                        count, laws, transport)


