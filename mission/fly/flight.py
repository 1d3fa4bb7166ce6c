"""What a flight is, whichever transport carries it: the settings both sides get, their
command-line arguments built from the scenario, the output files, and ``FlyError``."""

from __future__ import annotations

import time
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar, Self

if TYPE_CHECKING:  # the scenario imports scipy: loaded when flying, so that ``mission --help``
    from ..scenario import Scenario  # stays fast

LOCKSTEP_TIMEOUT_S = 2.0
"""Lockstep timeout handed to the bridge: long enough that a loaded machine never times out a
frame the companion is computing (a timeout would make the flight depend on wall time); a
dead companion still costs only 3 timeouts before the bridge runs free."""
WAIT_FOR_COMPANION_S = 60.0
"""How long the bridge holds frame 0 for the companion's first override."""
STOP_GRACE_S = 10.0
"""Wall seconds a process gets to exit after SIGINT before its group is killed."""
END_GRACE_S = 5.0
"""Wall seconds one process may outlive the other's normal end before it is stopped."""
POLL_S = 0.05
"""Wall seconds between two looks at the sides of a flight under way."""
VEHICLE_SYSID = 1
COMPANION_SYSID = 255
COMPANION_COMPID = 191


class FlyError(RuntimeError):
    """A flight that could not be flown to its end: ``str(err)`` is the one line to show."""


def bridge_args(scn: Scenario, truth_log: Path, realtime: bool, seed: int = 0) -> list[str]:
    """plant-bridge's arguments for the scenario (all but ``--out``): aircraft and initial
    condition from [aircraft], faults from the file, the plant's seed (noise, turbulence),
    armed in MANUAL, held at frame 0 until the companion answers."""
    args = [
        "--aircraft", scn.aircraft,
        "--airspeed-mps", repr(scn.airspeed_mps), "--altitude-m", repr(scn.altitude_m),
        "--heading-deg", repr(scn.heading_deg), "--scenario", str(scn.path),
        "--truth-log", str(truth_log), "--duration-s", repr(scn.duration_s),
        "--armed", "--mode", "MANUAL", "--wait-for-companion-s", repr(WAIT_FOR_COMPANION_S),
        "--seed", str(seed)]
    if realtime:
        return args + ["--clock", "realtime"]
    return args + ["--clock", "lockstep", "--lockstep-timeout-s", repr(LOCKSTEP_TIMEOUT_S)]


def companion_args(scn: Scenario, law: str, tlog: Path, realtime: bool = True) -> list[str]:
    """companion's arguments for the scenario (all but ``--connect``): controller from
    [controller], schedule from the file; ``--lockstep`` unless ``realtime``."""
    args = ["--controller", str(scn.controller_file), "--law", law,
            "--schedule", str(scn.path), "--tlog", str(tlog),
            "--sysid", str(COMPANION_SYSID), "--compid", str(COMPANION_COMPID),
            "--duration-s", repr(scn.duration_s), "--engage-now",
            *([] if realtime else ["--lockstep"])]
    return args if scn.longitudinal else args + ["--no-longitudinal"]



@dataclass
class BaseFlight(ABC):
    """What a flight is (scenario, law, output folder, clock, the plant's seed) and where it
    writes: the companion's tlog, the truth log, the two sides' own output."""

    transport: ClassVar[str]
    """How the two sides talk (``mission.fly.run.TRANSPORTS``)."""

    scenario: Scenario
    law: str
    out_dir: Path
    realtime: bool = False
    seed: int = 0
    companion_options: tuple[str, ...] = ()
    """More ``companion`` options (over UDP: its process's, e.g. ``--rt-priority 10``)."""
    wall_s: float = 0.0

    @property
    def tlog(self) -> Path:
        return self.out_dir / "companion.tlog"

    @property
    def truth_log(self) -> Path:
        return self.out_dir / "truth.csv"

    @property
    def bridge_log(self) -> Path:
        return self.out_dir / "bridge.log"

    @property
    def companion_log(self) -> Path:
        return self.out_dir / "companion.log"

    def _prepare(self) -> None:
        self.out_dir.mkdir(parents=True, exist_ok=True)
        for stale in (self.tlog, self.truth_log):  # the tlog writer appends
            stale.unlink(missing_ok=True)

    @abstractmethod
    def start(self) -> None:
        """Start both sides (each transport its own way)."""

    @abstractmethod
    def stop(self) -> None:
        """Stop both sides; idempotent."""

    @abstractmethod
    def _ended(self) -> bool:
        """Whether both sides have ended; FlyError (the other stopped) if either failed."""

    @abstractmethod
    def _pause(self, wall_s: float) -> None:
        """Wait up to ``wall_s`` before the next look."""

    def wait(self, timeout_s: float | None = None,
             tick: Callable[[], None] | None = None) -> None:
        """Until both sides have ended; FlyError (the other stopped) if either fails or dies,
        or the flight outlasts ``timeout_s`` of wall time. ``tick`` is called at each look
        (every ``POLL_S``)."""
        deadline = None if timeout_s is None else time.monotonic() + timeout_s
        try:
            while not self._ended():
                if tick is not None:
                    tick()
                if deadline is not None and time.monotonic() > deadline:
                    raise FlyError(f"flight {self.scenario.name}/{self.law} did not end within "
                                   f"{timeout_s:.0f} s of wall time")
                self._pause(POLL_S)
        finally:
            self.wall_s = time.monotonic() - self._t0

    def __enter__(self) -> Self:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop()
