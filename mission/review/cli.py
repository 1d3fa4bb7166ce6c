"""``mission review LOG ... [--truth TRUTH.csv|- ...] [--scenario FILE] [--out DIR]``.

Every log is read and checked before anything is written: a log that is empty or not a log,
or a bad option, stops the review with one line ``mission review: ...`` (exit 2) and leaves
``--out`` as it was. A log whose last frame is cut (power lost) is reviewed up to its last
complete frame by default, saying how many bytes were cut.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from . import ReviewError


def _review(args: argparse.Namespace) -> int:
    from .analysis import review
    from .logs import read_log
    from .report import render, write_outputs
    from .run import run_info
    from .segments import segment_flight
    from .truth import read_truth

    truths = args.truth or []
    if truths and len(truths) != len(args.logs):
        raise ReviewError(f"--truth given {len(truths)} times for {len(args.logs)} logs: give "
                          "one per log, in the same order ('-' for a log without), or none")
    logs = [read_log(p, refuse_truncated=args.refuse_truncated) for p in args.logs]
    truth_logs = [None if p == "-" else read_truth(p) for p in truths] or [None] * len(logs)
    runs = [run_info(log.path, args.scenario) for log in logs]
    reviews = [review(log, segment_flight(log), truth, run)
               for log, truth, run in zip(logs, truth_logs, runs, strict=True)]
    page, results = render(reviews)
    html_path, json_path = write_outputs(Path(args.out), page, results)
    for r in results["logs"]:
        f = r["flight"]
        osc = "; ".join(f"segment {m['index']}: {', '.join(m['oscillation']['named_peaks'])}"
                        for m in r["segments"] if m["oscillation"]["named_peaks"]) or "none"
        print(f"{r['name']}: {len(r['segments'])} segments, {f['duration_s']:.1f} s, "
              f"engaged {f['engaged_s']:.1f} s, oscillations: {osc}, "
              f"warnings: {len(r['warnings'])}")
    print(f"report: {html_path}\nresults: {json_path}")
    return 0


def run_review(args: argparse.Namespace) -> int:
    """The subcommand: one line naming it on any error a user can cause (exit 2)."""
    try:
        return _review(args)
    except (ValueError, OSError) as exc:
        print(f"mission review: {exc}", file=sys.stderr)
        return 2


class _HelpFormatter(argparse.RawDescriptionHelpFormatter,
                     argparse.ArgumentDefaultsHelpFormatter):
    """The description as written, every option's default in its help (a None default is
    explained in the help itself)."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None:
            return action.help
        return super()._get_help_string(action)


def add_review_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``review`` to the ``mission`` command's subparsers."""
    p = subparsers.add_parser("review", help="interactive HTML report and metrics from logs",
                              description=__doc__, formatter_class=_HelpFormatter)
    p.add_argument("logs", nargs="+", metavar="LOG",
                   help=".tlog (this project, ArduPilot, MAVProxy), DataFlash .bin or PX4 "
                        ".ulg; several logs give a side-by-side comparison")
    p.add_argument("--truth", action="append", metavar="TRUTH.csv", default=None,
                   help="plant-bridge --truth-log of the flight (repeat: one per log, in order; "
                        "'-' for a log without)")
    p.add_argument("--scenario", metavar="FILE", default=None,
                   help="scenario the flights flew: its [metrics] fault time and step windows "
                        "(default: the scenario named in the results.json beside the log, else "
                        "found in the log)")
    p.add_argument("--out", default="runs/review", help="folder for report.html and results.json")
    p.add_argument("--refuse-truncated", action="store_true", default=False,
                   help="stop on a log whose last frame is cut instead of reviewing its "
                        "complete part")
    p.set_defaults(func=run_review)
    return p
