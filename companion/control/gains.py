"""Gains dataclasses with a stated range for every value.

A law's gains are a frozen dataclass whose fields are declared with ``gain(default, low,
high)``: the value must be a finite number in (low, high] (``low`` excluded, so a positive gain
is ``low = 0``; ``include_low=True`` makes it [low, high]). A learning rate declared with
``matrix=True`` may also be a matrix (a numpy array; the law checks it is symmetric positive
definite of its size, ``learning_rate.gain_matrix``); a controller file gives scalars. The
check runs once, at construction; a controller file's ``[lateral.gains]`` tables are read
into these dataclasses (``companion.dataclass_toml``), so an out-of-range value is one line
naming the file, the table and the key.
"""

from __future__ import annotations

import math
from dataclasses import field, fields
from typing import Any

import numpy as np


def gain(default: float, low: float, high: float, *, include_low: bool = False,
         matrix: bool = False) -> Any:
    """A dataclass field holding a number in (low, high] (or [low, high]; or a matrix)."""
    return field(default=default, metadata={"range": (low, high), "include_low": include_low,
                                            "matrix": matrix})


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
            closed = f.metadata["include_low"]
            value = getattr(self, f.name)
            if f.metadata["matrix"] and isinstance(value, np.ndarray) and value.ndim == 2:
                continue
            if isinstance(value, bool) or not isinstance(value, int | float) \
                    or not (math.isfinite(value) and value <= high
                            and (low <= value if closed else low < value)):
                raise ValueError(f"{f.name} must be a number in {'[' if closed else '('}"
                                 f"{low:g}, {high:g}], got {value!r}")
