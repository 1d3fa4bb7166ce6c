"""The actuator part of the loop delay, identified in flight from the lateral model.

Telemetry reports the servo command (SERVO_OUTPUT_RAW), not the surface: the transport delay
after it (servo, linkage; on the fake vehicle ``SIM_ACT_DELAY`` and JSBSim's one integration
step between a surface and its force) shows only in how the aircraft responds.

Method. Samples live on the frame grid ``k = round(t * rate_hz)`` of vehicle time: the state
x_k = [beta, p, r, phi] at t_k and the report R_k = [aileron, rudder], the command held over
[t_{k-1}, t_k) (``companion.input_delay``'s convention). For each candidate tau on a grid
(0 .. ``MAX_DELAY_S``, ``GRID_S`` apart) the input the plant received over [t_k, t_{k+1}) is
R's interval mean delayed by tau, ``u_tau = (1 - f) R_{k+1-n} + f R_{k-n}`` with
tau = (n + f) dt (``InputDelayLine``'s rule), and the roll and yaw rate derivatives are fitted
by least squares to the structure of the design's model (rows p and r of A_p, B_p, 3.5.3):

    (x_{k+1} - x_k)_row / dt = a A_p[row] (x_k + x_{k+1}) / 2 + g_a u_a + g_r u_r + c,

with a free scale a of the state term (the dynamic pressure), free input gains g_a, g_r (an
aileron effectiveness fault does not bias tau) and a bias c per row. The cost J(tau) sums
over both rows the residual sum of squares over the derivative's variance (the unexplained
fraction). tau is the least J among candidates whose roll-row aileron gain is plausible,
``GAIN_RANGE`` times the design's B_p (a negative or tiny gain is a fit of the response to an
input that left the window, not of the surface), refined between the grid's points by the
vertex of the parabola through it and its neighbours (a delay off the grid, such as the fake
vehicle's whole 1/120 s steps, would otherwise read up to ``GRID_S`` / 2 off: 45 ms for the
41.7 ms of 30 ms of SIM_ACT_DELAY and JSBSim's step). Window: the last ``WINDOW_S`` (10 s)
of frames with every sample present, evaluated every ``EVERY_S``.

Cost per frame. The arithmetic is compiled (``companion.actuator_fit_kernel``: each
candidate's 4 x 4 normal equations from sums shared by all candidates). An evaluation runs
after the frame's override, in two slices. The frame before it fits the roll row on the
window the evaluation will take (its samples are all in by then: the window ends two frames
back); the evaluation's frame fits the yaw row and decides, on that slice's work unless a
sample of the window arrived in between (a late one: then it evaluates whole), so that every
estimate is the one a whole evaluation would give, at the same vehicle time.

A window counts (``Window.accepted``) when the aileron command varied (variance >=
``MIN_AILERON_VAR``: a standard deviation of 0.032, 13 PWM steps; a bank step does, a steady
turn does not), the model explains it (J / 2 <= ``MAX_UNEXPLAINED``) and the minimum is sharp:
the confidence ``1 - J(tau) / min J(tau +- 10 ms)`` >= ``MIN_CONFIDENCE``. The estimate is the
median of the last ``KEEP`` accepted windows (ready from the first), its confidence that of the
newest accepted window; windows that do not count leave it as it was. The aileron carries the
estimate: the rudder, held near trim for zero sideslip, rarely excites the yaw row.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .actuator_fit_kernel import input_sums, row_cost, warm, window_rows
from .input_delay import MAX_DELAY_S

GRID_S = 0.005
WINDOW_S = 10.0
EVERY_S = 0.5
MIN_AILERON_VAR = 1e-3
MAX_UNEXPLAINED = 0.08
MIN_CONFIDENCE = 0.05
CONFIDENCE_SPAN_S = 0.01
KEEP = 5
GAIN_RANGE = (0.25, 4.0)
ROWS = (1, 2)  # p and r in x_p = [beta, p, r, phi]


@dataclass(frozen=True)
class Window:
    """One evaluation: the best tau, its confidence, the unexplained fraction, the aileron
    variance, and whether it counts."""

    t_s: float
    tau_s: float
    confidence: float
    unexplained: float
    aileron_var: float
    accepted: bool


@dataclass(frozen=True, eq=False)
class _Rows:
    """A window's samples as the fit uses them: x_k and x_{k+1} per row, and the reports
    R_{k+1} .. R_{k+1-L} per row, shift and channel."""

    x: np.ndarray
    x_next: np.ndarray
    u: np.ndarray  # (rows, L, 2)


@dataclass(frozen=True, eq=False)
class _InputSums:
    """A window's sums over its rows of the input reports R_s (s = 0 .. L back), shared by
    both rows' fits (``actuator_fit_kernel.input_sums``)."""

    one: np.ndarray  # (L, 2)
    same: np.ndarray  # (L, 2, 2)
    next: np.ndarray  # (L, 2, 2), the last shift's unused
    trace: float


