"""The one interface every adaptive law has, and the reference model they share.

A law is called once per sample ``t_k``::

    u_k = law.step(x_k, r_k, u_applied)

with ``x_k`` the measured state, ``r_k`` the command, and ``u_applied`` the input the plant
actually received over the last interval [t_{k-1}, t_k) (its mean over the interval, after
saturation and any transport delay: on a real link, what the autopilot reports it drove the
servos with). The law advances its reference model, filters and weights over that interval,
then returns the input to command over [t_k, t_{k+1}). The first call initializes the state
(x_r = x_0, filters at their inputs, Eq 2.12) and only computes the control.

``internals()`` returns the law's internals record (an ``Internals`` subclass: a frozen
dataclass whose fields are the published names, units and shapes stated once), every quantity
a review or a log wants (weights, estimates, errors, Lambda_hat, filtered uncertainty); it
reads as a mapping by those names (``record["W_hat"]``, ``dict(record)``). A law never does
I/O itself.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Iterator, Mapping
from dataclasses import fields

import numpy as np
import scipy.linalg as sla

from .validation import require_finite, require_positive, require_shape


class Internals(Mapping):
    """Base of the laws' internals records (``@dataclass(frozen=True, eq=False)`` subclasses):
    the fields, in order, are the published names."""

    def __getitem__(self, name: str) -> float | np.ndarray:
        if name in self._names():
            return getattr(self, name)
        raise KeyError(name)

    def __iter__(self) -> Iterator[str]:
        return iter(self._names())

    def __len__(self) -> int:
        return len(self._names())

    @classmethod
    def _names(cls) -> tuple[str, ...]:
        names = cls.__dict__.get("_field_names")
        if names is None:
            names = tuple(f.name for f in fields(cls))  # type: ignore[arg-type]
            cls._field_names = names
        return names


class ReferenceModel:
    """x_r' = A_r x_r + B_r r (Eq 2.2), discretized exactly for r held over each sample."""

    def __init__(self, A_r: np.ndarray, B_r: np.ndarray, dt: float) -> None:
        dt = require_positive("dt", dt)
        n, q = B_r.shape
        block = np.zeros((n + q, n + q))
        block[:n, :n] = A_r
        block[:n, n:] = B_r
        Md = sla.expm(block * dt)
        self.Ad = Md[:n, :n]
        self.Bd = Md[:n, n:]
        self.A_r = A_r
        self.B_r = B_r
        self.x_r = np.zeros(n)

    def take_matrices(self, other: ReferenceModel) -> None:
        """Advance with ``other``'s model (a retune), keeping x_r."""
        self.Ad, self.Bd, self.A_r, self.B_r = other.Ad, other.Bd, other.A_r, other.B_r

    def reset(self, x_r0: np.ndarray) -> None:
        self.x_r = np.array(x_r0, dtype=float)

    def advance(self, r: np.ndarray) -> np.ndarray:
        """Advance one sample with ``r`` held; returns the new x_r."""
        self.x_r = self.Ad @ self.x_r + self.Bd @ r
        return self.x_r

    def rate(self, r: np.ndarray) -> np.ndarray:
        return self.A_r @ self.x_r + self.B_r @ r


class Law(ABC):
    """Common bookkeeping: argument checks, first-call initialization, finite output."""

    name: str = "law"

    def __init__(self, n: int, m: int, q: int, dt: float) -> None:
        self.n, self.m, self.q = n, m, q
        self.dt = require_positive("dt", dt)
        self.initialized = False
        self.t = 0.0

    def step(self, x, r, u_applied) -> np.ndarray:
        x, r = np.asarray(x, dtype=float), np.asarray(r, dtype=float)
        u_applied = np.asarray(u_applied, dtype=float)
        # one cheap test on the hot path (a sum is finite only if every entry is); the
        # detailed checks, which name the offender, only when it fails
        if x.shape != (self.n,) or r.shape != (self.q,) or u_applied.shape != (self.m,) \
                or not math.isfinite(x.sum() + r.sum() + u_applied.sum()):
            require_shape("x", require_finite("state x", x), (self.n,))
            require_shape("r", require_finite("command r", r), (self.q,))
            require_shape("u_applied", require_finite("applied input", u_applied), (self.m,))
        if not self.initialized:
            self._initialize(x, r, u_applied)
            self.initialized = True
        else:
            self.t += self.dt
            self._advance(x, r, u_applied)
        u = self._control(x, r)
        if not math.isfinite(u.sum()):
            require_finite(f"{self.name} control output", u)
        return u

    @abstractmethod
    def _initialize(self, x: np.ndarray, r: np.ndarray, u0: np.ndarray) -> None:
        """Set the state at t0 from the first sample."""

    @abstractmethod
    def _advance(self, x: np.ndarray, r: np.ndarray, u_applied: np.ndarray) -> None:
        """Advance reference model, filters and adaptation over the last interval."""

    @abstractmethod
    def _control(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        """The input to command now."""

    @abstractmethod
    def internals(self) -> Internals:
        """Named internals for logging."""

    def retune(self, other: Law) -> None:
        """Fly with the gains (and what is derived from them) of ``other``, a law of the same
        class on the same design, from the next step, keeping every state."""
        raise NotImplementedError(f"{self.name} cannot be retuned")
