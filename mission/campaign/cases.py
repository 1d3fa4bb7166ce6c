"""A campaign's cases: each one flight (a law, axis values, a plant seed), its id, and the
scenario and controller file it flies (the base's with the case's values applied)."""

from __future__ import annotations

import hashlib
import itertools
import json
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from .spec import SEED_LIMIT, CampaignSpec, at_start_parameter, axis_order, is_integer_axis


@dataclass(frozen=True)
class Case:
    """One flight: a law, axis values (not the law) and the plant seed."""

    index: int
    law: str
    values: tuple[tuple[str, float], ...]
    seed: int
    base_digest: str

    @property
    def case_id(self) -> str:
        key = json.dumps([self.law, [list(v) for v in self.values], self.seed, self.base_digest])
        return "c" + hashlib.sha1(key.encode()).hexdigest()[:10]

    def value(self, axis: str) -> float | None:
        return dict(self.values).get(axis)


def base_digest(scenario: Path) -> str:
    """A digest of what a case flies besides its axis values: the base scenario's text and
    the text of the controller file it names (a redesigned controller makes new cases)."""
    from ..scenario import load_scenario

    controller = load_scenario(scenario).controller_file
    return hashlib.sha1(scenario.read_bytes() + b"\0" + controller.read_bytes()).hexdigest()[:12]


def cases_of(spec: CampaignSpec) -> list[Case]:
    """The campaign's cases, in order (module docstring): deterministic from the spec."""
    import numpy as np

    swept = axis_order(spec.sweep)
    grid = [dict(zip(swept, combo, strict=True))
            for combo in itertools.product(*(spec.sweep[a] for a in swept))]
    rng = np.random.default_rng(spec.seed)
    draws: list[dict[str, float]] = []
    for _ in range(spec.count):
        draw: dict[str, float] = {}
        for axis in axis_order(spec.sample):
            lo, hi = spec.sample[axis]
            draw[axis] = (int(rng.integers(lo, hi, endpoint=True)) if is_integer_axis(axis)
                          else round(float(rng.uniform(lo, hi)), 6))
        draws.append(draw)
    digest = f"{base_digest(spec.scenario)}:{spec.fault_entry}"
    cases: list[Case] = []
    for p, (g, d) in enumerate(itertools.product(grid, draws or [{}])):
        point = {**g, **d}
        seed = int(point.pop("seed")) if "seed" in point else \
            int(np.random.default_rng([spec.seed, p]).integers(0, SEED_LIMIT))
        values = tuple((a, point[a]) for a in axis_order(point))
        for law in spec.laws:
            cases.append(Case(len(cases), law, values, seed, digest))
    return cases


def case_scenario(base_path: Path, case: Case, fault_entry: int = 0) -> dict[str, Any]:
    """The base scenario's document with the case's axis values applied (module docstring)."""
    from ..scenario import load_scenario

    doc = tomllib.loads(base_path.read_text())
    base = load_scenario(base_path)
    doc["name"] = f"{doc['name']}-{case.case_id}"
    doc["controller"]["file"] = str(base.controller_file.resolve())
    doc["controller"]["law"] = case.law
    faults = [dict(f) for f in doc.get("fault", [])]
    values = dict(case.values)
    if "fault_value" in values:
        faults[fault_entry]["value"] = values["fault_value"]
    if "fault_t_s" in values:  # the metrics' before/after split follows the onset
        faults[fault_entry]["t_s"] = values["fault_t_s"]
        doc["metrics"]["fault_t_s"] = values["fault_t_s"]
    at_start = [{"t_s": 0.0, "name": at_start_parameter(a), "value": values[a]}
                for a in axis_order(values) if at_start_parameter(a)]
    if "airspeed_mps" in values:
        shift = values["airspeed_mps"] - doc["aircraft"]["airspeed_mps"]
        doc["aircraft"]["airspeed_mps"] = values["airspeed_mps"]
        for cmd in doc.get("command", []):
            if "airspeed_mps" in cmd:
                cmd["airspeed_mps"] = round(cmd["airspeed_mps"] + shift, 6)
    if "duration_s" in values:
        d = values["duration_s"]
        doc["duration_s"] = d
        met = doc["metrics"]
        met["fault_t_s"] = min(met["fault_t_s"], d)
        for w in ("airspeed_step", "altitude_step"):
            met[w] = [met[w][0], min(met[w][1], d)]
    doc.pop("fault", None)
    if at_start or faults:
        doc["fault"] = at_start + faults
    return doc


def case_controller(controller: Path, input_delay_s: float, folder: Path) -> Path:
    """``folder/controller.toml``: ``controller`` with ``[actuators] input_delay_s`` set."""
    from companion.controller_config import load_controller, save_controller

    config = load_controller(controller)
    path = folder / "controller.toml"
    save_controller(replace(config, actuators=replace(config.actuators,
                                                      input_delay_s=input_delay_s)),
                    path, header=f"{controller.name} with input_delay_s = {input_delay_s:g}")
    return path


