"""The actuator delay fit's arithmetic compiled (``companion.actuator_delay``'s method).

``window_rows`` takes a window's complete rows from the sample ring buffers. Candidate c's
regressors on them are [A_p[row] x_mid, its aileron, its rudder, 1], its delayed input mixing
the reports n_c and n_c + 1 back with weights 1 - f_c and f_c. Its 4 x 4 Gram matrix needs
only sums over the rows of products of reports at most one shift apart (``input_sums``,
shared by every candidate and both rows of the model), of the state term with each report
and with itself (``row_cost``); each candidate's normal equations are solved by Gaussian
elimination with partial pivoting. The formulation on the whole design matrix
Z = [A_p[row] x_mid, R_{k+1} .. R_{k+1-L}, 1] is the readable reference
(tests/companion/test_actuator_fit_replay.py replays a recorded flight through both).
``@njit(cache=True)``, no fastmath; compiled or loaded and warmed when an estimator is built
(``warm``), and by ``python -m companion.warm`` into numba's on-disk cache.
"""

from __future__ import annotations

import numpy as np
from numba import njit

RIDGE = 1e-12  # of the trace of the row's Gram matrix of Z, added to every diagonal


@njit(cache=True)
def window_rows(x_buf, x_at, beta_at, u_buf, u_at, end, window, lag, shifts):
    """The rows k = end - window .. end - 1 of the ring buffers (slot m % capacity holds grid
    index m where its ``*_at`` says so) that have x at k and k + 1 and the reports
    R_{k+1-lag} .. R_{k+1}: x_k (rows, 4), x_{k+1} and the reports R_{k+1} .. R_{k+2-shifts}
    (rows, shifts, 2)."""
    capacity = x_buf.shape[0]
    start = end - window - lag  # the span read: start .. end
    span = end + 1 - start
    have_x = np.empty(span, dtype=np.bool_)
    run = np.empty(span, dtype=np.int64)  # reports present in a row up to here
    xs = np.empty((span, 4))
    us = np.empty((span, 2))
    count = 0
    for t in range(span):
        m = start + t
        i = m % capacity
        have_x[t] = x_at[i] == m and beta_at[i] == m
        count = count + 1 if u_at[i] == m else 0
        run[t] = count
        xs[t] = x_buf[i]
        us[t] = u_buf[i]
    keep = np.empty(window, dtype=np.int64)
    rows = 0
    for t in range(lag, lag + window):  # t: row k's place in the span
        if have_x[t] and have_x[t + 1] and run[t + 1] >= lag + 1:
            keep[rows] = t
            rows += 1
    x = np.empty((rows, 4))
    x_next = np.empty((rows, 4))
    u = np.empty((rows, shifts, 2))
    for r in range(rows):
        t = keep[r]
        x[r] = xs[t]
        x_next[r] = xs[t + 1]
        for s in range(shifts):
            u[r, s] = us[t + 1 - s]
    return x, x_next, u


@njit(cache=True)
def input_sums(u, one, same, nxt):
    """Of the reports u[k, s, i] (row, shift, channel): one[s, i] = sum_k u[k, s, i],
    same[s, i, j] = sum_k u[k, s, i] u[k, s, j], nxt[s, i, j] = sum_k u[k, s, i] u[k, s + 1, j];
    returns the sum of squares of every report plus the row count (the trace of Z^T Z but its
    state term's). Rows outermost: every sum is its own accumulator."""
    rows, shifts = u.shape[0], u.shape[1]
    one[:] = 0.0
    same[:] = 0.0
    nxt[:] = 0.0
    for k in range(rows):
        for s in range(shifts):
            for i in range(2):
                a = u[k, s, i]
                one[s, i] += a
                for j in range(2):
                    same[s, i, j] += a * u[k, s, j]
                    if s + 1 < shifts:
                        nxt[s, i, j] += a * u[k, s + 1, j]
    trace = float(rows)
    for s in range(shifts):
        trace += same[s, 0, 0] + same[s, 1, 1]
    return trace


