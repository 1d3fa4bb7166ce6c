"""``plant-bridge``: run the fake ArduPlane-like vehicle (JSBSim behind a MAVLink face).

    plant-bridge --aircraft c172p --out udpout:127.0.0.1:14550 [--out ...]
                 [--clock realtime|lockstep|speedup=N] [--airspeed-mps 50 --altitude-m 1000
                 --heading-deg 0] [--home LAT,LON,ALT,HDG] [--start airborne|ground]
                 [--defaults FILE.parm] [--rate-hz 50] [--sim-rate-hz 120]
                 [--scenario faults.toml] [--signing-key FILE] [--truth-log FILE]
                 [--duration-s S] [--seed N] [--wait-for-companion-s S]

``--home LAT,LON,ALT,HDG`` is SITL's: degrees, metres above mean sea level of the ground at
home, heading in degrees. ``--start airborne`` (the scenarios' start) trims the aircraft in level
flight at ``--altitude-m`` (MSL) over home; ``--start ground`` puts it at rest on its gear at
home, engine running, for a take-off. A crash (a touchdown sinking faster than 10 ft/s) is
announced by STATUSTEXT, marked in the truth log and ends the run with exit code 1.

``--wait-for-companion-s S`` holds the sim at frame 0 (re-sending heartbeat and frame-0
telemetry: every 0.2 s until a peer speaks, then on its stream requests or every 1 s) until the
first accepted RC_CHANNELS_OVERRIDE or S seconds, so that a lockstep run starts when the
companion does (deterministic).

A user's mistake (bad argument, connection string, scenario, key file, aircraft that does not
trim) ends with one line on stderr and exit code 2. SIGINT and SIGTERM end the run at the next
frame, truth log flushed and closed (exit code 0).
"""

from __future__ import annotations

import argparse
import functools
import importlib.metadata
import json
import math
import signal
import sys
from collections.abc import Sequence
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from plant_bridge.bridge import Bridge, RunSummary

PROG = "plant-bridge"
DISTRIBUTION = "irmrac-companion"
DEFAULT_HOME = (-35.363261, 149.165230, 0.0)
"""Latitude, longitude (ArduPilot SITL's CMAC) and ground altitude MSL (JSBSim's sea-level
ground) when no --home is given."""


class _Parser(argparse.ArgumentParser):
    def parse_known_args(self, args=None, namespace=None):  # noqa: ANN001, ANN201
        # SITL users write --home -35.36,149.16,584,353: a value that starts with "-"
        given = list(sys.argv[1:] if args is None else args)
        joined: list[str] = []
        i = 0
        while i < len(given):
            if given[i] == "--home" and i + 1 < len(given) and given[i + 1].startswith("-"):
                joined.append(f"--home={given[i + 1]}")
                i += 2
            else:
                joined.append(given[i])
                i += 1
        return super().parse_known_args(joined, namespace)

    def error(self, message: str) -> None:  # one line, no usage dump
        sys.stderr.write(f"{PROG}: error: {message}\n")
        raise SystemExit(2)


def _finite(kind: str, lo: float | None = None, lo_open: bool = False):  # noqa: ANN202
    def parse(text: str) -> float:
        try:
            v = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not math.isfinite(v):
            raise argparse.ArgumentTypeError(f"expected a finite number, got {text!r}")
        if lo is not None and (v < lo or (lo_open and v == lo)):
            rel = ">" if lo_open else ">="
            raise argparse.ArgumentTypeError(f"{kind} must be {rel} {lo:g}, got {text}")
        return v
    return parse


def _home(text: str) -> tuple[float, float, float, float]:
    """``LAT,LON,ALT,HDG`` (SITL's --home) -> four finite numbers in range."""
    parts = text.split(",")
    if len(parts) != 4:
        raise argparse.ArgumentTypeError(f"expected LAT,LON,ALT,HDG, got {text!r}")
    try:
        lat, lon, alt, hdg = (float(x) for x in parts)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected four numbers LAT,LON,ALT,HDG, got {text!r}") \
            from None
    if not all(math.isfinite(v) for v in (lat, lon, alt, hdg)):
        raise argparse.ArgumentTypeError(f"expected finite numbers, got {text!r}")
    if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0):
        raise argparse.ArgumentTypeError(f"latitude must be in -90..90 and longitude in "
                                         f"-180..180, got {text!r}")
    return lat, lon, alt, hdg


@functools.cache
def _version() -> str:
    try:
        return f"{PROG} {importlib.metadata.version(DISTRIBUTION)}"
    except importlib.metadata.PackageNotFoundError:
        return f"{PROG} (distribution {DISTRIBUTION} not installed)"


