"""ArduPilot DataFlash (.bin) read into one numpy column per field of every message type.

Each record is 0xA3 0x95, a type byte and its fields packed little-endian as the type's FMT
record (type 128: Type, Length, Name[4], Format[16], Columns[64]) declares, with pymavlink's
DFReader format letters and scales (``c``/``C``/``e``/``E`` hundredths, ``L`` 1e-7 degrees).
The file is memory-mapped and walked once to find every record's offset; each type is then
decoded in one vectorised step (numpy structured dtype), so that a 1-hour ~100 MB log takes
seconds, not the minutes of a per-record Python decoder, and memory stays near the size of
the columns. A record cut by the end of the file (power lost) ends the log: everything before
it is kept and ``cut_bytes`` says how much was not.
"""

from __future__ import annotations

import mmap
from array import array
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import ReviewError

HEAD = b"\xa3\x95"
FMT_TYPE = 0x80
FMT_LENGTH = 89
# format letter -> (numpy dtype, divisor or None, is text)
LETTERS: dict[str, tuple[str, float | None, bool]] = {
    "a": ("S64", None, True), "b": ("i1", None, False), "B": ("u1", None, False),
    "g": ("f2", None, False), "h": ("<i2", None, False), "H": ("<u2", None, False),
    "i": ("<i4", None, False), "I": ("<u4", None, False), "f": ("<f4", None, False),
    "n": ("S4", None, True), "N": ("S16", None, True), "Z": ("S64", None, True),
    "c": ("<i2", 100.0, False), "C": ("<u2", 100.0, False), "e": ("<i4", 100.0, False),
    "E": ("<u4", 100.0, False), "L": ("<i4", 1e7, False), "d": ("<f8", None, False),
    "M": ("i1", None, False), "q": ("<i8", None, False), "Q": ("<u8", None, False),
}


@dataclass
class DataFlash:
    """Columns per message type (``tables[name][column]``), in file order."""

    path: Path
    tables: dict[str, dict[str, np.ndarray]]
    counts: dict[str, int]
    size: int
    cut_bytes: int = 0  # bytes after the last complete record (0: a clean end)
    warnings: list[str] = field(default_factory=list)

    def column(self, name: str, col: str) -> np.ndarray | None:
        return self.tables.get(name, {}).get(col)


def _text(a: np.ndarray) -> list[str]:
    return [b.split(b"\0", 1)[0].decode("utf-8", errors="replace") for b in a.tolist()]


def _walk(buf, size: int) -> tuple[dict[int, array], dict[int, tuple[int, str, str, str]],
                                    int, int, str]:
    """Offsets of every record by type, the FMT declarations, the end of the last complete
    record, the record count and why the walk stopped early ("" at a clean end)."""
    lengths = {FMT_TYPE: FMT_LENGTH}
    offsets: dict[int, array] = {}  # 8 bytes a record
    fmts: dict[int, tuple[int, str, str, str]] = {}
    o = n = 0
    find = buf.find
    while o + 3 <= size:
        if buf[o] != 0xA3 or buf[o + 1] != 0x95:
            rest = buf[o:min(size, o + 4096)]
            if rest.strip(b"\x00") == b"" or rest.strip(b"\xff") == b"":
                return offsets, fmts, o, n, ""  # block-log padding
            nxt = find(HEAD, o + 1)
            if nxt < 0:
                return offsets, fmts, o, n, f"unexpected bytes from offset {o} to the end"
            o = nxt  # resynchronise on the next record header, as DFReader does
            continue
        mtype = buf[o + 2]
        length = lengths.get(mtype)
        if length is None:
            nxt = find(HEAD, o + 1)
            if nxt < 0:
                return offsets, fmts, o, n, f"record of undeclared type {mtype} at {o}"
            o = nxt
            continue
        if o + length > size:
            break
        if mtype == FMT_TYPE:
            t, ln = buf[o + 3], buf[o + 4]
            name = bytes(buf[o + 5:o + 9]).split(b"\0", 1)[0].decode("ascii", "replace")
            fmt = bytes(buf[o + 9:o + 25]).split(b"\0", 1)[0].decode("ascii", "replace")
            cols = bytes(buf[o + 25:o + 89]).split(b"\0", 1)[0].decode("ascii", "replace")
            lengths[t] = ln
            fmts[t] = (ln, name, fmt, cols)
        else:
            lst = offsets.get(mtype)
            if lst is None:
                offsets[mtype] = lst = array("q")
            lst.append(o)
        o += length
        n += 1
    return offsets, fmts, o, n, ""


def _dtype(fmt: str, columns: list[str]) -> np.dtype | None:
    try:
        return np.dtype([(c, LETTERS[f][0]) for f, c in zip(fmt, columns, strict=True)])
    except (KeyError, ValueError, TypeError):
        return None


def read_dataflash(path: str | Path, refuse_truncated: bool = False) -> DataFlash:
    """Read a .bin (``ReviewError`` naming it if it is no DataFlash log, or is cut and
    ``refuse_truncated``)."""
    path = Path(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise ReviewError(f"{path}: {exc.strerror or exc}") from None
    with fh:
        size = path.stat().st_size
        if size == 0:
            raise ReviewError(f"{path}: empty file, not a log")
        buf = mmap.mmap(fh.fileno(), 0, access=mmap.ACCESS_READ)
        try:
            if buf[:3] != b"\xa3\x95\x80":
                raise ReviewError(f"{path}: not a DataFlash log (it does not start with an FMT "
                                  "record)")
            offsets, fmts, end, n, stop = _walk(buf, size)
            if n == 0:
                raise ReviewError(f"{path}: truncated: no complete record in {size} bytes")
            warnings = [f"{stop}: skipped"] if stop else []
            cut = 0 if stop else size - end
            if cut:
                what = (f"the log ends inside a record at byte {end} of {size}: the last "
                        f"{cut} bytes were cut")
                if refuse_truncated:
                    raise ReviewError(f"{path}: truncated: {what} (without --refuse-truncated "
                                      f"the {n} complete records are reviewed)")
                warnings.append(f"truncated: {what}; the {n} complete records before them "
                                "are reviewed")
            arr = np.frombuffer(buf, np.uint8, count=end)
            tables: dict[str, dict[str, np.ndarray]] = {}
            counts: dict[str, int] = {"FMT": len(fmts)}
            for mtype, offs in offsets.items():
                if mtype not in fmts:
                    continue
                length, name, fmt, cols = fmts[mtype]
                columns = cols.split(",")
                dt = _dtype(fmt, columns)
                if dt is None or dt.itemsize != length - 3:
                    warnings.append(f"{name}: format {fmt!r} does not match its length; "
                                    "not read")
                    continue
                o = np.frombuffer(offs, np.int64) + 3
                raw = arr[o[:, None] + np.arange(dt.itemsize)[None, :]]
                rec = raw.view(dt).ravel()
                table: dict[str, np.ndarray] = {}
                for f, c in zip(fmt, columns, strict=True):
                    _, divisor, text = LETTERS[f]
                    if text:
                        table[c] = np.asarray(_text(rec[c]), dtype=object)
                    elif divisor is not None:  # divided, as DFReader does, for exact values
                        table[c] = rec[c].astype(float) / divisor
                    else:
                        table[c] = rec[c].copy()
                tables[name] = table
                counts[name] = len(offs)
            del arr  # the columns are copies: release the view before the map closes
        finally:
            try:
                buf.close()
            except BufferError:
                pass  # a view is still referenced: the map closes when it is collected
    return DataFlash(path, tables, counts, size, cut, warnings)
