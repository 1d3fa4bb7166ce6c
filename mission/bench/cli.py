"""``mission bench``'s command line."""

from __future__ import annotations

import argparse
import json

from companion.config import ConfigError

from ..campaign import CampaignError
from ..commands import HelpFormatter, run_command
from ..fly import FlyError
from .flight import BenchError
from .run import BENCH_SCENARIO, KEYS, run_bench


def _bench(args: argparse.Namespace) -> None:
    if args.campaign_cases < 2 or args.control_steps < 1:
        raise ConfigError("mission bench", "--campaign-cases/--control-steps",
                          "at least 2 cases (one per law) and 1 step",
                          [args.campaign_cases, args.control_steps])
    options = [*(["--rt-priority", str(args.rt_priority)] if args.rt_priority is not None
                 else []),
               *(["--cpu", str(args.cpu)] if args.cpu is not None else [])]
    figures, arrival = run_bench(args.scenario, args.campaign_cases, args.control_steps,
                                 args.law, realtime_options=tuple(options))
    width = max(len(k) for k in KEYS)
    for key in KEYS:
        print(f"{key:{width}s}  {figures[key]}")
    print(arrival)
    if args.json:
        print(json.dumps(figures))


def add_bench_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``mission bench [--json] [--scenario FILE] [--campaign-cases N] [--control-steps N]``."""
    p = subparsers.add_parser(
        "bench", help="fly the benchmark flights and print the speed figures",
        formatter_class=HelpFormatter,
        description="Fly the benchmark flights once and print, from that one run: JSBSim "
                    "alone, lockstep over the pipe and over UDP (real-time factors of the "
                    "bridge's loop), the control step, the loop latency of a real-time UDP "
                    "flight, a campaign's real-time factor per worker and its scaling from 1 "
                    "to 2 workers; then, on its own line, the real-time flight's latency from "
                    "the datagrams' arrival (the kernel's receive stamp). Run it on a quiet "
                    "machine: every figure is wall time.")
    p.add_argument("--json", action="store_true",
                   help="also print the figures as one JSON object, the last line")
    p.add_argument("--scenario", default=str(BENCH_SCENARIO),
                   help="the flights' scenario (lockstep and real time)")
    p.add_argument("--law", default="ir_mrac", help="lateral law flown and timed")
    p.add_argument("--campaign-cases", type=int, default=20,
                   help="cases of the campaign (8 s flights, half per law)")
    p.add_argument("--control-steps", type=int, default=5000, help="control steps timed")
    p.add_argument("--rt-priority", type=int, metavar="N",
                   help="the real-time flight's companion at SCHED_FIFO priority N (companion "
                   "--rt-priority)")
    p.add_argument("--cpu", type=int, metavar="N",
                   help="the real-time flight's companion on CPU N (companion --cpu)")
    p.set_defaults(func=lambda args: run_command(
        "bench", lambda: _bench(args), (ConfigError, FlyError, CampaignError, BenchError)))
    return p
