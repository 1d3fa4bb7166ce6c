"""A flight with both sides in this process, over the in-memory byte pipe of ``mission.pipe``.

``PipeFlight`` is ``mission.fly.udp.Flight`` without sockets or child processes: the same
plant-bridge and companion, built from the same command lines (``make_bridge`` /
``make_companion`` on the arguments of ``bridge_args`` / ``companion_args``), each running its
own loop, the MAVLink bytes between them going through memory. The two loops share one thread
and take turns where they wait (``mission.fly.turns``): no thread hand-off per frame. The
companion frames on each ATTITUDE and the bridge waits (lockstep) for its answer, exactly as
over UDP, so a lockstep flight gives the same truth log and the same results.json as a flight
over UDP (tested). It saves the two interpreter start-ups and the kernel round trips of each
case: a campaign's cases run this way by default.

The sides' own output goes to ``bridge.log`` and ``companion.log`` as from the processes. A
side that fails (a bad file, an exception) ends the flight with ``FlyError`` naming it, the
other side stopped, everything written kept. The thread is a daemon: a side that does not stop
within ``STOP_GRACE_S`` of being asked cannot keep the interpreter alive.
"""

from __future__ import annotations

import threading
import time
import traceback
from dataclasses import dataclass, field
from typing import IO, Any, ClassVar

from companion.config import ConfigError

from ..pipe import PipeEnd, pipe_pair
from .flight import (
    END_GRACE_S,
    STOP_GRACE_S,
    BaseFlight,
    FlyError,
    bridge_args,
    companion_args,
)
from .turns import Turns

CONNECT_TIMEOUT_S = 30.0
"""How long the companion waits for the vehicle's heartbeat (as its command line's default)."""


@dataclass
class _Side:
    """One side and how it ended."""

    name: str
    ended: threading.Event = field(default_factory=threading.Event)
    error: str | None = None

    @property
    def done(self) -> bool:
        return self.ended.is_set()


@dataclass
class PipeFlight(BaseFlight):
    """The two sides of one flight in threads (``with PipeFlight(...) as f: f.wait()``)."""

    transport: ClassVar[str] = "pipe"

    _bridge: Any = field(default=None, repr=False)
    _companion: Any = field(default=None, repr=False)
    _sides: dict[str, _Side] = field(default_factory=dict, repr=False)
    _thread: threading.Thread | None = field(default=None, repr=False)
    _logs: list[IO[str]] = field(default_factory=list, repr=False)

    def start(self) -> None:
        """Build both sides (a user's mistake: FlyError, nothing left open), then run them."""
        from companion.cli import build_parser as companion_parser
        from companion.cli import make_companion
        from companion.link import LinkError
        from plant_bridge.cli import build_parser as bridge_parser
        from plant_bridge.cli import make_bridge

        self._prepare()
        self._t0 = time.monotonic()
        vehicle_end, companion_end = pipe_pair(f"{self.scenario.name}/{self.law}")
        blog, clog = self.bridge_log.open("w"), self.companion_log.open("w")
        self._logs = [blog, clog]
        self._clog = clog
        c_args = companion_parser().parse_args(
            companion_args(self.scenario, self.law, self.tlog, self.realtime))
        b_args = bridge_parser(require_out=False).parse_args(
            bridge_args(self.scenario, self.truth_log, self.realtime, self.seed))
        try:
            self._companion = make_companion(c_args, companion_end, say=self._say)
        except (ConfigError, LinkError, OSError, ValueError) as exc:
            self._close_logs()
            raise FlyError(f"companion: {exc}") from None
        try:
            self._bridge = make_bridge(b_args, [vehicle_end])
        except ValueError as exc:
            self._companion.link.close()
            self._close_logs()
            raise FlyError(f"plant-bridge: {exc}") from None
        self._b_args = b_args
        self._sides = {"companion": _Side("companion"), "plant-bridge": _Side("plant-bridge")}
        turns = Turns()
        self._add(turns, "companion", self._run_companion, companion_end)
        self._add(turns, "plant-bridge", self._run_bridge, vehicle_end)
        self._thread = threading.Thread(target=turns.run, name=f"pipe flight {self.law}",
                                        daemon=True)
        self._thread.start()

    def _say(self, text: str) -> None:
        self._clog.write(text + "\n")
        self._clog.flush()

    def _add(self, turns: Turns, name: str, target: Any, end: PipeEnd) -> None:
        side = self._sides[name]

        def run() -> None:
            try:
                target()
            except Exception as exc:  # noqa: BLE001 - reported as the side's failure
                side.error = f"{type(exc).__name__}: {exc}".splitlines()[0]
                log = self._logs[0] if name == "plant-bridge" else self._clog
                log.write(traceback.format_exc())
                log.flush()
            finally:
                side.ended.set()

        turns.add(run, end)

    def _run_companion(self) -> None:
        from companion.cli import latency_text

        companion = self._companion
        try:
            companion.connect(CONNECT_TIMEOUT_S)
            companion.run(self.scenario.duration_s)
        finally:
            companion.link.close()
            self._say(latency_text(companion))

    def _run_bridge(self) -> None:
        from plant_bridge.cli import summary_text

        bridge = self._bridge
        try:
            summary = bridge.run()
        finally:
            bridge.face.close()
        self._logs[0].write(summary_text(summary, self._b_args))
        self._logs[0].flush()

    def _ended(self) -> bool:
        for side in self._sides.values():
            if side.error is not None:
                raise FlyError(f"{side.name} failed: {side.error}")
        ended = [s for s in self._sides.values() if s.done]
        if len(ended) == len(self._sides):
            return True
        if ended:
            # one ended at the scenario's end: the other follows within a frame; one that
            # does not is stopped, as the flight is over
            other = next(s for s in self._sides.values() if not s.done)
            other.ended.wait(END_GRACE_S)
            if not other.done:
                self.stop()
            if other.error is not None:
                raise FlyError(f"{other.name} failed: {other.error}")
            return True
        return False

    def _pause(self, wall_s: float) -> None:
        self._thread.join(wall_s)

    def stop(self) -> None:
        """Ask both sides to stop and wait for them; idempotent."""
        if self._companion is not None:
            self._companion.request_stop()
        if self._bridge is not None:
            self._bridge.request_stop()
        if self._thread is not None:
            self._thread.join(STOP_GRACE_S)
        if all(s.done for s in self._sides.values()):
            self._close_logs()

    def _close_logs(self) -> None:
        for log in self._logs:
            if not log.closed:
                log.close()
