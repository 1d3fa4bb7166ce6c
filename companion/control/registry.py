"""The law registry: one name -> law class, its gains dataclass and how it is built.

Every place that builds a law from a name (the lateral loop from its controller file, the
thesis examples, the benchmarks) asks here. Every law is constructed in one argument order,
``Law(design, <bases>, gains, dt, *, options)``: the design (Eq 2.1-2.4), the regressor
bases, the law's gains dataclass (``companion.control.gains``: every value in a stated range),
the sample time, then keyword-only options (``W0``, ``projection``, ``discretization``, ...);
and stepped as ``u = law.step(x, r, u_applied)`` (``companion.control.law``). The laws here
take one basis::

    law = build_law("ir_mrac", design, basis, dt, IRMRACGains(Gamma=10.0))

The CG-MRAC laws (Eq 5.13, 7.21) take more structure (an unmatched basis, a governor, D) and
are built by their callers in the same order. A name the registry does not know is a
ValueError listing the known ones.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from .bases import Basis
from .cmrac import CMRAC, CMRACGains
from .cmrac_lambda import CMRACLambda, CMRACLambdaGains
from .design import Design
from .gains import RangedGains
from .ir_cmrac import IRCMRAC, IRCMRACGains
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


REGISTRY: dict[str, LawEntry] = {
    "nominal": LawEntry(NominalLaw, NominalGains, _nominal),
    "mrac": LawEntry(StandardMRAC, MRACGains, StandardMRAC),
    "cmrac": LawEntry(CMRAC, CMRACGains, CMRAC),
    "ir_mrac": LawEntry(IRMRAC, IRMRACGains, IRMRAC),
    "cmrac_lambda": LawEntry(CMRACLambda, CMRACLambdaGains, CMRACLambda),
    "ir_cmrac": LawEntry(IRCMRAC, IRCMRACGains, IRCMRAC),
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
