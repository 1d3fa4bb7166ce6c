"""``mission campaign SPEC.toml``: many flights of one scenario, swept or sampled, each one full
closed loop (plant-bridge and companion exchanging the same MAVLink bytes as ``mission fly``,
lockstep), in parallel processes on this machine or on a Dask cluster. A case's two sides run
in one process over the in-memory byte pipe (``mission.pipe_flight``; a lockstep flight gives
the same results as over UDP, tested) unless the spec says ``transport = "udp"`` (two
processes over loopback UDP, as ``mission fly``).

The spec (TOML, checked on load: a bad one stops with one line naming file, key, expectation)::

    name = "example"
    scenario = "default.toml"   # base scenario: beside the spec, else mission/scenarios;
                                # default the shipped default
    seed = 1                    # campaign seed: the random draws and each case's plant seed
    metrics = ["bank_rms_after_deg", "disengagements"]   # keys of fly()'s results.json
    fault_entry = 0             # which [[fault]] of the base the fault_* axes change
    transport = "pipe"          # "pipe" (one process a case) or "udp" (two processes)
    [sweep]                     # axes swept: every combination (a grid)
    law = ["nominal", "ir_mrac"]
    fault_value = [0.3, 0.6]
    [sample]                    # axes drawn at random, uniform in [lo, hi], ``count`` draws
    count = 3
    act_delay_s = [0.0, 0.08]

Axes (:data:`AXES`): ``law`` (swept only), ``fault_value`` / ``fault_t_s`` (value and onset of
the base scenario's [[fault]] entry ``fault_entry``; the [metrics] fault_t_s, where the
``*_before`` / ``*_after`` metrics split, follows the onset), ``act_delay_s`` (SIM_ACT_DELAY as
a fault at t = 0), ``input_delay_s`` (the controller file's ``[actuators] input_delay_s``, the
delay the companion assumes between its commands and the surfaces: each case flies a copy of the
controller file with it set, ``<case id>/controller.toml``), ``wind_mps`` / ``wind_dir_deg``
(SIM_WIND_SPD / SIM_WIND_DIR at t = 0), ``turbulence`` (SIM_TURB at t = 0, an integer severity),
``seed`` (the plant's ``--seed``: turbulence and sensor noise), ``airspeed_mps`` (the [aircraft]
trim airspeed; every [[command]] airspeed_mps is shifted by the same amount, so the aircraft is
asked to hold the speed it was trimmed at. The controller file is designed at one airspeed: away
from it the laws fly an off-design aircraft, which is the point of this axis), ``duration_s``.
An unknown axis is an error.

Cases, deterministic (from the spec only): the grid of the swept axes other than ``law``, times
the ``count`` draws of the sampled ones (``numpy.random.default_rng(seed)``, axes in the order
of :data:`AXES`), times the laws. Each grid-and-draw point has one plant seed,
``default_rng([seed, point index])`` (unless ``seed`` is an axis), shared by its laws so that
the laws meet the same gusts. A case's id is a hash of its law, its axis values, its plant
seed, the base scenario's text, its controller file's text and ``fault_entry``: the same case
in any campaign (or margin search) over the same base has the same id.

Output, ``DIR`` (default ``runs/campaigns/<name>/``): ``cases.csv`` (one row per case, appended
and flushed as each case ends, so that a rerun of an interrupted campaign runs only the cases
missing from it), ``<case id>/`` (the case's scenario.toml and its flight's logs and
results.json), ``campaign.json`` (the case list) and the plots ``<metric>_vs_<axis>.png`` (one
line per law). A case whose flight fails is a row with its one-line error in ``status`` (and
no metrics): it is not rerun. A progress line with an ETA goes to stderr. SIGTERM (or Ctrl-C)
stops the campaign: each worker stops its flight (both processes) and exits, the rows written
stay; the workers of a SIGKILLed campaign notice within 0.5 s and do the same.

On a Dask cluster (``--scheduler``) each case is one task (``run_case``); the rows come back to
this process, which alone writes cases.csv, while each case's logs are written by the worker
under ``DIR/<case id>/``: on a cluster of several machines ``DIR`` should be a shared path (and
the project installed on every worker). The scheduler is reached before anything is written: an
unreachable one is one line (``CampaignError``), ``DIR`` untouched.

A case is flown by :func:`fly_case`, i.e. ``mission.fly.fly`` with the plant's seed.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import itertools
import json
import math
import os
import signal
import sys
import threading
import time
import tomllib
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from companion.config import ConfigError, Table, load_toml

from .fly import RESULT_KEYS, TRANSPORTS, FlyError

AXES = ("law", "fault_value", "fault_t_s", "act_delay_s", "input_delay_s", "wind_mps",
        "wind_dir_deg", "turbulence", "seed", "airspeed_mps", "duration_s")
"""The axes a campaign may sweep or sample, in the order cases and draws use."""
INTEGER_AXES = frozenset({"turbulence", "seed"})
METRICS = (*RESULT_KEYS, "disengagements", "engaged_fraction", "vehicle_time_s", "frames")
"""Keys of results.json a campaign may collect (``disengagements`` as a count)."""
AT_START_FAULTS = {"act_delay_s": "SIM_ACT_DELAY", "wind_mps": "SIM_WIND_SPD",
                   "wind_dir_deg": "SIM_WIND_DIR", "turbulence": "SIM_TURB"}
SEED_LIMIT = 2**31 - 1
CASE_TIMEOUT_FACTOR = 20.0
"""A case's flight may take this many times its sim duration of wall time (plus 120 s)."""


