"""The ``companion`` command: fly the adaptive loops on a MAVLink autopilot.

    companion --connect udpin:0.0.0.0:14550 --controller c172p.toml [--law ir_mrac]

It engages only on a pilot's act after it started (a transition into MANUAL, or the switch
channel going high), or at once with ``--engage-now`` (CI, scripted flights). Off by default:
``--rt-priority N`` (SCHED_FIFO where the OS grants it) and ``--cpu N`` (``companion.realtime``).

Exit codes: 0 flown; 2 a user's mistake (a bad connection string, option, controller or
schedule file, no vehicle: one line on stderr); 3 the run ended without the vehicle ever
following an override (never engaged, or overrides rejected); 1 stopped by a signal before
the vehicle was found. SIGINT and SIGTERM disengage, release every channel and close the tlog.
"""

from __future__ import annotations

import argparse
import math
import signal
import sys
from collections.abc import Callable
from importlib import metadata, resources
from pathlib import Path
from typing import TYPE_CHECKING

from .commanding import SCHEDULE_CLOCKS
from .config import ConfigError
from .controller_config import load_controller
from .lateral import LAWS
from .link import Link, LinkError, load_signing_key, parse_connection
from .loop import Companion
from .realtime import set_realtime
from .schedule import CommandSchedule
from .streams import check_budget, link_budget

if TYPE_CHECKING:
    from pymavlink.mavutil import mavfile

DESIGNS = Path(str(resources.files("companion") / "designs"))


def controller_path(name: str) -> Path:
    """A controller file by path, or by name among the shipped designs (``c172p``)."""
    path = Path(name)
    if path.is_file():
        return path
    shipped = DESIGNS / (name if name.endswith(".toml") else f"{name}.toml")
    if shipped.is_file():
        return shipped
    raise ConfigError(name, "(file)", f"a controller file or one of the shipped designs in "
                      f"{DESIGNS}: {', '.join(sorted(p.stem for p in DESIGNS.glob('*.toml')))}")


class _Formatter(argparse.RawDescriptionHelpFormatter, argparse.ArgumentDefaultsHelpFormatter):
    """The module docstring as written, and every option's default in its help."""


def positive_seconds(text: str) -> float:
    """An argparse type: a finite number of seconds above 0."""
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected seconds, got {text!r}") from None
    if not (math.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected a finite number of seconds > 0, got {text}")
    return value


def version() -> str:
    try:
        return metadata.version("irmrac-companion")
    except metadata.PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="companion", description=__doc__, formatter_class=_Formatter)
    p.add_argument("--version", action="version", version=f"companion {version()}")
    p.add_argument("--connect", default="udpin:0.0.0.0:14550",
                   help="pymavlink connection string (udpin:, udpout:, tcp:, serial device)")
    p.add_argument("--target-system", type=int, default=0,
                   help="the vehicle's sysid (0: the first fixed-wing ArduPilot autopilot)")
    p.add_argument("--controller", default="c172p", help="controller TOML (or a shipped name)")
    p.add_argument("--law", choices=LAWS, help="lateral law (none: the controller file's)")
    p.add_argument("--schedule", help="scenario TOML whose [[command]] table to fly")
    p.add_argument("--schedule-clock", choices=SCHEDULE_CLOCKS, default="engaged",
                   help="the schedule's t_s counts from the first engagement or vehicle boot")
    p.add_argument("--engage-now", action="store_true",
                   help="engage without waiting for a pilot's act (CI and scripted flights)")
    p.add_argument("--lockstep", action="store_true",
                   help="the vehicle is a simulator in lockstep (its clock waits for our "
                   "answers): its silence is a dead link only after 10 s, not stale_s")
    p.add_argument("--no-longitudinal", action="store_true",
                   help="fly only the lateral loop (throttle and elevator left alone)")
    p.add_argument("--tlog", help="telemetry log of every message in and out, and of the "
                   "laws' internals every frame")
    p.add_argument("--monitor", help="udpout:HOST:PORT: the laws' internals to a ground tool "
                   "too (none: only to the tlog; never to the autopilot)")
    p.add_argument("--link-baud", type=int,
                   help="the autopilot link's UART baud rate: refuse streams that do not fit")
    p.add_argument("--sysid", type=int, default=255, help="our MAVLink sysid (= SYSID_MYGCS)")
    p.add_argument("--compid", type=int, default=191, help="our component id")
    p.add_argument("--signing-key", help="MAVLink 2 signing key file (32 raw bytes, 64 hex "
                   "digits, or a passphrase)")
    p.add_argument("--duration-s", type=positive_seconds,
                   help="stop after this much vehicle time (none: run until stopped)")
    p.add_argument("--connect-timeout-s", type=positive_seconds, default=30.0,
                   help="give up if no vehicle heartbeat comes within this time")
    p.add_argument("--rt-priority", type=int, metavar="N",
                   help="run at SCHED_FIFO priority N (1..99) where the OS grants it (root or "
                   "CAP_SYS_NICE), else say so and run at normal priority")
    p.add_argument("--cpu", type=int, metavar="N", help="run on CPU N only")
    return p


