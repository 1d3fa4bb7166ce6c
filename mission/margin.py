"""``mission margin --aircraft c172p --law ir_mrac [--law nominal ...]``: the actuator-delay
margin of each law on the JSBSim airframe, by bisection over SIM_ACT_DELAY, as a campaign.

The flight (``margin_<aircraft>.toml``, written into the output folder): the airframe trimmed
at its design point (the controller file's ``[longitudinal.model]`` airspeed and altitude), bank
steps 0 / +30 / -30 / 0 / +30 / 0 deg (``BANK_STEPS``), 40 s by default, the delay set at
t = 0 (SIM_ACT_DELAY, a transport delay of all four commands in the plant).

With ``--input-delay match`` each flight's controller assumes the plant's delay (the campaign
axis ``input_delay_s`` set to SIM_ACT_DELAY: ``companion.input_delay`` feeds the laws the
input the surfaces had); by default the controller file's own value (0 as shipped).
``--link-latency-ms MS`` flies every flight on a link with that mean one-way latency
(SIM_LINK_LAT_MS at t = 0, a plant parameter as the campaign's axes set them).

Criterion (a delay *holds* when the flight): ends engaged throughout (no disengagement: the
companion disengages on envelope exceedance or non-finite numbers, i.e. divergence) and tracks
the law's reference model with a bank RMS error (``bank_rms_after_deg``, from 5 s on) at most
``--rms-bound-deg`` (default 5 deg: several times the error of a healthy flight, well below a
limit cycle's). The margin is the largest delay that holds.

The flights fly a copy of the controller file without its ``[margins]``
(``margin_controller``: the companion's margin gate must not stand in for the law measured);
its ``[[delay_bands]]`` fly, picked by the companion at the told delay (``match``).

Beside it, the "no harm" margin of every adaptive law (``mission.margin_no_harm``: bank RMS
<= 1.1x the nominal law's at the same delay before a fault, <= 1.0x after; ``--stable-only``
skips it), flown in ``DIR/no_harm/``. ``--write`` (with ``match``) writes both into the
airframe's controller file's ``[margins]`` (``mission.margin_file``), where the companion's
margin gate reads them.

Bisection: the first batch flies ``lo`` and ``hi`` for every law (``lo`` must hold, ``hi`` must
not: otherwise the margin is reported as ``< lo`` / ``>= hi``), then each step flies the
midpoint of every law whose bracket is wider than ``--tol-s``, one case per law, run in
parallel (the cases of a step are one batch of the campaign). Each flight is a case of the
campaign machinery (``mission.campaign``): rows in ``DIR/cases.csv``, so an interrupted search
resumes from the flights already flown. The margins go to ``DIR/margin.json``, beside the wing
rock's (``runs/reproduce/results.json``: ``wing_rock.delay_margin_s``) when that file exists.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

from companion.config import ConfigError
from companion.dataclass_toml import dumps

from .campaign import CampaignError, Case, CaseRunner, base_digest
from .campaign.spec import axis_order
from .commands import HelpFormatter, run_command
from .fly import FlyError
from .margin_file import write_margins
from .margin_no_harm import FAULT, NO_HARM_CRITERION, no_harm

BANK_STEPS = ((0.0, 0.0), (5.0, 30.0), (15.0, -30.0), (25.0, 0.0), (30.0, 30.0), (37.0, 0.0))
"""(t_s, bank_deg) of the margin flight's bank commands (scaled to the duration)."""
SETTLE_S = 5.0
METRICS = ("bank_rms_after_deg", "disengagements", "engaged_fraction")
WING_ROCK_RESULTS = Path("runs/reproduce/results.json")


def design_point(controller: Path) -> tuple[float, float]:
    """(calibrated airspeed_mps, altitude_m) the controller file was designed at
    (``[longitudinal.model]``, whose airspeed is the true one; 50 m/s and 1000 m if it does not
    say)."""
    import tomllib

    from companion.airdata import calibrated_from_true

    model = tomllib.loads(controller.read_text()).get("longitudinal", {}).get("model", {})
    v, h = model.get("airspeed_mps"), model.get("altitude_m")
    h = round(float(h), 3) if isinstance(h, int | float) else 1000.0
    return (round(calibrated_from_true(float(v), h), 3) if isinstance(v, int | float)
            else 50.0, h)


