"""``mission fly``'s progress on a terminal: one line, updated in place, with the simulated time
the flight has reached, the real-time factor so far and the law.

The simulated time is the vehicle's (its last ATTITUDE's ``time_boot_ms``) as the companion's
tlog holds it, read from the bytes appended since the last look: the same for both transports,
and nothing asked of either side (the tlog is flushed at least once a second)."""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import TextIO

from .flight import VEHICLE_SYSID
from .tlog import tlog_frames

ATTITUDE_ID = 30
UPDATE_S = 0.5
"""Wall seconds between two updates of the line."""


class TlogClock:
    """The vehicle time a growing tlog has reached."""

    def __init__(self, path: Path, vehicle_sysid: int = VEHICLE_SYSID) -> None:
        self.path, self.sysid = path, vehicle_sysid
        self._offset = 0  # the first record not yet read
        self.vehicle_time_s = 0.0

    def read(self) -> float:
        """The vehicle time of the last whole vehicle ATTITUDE written so far, s."""
        try:
            with self.path.open("rb") as f:
                f.seek(self._offset)
                data = f.read()
        except OSError:  # not written yet
            return self.vehicle_time_s
        read = 0
        try:
            for start, end, msgid in tlog_frames(data):
                read = end
                if msgid == ATTITUDE_ID and self._sysid(data, start) == self.sysid:
                    payload = data[start + (10 if data[start] == 0xFD else 6):][:4]
                    self.vehicle_time_s = int.from_bytes(payload.ljust(4, b"\0"),
                                                         "little") / 1000.0
        except ValueError:  # not a tlog: the flight's own reading will say so
            pass
        self._offset += read
        return self.vehicle_time_s

    @staticmethod
    def _sysid(data: bytes, start: int) -> int:
        return data[start + (5 if data[start] == 0xFD else 3)]


class FlightProgress:
    """The progress line of one flight on ``stream`` (stderr): written only to a terminal."""

    def __init__(self, label: str, duration_s: float, tlog: Path,
                 stream: TextIO | None = None) -> None:
        self.label, self.duration_s = label, duration_s
        self.clock = TlogClock(tlog)
        self.stream = stream or sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = self._last = time.monotonic()
        self.written = False

    def line(self) -> str:
        sim_s = self.clock.read()
        wall_s = time.monotonic() - self.t0
        frac = min(1.0, sim_s / self.duration_s) if self.duration_s > 0 else 1.0
        bar = "#" * int(20 * frac) + "." * (20 - int(20 * frac))
        rtf = f"x{sim_s / wall_s:.1f}" if wall_s > 0 and sim_s > 0 else "x-"
        return (f"fly {self.label} [{bar}] {sim_s:6.1f}/{self.duration_s:.1f} s simulated, "
                f"{wall_s:6.1f} s wall, {rtf} real time")

    def tick(self) -> None:
        """Update the line if ``UPDATE_S`` has passed (called from the flight's wait loop)."""
        now = time.monotonic()
        if not self.tty or now - self._last < UPDATE_S:
            return
        self._last = now
        self.stream.write("\r" + self.line()[:160].ljust(120))
        self.stream.flush()
        self.written = True

    def close(self) -> None:
        """End the line (the flight's summary follows on its own lines)."""
        if self.written:
            self.stream.write("\r" + self.line()[:160].ljust(120) + "\n")
            self.stream.flush()
