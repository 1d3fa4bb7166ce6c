"""What a log's folder says about the flight: ``mission fly`` writes ``results.json`` (law,
scenario) beside ``companion.tlog``; its scenario's ``[metrics]`` give the fault time and the
step windows the flight was judged on, so that a review of that folder reports the same
numbers as ``mission fly``. A ``--scenario`` file given by the user takes precedence."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from . import ReviewError


@dataclass(frozen=True)
class RunInfo:
    """The run a log belongs to: its label and the windows its metrics are judged on."""

    label: str
    law: str | None = None
    scenario: str | None = None
    fault_t_s: float | None = None
    airspeed_step: tuple[float, float] | None = None
    altitude_step: tuple[float, float] | None = None


def _scenario(path: Path):
    from companion.config import ConfigError
    from mission.scenario import load_scenario

    try:
        return load_scenario(path)
    except (ConfigError, ValueError, OSError) as exc:
        raise ReviewError(f"{path}: not a scenario ({exc})") from None


def run_info(log_path: Path, scenario_path: str | Path | None = None) -> RunInfo:
    """Label and windows of the run holding ``log_path`` (the bare file name without one)."""
    from mission.scenario import DEFAULT_SCENARIO

    law = name = None
    results = log_path.parent / "results.json"
    if results.is_file():
        try:
            doc = json.loads(results.read_text())
            law, name = doc.get("law"), doc.get("scenario")
        except (OSError, ValueError, AttributeError):
            law = name = None
    label = log_path.name
    if law:  # runs/<scenario>/<law>/companion.tlog: "<scenario>/<law>"
        folder = log_path.parent.parent if log_path.parent.name == law else log_path.parent
        label = f"{folder.name}/{law}"
    scn = None
    if scenario_path is not None:
        scn = _scenario(Path(scenario_path))
    elif isinstance(name, str) and (DEFAULT_SCENARIO.parent / f"{name}.toml").is_file():
        scn = _scenario(DEFAULT_SCENARIO.parent / f"{name}.toml")
    if scn is None:
        return RunInfo(label, law, name if isinstance(name, str) else None)
    return RunInfo(label, law, scn.name, scn.fault_t_s, tuple(scn.airspeed_step),
                   tuple(scn.altitude_step))