def margin_scenario(aircraft: str, out_dir: Path, duration_s: float = 40.0,
                    fault: tuple[float, str, float] | None = None) -> Path:
    """Write the margin flight for ``aircraft`` (its design ``companion/designs/<name>.toml``
    without its ``[margins]``, ``margin_controller``); ``fault`` (t_s, name, value): the
    flight with that fault, split there for the before / after metrics."""
    from .scenario import DESIGNS

    controller = DESIGNS / f"{aircraft}.toml"
    if not controller.is_file():
        known = ", ".join(sorted(p.stem for p in DESIGNS.glob("*.toml")))
        raise ConfigError("--aircraft", "aircraft", f"an airframe with a design ({known})",
                          aircraft)
    if not duration_s > SETTLE_S + 5.0:
        raise ConfigError("--duration-s", "duration_s", f"more than {SETTLE_S + 5:g} s",
                          duration_s)
    airspeed, altitude = design_point(controller)
    out_dir.mkdir(parents=True, exist_ok=True)
    flown = margin_controller(controller, out_dir)
    scale = duration_s / 40.0
    commands = [{"t_s": 0.0, "bank_deg": 0.0, "sideslip_deg": 0.0, "airspeed_mps": airspeed,
                 "altitude_m": altitude}]
    commands += [{"t_s": round(t * scale, 3), "bank_deg": b} for t, b in BANK_STEPS[1:]]
    doc = {"name": f"margin_{aircraft}", "duration_s": float(duration_s),
           "aircraft": {"name": aircraft, "airspeed_mps": airspeed, "altitude_m": altitude,
                        "heading_deg": 0.0},
           "controller": {"file": flown.name, "law": "ir_mrac", "longitudinal": True},
           "metrics": {"fault_t_s": SETTLE_S, "airspeed_step": [0.0, float(duration_s)],
                       "altitude_step": [0.0, float(duration_s)]},
           "command": commands}
    if fault is not None:
        doc["name"] += "_fault"
        doc["metrics"]["fault_t_s"] = fault[0]
        doc["fault"] = [{"t_s": fault[0], "name": fault[1], "value": fault[2]}]
    path = out_dir / f"{doc['name']}.toml"
    _write_if_changed(path, dumps(doc))
    return path


def _write_if_changed(path: Path, text: str) -> None:
    if not path.is_file() or path.read_text() != text:  # unchanged: case ids stay the same
        path.write_text(text)


def margin_controller(controller: Path, out_dir: Path) -> Path:
    """``out_dir/controller.toml``: the controller file without its ``[margins]``, so that the
    margin gate (``companion.margin_gate``) never stands in for the law being measured; its
    ``[[delay_bands]]`` fly (the companion picks them at the told delay)."""
    from companion.controller_config import load_controller, save_controller
    from companion.gain_bands import DelayDesign

    config = load_controller(controller)
    config = replace(config, delay_design=DelayDesign(config.delay_design.bands))
    path = out_dir / "controller.toml"
    save_controller(config, path, f"{controller.name} without [margins], for mission margin")
    return path


def holds(row: dict[str, str], rms_bound_deg: float) -> bool:
    """The criterion of the module docstring."""
    if row["status"] != "ok" or row["disengagements"] != "0":
        return False
    try:
        rms, engaged = float(row["bank_rms_after_deg"]), float(row["engaged_fraction"])
    except ValueError:
        return False
    return math.isfinite(rms) and rms <= rms_bound_deg and engaged >= 0.999


@dataclass
class Bracket:
    lo: float  # holds
    hi: float  # does not hold
    note: str = ""

    @property
    def margin_s(self) -> float:
        return self.lo


def margin_case(law: str, delay: float, axes: tuple[str, ...], delays: tuple[str, ...],
                fixed: dict[str, float], digest: str) -> Case:
    """The flight of ``law`` at ``delay`` (every axis in ``delays`` set to it)."""
    return Case(0, law, tuple((a, round(delay, 6) if a in delays else fixed[a]) for a in axes),
                0, digest)


