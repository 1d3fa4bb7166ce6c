"""A telemetry log in the standard .tlog format: for every MAVLink frame, an 8-byte big-endian
timestamp in microseconds since the Unix epoch followed by the raw frame, as MAVProxy and
Mission Planner write it (pymavlink's ``mavlogfile`` reads it back).

pymavlink's own ``setup_logfile`` writes nothing for UDP connections, so the companion writes
the log itself, for frames in and out alike. Frames are kept in memory and written to the file
only at ``flush_if_due``, once ``BUFFER_BYTES`` are held or ``flush_s`` has passed (a crash or
a killed process loses at most the last second): a flying loop calls it after each frame's
override, so that no disk write (a 64 kB write took up to 3 ms in a real-time flight) falls
between a frame's telemetry and its override. Past ``HOLD_BYTES`` a write goes to the file at
once, so that a caller that never flushes still keeps a bounded buffer.
"""

from __future__ import annotations

import struct
import time
from pathlib import Path

_STAMP = struct.Struct(">Q")
BUFFER_BYTES = 1 << 16
"""Written to the file in blocks of this size (about 45 frames of 50 Hz flight), or at the
latest every ``flush_s``."""
HOLD_BYTES = 1 << 20
"""The most held in memory between two ``flush_if_due``."""


class TlogWriter:
    """Appends timestamped raw frames to a .tlog file, written at ``flush_if_due``."""

    def __init__(self, path: str | Path, flush_s: float = 1.0) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file = open(self.path, "ab")  # noqa: SIM115 - closed in close()
        self._held = bytearray()
        self._flush_s = flush_s
        self._last_flush = time.monotonic()
        self.frames = 0

    def write(self, frame: bytes, t_unix_s: float | None = None) -> None:
        """Log one raw frame, stamped now unless a time is given."""
        t = time.time() if t_unix_s is None else t_unix_s
        held = self._held
        held += _STAMP.pack(int(t * 1e6))
        held += frame
        self.frames += 1
        if len(held) >= HOLD_BYTES:
            self._write_held()

    def write_frames(self, frames: list[bytes]) -> None:
        """Log raw frames with one time stamp, now."""
        if not frames:
            return
        stamp = _STAMP.pack(int(time.time() * 1e6))
        held = self._held
        held += stamp
        held += stamp.join(frames)
        self.frames += len(frames)
        if len(held) >= HOLD_BYTES:
            self._write_held()

    def flush_if_due(self) -> None:
        """Write what is held once ``BUFFER_BYTES`` are, or ``flush_s`` after the last write."""
        if len(self._held) >= BUFFER_BYTES or time.monotonic() - self._last_flush >= self._flush_s:
            self._write_held()

    def _write_held(self) -> None:
        self._file.write(self._held)
        self._file.flush()
        self._held.clear()
        self._last_flush = time.monotonic()

    def close(self) -> None:
        if not self._file.closed:
            self._write_held()
            self._file.close()
