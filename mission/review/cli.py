"""``mission review LOG ... [--truth TRUTH.csv|- ...] [--out DIR] [--allow-truncated]``.

Every log is read and checked before anything is written: a log that is empty, truncated or
not a log stops the review with one line naming it (exit 2) and leaves ``--out`` as it was.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from . import ReviewError


def run_review(args: argparse.Namespace) -> int:
    from .analysis import review
    from .logs import read_log
    from .report import render, write_outputs
    from .segments import segment_flight
    from .truth import read_truth

    truths = args.truth or []
    if truths and len(truths) != len(args.logs):
        raise ReviewError(f"--truth given {len(truths)} times for {len(args.logs)} logs: give "
                          "one per log, in the same order ('-' for a log without), or none")
    logs = [read_log(p, allow_truncated=args.allow_truncated) for p in args.logs]
    truth_logs = [None if p == "-" else read_truth(p) for p in truths] or [None] * len(logs)
    reviews = [review(log, segment_flight(log), truth) for log, truth in zip(logs, truth_logs,
                                                                            strict=True)]
    page, results = render(reviews)
    html_path, json_path = write_outputs(Path(args.out), page, results)
    for r in results["logs"]:
        f = r["flight"]
        osc = "; ".join(f"segment {m['index']}: {', '.join(m['oscillation']['named_peaks'])}"
                        for m in r["segments"] if m["oscillation"]["named_peaks"]) or "none"
        print(f"{r['name']}: {len(r['segments'])} segments, {f['duration_s']:.1f} s, "
              f"engaged {f['engaged_s']:.1f} s, oscillations: {osc}")
    print(f"report: {html_path}\nresults: {json_path}")
    return 0


def add_review_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``review`` to the ``mission`` command's subparsers."""
    p = subparsers.add_parser("review", help="metrics and an HTML report from flight logs",
                              description=__doc__,
                              formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("logs", nargs="+", metavar="LOG",
                   help=".tlog (this project, ArduPilot, MAVProxy) or DataFlash .bin; several "
                        "logs give a side-by-side comparison")
    p.add_argument("--truth", action="append", metavar="TRUTH.csv",
                   help="plant-bridge --truth-log of the flight (repeat: one per log, in order; "
                        "'-' for a log without)")
    p.add_argument("--out", default="runs/review", help="folder for report.html and results.json")
    p.add_argument("--allow-truncated", action="store_true",
                   help="review a log whose last frame is cut off (a crash) up to that frame")
    p.set_defaults(func=run_review)
    return p