def bisect(runner: CaseRunner, laws: list[str], lo: float, hi: float, tol_s: float,
           cases_at: Callable[[str, float], list[Case]],
           verdict: Callable[[str, float, dict[str, dict[str, str]]], bool],
           echo: bool) -> dict[str, Bracket]:
    """Each law's bracket of the largest delay whose flights (``cases_at``) pass ``verdict``
    (module docstring: lo and hi first, then the midpoints, one batch a step)."""
    rows = runner.run([c for law in laws for d in (lo, hi) for c in cases_at(law, d)])
    brackets: dict[str, Bracket] = {}
    for law in laws:
        lo_ok, hi_ok = verdict(law, lo, rows), verdict(law, hi, rows)
        if not lo_ok:
            brackets[law] = Bracket(math.nan, lo, f"< {lo:g} s (fails at the lower bound)")
        elif hi_ok:
            brackets[law] = Bracket(hi, math.nan, f">= {hi:g} s (holds at the upper bound)")
        else:
            brackets[law] = Bracket(lo, hi)
    step = 0
    while True:
        open_laws = [law for law, b in brackets.items()
                     if not b.note and b.hi - b.lo > tol_s + 1e-9]
        if not open_laws:
            return brackets
        step += 1
        mids = {law: round(0.5 * (brackets[law].lo + brackets[law].hi), 6) for law in open_laws}
        rows = runner.run([c for law in open_laws for c in cases_at(law, mids[law])])
        for law in open_laws:
            if verdict(law, mids[law], rows):
                brackets[law].lo = mids[law]
            else:
                brackets[law].hi = mids[law]
        if echo:
            print("margin step " + str(step) + ": " + ", ".join(
                f"{law} [{brackets[law].lo:.4f}, {brackets[law].hi:.4f}] s"
                for law in open_laws), file=sys.stderr)


def find_margins(aircraft: str, laws: list[str], out_dir: Path, *, lo: float = 0.0,
                 hi: float = 0.4, tol_s: float = 0.01, duration_s: float = 40.0,
                 rms_bound_deg: float = 5.0, workers: int = 2, scheduler: str | None = None,
                 echo: bool = True, match_input_delay: bool = False,
                 plant_parameters: dict[str, float] | None = None,
                 no_harm: bool = True) -> dict[str, dict[str, object]]:
    """Bisect each law's delay margin (module docstring); margin.json's content.
    ``match_input_delay``: each flight's controller assumes the delay the plant has
    (``[actuators] input_delay_s`` = SIM_ACT_DELAY, the campaign axis ``input_delay_s``).
    ``plant_parameters``: plant parameters set at t = 0 in every flight (``{"SIM_LINK_LAT_MS":
    20.0}``: the margin on that link), as the campaign's plant-parameter axes. ``no_harm``:
    also each adaptive law's no-harm margin (``mission.margin_no_harm``)."""
    from companion.lateral import LAWS
    from plant_bridge.fault_schedule import check_parameter

    bad = [law for law in laws if law not in LAWS]
    if bad or not laws:
        raise ConfigError("--law", "law", f"one of {', '.join(LAWS)}", ",".join(bad))
    if not 0.0 <= lo < hi <= 1.0 or not tol_s > 0:
        raise ConfigError("--lo/--hi/--tol-s", "delay", "0 <= lo < hi <= 1 s and tol > 0",
                          [lo, hi, tol_s])
    fixed: dict[str, float] = {}
    for name, value in (plant_parameters or {}).items():
        if name == "SIM_ACT_DELAY":
            raise ConfigError("plant parameter", name, "a parameter other than the delay "
                              "bisected", value)
        try:
            fixed[name] = check_parameter(name, value)
        except ValueError as exc:
            raise ConfigError("plant parameter", name, f"a valid value ({exc})") from None
    delays = ("act_delay_s", "input_delay_s") if match_input_delay else ("act_delay_s",)
    axes = tuple(axis_order([*delays, *fixed]))
    # the base scenario is set below: the scheduler is reached before anything is written
    runner = CaseRunner(Path(), out_dir, axes, METRICS, workers, scheduler, echo=echo)
    runner.connect()  # an unreachable scheduler stops here, nothing written
    base = margin_scenario(aircraft, out_dir, duration_s)
    runner.base = base
    digest = base_digest(base)

    def case(law: str, delay: float) -> Case:
        return margin_case(law, delay, axes, delays, fixed, digest)

    try:
        brackets = bisect(runner, laws, lo, hi, tol_s, lambda law, d: [case(law, d)],
                          lambda law, d, rows: holds(rows[case(law, d).case_id],
                                                     rms_bound_deg), echo)
    finally:
        runner.close()
    harmless: dict[str, Bracket] = {}
    adaptive = [law for law in laws if law != "nominal"]
    if no_harm and adaptive:
        harmless = no_harm_margins(aircraft, adaptive, out_dir / "no_harm", lo, hi, tol_s,
                                   duration_s, workers, scheduler, echo, delays, fixed)
    report: dict[str, object] = {
        "aircraft": aircraft, "scenario": str(base), "input_delay_matched": match_input_delay,
        "plant_parameters": fixed,
        "criterion":
            f"no disengagement, engaged throughout and bank RMS against the reference model "
            f"(from {SETTLE_S:g} s) <= {rms_bound_deg:g} deg", "tol_s": tol_s,
        "flights": runner.flights_run,
        "delay_margin_s": {law: (None if math.isnan(b.margin_s) else round(b.margin_s, 6))
                           for law, b in brackets.items()},
        "bracket_s": {law: [None if math.isnan(v) else round(v, 6) for v in (b.lo, b.hi)]
                      for law, b in brackets.items()},
        "notes": {law: b.note for law, b in brackets.items() if b.note},
    }
    if harmless:
        report["no_harm_criterion"] = NO_HARM_CRITERION
        report["no_harm_margin_s"] = {law: None if math.isnan(b.margin_s)
                                      else round(b.margin_s, 6) for law, b in harmless.items()}
        report["no_harm_notes"] = {law: b.note for law, b in harmless.items() if b.note}
    if WING_ROCK_RESULTS.is_file():
        try:
            wing = json.loads(WING_ROCK_RESULTS.read_text()).get("wing_rock", {})
            if "delay_margin_s" in wing:
                report["wing_rock_delay_margin_s"] = wing["delay_margin_s"]
        except (OSError, json.JSONDecodeError, AttributeError):
            pass
    (out_dir / "margin.json").write_text(json.dumps(report, indent=2, sort_keys=True) + "\n")
    if echo:
        print(margin_table(report))
    return report


