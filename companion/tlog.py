"""A telemetry log in the standard .tlog format: for every MAVLink frame, an 8-byte big-endian
timestamp in microseconds since the Unix epoch followed by the raw frame, as MAVProxy and
Mission Planner write it (pymavlink's ``mavlogfile`` reads it back).

pymavlink's own ``setup_logfile`` writes nothing for UDP connections, so the companion writes
the log itself, for frames in and out alike, in blocks of 64 kB; it is flushed at least once
a second so that a crash or a killed process loses at most the last second.
"""

from __future__ import annotations

import struct
import time
from pathlib import Path

_STAMP = struct.Struct(">Q")
BUFFER_BYTES = 1 << 16
"""Written to the file in blocks of this size (about 45 frames of 50 Hz flight), or at the
latest every ``flush_s``."""


class TlogWriter:
    """Appends timestamped raw frames to a .tlog file, flushed at least every ``flush_s``."""

    def __init__(self, path: str | Path, flush_s: float = 1.0) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "ab", buffering=BUFFER_BYTES)  # noqa: SIM115 - closed in close()
        self._flush_s = flush_s
        self._last_flush = time.monotonic()
        self.frames = 0

    def write(self, frame: bytes, t_unix_s: float | None = None) -> None:
        """Log one raw frame, stamped now unless a time is given."""
        t = time.time() if t_unix_s is None else t_unix_s
        self._file.write(_STAMP.pack(int(t * 1e6)) + frame)
        self.frames += 1
        self.flush_if_due()

    def write_frames(self, frames: list[bytes]) -> None:
        """Log raw frames with one time stamp, now, in one write."""
        if not frames:
            return
        stamp = _STAMP.pack(int(time.time() * 1e6))
        self._file.write(stamp + stamp.join(frames))
        self.frames += len(frames)
        self.flush_if_due()

    def flush_if_due(self) -> None:
        now = time.monotonic()
        if now - self._last_flush >= self._flush_s:
            self._file.flush()
            self._last_flush = now

    def close(self) -> None:
        if not self._file.closed:
            self._file.flush()
            self._file.close()