class CampaignError(RuntimeError):
    """A campaign that cannot go on: ``str(err)`` is the one line to show."""


# --------------------------------------------------------------------------- the spec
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
        """The axes varied (not ``law``), in :data:`AXES` order."""
        return tuple(a for a in AXES if a != "law" and (a in self.sweep or a in self.sample))


def base_digest(scenario: Path) -> str:
    """A digest of what a case flies besides its axis values: the base scenario's text and
    the text of the controller file it names (a redesigned controller makes new cases)."""
    from .scenario import load_scenario

    controller = load_scenario(scenario).controller_file
    return hashlib.sha1(scenario.read_bytes() + b"\0" + controller.read_bytes()).hexdigest()[:12]


def _scenario_path(spec_path: Path, name: str | None) -> Path:
    from .scenario import DEFAULT_SCENARIO

    if name is None:
        return DEFAULT_SCENARIO
    for candidate in (spec_path.parent / name, DEFAULT_SCENARIO.parent / name):
        if candidate.is_file():
            return candidate
    raise ConfigError(spec_path, "scenario",
                      f"a scenario file beside the spec or in {DEFAULT_SCENARIO.parent}", name)


def _check_axis_value(spec_path: Path, key: str, axis: str, value: Any, laws: Iterable[str],
                      fault_name: str | None, duration_ok: Callable[[float], str | None]) -> Any:
    """One axis value, checked; the value (float, int or law name)."""
    if axis == "law":
        if value not in laws:
            raise ConfigError(spec_path, key, f"a law, one of {', '.join(laws)}", value)
        return value
    if isinstance(value, bool) or not isinstance(value, int | float) or not math.isfinite(value):
        raise ConfigError(spec_path, key, "finite numbers", value)
    if axis in INTEGER_AXES and value != int(value):
        raise ConfigError(spec_path, key, "whole numbers", value)
    from plant_bridge.faults import check_fault

    try:
        if axis in AT_START_FAULTS:
            check_fault(AT_START_FAULTS[axis], value)
        elif axis == "fault_value":
            check_fault(fault_name, value)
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
    return int(value) if axis in INTEGER_AXES else float(value)


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and check a campaign spec (module docstring)."""
    from companion.lateral import LAWS

    from .scenario import load_scenario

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
        if axis not in AXES:
            raise ConfigError(path, table.key(axis), f"an axis, one of {', '.join(AXES)}")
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
    laws = tuple(sweep.pop("law", [base.law]))
    return CampaignSpec(path, name, scenario, seed, tuple(metrics), entry, sweep, sample,
                        count, laws, transport)


def cases_of(spec: CampaignSpec) -> list[Case]:
    """The campaign's cases, in order (module docstring): deterministic from the spec."""
    import numpy as np

    swept = [a for a in AXES if a in spec.sweep]
    grid = [dict(zip(swept, combo, strict=True))
            for combo in itertools.product(*(spec.sweep[a] for a in swept))]
    rng = np.random.default_rng(spec.seed)
    draws: list[dict[str, float]] = []
    for _ in range(spec.count):
        draw: dict[str, float] = {}
        for axis in (a for a in AXES if a in spec.sample):
            lo, hi = spec.sample[axis]
            draw[axis] = (int(rng.integers(lo, hi, endpoint=True)) if axis in INTEGER_AXES
                          else round(float(rng.uniform(lo, hi)), 6))
        draws.append(draw)
    digest = f"{base_digest(spec.scenario)}:{spec.fault_entry}"
    cases: list[Case] = []
    for p, (g, d) in enumerate(itertools.product(grid, draws or [{}])):
        point = {**g, **d}
        seed = int(point.pop("seed")) if "seed" in point else \
            int(np.random.default_rng([spec.seed, p]).integers(0, SEED_LIMIT))
        values = tuple((a, point[a]) for a in AXES if a in point)
        for law in spec.laws:
            cases.append(Case(len(cases), law, values, seed, digest))
    return cases