def no_harm_margins(aircraft: str, laws: list[str], out_dir: Path, lo: float, hi: float,
                    tol_s: float, duration_s: float, workers: int, scheduler: str | None,
                    echo: bool, delays: tuple[str, ...], fixed: dict[str, float]
                    ) -> dict[str, Bracket]:
    """Each adaptive law's no-harm bracket (``mission.margin_no_harm``), flights in
    ``out_dir``: the margin flight with the fault at half time, each law beside the nominal
    law at the same delay."""
    axes = tuple(axis_order([*delays, *fixed]))
    base = margin_scenario(aircraft, out_dir, duration_s, (0.5 * duration_s, *FAULT))
    runner = CaseRunner(base, out_dir, axes, (*METRICS, "bank_rms_before_deg"), workers,
                        scheduler, echo=echo)
    digest = base_digest(base)

    def cases(law: str, d: float) -> list[Case]:
        return [margin_case(law, d, axes, delays, fixed, digest),
                margin_case("nominal", d, axes, delays, fixed, digest)]

    def verdict(law: str, d: float, rows: dict[str, dict[str, str]]) -> bool:
        flown, nominal = cases(law, d)
        return no_harm(rows[flown.case_id], rows[nominal.case_id])

    try:
        return bisect(runner, laws, lo, hi, tol_s, cases, verdict, echo)
    finally:
        runner.close()