@dataclass(frozen=True, eq=False)
class _Slice:
    """An evaluation's first slice: its window's end, samples and input sums, the roll row's
    costs and the candidates' aileron gains."""

    end: int
    rows: _Rows
    sums: _InputSums
    costs: np.ndarray
    gain: np.ndarray


class ActuatorDelayEstimator:
    """Fed samples on the vehicle clock; ``estimate_s`` / ``confidence`` / ``ready``."""

    def __init__(self, A_p: np.ndarray, B_p: np.ndarray, rate_hz: float) -> None:
        self.A_p, self.B_p = np.ascontiguousarray(A_p, float), np.asarray(B_p, float)
        self.rate_hz = rate_hz
        self.taus = np.arange(0.0, MAX_DELAY_S + 1e-9, GRID_S)
        frames = self.taus * rate_hz
        self._n = np.floor(frames + 1e-9).astype(np.int64)
        self._f = np.where(frames - self._n > 1e-9, frames - self._n, 0.0)
        # candidate c's delayed input mixes the reports n_c and n_c + 1 back, weights 1 - f, f
        self._shifts = int(self._n.max()) + 2
        self._w0, self._w1 = 1.0 - self._f, self._f
        warm(self._shifts, self._n, self._w0, self._w1)
        self._lag = int(math.ceil(MAX_DELAY_S * rate_hz)) + 2
        self._window = int(round(WINDOW_S * rate_hz))
        self._capacity = self._window + self._lag + 2
        self._every = max(1, int(round(EVERY_S * rate_hz)))
        self.reset()

    def reset(self) -> None:
        """Forget every sample and estimate (a restarted vehicle clock)."""
        n = self._capacity
        self._x = np.zeros((n, 4))  # slot k % n holds grid index k (``*_at``: which k, -1 none)
        self._x_at = np.full(n, -1, dtype=np.int64)
        self._beta_at = np.full(n, -1, dtype=np.int64)
        self._u = np.zeros((n, 2))
        self._u_at = np.full(n, -1, dtype=np.int64)
        self._newest = -1
        self._next_eval = -1
        self._sliced: _Slice | None = None  # the first slice of the coming evaluation
        self._accepted: list[float] = []
        self.last: Window | None = None
        self.estimate_s: float | None = None
        self.confidence = 0.0

    @property
    def ready(self) -> bool:
        return self.estimate_s is not None

    def _slot(self, t_s: float) -> int:
        k = int(round(t_s * self.rate_hz))
        if self._newest >= 0 and k <= self._newest - self._capacity:
            self.reset()  # older than anything kept: the vehicle's clock went back (a restart)
        # a sample of the sliced window makes its evaluation whole; a later one, up to the
        # evaluation's newest, overwrites only slots older than the window reads (the ring
        # holds two frames more than the window reads)
        if self._sliced is not None and k <= self._sliced.end:
            self._sliced = None
        self._newest = max(self._newest, k)
        return k

    def add_state(self, t_s: float, p: float, r: float, phi: float) -> None:
        """Roll and yaw rate, bank (rad, rad/s) at vehicle time ``t_s`` (ATTITUDE)."""
        k = self._slot(t_s)
        if all(math.isfinite(v) for v in (p, r, phi)):
            i = k % self._capacity
            self._x[i, 1:] = (p, r, phi)
            self._x_at[i] = k

    def add_sideslip(self, t_s: float, beta: float) -> None:
        """Sideslip (rad) at vehicle time ``t_s`` (AOA_SSA)."""
        k = self._slot(t_s)
        if math.isfinite(beta):
            i = k % self._capacity
            self._x[i, 0] = beta
            self._beta_at[i] = k

    def add_input(self, t_s: float, aileron: float, rudder: float) -> None:
        """The servo command reported at vehicle time ``t_s``, held over the frame before it
        (normalized, trim included)."""
        k = self._slot(t_s)
        if math.isfinite(aileron) and math.isfinite(rudder):
            i = k % self._capacity
            self._u[i] = (aileron, rudder)
            self._u_at[i] = k

    def add(self, t_s: float, x_p: np.ndarray, u: np.ndarray) -> Window | None:
        """One whole frame: x_p = [beta, p, r, phi] and its input report [aileron, rudder];
        evaluates when due (``update``)."""
        self.add_sideslip(t_s, float(x_p[0]))
        self.add_state(t_s, float(x_p[1]), float(x_p[2]), float(x_p[3]))
        self.add_input(t_s, float(u[0]), float(u[1]))
        return self.update()

    def update(self) -> Window | None:
        """Evaluate the window if ``EVERY_S`` has passed since the last evaluation; the frame
        before, its first slice (module docstring)."""
        if self._newest < 0:
            return None
        if self._newest < self._next_eval:
            if self._newest == self._next_eval - 1:
                self._sliced = self._first_slice(self._newest - 1)
            return None
        self._next_eval = self._newest + self._every
        window = self.evaluate()
        if window is None:
            return None
        self.last = window
        if window.accepted:
            self._accepted = [*self._accepted[-(KEEP - 1):], window.tau_s]
            self.estimate_s = float(np.median(self._accepted))
            self.confidence = window.confidence
        return window

    def evaluate(self) -> Window | None:
        """The window ending two frames before the newest sample (late arrivals are in)."""
        end = self._newest - 2
        sliced, self._sliced = self._sliced, None
        if sliced is None or sliced.end != end:
            sliced = self._first_slice(end)
            if sliced is None:
                return None
        self._row_cost(sliced.rows, sliced.sums, ROWS[1], sliced.costs)
        return self._decide(sliced.costs, sliced.gain, sliced.rows.u[:, 0, 0],
                            float(end) / self.rate_hz)

    def _rows(self, end: int) -> _Rows | None:
        """The fit's samples of the window ending at grid index ``end``: a row needs x at k and
        k + 1 and every input report the grid can reach (None: under half the window)."""
        x, x_next, u = window_rows(self._x, self._x_at, self._beta_at, self._u, self._u_at,
                                   end, self._window, self._lag, self._shifts)
        if len(x) < self._window // 2:
            return None
        return _Rows(x, x_next, u)

    def _first_slice(self, end: int) -> _Slice | None:
        """The input sums of the window ending at ``end`` and its roll row's fit."""
        rows = self._rows(end)
        if rows is None:
            return None
        L = self._shifts
        one, same, nxt = np.empty((L, 2)), np.empty((L, 2, 2)), np.zeros((L, 2, 2))
        sums = _InputSums(one, same, nxt, input_sums(rows.u, one, same, nxt))
        costs = np.zeros(len(self.taus))
        theta = self._row_cost(rows, sums, ROWS[0], costs)
        gain = theta[:, 1] / self.B_p[ROWS[0], 0]  # aileron's, relative to the design's
        return _Slice(end, rows, sums, costs, gain)

    def _row_cost(self, rows: _Rows, sums: _InputSums, row: int,
                  costs: np.ndarray) -> np.ndarray:
        """Fit ``row`` of the model for every candidate: its unexplained fraction added to
        ``costs``; the candidates' parameters [a, g_a, g_r, c]."""
        theta = np.empty((len(self.taus), 4))
        row_cost(rows.x, rows.x_next, rows.u, self.A_p[row], row, float(self.rate_hz),
                 self._n, self._w0, self._w1, sums.one, sums.same, sums.next, sums.trace,
                 costs, theta)
        return theta

    def _decide(self, costs: np.ndarray, gain: np.ndarray, aileron: np.ndarray,
                t_s: float) -> Window:
        """The window's best plausible candidate, refined, and whether it counts."""
        plausible = (gain >= GAIN_RANGE[0]) & (gain <= GAIN_RANGE[1])
        if not plausible.any():
            return Window(t_s, 0.0, 0.0, 1.0, 0.0, False)
        best = int(np.argmin(np.where(plausible, costs, np.inf)))
        span = int(round(CONFIDENCE_SPAN_S / GRID_S))
        neighbours = [costs[j] for j in (best - span, best + span) if 0 <= j < len(costs)]
        confidence = max(0.0, 1.0 - costs[best] / min(neighbours)) if neighbours else 0.0
        unexplained = costs[best] / len(ROWS)
        aileron_var = float(np.var(aileron))
        accepted = bool(aileron_var >= MIN_AILERON_VAR and unexplained <= MAX_UNEXPLAINED
                        and confidence >= MIN_CONFIDENCE)
        return Window(t_s, self._vertex(costs, best), float(confidence), float(unexplained),
                      aileron_var, accepted)

    def _vertex(self, costs: np.ndarray, best: int) -> float:
        """The least cost between the grid's points: the vertex of the parabola through the
        best candidate and its two neighbours (within half a step of the best; the grid point
        itself at the grid's ends or where the three are not convex)."""
        tau = float(self.taus[best])
        if not 0 < best < len(costs) - 1:
            return tau
        left, mid, right = costs[best - 1], costs[best], costs[best + 1]
        curvature = left - 2.0 * mid + right
        if not (math.isfinite(curvature) and curvature > 0.0):
            return tau
        return tau + GRID_S * min(0.5, max(-0.5, 0.5 * (left - right) / curvature))
