"""``mission fly``'s command line."""

from __future__ import annotations

import argparse
from pathlib import Path

from companion.config import ConfigError

from ..commands import HelpFormatter, run_command
from .flight import FlyError
from .run import TRANSPORTS, compare, fly


def _run(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out else None
    if args.compare:
        laws = [x.strip() for x in args.compare.split(",") if x.strip()]
        return run_command("fly", lambda: compare(args.scenario, laws, out, args.realtime,
                                                  transport=args.transport, progress=True),
                           (ConfigError, FlyError))
    return run_command("fly", lambda: fly(args.scenario, args.law, out, args.realtime,
                                          transport=args.transport, progress=True),
                       (ConfigError, FlyError))


def add_fly_parser(subparsers: argparse._SubParsersAction) -> argparse.ArgumentParser:
    """``mission fly [SCENARIO.toml] [--law L] [--compare a,b,c] [--out DIR] [--realtime]``."""
    p = subparsers.add_parser(
        "fly", help="fly a scenario: plant-bridge and companion over UDP",
        formatter_class=HelpFormatter,
        description="Fly a scenario (default: the shipped one) with plant-bridge and companion "
                    "as two processes over UDP on 127.0.0.1; writes the tlog, the truth log "
                    "and results.json to runs/<scenario>/<law>/.")
    p.add_argument("scenario", nargs="?", help="scenario TOML (default: the shipped default)")
    which = p.add_mutually_exclusive_group()
    which.add_argument("--law", metavar="LAW", help="lateral law: nominal, mrac, cmrac, "
                       "ir_mrac or cg_mrac (companion.lateral.LAWS; default: the scenario's)")
    which.add_argument("--compare", metavar="LAWS",
                       help="fly once per law (comma list, e.g. nominal,mrac,ir_mrac) and "
                            "compare")
    p.add_argument("--out", help="output folder (default runs/<scenario>/<law>/ or "
                                 "runs/<scenario>/ with --compare)")
    p.add_argument("--realtime", action="store_true", help="real time instead of lockstep")
    p.add_argument("--transport", choices=TRANSPORTS, default="udp",
                   help="udp: two processes over loopback UDP (a real flight's topology); "
                        "pipe: both in this process over an in-memory byte pipe, the same "
                        "bytes")
    p.set_defaults(func=_run)
    return p