def margin_table(report: dict[str, object]) -> str:
    """Each law's margin on the airframe, beside the wing rock's (if known)."""
    wing = report.get("wing_rock_delay_margin_s", {}) or {}
    margins: dict = report["delay_margin_s"]  # type: ignore[assignment]
    notes: dict = report["notes"]  # type: ignore[assignment]
    harmless: dict = report.get("no_harm_margin_s") or {}  # type: ignore[assignment]
    harm_notes: dict = report.get("no_harm_notes") or {}  # type: ignore[assignment]
    plant = report.get("plant_parameters") or {}
    on = "".join(f", {k} = {v:g}" for k, v in plant.items())  # type: ignore[union-attr]
    lines = [f"delay margin ({report['aircraft']}{on}, {report['criterion']})"]
    if harmless:
        lines.append(f"no harm: {report['no_harm_criterion']}")
    lines.append(f"{'law':10s}{report['aircraft'] + ' s':>14s}"
                 + (f"{'no harm s':>14s}" if harmless else "") + f"{'wing rock s':>14s}")

    def cell(values: dict, law_notes: dict, law: str) -> str:
        m = values.get(law)
        return law_notes.get(law) or ("-" if m is None else f"{m:.4f}")

    for law in sorted(set(margins) | set(wing)):
        w = wing.get(law)
        lines.append(f"{law:10s}{cell(margins, notes, law):>14s}"
                     + (f"{cell(harmless, harm_notes, law):>14s}" if harmless else "")
                     + f"{'-' if w is None else f'{w:.4f}':>14s}")
    return "\n".join(lines)


def _run(args: argparse.Namespace) -> int:
    from .scenario import DESIGNS

    out = Path(args.out) if args.out else Path("runs") / "margin" / args.aircraft
    if args.write and args.input_delay != "match":
        print("mission margin: error: --write needs --input-delay match (the gate acts on the "
              "measured delay, which the companion is then told)", file=sys.stderr)
        return 2

    def go() -> None:
        report = find_margins(
            args.aircraft, args.law or ["ir_mrac"], out, lo=args.lo, hi=args.hi,
            tol_s=args.tol_s, duration_s=args.duration_s, rms_bound_deg=args.rms_bound_deg,
            workers=args.workers, scheduler=args.scheduler,
            match_input_delay=args.input_delay == "match",
            plant_parameters=None if args.link_latency_ms is None
            else {"SIM_LINK_LAT_MS": args.link_latency_ms}, no_harm=not args.stable_only)
        if args.write:
            target = DESIGNS / f"{args.aircraft}.toml"
            write_margins(report, target)
            print(f"mission margin: wrote [margins] to {target}")

    return run_command("margin", go, (ConfigError, CampaignError, FlyError))


def add_margin_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``mission margin --aircraft c172p --law ir_mrac [--law nominal ...] [--out DIR]``."""
    p = subparsers.add_parser(
        "margin", help="actuator-delay margin of each law on a JSBSim airframe (bisection)",
        formatter_class=HelpFormatter,
        description="Bisect SIM_ACT_DELAY for each law: the largest delay with no "
                    "disengagement and bank RMS against the reference model <= the bound, "
                    "and the largest with no harm against the nominal law at that delay "
                    "(mission.margin_no_harm).")
    p.add_argument("--aircraft", default="c172p",
                   help="airframe with a shipped design (companion/designs/<name>.toml)")
    p.add_argument("--law", action="append", help="law (repeat for several; default ir_mrac)")
    p.add_argument("--out", help="output folder (default runs/margin/<aircraft>/)")
    p.add_argument("--lo", type=float, default=0.0, help="delay that should hold, s")
    p.add_argument("--hi", type=float, default=0.4, help="delay that should not hold, s")
    p.add_argument("--tol-s", type=float, default=0.01, help="bracket width to stop at, s")
    p.add_argument("--duration-s", type=float, default=40.0, help="flight length, s")
    p.add_argument("--rms-bound-deg", type=float, default=5.0,
                   help="bank RMS error bound of the criterion, deg")
    p.add_argument("--workers", type=int, default=2, help="parallel flights")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler (tcp://host:8786): run the flights on that cluster")
    p.add_argument("--input-delay", choices=("design", "match"), default="design",
                   help="design: the controller file's input_delay_s; match: "
                        "each flight's controller assumes the plant's delay")
    p.add_argument("--link-latency-ms", type=float, metavar="MS",
                   help="mean one-way link latency of the fake vehicle in every flight "
                        "(SIM_LINK_LAT_MS at t = 0; default: the plant's, none)")
    p.add_argument("--stable-only", action="store_true",
                   help="only the stable criterion (no no-harm search: no nominal flights)")
    p.add_argument("--write", action="store_true",
                   help="write the margins into the airframe's controller file ([margins]; "
                        "needs --input-delay match)")
    p.set_defaults(func=_run)
    return p