@njit(cache=True)
def _solve4(G, b, out):
    """out = G^-1 b for a 4 x 4 G (G and b overwritten); 0 where G is singular."""
    for col in range(4):
        pivot = col
        for r in range(col + 1, 4):
            if abs(G[r, col]) > abs(G[pivot, col]):
                pivot = r
        if G[pivot, col] == 0.0:
            out[:] = 0.0
            return
        if pivot != col:
            for j in range(4):
                G[col, j], G[pivot, j] = G[pivot, j], G[col, j]
            b[col], b[pivot] = b[pivot], b[col]
        for r in range(col + 1, 4):
            m = G[r, col] / G[col, col]
            for j in range(col, 4):
                G[r, j] -= m * G[col, j]
            b[r] -= m * b[col]
    for r in range(3, -1, -1):
        acc = b[r]
        for j in range(r + 1, 4):
            acc -= G[r, j] * out[j]
        out[r] = acc / G[r, r]


@njit(cache=True)
def row_cost(x, x_next, u, a_row, row, rate_hz, cand_n, w0, w1, one, same, nxt, trace,
             costs, theta):
    """Fit model row ``row`` (a_row = A_p[row]) on the rows x_k, x_{k+1}, reports u for every
    candidate (delay n + f frames: cand_n, w0 = 1 - f, w1 = f): its unexplained fraction
    (residual sum of squares over the derivative's variance times the row count) added to
    ``costs``, its parameters [a, g_a, g_r, c] into ``theta``."""
    rows, shifts = x.shape[0], u.shape[1]
    y = np.empty(rows)
    zu = np.zeros((shifts, 2))
    yu = np.zeros((shifts, 2))
    zz = z1 = yz = y1 = yy = 0.0
    for k in range(rows):
        zk = 0.0
        for j in range(4):
            zk += 0.5 * (x[k, j] + x_next[k, j]) * a_row[j]
        yk = (x_next[k, row] - x[k, row]) * rate_hz
        y[k] = yk
        zz += zk * zk
        z1 += zk
        yz += zk * yk
        y1 += yk
        yy += yk * yk
        for s in range(shifts):
            for i in range(2):
                zu[s, i] += zk * u[k, s, i]
                yu[s, i] += yk * u[k, s, i]
    mean = y1 / rows
    var = 0.0
    for k in range(rows):
        var += (y[k] - mean) ** 2
    scale = max(var, 1e-30)  # the variance times the row count
    ridge = RIDGE * (zz + trace)
    G = np.empty((4, 4))
    rhs = np.empty(4)
    b = np.empty(4)
    sol = np.empty(4)
    for c in range(cand_n.shape[0]):
        n, p, q = cand_n[c], w0[c], w1[c]
        G[0, 0], G[0, 3], G[3, 3] = zz, z1, float(rows)
        rhs[0], rhs[3] = yz, y1
        for i in range(2):
            G[0, 1 + i] = p * zu[n, i] + q * zu[n + 1, i]
            G[1 + i, 3] = p * one[n, i] + q * one[n + 1, i]
            rhs[1 + i] = p * yu[n, i] + q * yu[n + 1, i]
            for j in range(2):
                G[1 + i, 1 + j] = (p * p * same[n, i, j] + p * q * (nxt[n, i, j] + nxt[n, j, i])
                                   + q * q * same[n + 1, i, j])
        for i in range(4):
            for j in range(i):
                G[i, j] = G[j, i]
            G[i, i] += ridge
            b[i] = rhs[i]
        _solve4(G, b, sol)
        rss = yy
        for i in range(4):
            theta[c, i] = sol[i]
            rss -= sol[i] * rhs[i]
        costs[c] += max(rss, 0.0) / scale


def warm(shifts: int, cand_n: np.ndarray, w0: np.ndarray, w1: np.ndarray) -> None:
    """Compile (or load from the cache) the kernels with a flight's argument types, on
    scratch arrays."""
    rows = 8
    at = np.full(4, -1, dtype=np.int64)
    window_rows(np.zeros((4, 4)), at, at, np.zeros((4, 2)), at, 2, 1, 1, shifts)
    u = np.zeros((rows, shifts, 2))
    one, same, nxt = np.empty((shifts, 2)), np.empty((shifts, 2, 2)), np.empty((shifts, 2, 2))
    trace = input_sums(u, one, same, nxt)
    x = np.zeros((rows, 4))
    row_cost(x, x, u, np.zeros(4), 1, 50.0, cand_n, w0, w1, one, same, nxt, trace,
             np.zeros(len(cand_n)), np.empty((len(cand_n), 4)))
