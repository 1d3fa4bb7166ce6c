"""``mission campaign``'s command line."""

from __future__ import annotations

import argparse

from companion.config import ConfigError

from ..commands import HelpFormatter, run_command
from ..fly import FlyError
from .run import run_campaign
from .spec import CampaignError


def _run(args: argparse.Namespace) -> int:
    return run_command("campaign",
                       lambda: run_campaign(args.spec, args.out, args.workers, args.scheduler),
                       (ConfigError, CampaignError, FlyError))


def add_campaign_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``mission campaign SPEC.toml [--workers N] [--scheduler ADDRESS] [--out DIR]``."""
    p = subparsers.add_parser(
        "campaign", help="run many flights: sweeps and Monte Carlo of a scenario",
        formatter_class=HelpFormatter,
        description="Run a campaign spec: one closed-loop flight per case, in parallel "
                    "processes (or on a Dask cluster); cases.csv, plots; a rerun resumes.")
    p.add_argument("spec", help="campaign spec TOML (see mission/campaigns/example.toml)")
    p.add_argument("--workers", type=int, default=2, help="parallel flights")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="Dask scheduler (tcp://host:8786): run the cases on that cluster")
    p.add_argument("--out", help="output folder (default runs/campaigns/<name>/)")
    p.set_defaults(func=_run)
    return p
