"""The truth log: a CSV file, one row per frame, its columns named by the bridge.

Numbers are written as ``csv.writer`` writes them (``repr``; the header through it). Rows are
kept in memory and written as one block at each ``flush`` (the bridge flushes every second of
sim time) and at ``close``, which the bridge calls however its run ends (its end, a crash, a
stop asked by a signal, an exception): a run that ends loses no row, a process killed outright
at most the rows since the last flush. A row is given in segments; a segment made of the same
objects as the same segment of the last row (the faults in force, constant over most rows)
reuses its text.
"""

from __future__ import annotations

import csv
import functools
from collections.abc import Sequence
from operator import is_
from pathlib import Path
from typing import IO

Value = float | int


class TruthLog:
    """One CSV file written in blocks (see the module docstring)."""

    def __init__(self, path: str | Path) -> None:
        self.path = Path(path)
        try:
            self._fh: IO[str] | None = self.path.open("w", newline="")
        except OSError as e:
            raise ValueError(f"truth log {str(self.path)!r}: {e.strerror}") from None
        self.columns: list[str] | None = None
        self._rows: list[str] = []
        self._last: list[tuple[Sequence[Value], str]] = []

    def write(self, columns: list[str], *segments: Sequence[Value]) -> None:
        """One row: the values of ``segments`` in order; ``columns`` (the header, written
        before the first row) name them."""
        if self._fh is None:
            return
        if self.columns is None:
            self.columns = columns
            csv.writer(self._fh).writerow(columns)
        last, texts = self._last, []
        if len(last) != len(segments):
            last[:] = [((), "")] * len(segments)
        for i, seg in enumerate(segments):
            if not seg:
                continue
            before, text = last[i]
            if len(seg) != len(before) or not all(map(is_, seg, before)):
                text = _row_format(len(seg)) % tuple(seg)
                last[i] = (seg, text)
            texts.append(text)
        self._rows.append(",".join(texts) + "\r\n")

    def flush(self) -> None:
        """Write the rows kept so far to the file."""
        if self._fh is not None:
            self._fh.write("".join(self._rows))
            self._rows.clear()
            self._fh.flush()

    def close(self) -> None:
        """Flush and close (idempotent)."""
        if self._fh is not None:
            self.flush()
            self._fh.close()
            self._fh = None


@functools.cache
def _row_format(n: int) -> str:
    return ",".join(["%r"] * n)
