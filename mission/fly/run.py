"""``fly`` (one scenario, one law) and ``compare`` (one scenario, several laws): the flight
over the chosen transport, then its results from the tlog."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

from companion.config import ConfigError

from .flight import FlyError
from .progress import FlightProgress
from .results import flight_results, summary_table, timing, write_json
from .tlog import read_tlog
from .udp import Flight

if TYPE_CHECKING:
    from ..scenario import Scenario
    from .pipe_flight import PipeFlight


def default_out_dir(scn: Scenario, law: str) -> Path:
    return Path("runs") / scn.name / law


TRANSPORTS = ("udp", "pipe")
"""How the two sides talk: two processes over UDP on 127.0.0.1 (``udp.Flight``), or one
process over the in-memory byte pipe (``pipe_flight.PipeFlight``): the same bytes either way."""


def fly(scenario_path: str | Path | None = None, law: str | None = None,
        out_dir: Path | None = None, realtime: bool = False, *,
        timeout_s: float | None = None, echo: bool = True, seed: int = 0,
        transport: str = "udp", progress: bool = False,
        companion_options: tuple[str, ...] = ()) -> dict[str, object]:
    """Fly one scenario (the shipped default if None) with ``law`` (the scenario's if None) and
    the plant's ``seed`` over ``transport`` (``TRANSPORTS``); returns results.json's content.
    ``companion_options``: more options of the companion process (UDP only).
    ``progress``: the progress line on stderr, if it is a terminal. ConfigError for a bad
    scenario, FlyError for a flight that could not be flown (logs kept)."""
    from companion.lateral import LAWS

    from ..scenario import load_scenario

    scn = load_scenario(scenario_path)
    law = law or scn.law
    if law not in LAWS:
        raise ConfigError(scn.path, "--law", f"one of {', '.join(LAWS)}", law)
    if transport not in TRANSPORTS:
        raise FlyError(f"transport must be one of {', '.join(TRANSPORTS)}, got {transport!r}")
    out = Path(out_dir) if out_dir is not None else default_out_dir(scn, law)
    if transport == "pipe":
        if companion_options:
            raise FlyError("companion options are for the companion's process: over UDP only")
        from .pipe_flight import PipeFlight

        flight: Flight | PipeFlight = PipeFlight(scn, law, out, realtime, seed)
    else:
        flight = Flight(scn, law, out, realtime, seed, companion_options)
    line = FlightProgress(f"{scn.name} / {law}", scn.duration_s, flight.tlog) if progress \
        else None
    with flight:
        try:
            flight.wait(timeout_s, line.tick if line else None)
        finally:
            if line:
                line.close()
    rec = read_tlog(flight.tlog)
    results = flight_results(scn, law, rec)
    write_json(out / "results.json", results)
    times = timing(flight, rec)
    write_json(out / "timing.json", times)
    if echo:
        print(f"{scn.name} / {law}: {results['vehicle_time_s']:.1f} s flown in "
              f"{flight.wall_s:.1f} s wall (x{times['real_time_factor']}), {out}")
        print(summary_table({law: results}))
    return results


def compare(scenario_path: str | Path | None, laws: list[str], out_dir: Path | None = None,
            realtime: bool = False, *, echo: bool = True, transport: str = "udp",
            progress: bool = False) -> dict[str, dict[str, object]]:
    """Fly the scenario once per law into ``out_dir/<law>/``; compare.json keyed by law (the
    flights done so far are written even if a later one fails)."""
    from companion.lateral import LAWS

    from ..scenario import load_scenario

    scn = load_scenario(scenario_path)
    bad = [law for law in laws if law not in LAWS]
    if bad or not laws:
        raise ConfigError(scn.path, "--compare", f"a comma list of {', '.join(LAWS)}",
                          ",".join(laws))
    root = Path(out_dir) if out_dir is not None else Path("runs") / scn.name
    root.mkdir(parents=True, exist_ok=True)
    results: dict[str, dict[str, object]] = {}
    try:
        for law in laws:
            results[law] = fly(scn.path, law, root / law, realtime, echo=False,
                               transport=transport, progress=progress)
            if echo:
                print(f"{scn.name} / {law}: done ({root / law})")
    finally:
        if results:
            write_json(root / "compare.json", results)
    if echo:
        print(summary_table(results))
    return results