# --------------------------------------------------------------------------- a case's scenario
def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int | float):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {v!r} as TOML")


def dump_toml(doc: dict[str, Any]) -> str:
    """TOML text of a scenario-shaped document: scalars, tables of scalars, arrays of tables."""
    lines = [f"{k} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict | list)
             or isinstance(v, list) and not (v and isinstance(v[0], dict))]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += ["", f"[{k}]", *(f"{kk} = {_toml_value(vv)}" for kk, vv in v.items())]
    for k, v in doc.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                lines += ["", f"[[{k}]]", *(f"{kk} = {_toml_value(vv)}" for kk, vv in item.items())]
    return "\n".join(lines) + "\n"


def case_scenario(base_path: Path, case: Case, fault_entry: int = 0) -> dict[str, Any]:
    """The base scenario's document with the case's axis values applied (module docstring)."""
    from .scenario import load_scenario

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
    at_start = [{"t_s": 0.0, "name": AT_START_FAULTS[a], "value": values[a]}
                for a in AT_START_FAULTS if a in values]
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
    commands = doc.pop("command", [])  # written after the tables ([[fault]] too)
    doc["command"] = commands
    if at_start or faults:
        doc["fault"] = at_start + faults
    return doc


# --------------------------------------------------------------------------- flying a case
def fly_case(scenario_path: Path, law: str, out_dir: Path, seed: int,
             timeout_s: float | None = None, transport: str = "pipe") -> dict[str, object]:
    """One case: ``fly()`` with the plant seeded over ``transport`` (results.json's content,
    written to ``out_dir``)."""
    from .fly import fly

    return fly(scenario_path, law, out_dir, timeout_s=timeout_s, echo=False, seed=seed,
               transport=transport)


def case_controller(controller: Path, input_delay_s: float, folder: Path) -> Path:
    """``folder/controller.toml``: ``controller`` with ``[actuators] input_delay_s`` set."""
    from companion.controller_config import load_controller, save_controller

    config = load_controller(controller)
    path = folder / "controller.toml"
    save_controller(replace(config, actuators=replace(config.actuators,
                                                      input_delay_s=input_delay_s)),
                    path, header=f"{controller.name} with input_delay_s = {input_delay_s:g}")
    return path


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
    scenario.write_text(dump_toml(doc))
    try:
        results = fly_case(scenario, case.law, folder, case.seed,
                           timeout_s=120.0 + CASE_TIMEOUT_FACTOR * float(doc["duration_s"]),
                           transport=transport)
        status = "ok"
    except (FlyError, ConfigError) as exc:
        results, status = None, "error: " + str(exc).replace("\n", " ")
    return {"results": results, "status": status, "wall_s": round(time.monotonic() - t0, 3)}


# --------------------------------------------------------------------------- cases.csv
def _cell(results: dict[str, Any] | None, metric: str) -> str:
    if results is None:
        return ""
    v = results.get(metric)
    if metric == "disengagements":
        return str(len(v or []))
    return "" if v is None else repr(v)


