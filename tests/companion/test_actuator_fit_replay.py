"""The actuator delay fit against its formulation on the design matrix, on a recorded flight.

``data/actuator_fit_flight.npz`` holds every call the loop made to an
``ActuatorDelayEstimator`` in a real lockstep flight (mission/scenarios/bench.toml flown by
ir_mrac over the in-memory pipe; ``data/record_actuator_fit.py`` makes it). The calls are
replayed into the estimator and into ``DesignMatrixFit``, the fit as it was first written
(Z = [A_p[row] x_mid, R_{k+1} .. R_{k+1-L}, 1], one Gram matrix of Z per row): every window
(tau, confidence, unexplained fraction, aileron variance, accepted or not) and the estimate
agree to ``TOL``. Measured on this recording (49 windows, 13 accepted): 5.7e-13 at most (a
confidence), tau 5.3e-14 s.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from companion.actuator_delay import ROWS, ActuatorDelayEstimator, _Rows, _Slice
from companion.cli import controller_path
from companion.controller_config import load_controller

TOL = 1e-10
CALLS = np.load(Path(__file__).with_name("data") / "actuator_fit_flight.npz")["calls"]
KINDS = ("add_state", "add_sideslip", "add_input", "update")
ARITY = {"add_state": 4, "add_sideslip": 2, "add_input": 3, "update": 0}


class DesignMatrixFit(ActuatorDelayEstimator):
    """The reference: each row's Gram matrix of the whole design matrix Z, every candidate's
    4 x 4 Gram matrix picked from it by its columns (``_I``) and weights (``_V``)."""

    def __init__(self, A_p: np.ndarray, B_p: np.ndarray, rate_hz: float) -> None:
        super().__init__(A_p, B_p, rate_hz)
        C = len(self.taus)
        self._I = np.zeros((C, 4, 2), dtype=np.int64)
        self._V = np.zeros((C, 4, 2))
        for c, (n, f) in enumerate(zip(self._n, self._f, strict=True)):
            self._V[c, 0, 0] = 1.0  # column 0: the state term
            for i in range(2):
                self._I[c, 1 + i] = (1 + 2 * n + i, 1 + 2 * (n + 1) + i)
                self._V[c, 1 + i] = (1.0 - f, f)
            self._I[c, 3, 0] = 2 * self._shifts + 1  # the bias
            self._V[c, 3, 0] = 1.0
        self._weights = self._V[:, :, None, :, None] * self._V[:, None, :, None, :]
        self._pairs = (self._I[:, :, None, :, None], self._I[:, None, :, None, :])
        self._eye = np.eye(4)

    def _first_slice(self, end: int) -> _Slice | None:
        rows = self._rows(end)
        if rows is None:
            return None
        n = len(rows.x)
        Z = np.empty((n, 2 * self._shifts + 2))
        Z[:, 1:-1] = rows.u.reshape(n, -1)  # column 1 + 2 s + channel
        Z[:, -1] = 1.0
        costs = np.zeros(len(self.taus))
        theta = self._row_cost(rows, Z, ROWS[0], costs)
        return _Slice(end, rows, Z, costs, theta[:, 1] / self.B_p[ROWS[0], 0])

    def _row_cost(self, rows: _Rows, Z: np.ndarray, row: int, costs: np.ndarray) -> np.ndarray:
        mid = 0.5 * (rows.x + rows.x_next)
        Z[:, 0] = np.einsum("nj,j->n", mid, self.A_p[row])
        y = (rows.x_next[:, row] - rows.x[:, row]) * self.rate_hz
        S = np.einsum("ni,nj->ij", Z, Z)
        gram = np.einsum("cpqab,cpqab->cpq", self._weights, S[self._pairs])
        gram += 1e-12 * np.trace(S) * self._eye
        rhs = np.einsum("cpa,cpa->cp", self._V, np.einsum("ni,n->i", Z, y)[self._I])
        theta = np.linalg.solve(gram, rhs[:, :, None])[:, :, 0]
        rss = float(np.einsum("n,n->", y, y)) - np.sum(theta * rhs, axis=1)
        costs += np.maximum(rss, 0.0) / max(float(np.var(y)) * len(y), 1e-30)
        return theta


@pytest.fixture(scope="module")
def replayed():
    lat = load_controller(controller_path("c172p")).lateral
    fits = (ActuatorDelayEstimator(lat.A_p, lat.B_p, 50.0),
            DesignMatrixFit(lat.A_p, lat.B_p, 50.0))
    windows = []
    for row in CALLS.tolist():
        kind = KINDS[int(row[0])]
        out = [getattr(fit, kind)(*row[1:1 + ARITY[kind]]) for fit in fits]
        if kind == "update" and out[1] is not None:
            windows.append(out)
    return fits, windows


def test_every_window_is_the_design_matrix_fits(replayed):
    _, windows = replayed
    assert len(windows) >= 45 and sum(w.accepted for w, _ in windows) >= 10
    for new, ref in windows:
        assert new is not None and (new.t_s, new.accepted) == (ref.t_s, ref.accepted)
        for field in ("tau_s", "confidence", "unexplained", "aileron_var"):
            assert abs(getattr(new, field) - getattr(ref, field)) <= TOL, (field, new, ref)


def test_the_estimate_is_the_design_matrix_fits(replayed):
    (new, ref), _ = replayed
    assert new.ready and ref.ready
    assert abs(new.estimate_s - ref.estimate_s) <= TOL
    assert abs(new.confidence - ref.confidence) <= TOL
