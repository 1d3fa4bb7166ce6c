"""The campaign's progress line on stderr, with an ETA."""

from __future__ import annotations

import sys
import time
from typing import Any


class Progress:
    """One line on stderr, updated with \\r on a TTY, a line per case otherwise."""

    def __init__(self, total: int, done: int, workers: int, stream: Any = None) -> None:
        self.total, self.done, self.ran, self.workers = total, done, 0, workers
        self.stream = stream or sys.stderr
        self.tty = getattr(self.stream, "isatty", lambda: False)()
        self.t0 = time.monotonic()

    def line(self, last: str = "") -> str:
        frac = self.done / self.total if self.total else 1.0
        bar = "#" * int(20 * frac) + "." * (20 - int(20 * frac))
        remaining = self.total - self.done
        if self.ran:
            eta_s = (time.monotonic() - self.t0) / self.ran * remaining
            eta = f"ETA {int(eta_s // 60)}m{int(eta_s % 60):02d}s"
        else:
            eta = "ETA -"
        return f"campaign [{bar}] {self.done}/{self.total} {100 * frac:3.0f}% {eta} {last}"

    def update(self, last: str) -> None:
        self.done += 1
        self.ran += 1
        text = self.line(last)
        if self.tty:
            self.stream.write("\r" + text[:160].ljust(160))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()

    def close(self) -> None:
        if self.tty and self.ran:
            self.stream.write("\n")
            self.stream.flush()

