"""Low-pass filters of the laws: the filter bank of Eq 2.12 and the cascade of Eq 5.17.

Both are first-order filters ``y' = omega (v - y)`` discretized exactly for the way their input
varies between samples:

- ``hold="zoh"``: the input is piecewise constant over a sample (the plant input, which a
  sample-and-hold drives). Exact: ``y+ = a y + (1 - a) v`` with ``a = exp(-omega dt)``.
- ``hold="foh"``: the input is a continuous signal sampled at the ends of the interval (a state,
  a basis function of the state). Exact for a linear ramp between the samples:
  ``y+ = a y + b0 v_k + b1 v_{k+1}``.

Filtering every signal with the exact discretization of the same continuous filter keeps the
identity of Eq 2.13, ``B^+ (x_f' - A x_f) - u_f = Delta_f``, consistent to O(dt^2) instead of
O(dt), which matters because an inconsistency is integrated into M (Eq 3.2) and never forgotten.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from .validation import require_finite, require_positive

Hold = Literal["zoh", "foh"]


class FirstOrderLowPass:
    """``y' = omega (v - y)`` on a vector or matrix signal, exact for ZOH or FOH inputs."""

    def __init__(self, omega: float | np.ndarray, dt: float, hold: Hold = "foh") -> None:
        self.omega = np.asarray(omega, dtype=float)
        if np.any(self.omega <= 0) or not np.all(np.isfinite(self.omega)):
            raise ValueError(f"filter cut-off frequency must be positive and finite, got {omega}")
        self.dt = require_positive("dt", dt)
        if hold not in ("zoh", "foh"):
            raise ValueError(f"hold must be 'zoh' or 'foh', got {hold!r}")
        self.hold: Hold = hold
        w = self.omega * self.dt
        self._a = np.exp(-w)
        # FOH coefficients: y+ = a y + b0 v_k + b1 v_{k+1}
        self._b1 = 1.0 - (1.0 - self._a) / w
        self._b0 = (1.0 - self._a) / w - self._a
        self.value: np.ndarray = np.zeros(0)
        self._last_input: np.ndarray = np.zeros(0)

    def take_coefficients(self, other: FirstOrderLowPass) -> None:
        """Filter with ``other``'s cut-off (a retune), keeping this filter's state."""
        self.omega, self._a, self._b0, self._b1 = other.omega, other._a, other._b0, other._b1

    def reset(self, value: np.ndarray, input_value: np.ndarray | None = None) -> None:
        """Set the filter state (Eq 2.12: ``y(t0) = v(t0)`` unless told otherwise)."""
        self.value = np.array(value, dtype=float)
        self._last_input = np.array(value if input_value is None else input_value, dtype=float)

    def update(self, v: np.ndarray) -> np.ndarray:
        """Advance one sample. For FOH, ``v`` is the input at the end of the interval; for
        ZOH, the (mean) input held over the interval. Returns the new state."""
        v = np.asarray(v, dtype=float)
        if self.hold == "zoh":
            self.value = self._a * self.value + (1.0 - self._a) * v
        else:
            self.value = self._a * self.value + self._b0 * self._last_input + self._b1 * v
        self._last_input = v
        return self.value

    @property
    def rate(self) -> np.ndarray:
        """The continuous-time derivative ``omega (v - y)`` at the latest sample."""
        return self.omega * (self._last_input - self.value)


class FilterBank:
    """The low-pass filters of Eq 2.12 on x, u, r, phi (and psi, chapter 5), one cut-off.

    ``u`` is filtered with ZOH (it is the input actually applied to the plant, held between
    samples: the caller passes it, after saturation and delay); the others with FOH.
    """

    def __init__(self, omega_f: float, dt: float, with_psi: bool = False) -> None:
        require_positive("omega_f", omega_f)
        self.omega_f = float(omega_f)
        self.x = FirstOrderLowPass(omega_f, dt, "foh")
        self.u = FirstOrderLowPass(omega_f, dt, "zoh")
        self.r = FirstOrderLowPass(omega_f, dt, "foh")
        self.phi = FirstOrderLowPass(omega_f, dt, "foh")
        self.psi = FirstOrderLowPass(omega_f, dt, "foh") if with_psi else None

    def take_coefficients(self, other: FilterBank) -> None:
        """Filter with ``other``'s cut-off (a retune), keeping every filter's state."""
        self.omega_f = other.omega_f
        for mine, theirs in ((self.x, other.x), (self.u, other.u), (self.r, other.r),
                             (self.phi, other.phi), (self.psi, other.psi)):
            if mine is not None:
                mine.take_coefficients(theirs)

    def reset(self, x, u, r, phi, psi=None) -> None:
        """Eq 2.12's initial conditions: every filter starts at its input's initial value, so
        that x_f, u_f and phi_f are mutually consistent at t0 (INDEX.md)."""
        self.x.reset(x)
        self.u.reset(u)
        self.r.reset(r)
        self.phi.reset(phi)
        if self.psi is not None:
            if psi is None:
                raise ValueError("this filter bank filters psi: give its initial value")
            self.psi.reset(psi)

    def update(self, x, u_applied, r, phi, psi=None) -> None:
        """Advance every filter one sample with the newest samples (``u_applied``: the input
        the plant actually received over the last interval)."""
        require_finite("x", x)
        require_finite("u_applied", u_applied)
        self.x.update(x)
        self.u.update(u_applied)
        self.r.update(r)
        self.phi.update(phi)
        if self.psi is not None:
            self.psi.update(psi)


class CascadedLowPass:
    """The multi-level filter of Eq 5.17: stage 1 filters the signal, stage i filters the
    *derivative* of stage i-1, all with the diagonal gain Gamma_f.

    Initial states (Eq 5.17): stage 1 equals the signal, the other stages are zero.
    ``values[i]`` and ``rates[i]`` are Delta_uf,i+1 and its time derivative.
    """

    def __init__(self, levels: int, gamma_f: float | np.ndarray, dt: float) -> None:
        if levels < 1:
            raise ValueError(f"cascade needs at least one level, got {levels}")
        self.stages = [FirstOrderLowPass(gamma_f, dt, "foh") for _ in range(levels)]

    def reset(self, signal: np.ndarray) -> None:
        signal = np.asarray(signal, dtype=float)
        self.stages[0].reset(signal)
        for stage in self.stages[1:]:
            stage.reset(np.zeros_like(signal))

    def update(self, signal: np.ndarray) -> None:
        require_finite("cascade input", signal)
        v = np.asarray(signal, dtype=float)
        for stage in self.stages:
            stage.update(v)
            v = stage.rate

    @property
    def values(self) -> list[np.ndarray]:
        return [s.value for s in self.stages]

    @property
    def rates(self) -> list[np.ndarray]:
        return [s.rate for s in self.stages]