class CaseLog:
    """``DIR/cases.csv``: the rows done so far; a row appended and flushed per case."""

    def __init__(self, path: Path, columns: Sequence[str]) -> None:
        self.path, self.columns = path, list(columns)
        self.rows: dict[str, dict[str, str]] = {}
        if path.is_file():
            data = path.read_bytes()
            if data and not data.endswith(b"\n"):  # a row cut short by a kill: dropped
                with path.open("r+b") as f:
                    f.truncate(data.rfind(b"\n") + 1)
            with path.open(newline="") as f:
                reader = csv.DictReader(f)
                if reader.fieldnames and list(reader.fieldnames) != self.columns:
                    raise CampaignError(
                        f"{path}: its columns ({','.join(reader.fieldnames)}) are not this "
                        f"campaign's ({','.join(self.columns)}): use another --out")
                for row in reader:
                    if row.get("case_id") and None not in row.values():
                        self.rows[row["case_id"]] = row
        new = not path.is_file() or path.stat().st_size == 0
        self._file = path.open("a", newline="")
        self._writer = csv.DictWriter(self._file, self.columns)
        if new:
            self._writer.writeheader()
            self._file.flush()

    def append(self, row: dict[str, str]) -> None:
        self._writer.writerow(row)
        self._file.flush()
        self.rows[row["case_id"]] = row

    def close(self) -> None:
        self._file.close()


def columns_of(axes: Sequence[str], metrics: Sequence[str]) -> list[str]:
    return ["case_id", "index", "law", *axes, "plant_seed", *metrics, "status", "wall_s"]


def case_row(case: Case, axes: Sequence[str], metrics: Sequence[str],
             outcome: dict[str, Any]) -> dict[str, str]:
    row = {"case_id": case.case_id, "index": str(case.index), "law": case.law,
           "plant_seed": str(case.seed), "status": outcome["status"],
           "wall_s": repr(outcome["wall_s"])}
    row.update({a: repr(case.value(a)) for a in axes})
    row.update({m: _cell(outcome["results"], m) for m in metrics})
    return row


# --------------------------------------------------------------------------- progress
class Progress:
    """One line on stderr, updated with \\r on a TTY, a line per case otherwise."""

    def __init__(self, total: int, done: int, workers: int, stream: Any = None) -> None:
        self.total, self.done, self.ran, self.workers = total, done, 0, workers
        self.stream = stream or sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = time.monotonic()

    def line(self, last: str = "") -> str:
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(20 * frac) + "." * (20 - int(20 * frac))
        remaining = self.total - self.done
        if self.ran:
            eta_s = (time.monotonic() - self.t0) / self.ran * remaining
            eta = f"ETA {int(eta_s // 60)}m{int(eta_s % 60):02d}s"
        else:
            eta = "ETA -"
        return f"campaign [{bar}] {self.done}/{self.total} {100 * frac:3.0f}% {eta} {last}"

    def update(self, last: str) -> None:
        self.done += 1
        self.ran += 1
        text = self.line(last)
        if self.tty:
            self.stream.write("\r" + text[:160].ljust(160))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self.ran:
            self.stream.write("\n")
            self.stream.flush()


# --------------------------------------------------------------------------- executors
_WORKER_STOPPING = threading.Event()
"""Set in a pool worker told to stop: the flight under way is unwound, then the worker exits
(a ProcessPoolExecutor worker would otherwise take the SystemExit as the task's result and go
on with the next queued case)."""
PARENT_GONE_EXIT_S = 30.0
"""A worker whose campaign died exits after this long even if its flight did not unwind."""


def _worker_terminate(signum: int, frame: object) -> None:
    _WORKER_STOPPING.set()
    raise SystemExit(128 + signum)


def _worker_init(parent: int) -> None:
    """In a pool worker: SIGTERM unwinds the flight (both processes stopped) and ends the
    worker; if the campaign process dies (SIGKILL), the worker does the same to itself instead
    of lingering or flying the cases queued to it."""
    signal.signal(signal.SIGTERM, _worker_terminate)

    def watch() -> None:
        while os.getppid() == parent:
            time.sleep(0.5)
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(PARENT_GONE_EXIT_S)
        os._exit(128 + signal.SIGTERM)

    threading.Thread(target=watch, daemon=True).start()


def _pool_case(*args: Any) -> dict[str, Any]:
    """``run_case`` in a pool worker: a worker told to stop exits once its flight is stopped."""
    if _WORKER_STOPPING.is_set():
        os._exit(128 + signal.SIGTERM)
    try:
        return run_case(*args)
    except BaseException:
        if _WORKER_STOPPING.is_set():
            os._exit(128 + signal.SIGTERM)
        raise


def _terminate(signum: int, frame: object) -> None:
    raise SystemExit(128 + signum)


