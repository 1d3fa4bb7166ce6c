"""Gains dataclasses with a stated range for every value.

A law's gains are a frozen dataclass whose fields are declared with ``gain(default, low,
high)``: the value must be a finite number in (low, high] (``low`` excluded, so a positive gain
is ``low = 0``). The check runs once, at construction; a controller file's ``[lateral.gains]``
tables are read into these dataclasses (``companion.dataclass_toml``), so an out-of-range value
is one line naming the file, the table and the key.
"""

from __future__ import annotations

import math
from dataclasses import field, fields
from typing import Any


def gain(default: float, low: float, high: float) -> Any:
    """A dataclass field holding a number in (low, high]."""
    return field(default=default, metadata={"range": (low, high)})


def gain_range(cls: type, name: str) -> tuple[float, float]:
    """The stated (low, high] of field ``name`` of a gains dataclass."""
    for f in fields(cls):
        if f.name == name:
            return f.metadata["range"]
    raise KeyError(name)


class RangedGains:
    """Base of the gains dataclasses: checks every ``gain`` field against its range."""

    def __post_init__(self) -> None:
        for f in fields(self):  # type: ignore[arg-type]
            if "range" not in f.metadata:
                continue
            low, high = f.metadata["range"]
            value = getattr(self, f.name)
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not (math.isfinite(value) and low < value <= high):
                raise ValueError(f"{f.name} must be a number in ({low:g}, {high:g}], "
                                 f"got {value!r}")
