"""A flight as two processes over UDP on 127.0.0.1: ``plant-bridge --out udpout:127.0.0.1:P``
and ``companion --connect udpin:127.0.0.1:P``, each in its own process group, stopped (SIGINT,
then killed) in ``finally``: nothing is left running."""

from __future__ import annotations

import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, ClassVar

from .flight import (
    END_GRACE_S,
    STOP_GRACE_S,
    BaseFlight,
    FlyError,
    bridge_args,
    companion_args,
)

if TYPE_CHECKING:
    from ..scenario import Scenario


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 free right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _console(script: str, module: str) -> list[str]:
    """The console script beside this interpreter (the venv's), else ``python -m module``."""
    exe = Path(sys.executable).parent / script
    if exe.is_file() and os.access(exe, os.X_OK):
        return [str(exe)]
    found = shutil.which(script)
    return [found] if found else [sys.executable, "-m", module]


def bridge_command(scn: Scenario, port: int, truth_log: Path, realtime: bool,
                   seed: int = 0) -> list[str]:
    """The plant-bridge process, sending to the companion's port."""
    return (_console("plant-bridge", "plant_bridge.cli") + ["--out", f"udpout:127.0.0.1:{port}"]
            + bridge_args(scn, truth_log, realtime, seed))


def companion_command(scn: Scenario, law: str, port: int, tlog: Path,
                      realtime: bool = True) -> list[str]:
    """The companion process, listening on ``port``."""
    return (_console("companion", "companion.cli") + ["--connect", f"udpin:127.0.0.1:{port}"]
            + companion_args(scn, law, tlog, realtime))


def _last_line(path: Path, errors_only: bool = False) -> str:
    """The process's last error line (``NAME: error: ...``), else its last line."""
    try:
        lines = [ln.strip() for ln in path.read_text(errors="replace").splitlines() if ln.strip()]
    except OSError:
        return ""
    errors = [ln for ln in lines if ": error:" in ln]
    return (errors or ([] if errors_only else lines) or [""])[-1]


def stop_process(proc: subprocess.Popen | None, sig: int = signal.SIGINT,
                 grace_s: float = STOP_GRACE_S) -> int | None:
    """Signal the process's group, wait ``grace_s``, then kill the group; the exit code."""
    if proc is None:
        return None
    if proc.poll() is None:
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            pass
        try:
            proc.wait(grace_s)
        except subprocess.TimeoutExpired:
            pass
    try:
        os.killpg(proc.pid, signal.SIGKILL)  # anything left in the group
    except (ProcessLookupError, PermissionError):
        pass
    return proc.wait()



@dataclass
class Flight(BaseFlight):
    """The two processes of one flight over UDP (``with Flight(...) as f: f.wait()``)."""

    transport: ClassVar[str] = "udp"

    port: int = field(default_factory=free_udp_port)
    bridge: subprocess.Popen | None = None
    companion: subprocess.Popen | None = None

    def start(self) -> None:
        """Companion first (it binds the port), then the bridge; each in its own group."""
        self._prepare()
        self._t0 = time.monotonic()
        try:
            self.companion = self._spawn(
                companion_command(self.scenario, self.law, self.port, self.tlog,
                                  self.realtime) + list(self.companion_options), self.companion_log)
            self.bridge = self._spawn(
                bridge_command(self.scenario, self.port, self.truth_log, self.realtime,
                               self.seed),
                self.bridge_log)
        except OSError as exc:
            self.stop()
            raise FlyError(f"cannot start the flight's processes: {exc}") from None

    @staticmethod
    def _spawn(cmd: list[str], log: Path) -> subprocess.Popen:
        with log.open("w") as out:
            return subprocess.Popen(cmd, stdin=subprocess.DEVNULL, stdout=out,
                                    stderr=subprocess.STDOUT, start_new_session=True,
                                    env={**os.environ, "PYTHONUNBUFFERED": "1"})

    def _ended(self) -> bool:
        b, c = self.bridge.poll(), self.companion.poll()
        if b is not None and b != 0:
            raise FlyError(self._died("plant-bridge", b, self.bridge_log))
        if c is not None and c != 0:
            raise FlyError(self._died("companion", c, self.companion_log))
        if b == 0 and c == 0:
            return True
        if b == 0 or c == 0:
            # one ended at the scenario's end: the other follows within a frame (the
            # companion stops at the vehicle time of the bridge's last frame); one that does
            # not is stopped, as the flight is over
            name, proc, log = (("companion", self.companion, self.companion_log) if b == 0
                               else ("plant-bridge", self.bridge, self.bridge_log))
            try:
                proc.wait(END_GRACE_S)
            except subprocess.TimeoutExpired:
                stop_process(proc)
            if proc.returncode != 0:
                raise FlyError(self._died(name, proc.returncode, log))
            return True
        return False

    def _pause(self, wall_s: float) -> None:
        time.sleep(wall_s)

    def _died(self, name: str, code: int, log: Path) -> str:
        how = f"signal {-code}" if code < 0 else f"code {code}"
        line = _last_line(log, errors_only=code < 0)
        return f"{name} exited with {how}" + (f": {line}" if line else f" (see {log})")

    def stop(self) -> None:
        """Stop both (SIGINT, then kill); idempotent."""
        stop_process(self.companion)
        stop_process(self.bridge)