@dataclass
class CaseRunner:
    """Runs cases of one base scenario into ``out_dir`` (local pool, or Dask if ``scheduler``),
    skipping those already in cases.csv; ``run`` returns {case_id: row} of the cases asked."""

    base: Path
    out_dir: Path
    axes: tuple[str, ...]
    metrics: tuple[str, ...]
    workers: int = 2
    scheduler: str | None = None
    fault_entry: int = 0
    echo: bool = True
    transport: str = "pipe"
    flights_run: int = 0
    _client: Any = field(default=None, repr=False)

    def __post_init__(self) -> None:
        if self.workers < 1:
            raise CampaignError(f"--workers must be >= 1, got {self.workers}")

    def connect(self) -> None:
        """Reach the Dask scheduler (if any) before anything is written."""
        if self.scheduler is None or self._client is not None:
            return
        try:
            from dask.distributed import Client
        except ImportError:
            raise CampaignError("--scheduler needs dask.distributed: pip install "
                                "'dask[distributed]'") from None
        try:
            self._client = Client(self.scheduler, timeout="5s", set_as_default=False)
        except (OSError, TimeoutError, ValueError) as exc:
            reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise CampaignError(f"cannot reach the Dask scheduler at {self.scheduler}: "
                                f"{reason}") from None

    def close(self) -> None:
        if self._client is not None:
            self._client.close()
            self._client = None

    def run(self, cases: Sequence[Case]) -> dict[str, dict[str, str]]:
        self.connect()
        self.out_dir.mkdir(parents=True, exist_ok=True)
        log = CaseLog(self.out_dir / "cases.csv", columns_of(self.axes, self.metrics))
        try:
            todo = list({c.case_id: c for c in cases if c.case_id not in log.rows}.values())
            unique = len({c.case_id for c in cases})  # two draws may make one case
            progress = Progress(unique, unique - len(todo), self.workers)
            if todo:
                for case, outcome in self._execute(todo):
                    log.append(case_row(case, self.axes, self.metrics, outcome))
                    self.flights_run += 1
                    if self.echo:
                        progress.update(f"{case.case_id} {case.law} {outcome['status'][:60]}")
            if self.echo:
                progress.close()
            return {c.case_id: log.rows[c.case_id] for c in cases}
        finally:
            log.close()

    def _execute(self, todo: Sequence[Case]) -> Iterable[tuple[Case, dict[str, Any]]]:
        args = [(str(self.base), c, str(self.out_dir / c.case_id), self.fault_entry,
                 self.transport) for c in todo]
        if self._client is not None:
            from dask.distributed import as_completed

            futures = {self._client.submit(run_case, *a, pure=False, key=f"case-{a[1].case_id}"):
                       a[1] for a in args}
            try:
                for fut in as_completed(futures, loop=self._client.loop):
                    yield futures[fut], fut.result()
            finally:
                for fut in futures:
                    fut.cancel()
            return
        from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait

        pool = ProcessPoolExecutor(max_workers=min(self.workers, len(todo)),
                                   initializer=_worker_init, initargs=(os.getpid(),))
        clean = False
        try:
            pending = {pool.submit(_pool_case, *a): a[1] for a in args}
            while pending:
                done, _ = wait(pending, return_when=FIRST_COMPLETED)
                for fut in sorted(done, key=lambda f: pending[f].index):
                    yield pending.pop(fut), fut.result()
            clean = True
        finally:
            if not clean:  # interrupted: each worker stops its flight (SIGTERM), then ends
                for proc in list(getattr(pool, "_processes", {}).values()):
                    if proc.is_alive():
                        os.kill(proc.pid, signal.SIGTERM)
            pool.shutdown(wait=True, cancel_futures=True)