def build_parser(require_out: bool = True) -> argparse.ArgumentParser:
    """The command line; ``require_out=False`` for a caller that hands the face its endpoints
    itself (``make_bridge``)."""
    p = _Parser(prog=PROG, description="Fake ArduPlane-like vehicle: JSBSim behind MAVLink.")
    p.add_argument("--version", action="version", version=_version())
    p.add_argument("--aircraft", default="c172p",
                   help="JSBSim model name or path (default: %(default)s)")
    p.add_argument("--out", action="append", required=require_out, metavar="CONN",
                   help="pymavlink connection string (udpout:, udpin:, tcp:, tcpin:); "
                        "repeatable (no default: at least one)")
    p.add_argument("--clock", default="realtime",
                   help="realtime | lockstep | speedup=N (default: %(default)s)")
    p.add_argument("--lockstep-timeout-s", type=_finite("timeout", 0, True), default=0.25,
                   metavar="S", help="lockstep: wall seconds to wait for the companion's answer "
                                     "to a frame (default: %(default)s)")
    p.add_argument("--airspeed-mps", type=_finite("airspeed", 0, True), default=50.0,
                   help="calibrated airspeed of the airborne start, and the one the stabilizer "
                        "holds after a ground start, m/s (default: %(default)s)")
    p.add_argument("--altitude-m", type=_finite("altitude"), default=1000.0,
                   help="airborne start: altitude above mean sea level, m "
                        "(default: %(default)s)")
    p.add_argument("--heading-deg", type=_finite("heading"), default=None,
                   help="initial true heading, deg (default: HDG of --home, else 0)")
    p.add_argument("--home", type=_home, default=None, metavar="LAT,LON,ALT,HDG",
                   help="home as SITL's --home: deg, deg, ground altitude MSL m, deg (default: "
                        f"{DEFAULT_HOME[0]},{DEFAULT_HOME[1]},{DEFAULT_HOME[2]:g},0)")
    p.add_argument("--start", choices=("airborne", "ground"), default="airborne",
                   help="airborne: trimmed level flight; ground: at rest on the gear at home "
                        "(default: %(default)s)")
    p.add_argument("--defaults", metavar="FILE.parm",
                   help="ArduPilot parameter file (NAME VALUE lines, # comments) applied at "
                        "boot (default: none)")
    p.add_argument("--rate-hz", type=_finite("rate", 0, True), default=50.0,
                   help="control frame rate, Hz (default: %(default)s)")
    p.add_argument("--sim-rate-hz", type=_finite("sim rate", 0, True), default=120.0,
                   help="JSBSim integration rate, Hz (default: %(default)s)")
    p.add_argument("--scenario", metavar="TOML",
                   help="fault schedule ([[fault]] t_s/name/value) (default: none)")
    p.add_argument("--signing-key", metavar="FILE",
                   help="MAVLink2 signing key file: 32 raw bytes, 64 hex digits, or a passphrase "
                        "(default: unsigned)")
    p.add_argument("--truth-log", metavar="CSV",
                   help="truth log, one row per frame (default: none)")
    p.add_argument("--duration-s", type=_finite("duration", 0, True), default=None, metavar="S",
                   help="sim seconds to fly (default: until stopped)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of sensor noise, turbulence and link impairments "
                        "(default: %(default)s)")
    p.add_argument("--mode", choices=("MANUAL", "FBWA"), default="MANUAL",
                   help="mode at start, as ArduPlane boots in MANUAL (default: %(default)s)")
    p.add_argument("--armed", action="store_true",
                   help="start armed (default: disarmed, as ArduPlane boots)")
    p.add_argument("--wait-for-companion-s", type=_finite("wait", 0), default=0.0, metavar="S",
                   help="hold at frame 0 until the first accepted RC override or S seconds "
                        "(default: %(default)s, no hold)")
    return p


def _fail(message: str) -> int:
    sys.stderr.write(f"{PROG}: error: {message}\n")
    return 2


class _Stop:
    """SIGINT/SIGTERM: stop the bridge at the next frame (or before it starts)."""

    def __init__(self) -> None:
        self.requested = False
        self.bridge = None

    def __call__(self, signum: int, frame: object) -> None:
        self.requested = True
        if self.bridge is not None:
            self.bridge.request_stop()


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    stop = _Stop()
    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        return _run(args, stop)
    finally:
        for s, h in old.items():
            signal.signal(s, h)


def _run(args: argparse.Namespace, stop: _Stop) -> int:
    try:
        bridge = make_bridge(args, args.out)
    except ValueError as e:
        return _fail(str(e))
    stop.bridge = bridge
    if stop.requested:
        bridge.request_stop()
    try:
        summary = bridge.run()
    finally:
        bridge.face.close()
    sys.stderr.write(summary_text(summary, args))
    return 1 if summary.crash is not None else 0


