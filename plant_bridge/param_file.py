"""ArduPilot parameter files (``--defaults FILE.parm``): one ``NAME VALUE`` per line.

As ArduPilot's SITL and MAVProxy's ``param load`` read them: ``#`` starts a comment, blank lines
are skipped, NAME and VALUE are separated by white space or one comma. Every name must be a
parameter of the fake vehicle and every value within its range: the first line that is not ends
the load with one error naming the file and the line.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path

from plant_bridge.params import ParamTable

_LINE = re.compile(r"^\s*([A-Za-z0-9_]{1,16})\s*(?:,|\s)\s*(\S+)\s*$")


def read_parm(path: str | os.PathLike[str]) -> list[tuple[int, str, float]]:
    """The (line number, name, value) entries of the file; ValueError names file and line."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise ValueError(f"parameter file {str(p)!r}: {getattr(e, 'strerror', None) or e}") \
            from None
    entries = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.split("#", 1)[0]
        if not line.strip():
            continue
        m = _LINE.match(line)
        where = f"{p}:{number}"
        if m is None:
            raise ValueError(f"{where}: expected NAME VALUE, got {raw.strip()!r}")
        try:
            value = float(m.group(2))
        except ValueError:
            raise ValueError(f"{where}: {m.group(1)} value {m.group(2)!r} is not a number") \
                from None
        if not math.isfinite(value):
            raise ValueError(f"{where}: {m.group(1)} value {m.group(2)!r} is not finite")
        entries.append((number, m.group(1), value))
    return entries


def load_parm(path: str | os.PathLike[str], params: ParamTable) -> int:
    """Set every parameter of the file in ``params``; the number set. ValueError (file and
    line) for an unknown name or a value out of range (the load stops at that line)."""
    entries = read_parm(path)
    for number, name, value in entries:
        where = f"{path}:{number}"
        if name not in params:
            raise ValueError(f"{where}: {name} is not a parameter of the fake vehicle")
        spec = params.spec(name)
        if not params.set(name, value):
            raise ValueError(f"{where}: {name} = {value:g} is outside "
                             f"{spec.minimum:g}..{spec.maximum:g}")
    return len(entries)