# --------------------------------------------------------------------------- plots
def _number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def plot_summary(rows: Sequence[dict[str, str]], axes: Sequence[str], metrics: Sequence[str],
                 out_dir: Path) -> list[Path]:
    """``<metric>_vs_<axis>.png``: each metric against each varied axis, one line per law (the
    mean over the other axes at each value, the cases as dots); ``<metric>_by_law.png`` when no
    axis varies."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = sorted({r["law"] for r in rows})
    varied = [a for a in axes if len({r[a] for r in rows}) > 1]
    paths: list[Path] = []
    for metric in metrics:
        for axis in varied or [None]:
            fig, ax = plt.subplots(figsize=(6, 4))
            for i, law in enumerate(laws):
                pts = sorted((_number(r[axis]) if axis else float(i), _number(r[metric]))
                             for r in rows if r["law"] == law)
                xs = [p[0] for p in pts]
                ys = [p[1] for p in pts]
                ax.plot(xs, ys, "o", alpha=0.35, color=f"C{i}")
                ux = sorted(set(xs))
                means = [float(sum(y for x, y in pts if x == u and math.isfinite(y))
                               / max(1, sum(1 for x, y in pts if x == u and math.isfinite(y))))
                         if any(x == u and math.isfinite(y) for x, y in pts) else math.nan
                         for u in ux]
                ax.plot(ux, means, "-", color=f"C{i}", label=law)
            ax.set_xlabel(axis or "law")
            if axis is None:
                ax.set_xticks(range(len(laws)), laws)
            ax.set_ylabel(metric)
            ax.grid(True, alpha=0.3)
            ax.legend()
            fig.tight_layout()
            path = out_dir / (f"{metric}_vs_{axis}.png" if axis else f"{metric}_by_law.png")
            fig.savefig(path, dpi=90)
            plt.close(fig)
            paths.append(path)
    return paths


# --------------------------------------------------------------------------- the campaign
@dataclass
class CampaignResult:
    out_dir: Path
    rows: list[dict[str, str]]
    flights_run: int
    plots: list[Path]


def run_campaign(spec_path: str | Path, out_dir: str | Path | None = None, workers: int = 2,
                 scheduler: str | None = None, *, echo: bool = True,
                 plots: bool = True) -> CampaignResult:
    """Run (or resume) a campaign; ConfigError for a bad spec, CampaignError otherwise."""
    spec = load_spec(spec_path)
    cases = cases_of(spec)
    out = Path(out_dir) if out_dir is not None else Path("runs") / "campaigns" / spec.name
    runner = CaseRunner(spec.scenario, out, spec.axes, spec.metrics, workers, scheduler,
                        spec.fault_entry, echo, spec.transport)
    try:
        runner.connect()
        out.mkdir(parents=True, exist_ok=True)
        (out / "campaign.json").write_text(json.dumps(
            {"spec": str(spec.path), "scenario": str(spec.scenario),
             "cases": [{"case_id": c.case_id, "index": c.index, "law": c.law,
                        "plant_seed": c.seed, **dict(c.values)} for c in cases]},
            indent=1) + "\n")
        done = runner.run(cases)
    finally:
        runner.close()
    rows = [done[c.case_id] for c in cases]
    pngs = plot_summary(rows, spec.axes, spec.metrics, out) if plots else []
    if echo:
        failed = sum(r["status"] != "ok" for r in rows)
        print(f"campaign {spec.name}: {len(rows)} cases ({runner.flights_run} flown now, "
              f"{len(rows) - runner.flights_run} from before, {failed} failed), "
              f"{out / 'cases.csv'}, {len(pngs)} plots")
    return CampaignResult(out, rows, runner.flights_run, pngs)


def _run(args: argparse.Namespace) -> int:
    previous = signal.signal(signal.SIGTERM, _terminate)
    try:
        run_campaign(args.spec, args.out, args.workers, args.scheduler)
    except (ConfigError, CampaignError, FlyError) as exc:
        print(f"mission campaign: error: {exc}", file=sys.stderr)
        return 2
    finally:
        signal.signal(signal.SIGTERM, previous)
    return 0


def add_campaign_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``mission campaign SPEC.toml [--workers N] [--scheduler ADDRESS] [--out DIR]``."""
    p = subparsers.add_parser(
        "campaign", help="run many flights: sweeps and Monte Carlo of a scenario",
        description="Run a campaign spec: one closed-loop flight per case, in parallel "
                    "processes (or on a Dask cluster); cases.csv, plots; a rerun resumes.")
    p.add_argument("spec", help="campaign spec TOML (see mission/campaigns/example.toml)")
    p.add_argument("--workers", type=int, default=2, help="parallel flights (default 2)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler (tcp://host:8786): run the cases on that cluster")
    p.add_argument("--out", help="output folder (default runs/campaigns/<name>/)")
    p.set_defaults(func=_run)
    return p