def make_companion(args: argparse.Namespace, conn: mavfile | None = None,
                   say: Callable[[str], None] = print) -> Companion:
    """The companion the parsed ``args`` describe, on ``args.connect`` or, if given, the open
    connection ``conn`` (e.g. an end of ``mission.pipe.pipe_pair``). ConfigError, LinkError,
    OSError or ValueError for a user's mistake."""
    if conn is None:
        parse_connection(args.connect)
    config = load_controller(controller_path(args.controller))
    if args.law:
        config = config.with_law(args.law)
    schedule = CommandSchedule.from_file(args.schedule) if args.schedule else None
    if schedule is not None:
        schedule.check(config.commands)
    key = load_signing_key(args.signing_key) if args.signing_key else None
    budget = check_budget(*link_budget(config.rate_hz, key is not None), args.link_baud)
    link = Link("pipe" if conn is not None else args.connect, sysid=args.sysid,
                compid=args.compid, signing_key=key, tlog_path=args.tlog, conn=conn,
                target_system=args.target_system)
    if args.monitor:
        link.add_monitor(args.monitor)
    say(f"companion: {budget}")
    return Companion(link, config, schedule=schedule, longitudinal=not args.no_longitudinal,
                     say=say, engage_now=args.engage_now, schedule_clock=args.schedule_clock,
                     lockstep=args.lockstep)


def latency_text(companion: Companion) -> str:
    """The line a run ends with: frames flown, the loop latency, what the gate kept out."""
    lat = sorted(companion.latency_us)
    kept_out = (f", {companion.intake.gate.rejected} samples rejected, "
                f"{companion.dropped_frames} backlog frames dropped")
    if not lat:
        return f"companion: {companion.frames} frames, none engaged{kept_out}"
    return (f"companion: {companion.frames} frames, loop latency median "
            f"{lat[len(lat) // 2]:.0f} us, p99 {lat[int(len(lat) * 0.99)]:.0f} us{kept_out}")


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    companion = None
    try:
        for line in set_realtime(args.rt_priority, args.cpu):
            print(f"companion: {line}")
        stop = []  # a signal before the companion exists (its controller is being built)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: companion.request_stop() if companion is not None
                          else stop.append(True))
        companion = make_companion(args)
        if stop:
            companion.request_stop()
        companion.connect(args.connect_timeout_s)
        companion.run(args.duration_s)
        if not companion.flew:
            print("companion: never flew: the vehicle followed none of our overrides"
                  if companion.frames else "companion: never flew: no frame came",
                  file=sys.stderr)
            return 3
        return 0
    except (ConfigError, LinkError, OSError, ValueError) as exc:
        if companion is not None and companion.link.target_system == 0 \
                and companion.link.stopped():
            print("companion: stopped before the vehicle was found", file=sys.stderr)
            return 1
        print(f"companion: error: {exc}", file=sys.stderr)
        return 2
    finally:
        if companion is not None:
            companion.link.close()
            print(latency_text(companion), file=sys.stderr)


if __name__ == "__main__":
    sys.exit(main())
