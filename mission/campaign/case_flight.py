"""Flying one case: its scenario and controller written into its folder, then ``fly``."""

from __future__ import annotations

import time
from pathlib import Path
from typing import Any

from companion.config import ConfigError
from companion.dataclass_toml import dumps

from ..fly import FlyError, fly
from .cases import Case, case_controller, case_scenario

CASE_TIMEOUT_FACTOR = 20.0
"""A case's flight may take this many times its sim duration of wall time (plus 120 s)."""


def fly_case(scenario_path: Path, law: str, out_dir: Path, seed: int,
             timeout_s: float | None = None, transport: str = "pipe") -> dict[str, object]:
    """One case: ``fly()`` with the plant seeded over ``transport`` (results.json's content,
    written to ``out_dir``)."""
    return fly(scenario_path, law, out_dir, timeout_s=timeout_s, echo=False, seed=seed,
               transport=transport)


def run_case(base_path: str, case: Case, case_dir: str, fault_entry: int = 0,
             transport: str = "pipe") -> dict[str, Any]:
    """Fly one case (in a worker): {"results": results.json or None, "status", "wall_s"}."""
    t0 = time.monotonic()
    folder = Path(case_dir)
    folder.mkdir(parents=True, exist_ok=True)
    doc = case_scenario(Path(base_path), case, fault_entry)
    if case.value("input_delay_s") is not None:
        doc["controller"]["file"] = str(case_controller(
            Path(doc["controller"]["file"]), float(case.value("input_delay_s")),
            folder).resolve())
    scenario = folder / "scenario.toml"
    scenario.write_text(dumps(doc))
    try:
        results = fly_case(scenario, case.law, folder, case.seed,
                           timeout_s=120.0 + CASE_TIMEOUT_FACTOR * float(doc["duration_s"]),
                           transport=transport)
        status = "ok"
    except (FlyError, ConfigError) as exc:
        results, status = None, "error: " + str(exc).replace("\n", " ")
    return {"results": results, "status": status, "wall_s": round(time.monotonic() - t0, 3)}


