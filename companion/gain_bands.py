"""The controller file's delay tables: adaptation gains per band of loop delay, and each law's
delay margins (written by ``mission design --delay-s`` / ``mission margin --write``)::

    [[delay_bands]]            # a band: min_delay_s <= total delay < max_delay_s
    min_delay_s = 0.04
    max_delay_s = 0.08
    [delay_bands.ir_mrac]      # only the gains this band changes; the rest as [lateral.gains]
    Gamma = 2.0

    [margins.ir_mrac]          # the largest total delay (s) that held, on each criterion
    stable_s = 0.156           # engaged and bank RMS below the bound (mission.margin)
    no_harm_s = 0.05           # bank RMS <= 1.1x / 1.0x the nominal law's before / after a fault
    [margins.pitch]            # the pitch loop's (every law's): elevator clear of a limit cycle
    stable_s = 0.15

Bands may hold the laws ``FlightController.retune`` retunes (``BAND_LAWS``), must lie in
0..``MAX_DELAY_S`` and must not overlap. Every key is checked: an unknown one, a value out of
its gains' range or a band out of order is one line naming the file and the key. The tables
apply only when a delay is measured or told (``companion.margin_gate``): with none the file's
``[lateral.gains]`` fly unchanged.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from .config import ConfigError, Table
from .control.gains import RangedGains
from .input_delay import MAX_DELAY_S
from .lateral import LAWS, LateralGains

BAND_LAWS = ("mrac", "cmrac", "ir_mrac")
"""The laws a band may retune (the registry's Gamma-driven laws)."""
MARGIN_KEYS = ("stable_s", "no_harm_s")
PITCH = "pitch"
"""``[margins.pitch]``: the pitch loop's (the same for every lateral law) stable margin."""


@dataclass(frozen=True)
class GainBand:
    """Gains of some laws for ``min_delay_s <= delay < max_delay_s`` (full gains dataclasses:
    the file's values over ``[lateral.gains]``)."""

    min_delay_s: float
    max_delay_s: float
    gains: dict[str, RangedGains] = field(default_factory=dict)

    def holds(self, delay_s: float) -> bool:
        return self.min_delay_s <= delay_s < self.max_delay_s

    def text(self) -> str:
        return f"{self.min_delay_s:g}..{self.max_delay_s:g} s"


@dataclass(frozen=True)
class LawMargin:
    """A law's delay margins in seconds (None: not measured)."""

    stable_s: float | None = None
    no_harm_s: float | None = None


@dataclass(frozen=True)
class DelayDesign:
    """``[[delay_bands]]`` in delay order and ``[margins]`` by law."""

    bands: tuple[GainBand, ...] = ()
    margins: dict[str, LawMargin] = field(default_factory=dict)

    def band_for(self, delay_s: float) -> GainBand | None:
        """The band holding ``delay_s``, None if none does."""
        return next((b for b in self.bands if b.holds(delay_s)), None)


def _delay(table: Table, name: str) -> float:
    return table.number(name, minimum=0.0, maximum=MAX_DELAY_S)


def _gains(table: Table, base: RangedGains) -> RangedGains:
    """``base`` with the keys of ``table`` (each a field of its dataclass, in its range)."""
    names = [f.name for f in fields(base)]  # type: ignore[arg-type]
    values = {k: table.number(k) for k in list(table.data) if k in names}
    table.done()
    try:
        return replace(base, **values)
    except ValueError as exc:
        key = next((k for k in values if str(exc).startswith(k)), "(table)")
        raise ConfigError(table.file, table.key(key), f"a valid gain ({exc})") from None


def read_delay_design(data: dict, file: str | Path, shipped: LateralGains) -> DelayDesign:
    """``delay_bands`` and ``margins`` of a controller file (``data``: those two keys)."""
    root = Table(data, file)
    bands = []
    for t in root.tables("delay_bands"):
        lo, hi = _delay(t, "min_delay_s"), _delay(t, "max_delay_s")
        if hi <= lo:
            raise ConfigError(file, t.key("max_delay_s"), f"more than min_delay_s ({lo:g})", hi)
        gains = {law: _gains(t.table(law), shipped.of(law)) for law in BAND_LAWS if t.has(law)}
        t.done()
        if bands and lo < bands[-1].max_delay_s:
            raise ConfigError(file, t.key("min_delay_s"), "bands in delay order, not "
                              f"overlapping (the previous ends at {bands[-1].max_delay_s:g})", lo)
        bands.append(GainBand(lo, hi, gains))
    margins = {}
    m = root.table("margins", required=False)
    for law in list(m.data):
        if law not in (*LAWS, PITCH):
            raise ConfigError(file, m.key(law), "a law: " + ", ".join(LAWS) + f" (or {PITCH})")
        t = m.table(law)
        margins[law] = LawMargin(**{k: _delay(t, k) for k in MARGIN_KEYS if t.has(k)})
        t.done()
    root.done()
    return DelayDesign(tuple(bands), margins)


def delay_tables(design: DelayDesign, shipped: LateralGains) -> dict[str, Any]:
    """The TOML document part of ``design`` (inverse of ``read_delay_design``): each band
    writes only the gains that differ from ``shipped``."""
    out: dict[str, Any] = {}
    if design.bands:
        out["delay_bands"] = []
        for b in design.bands:
            doc: dict[str, Any] = {"min_delay_s": b.min_delay_s, "max_delay_s": b.max_delay_s}
            for law, g in b.gains.items():
                base = shipped.of(law)
                doc[law] = {f.name: getattr(g, f.name) for f in fields(g)  # type: ignore[arg-type]
                            if getattr(g, f.name) != getattr(base, f.name)}
            out["delay_bands"].append(doc)
    if design.margins:
        out["margins"] = {law: {k: getattr(m, k) for k in MARGIN_KEYS
                                if getattr(m, k) is not None and math.isfinite(getattr(m, k))}
                          for law, m in design.margins.items()}
    return out
