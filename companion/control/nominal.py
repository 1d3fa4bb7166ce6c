"""The nominal controller of Eq 2.4, u_n = -K_x x + K_r r, with its reference model for
comparison (tracking error against x_r)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .design import Design
from .law import Internals, Law, ReferenceModel


@dataclass(frozen=True, eq=False)
class NominalInternals(Internals):
    """x_r: the reference model's state; e = x_r - x."""

    x_r: np.ndarray
    e: np.ndarray


class NominalLaw(Law):
    """No adaptation: u = u_n (Eq 2.4)."""

    name = "nominal"

    def __init__(self, design: Design, dt: float) -> None:
        super().__init__(design.n, design.m, design.q, dt)
        self.design = design
        self.reference = ReferenceModel(design.A_r, design.B_r, dt)
        self._r_prev = np.zeros(design.q)
        self._e = np.zeros(design.n)

    def _initialize(self, x, r, u0) -> None:
        self.reference.reset(x)
        self._r_prev = r

    def _advance(self, x, r, u_applied) -> None:
        self.reference.advance(self._r_prev)
        self._r_prev = r
        self._e = self.reference.x_r - x

    def _control(self, x, r) -> np.ndarray:
        return self.design.nominal(x, r)

    def retune(self, other: NominalLaw) -> None:
        """Eq 2.4 has no gains: nothing changes."""

    def internals(self) -> NominalInternals:
        return NominalInternals(x_r=self.reference.x_r.copy(), e=self._e.copy())
