"""The ``mission`` command: what to fly and reproduce, on the ground."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from .commands import HelpFormatter

DISTRIBUTION = "irmrac-companion"
"""The distribution ``--version`` reports (pyproject.toml's name)."""


def _reproduce(args: argparse.Namespace) -> int:
    from .reproduce import run_examples

    run_examples(args.only, Path(args.out))
    return 0


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(DISTRIBUTION)
    except PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="mission", description=__doc__)
    parser.add_argument("--version", action="version",
                        version=f"%(prog)s {_version()} ({DISTRIBUTION})")
    sub = parser.add_subparsers(dest="command", required=True)
    rep = sub.add_parser("reproduce", help="run the thesis's numerical examples",
                         formatter_class=HelpFormatter)
    rep.add_argument("--only", nargs="+", metavar="NAME", help="examples to run (default all)")
    rep.add_argument("--out", default="runs/reproduce", help="output folder")
    rep.set_defaults(func=_reproduce)
    from .bench import add_bench_parser
    from .campaign import add_campaign_parser
    from .design import add_design_parser
    from .fly import add_fly_parser
    from .margin import add_margin_parser
    from .review.cli import add_review_parser

    add_design_parser(sub)
    add_fly_parser(sub)
    add_review_parser(sub)
    add_campaign_parser(sub)
    add_margin_parser(sub)
    add_bench_parser(sub)
    return parser


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError) as exc:
        print(f"mission {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"mission {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
