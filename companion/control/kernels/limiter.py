"""The surface limiter compiled: ``limit_step`` is ``companion.actuators.SurfaceLimiter.apply``
(saturation, then the rate limit against the last command) on the surfaces in a fixed order,
and the lateral loop's anti-windup flag (aileron or rudder changed by more than 1e-12)."""

from __future__ import annotations

import numpy as np
from numba import njit

LATERAL_CHANGE = 1e-12


@njit(cache=True)
def limit_step(v0, v1, v2, v3, count, dt, limits, state):
    """Limit the first ``count`` of (v0..v3) in place of ``state[:4]`` (``state[4]``: 1 once
    a command was limited before, so the rate limit applies); ``limits`` rows are (minimum,
    maximum, rate_per_s). Returns 1 if surface 0 or 1 was changed (anti-windup), 2 if a
    limited command is not finite, else 0."""
    values = (v0, v1, v2, v3)
    lateral = 0
    finite = True
    for i in range(count):
        value = values[i]
        v = min(max(value, limits[3 * i]), limits[3 * i + 1])
        rate = limits[3 * i + 2]
        if state[4] != 0.0 and rate > 0.0:
            step = rate * dt
            v = min(max(v, state[i] - step), state[i] + step)
        if i < 2 and abs(v - value) > LATERAL_CHANGE:
            lateral = 1
        finite = finite and np.isfinite(v)
        state[i] = v
    state[4] = 1.0
    return lateral if finite else 2


class CompiledLimiter:
    """``SurfaceLimiter`` over ``surfaces`` (name -> SurfaceLimit), in that order; the last
    limited commands in ``state[:len(surfaces)]``."""

    def __init__(self, surfaces: dict, dt: float) -> None:
        self.names = tuple(surfaces)
        self.limits = np.array([[s.minimum, s.maximum, s.rate_per_s]
                                for s in surfaces.values()], dtype=float).ravel()
        self.limits = np.concatenate([self.limits, np.zeros(12 - self.limits.size)])
        self.count = len(self.names)
        self.dt = float(dt)
        self.state = np.zeros(5)
        limit_step(0.0, 0.0, 0.0, 0.0, self.count, self.dt, self.limits, self.state.copy())

    def apply_values(self, v0: float, v1: float, v2: float = 0.0, v3: float = 0.0) -> int:
        """Limit the commands (in ``names`` order) into ``state``; the kernel's status."""
        return limit_step(v0, v1, v2, v3, self.count, self.dt, self.limits, self.state)

    def apply(self, command: dict[str, float], dt: float) -> tuple[dict[str, float], bool]:
        """``SurfaceLimiter.apply`` (the surfaces of ``names``, dt the limiter's)."""
        before = [command[name] for name in self.names]
        self.apply_values(*before)
        out = dict(zip(self.names, self.state[:self.count].tolist(), strict=True))
        return out, any(abs(out[n] - v) > LATERAL_CHANGE
                        for n, v in zip(self.names, before, strict=True))
