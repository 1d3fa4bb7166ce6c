"""What the ``mission`` subcommands share: the help format (each option's default shown), and
running a subcommand with SIGTERM as an exit that unwinds (each ``finally`` on the way stops
what it started: a flight's processes, a campaign's workers, as Ctrl-C does) and a user's
mistake as one line naming the subcommand."""

from __future__ import annotations

import argparse
import signal
import sys
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from typing import NoReturn

USER_ERRORS: tuple[type[Exception], ...] = (ValueError, OSError)
"""What a user can cause besides each subcommand's own errors (``ConfigError`` is a
ValueError): a bad value, a missing or unwritable file."""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """``--help`` with each option's default, where it has one (not None or a False flag)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        text = action.help or ""
        if action.default is None or action.default is False or "%(default)" in text \
                or action.default == argparse.SUPPRESS:
            return text
        return super()._get_help_string(action) or text


def exit_on_signal(signum: int, frame: object) -> NoReturn:
    """A signal handler: ``SystemExit(128 + signum)``, the shell's code for the signal."""
    raise SystemExit(128 + signum)


@contextmanager
def sigterm_exits() -> Iterator[None]:
    """SIGTERM raises ``SystemExit`` while inside; the previous handler is restored after."""
    previous = signal.signal(signal.SIGTERM, exit_on_signal)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def run_command(name: str, action: Callable[[], object],
                errors: tuple[type[Exception], ...] = ()) -> int:
    """Run a subcommand's ``action``: 0, or 2 with ``mission NAME: error: ...`` on stderr for
    ``errors`` and ``USER_ERRORS``."""
    try:
        with sigterm_exits():
            action()
    except (*errors, *USER_ERRORS) as exc:
        print(f"mission {name}: error: {exc}", file=sys.stderr)
        return 2
    return 0
