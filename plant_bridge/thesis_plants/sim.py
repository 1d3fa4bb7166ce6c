"""Sampled-data simulation of an ODE plant: control held between samples (zero-order hold),
an optional true input transport delay, RK4 on sub-steps.

``SampledPlant.step(u)`` commands ``u`` at the current sample time t_k, integrates to
t_k + dt and returns the state there. The applied input is ``u(t - t_d)``: the delay is
exact (not rounded to a step) because the held commands are kept with their issue times and
the input is evaluated at every RK4 stage time. ``applied_mean`` is the mean input the plant
actually received over the last interval, which is what a law's filters must be fed.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable

import numpy as np

Dynamics = Callable[[float, np.ndarray, np.ndarray], np.ndarray]


class DelayedHold:
    """Piecewise-constant commands, applied ``delay_s`` after they were issued."""

    def __init__(self, delay_s: float, u0: np.ndarray) -> None:
        if not np.isfinite(delay_s) or delay_s < 0:
            raise ValueError(f"transport delay must be finite and >= 0, got {delay_s}")
        self.delay_s = float(delay_s)
        # (time from which the value applies, value); the first entry applies from -inf
        self._segments: deque[tuple[float, np.ndarray]] = deque([(-np.inf, np.asarray(u0, float))])

    def command(self, t_issue: float, u: np.ndarray) -> None:
        self._segments.append((t_issue + self.delay_s, np.asarray(u, dtype=float)))

    def value(self, t: float) -> np.ndarray:
        """Input applied at time t (a segment starts applying at its start time)."""
        current = self._segments[0][1]
        for start, u in self._segments:
            if start <= t + 1e-12:
                current = u
            else:
                break
        return current

    def mean(self, t0: float, t1: float) -> np.ndarray:
        """Exact mean of the applied input over [t0, t1)."""
        total = np.zeros_like(self._segments[0][1])
        starts = [s for s, _ in self._segments] + [np.inf]
        for i, (start, u) in enumerate(self._segments):
            lo, hi = max(start, t0), min(starts[i + 1], t1)
            if hi > lo:
                total = total + u * (hi - lo)
        return total / (t1 - t0)

    def forget_before(self, t: float) -> None:
        """Drop segments that ended before t (keeps the history short)."""
        while len(self._segments) > 1 and self._segments[1][0] <= t:
            self._segments.popleft()


def rk4(f: Dynamics, t: float, x: np.ndarray, h: float,
        u_of_t: Callable[[float], np.ndarray]) -> np.ndarray:
    """One classical Runge-Kutta step with the input evaluated at each stage time."""
    k1 = f(t, x, u_of_t(t))
    k2 = f(t + h / 2, x + h / 2 * k1, u_of_t(t + h / 2))
    k3 = f(t + h / 2, x + h / 2 * k2, u_of_t(t + h / 2))
    k4 = f(t + h, x + h * k3, u_of_t(t + h))
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


class SampledPlant:
    """An ODE plant x' = f(t, x, u) driven at a fixed sample rate with an input delay."""

    def __init__(self, f: Dynamics, x0: np.ndarray, m: int, dt: float = 0.01,
                 substeps: int = 10, delay_s: float = 0.0) -> None:
        if dt <= 0 or substeps < 1:
            raise ValueError(f"need dt > 0 and substeps >= 1, got dt={dt}, substeps={substeps}")
        self.f = f
        self.dt = float(dt)
        self.substeps = int(substeps)
        self.x = np.array(x0, dtype=float)
        self.t = 0.0
        self.m = m
        self.hold = DelayedHold(delay_s, np.zeros(m))
        self.applied_mean = np.zeros(m)

    def step(self, u: np.ndarray) -> np.ndarray:
        """Issue ``u`` now, integrate one sample, return the state at the next sample."""
        u = np.asarray(u, dtype=float).reshape(self.m)
        self.hold.command(self.t, u)
        h = self.dt / self.substeps
        t0 = self.t
        for i in range(self.substeps):
            self.x = rk4(self.f, t0 + i * h, self.x, h, self.hold.value)
        self.t = t0 + self.dt
        self.applied_mean = self.hold.mean(t0, self.t)
        self.hold.forget_before(t0)
        if not np.all(np.isfinite(self.x)):
            raise FloatingPointError(f"plant state diverged to {self.x} at t={self.t:.2f} s")
        return self.x.copy()
