"""Faults scheduled by sim time: ``[[fault]]`` entries of a TOML file, applied as time passes.

A scenario file (or a file of its own) holds::

    [[fault]]
    t_s = 5.0            # sim time at which the fault is set, s (>= 0)
    name = "SIM_AIL_LOSS"
    value = 0.8

Every entry is checked on load against the fault set (by default the plant's
:data:`plant_bridge.faults.FAULTS` and the link impairments
:data:`plant_bridge.link_impairment.LINK_PARAMS`): an unknown name, a non-finite or
out-of-range value, a negative or non-finite time, a missing or extra key stop with
``ValueError`` naming the file, the entry index, the key and what was expected. Entries at the
same time are applied in file order.
"""

from __future__ import annotations

import difflib
import math
import tomllib
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

from plant_bridge.aircraft import FaultSpec
from plant_bridge.faults import FAULTS, check_fault
from plant_bridge.link_impairment import LINK_PARAMS

_KEYS = ("t_s", "name", "value")
DEFAULT_KNOWN: dict[str, FaultSpec] = {**FAULTS, **LINK_PARAMS}


def check_parameter(name: str, value: float) -> float:
    """``value`` as a float if ``name`` is a parameter a scenario's ``[[fault]]`` may set (a
    fault of :data:`plant_bridge.faults.FAULTS` or a link impairment) and ``value`` is in its
    range; ``ValueError`` naming the parameter and what was expected otherwise."""
    if name not in LINK_PARAMS:
        if name not in FAULTS:
            close = difflib.get_close_matches(str(name), DEFAULT_KNOWN, n=1)
            hint = f" (did you mean {close[0]}?)" if close else ""
            raise ValueError(f"unknown plant parameter {name!r}{hint}; known: "
                             f"{', '.join(DEFAULT_KNOWN)}")
        return check_fault(name, value)
    spec = LINK_PARAMS[name]
    number = value if isinstance(value, int | float) and not isinstance(value, bool) else None
    if number is None or not (math.isfinite(number)
                              and spec.minimum <= number <= spec.maximum):
        raise ValueError(f"{name}: expected a finite number in [{spec.minimum:g}, "
                         f"{spec.maximum:g}] ({spec.doc}), got {value!r}")
    return float(number)


class FaultSettable(Protocol):
    """What a schedule needs of a plant."""

    def set_fault(self, name: str, value: float) -> None: ...


@dataclass(frozen=True)
class FaultEvent:
    """Set fault ``name`` to ``value`` at sim time ``t_s``."""

    t_s: float
    name: str
    value: float


class FaultSchedule:
    """Time-ordered fault events; :meth:`apply_due` sets the ones whose time has come."""

    def __init__(self, events: Iterable[FaultEvent]) -> None:
        # sorted() is stable: entries at the same time keep their file order.
        self.events: tuple[FaultEvent, ...] = tuple(sorted(events, key=lambda e: e.t_s))
        self._next = 0

    @classmethod
    def from_toml(cls, path: str | Path,
                  known: Mapping[str, FaultSpec] | None = None) -> FaultSchedule:
        """Load the ``[[fault]]`` array of the TOML file at ``path`` (none -> empty schedule)."""
        path = Path(path)
        try:
            with path.open("rb") as handle:
                data = tomllib.load(handle)
        except OSError as error:
            raise ValueError(f"{path}: cannot read fault schedule ({error.strerror})") from None
        except tomllib.TOMLDecodeError as error:
            raise ValueError(f"{path}: not valid TOML ({error})") from None
        return cls.from_table(data, str(path), known)

    @classmethod
    def from_table(cls, data: Mapping[str, Any], source: str,
                   known: Mapping[str, FaultSpec] | None = None) -> FaultSchedule:
        """Build from an already parsed TOML document; ``source`` names it in errors."""
        entries = data.get("fault", [])
        if not isinstance(entries, list):
            raise ValueError(f"{source}: 'fault' must be an array of tables ([[fault]]), "
                             f"got {type(entries).__name__}")
        return cls(_parse_entry(entry, index, source, known or DEFAULT_KNOWN)
                   for index, entry in enumerate(entries))

    def apply_due(self, plant: FaultSettable, t_s: float) -> list[FaultEvent]:
        """Set on ``plant`` every not yet applied event with time <= ``t_s``; return them."""
        applied = []
        while self._next < len(self.events) and self.events[self._next].t_s <= t_s:
            event = self.events[self._next]
            plant.set_fault(event.name, event.value)
            applied.append(event)
            self._next += 1
        return applied

    @property
    def pending(self) -> tuple[FaultEvent, ...]:
        """Events not applied yet."""
        return self.events[self._next:]

    def reset(self) -> None:
        """Forget what was applied (to fly the schedule again)."""
        self._next = 0


def _parse_entry(entry: Any, index: int, source: str,
                 known: Mapping[str, FaultSpec]) -> FaultEvent:
    where = f"{source}: [[fault]] entry {index}"
    if not isinstance(entry, Mapping):
        raise ValueError(f"{where}: expected a table with keys {', '.join(_KEYS)}")
    missing = [key for key in _KEYS if key not in entry]
    extra = sorted(set(entry) - set(_KEYS))
    if missing or extra:
        problem = (f"missing key {', '.join(missing)}" if missing
                   else f"unknown key {', '.join(extra)}")
        raise ValueError(f"{where}: {problem} (expected exactly {', '.join(_KEYS)})")
    t_s, name, value = entry["t_s"], entry["name"], entry["value"]
    if isinstance(t_s, bool) or not isinstance(t_s, int | float) or not math.isfinite(t_s) \
            or t_s < 0:
        raise ValueError(f"{where}, key t_s: expected a finite time >= 0 s, got {t_s!r}")
    if not isinstance(name, str) or name not in known:
        raise ValueError(f"{where}, key name: expected one of {', '.join(known)}, got {name!r}")
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError(f"{where}, key value: expected a number, got {value!r}")
    spec = known[name]
    try:
        number = check_fault(name, value) if name in FAULTS else float(value)
    except ValueError as error:
        raise ValueError(f"{where}, key value: {error}") from None
    if not (math.isfinite(number) and spec.minimum <= number <= spec.maximum):
        raise ValueError(f"{where}, key value: expected a finite number in "
                         f"[{spec.minimum:g}, {spec.maximum:g}] for {name}, got {number!r}")
    return FaultEvent(float(t_s), name, number)
