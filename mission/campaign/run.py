"""``run_campaign``: a spec's cases run (or resumed) into the output folder, then plotted."""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path

from .cases import cases_of
from .executors import CaseRunner
from .plots import plot_summary
from .spec import load_spec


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


