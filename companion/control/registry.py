"""The law registry: one name -> law class, its gains dataclass and how it is built.

Every place that builds a law from a name (the lateral loop from its controller file, the
thesis examples, the benchmarks) asks here. The laws in ``LAWS`` are built on a ``Design`` and
a regressor ``Basis``::

    law = build_law("ir_mrac", design, basis, dt, IRMRACGains(Gamma=10.0))

``options`` are the law's own keyword options (``W0``, ``projection``, ``discretization``);
a name the registry does not know is a ValueError listing the known ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .bases import Basis
from .cmrac import CMRAC, CMRACGains
from .design import Design
from .gains import RangedGains
from .ir_mrac import IRMRAC, IRMRACGains
from .law import Law
from .mrac import MRACGains, StandardMRAC
from .nominal import NominalLaw


@dataclass(frozen=True)
class NominalGains(RangedGains):
    """Eq 2.4 has no adaptive gains."""


@dataclass(frozen=True)
class LawEntry:
    """A law class, its gains dataclass, and ``build(design, basis, gains, dt, **options)``."""

    law: type[Law]
    gains: type
    build: Callable[..., Law]


def _nominal(design: Design, basis: Basis, g: NominalGains, dt: float, **options: Any) -> Law:
    return NominalLaw(design, dt, **options)


def _mrac(design: Design, basis: Basis, g: MRACGains, dt: float, **options: Any) -> Law:
    return StandardMRAC(design, basis, g.Gamma, dt, **options)


def _cmrac(design: Design, basis: Basis, g: CMRACGains, dt: float, **options: Any) -> Law:
    return CMRAC(design, basis, g.Gamma, g.gamma_c, g.omega_f, dt, **options)


def _ir_mrac(design: Design, basis: Basis, g: IRMRACGains, dt: float, **options: Any) -> Law:
    return IRMRAC(design, basis, g.Gamma, g.gamma_1, g.gamma_2, g.gamma_m, g.omega_f, dt,
                  **options)


REGISTRY: dict[str, LawEntry] = {
    "nominal": LawEntry(NominalLaw, NominalGains, _nominal),
    "mrac": LawEntry(StandardMRAC, MRACGains, _mrac),
    "cmrac": LawEntry(CMRAC, CMRACGains, _cmrac),
    "ir_mrac": LawEntry(IRMRAC, IRMRACGains, _ir_mrac),
}
LAWS = tuple(REGISTRY)


def law_entry(name: str) -> LawEntry:
    """The registry's entry for ``name``; ValueError naming the known laws."""
    try:
        return REGISTRY[name]
    except KeyError:
        raise ValueError(f"unknown law {name!r}; known: {', '.join(LAWS)}") from None


def build_law(name: str, design: Design, basis: Basis, dt: float,
              gains: Any = None, **options: Any) -> Law:
    """Law ``name`` on ``design`` and ``basis``; ``gains`` its gains dataclass (None: defaults)."""
    entry = law_entry(name)
    gains = entry.gains() if gains is None else gains
    if not isinstance(gains, entry.gains):
        raise TypeError(f"{name} needs {entry.gains.__name__}, got {type(gains).__name__}")
    return entry.build(design, basis, gains, dt, **options)
