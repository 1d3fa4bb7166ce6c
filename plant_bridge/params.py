"""The fake vehicle's parameter table: ArduPilot-style names, every value a REAL32 float.

Unlike ArduPilot (which only refuses NaN/inf), values outside the documented range are refused
too; a refused set leaves the value unchanged (the face answers with it).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class Param:
    """One parameter: a float with its allowed range and an optional setter hook."""

    value: float
    minimum: float
    maximum: float
    doc: str = ""
    on_set: Callable[[float], None] | None = None


class ParamTable:
    """Ordered float parameters (ArduPilot-style names, at most 16 characters)."""

    def __init__(self) -> None:
        self._p: dict[str, Param] = {}
        self._names: list[str] = []
        self.version = 0
        """Counts the changes (adds and sets): what is derived from values is rebuilt on it."""

    def add(self, name: str, value: float, minimum: float, maximum: float, doc: str = "",
            on_set: Callable[[float], None] | None = None) -> None:
        if len(name) > 16:
            raise ValueError(f"parameter name {name!r} is longer than 16 characters")
        if name not in self._p:
            self._names.append(name)
        self._p[name] = Param(float(value), float(minimum), float(maximum), doc, on_set)
        self.version += 1

    def __contains__(self, name: str) -> bool:
        return name in self._p

    def __getitem__(self, name: str) -> float:
        return self._p[name].value

    def __len__(self) -> int:
        return len(self._names)

    def names(self) -> list[str]:
        return list(self._names)

    def spec(self, name: str) -> Param:
        return self._p[name]

    def index(self, name: str) -> int:
        return self._names.index(name)

    def name_at(self, index: int) -> str | None:
        return self._names[index] if 0 <= index < len(self._names) else None

    def set(self, name: str, value: float) -> bool:
        """Set ``name`` to ``value``; False (unchanged) if unknown, non-finite or out of range."""
        p = self._p.get(name)
        if p is None or not math.isfinite(value) or not (p.minimum <= value <= p.maximum):
            return False
        value = float(struct.unpack("<f", struct.pack("<f", value))[0])  # REAL32 on the wire
        if p.on_set is not None:
            try:
                p.on_set(value)
            except ValueError:
                return False
        p.value = value
        self.version += 1
        return True