def make_bridge(args: argparse.Namespace, endpoints: Sequence[object]) -> Bridge:
    """The bridge the parsed ``args`` describe, its face on ``endpoints`` (connection strings,
    or open datagram connections such as ``mission.pipe`` ends). ValueError, one line, for a
    user's mistake; nothing is left open then."""
    if args.rate_hz > args.sim_rate_hz:
        raise ValueError(f"--rate-hz {args.rate_hz:g} exceeds --sim-rate-hz "
                         f"{args.sim_rate_hz:g}")
    if args.sim_rate_hz < 10:
        raise ValueError(f"--sim-rate-hz must be >= 10, got {args.sim_rate_hz:g}")

    # imports here so that --help and argument errors stay fast
    from plant_bridge.autopilot_face import AutopilotFace
    from plant_bridge.bridge import Bridge
    from plant_bridge.clock import parse_clock
    from plant_bridge.fault_schedule import FaultSchedule
    from plant_bridge.jsbsim_aircraft import JsbsimAircraft
    from plant_bridge.link_impairment import LINK_PARAMS
    from plant_bridge.mavlink_wire import check_endpoint
    from plant_bridge.modes import MODE_FBWA, MODE_MANUAL
    from plant_bridge.param_file import load_parm
    from plant_bridge.signing import load_signing_key
    from plant_bridge.truth_log import TruthLog

    for spec in endpoints:
        if isinstance(spec, str):
            check_endpoint(spec)
    clock = parse_clock(args.clock, args.rate_hz, lockstep_timeout_s=args.lockstep_timeout_s)
    key = load_signing_key(args.signing_key) if args.signing_key else None
    lat, lon, ground_m, home_hdg = args.home if args.home else (*DEFAULT_HOME, 0.0)
    heading = home_hdg if args.heading_deg is None else args.heading_deg
    if args.home and args.heading_deg is not None and args.heading_deg != home_hdg:
        raise ValueError(f"--heading-deg {args.heading_deg:g} contradicts the heading "
                         f"{home_hdg:g} of --home: give one")
    try:
        plant = JsbsimAircraft(args.aircraft, airspeed_mps=args.airspeed_mps,
                               altitude_m=args.altitude_m, heading_deg=heading, lat_deg=lat,
                               lon_deg=lon, ground_elevation_m=ground_m,
                               on_ground=args.start == "ground", dt_s=1.0 / args.sim_rate_hz,
                               seed=args.seed)
    except ValueError as e:
        raise ValueError(f"aircraft: {e}".replace("\n", " ")) from None
    try:
        known = {**plant.faults(), **LINK_PARAMS}
        schedule = FaultSchedule.from_toml(args.scenario, known) if args.scenario \
            else None
    except ValueError as e:
        raise ValueError(str(e).replace("\n", " ")) from None

    face = None
    log = None
    try:
        face = AutopilotFace(plant, endpoints, rate_hz=args.rate_hz, signing_key=key,
                             start_armed=args.armed,
                             start_mode=MODE_FBWA if args.mode == "FBWA" else MODE_MANUAL,
                             cruise_airspeed_mps=args.airspeed_mps if args.start == "ground"
                             else None, seed=args.seed)
        if args.defaults:
            load_parm(args.defaults, face.params)
        log = TruthLog(args.truth_log) if args.truth_log else None
        return Bridge(plant, face, clock, schedule=schedule, truth_log=log,
                      duration_s=args.duration_s,
                      wait_for_companion_s=args.wait_for_companion_s)
    except ValueError:
        if face is not None:
            face.close()
        if log is not None:
            log.close()
        raise


def summary_text(summary: RunSummary, args: argparse.Namespace) -> str:
    """The two lines a run ends with (frames, timing, hold; the face's counters)."""
    hold = (f", held {summary.companion_wait_s:.2f} s at frame 0 "
            f"({'companion answered' if summary.companion_arrived else 'no companion'})"
            if args.wait_for_companion_s > 0 else "")
    return (f"{PROG}: {summary.frames} frames, {summary.sim_time_s:.2f} s sim in "
            f"{summary.wall_time_s:.2f} s wall (x{summary.real_time_factor:.2f}), "
            f"{summary.overruns} overruns, {summary.lockstep_timeouts} lockstep timeouts"
            f"{hold}\n"
            f"{PROG}: counters {json.dumps(summary.counters, sort_keys=True)}\n"
            + "".join(f"{PROG}: touchdown at {t}\n" for t in summary.touchdowns))


if __name__ == "__main__":
    raise SystemExit(main())
