"""``mission reproduce``: run the thesis's examples, write results.json, report.md and plots.

results.json holds one section per example (``wing_rock``, ``roll_lambda``, ...) with its
named figures, and under ``how`` a short text of how each figure was obtained. Runs that
diverged are reported as ``Infinity`` (JSON's extension for inf, which Python reads back).
"""

from __future__ import annotations

import importlib
import json
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from .examples import EXAMPLES
from .examples.context import ExampleContext, ExampleResult


def _progress_printer(name: str, t_start: float) -> Callable[[str], None]:
    def progress(message: str) -> None:
        print(f"[{time.monotonic() - t_start:7.1f} s] {name}: {message}", flush=True)
    return progress


def run_examples(names: Sequence[str] | None, out_dir: Path) -> dict:
    """Run the named examples (all by default) and write the outputs into ``out_dir``."""
    names = list(names) if names else list(EXAMPLES)
    unknown = [n for n in names if n not in EXAMPLES]
    if unknown:
        raise ValueError(f"unknown example {unknown[0]!r}; known: {', '.join(EXAMPLES)}")
    import matplotlib

    matplotlib.use("Agg")
    out_dir.mkdir(parents=True, exist_ok=True)
    results_path = out_dir / "results.json"
    results: dict = json.loads(results_path.read_text()) if results_path.exists() else {}
    sections: list[str] = []
    t_start = time.monotonic()
    for name in names:
        module = importlib.import_module(EXAMPLES[name])
        ctx = ExampleContext(name, out_dir, _progress_printer(name, t_start))
        ctx.progress("start")
        result: ExampleResult = module.run(ctx)
        results[module.KEY] = {**result.figures, "how": result.how}
        sections.append(result.report_md)
        # write after every example so an interruption keeps what was finished
        results_path.write_text(json.dumps(results, indent=2, sort_keys=True))
        ctx.progress("done")
    report = "# Thesis examples reproduced\n\n" + "\n\n".join(sections) + "\n"
    (out_dir / "report.md").write_text(report)
    print(f"wrote {results_path} and {out_dir / 'report.md'}", file=sys.stderr)
    return results
