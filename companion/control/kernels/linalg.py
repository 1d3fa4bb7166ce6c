"""The compiled building blocks the kernels share, each the loop form of a reference function
(named in its docstring) with the same order of operations. Matrices are flat row-major
vectors (``A[i, j]`` is ``A[i * cols + j]``: a 2-D view costs more than the arithmetic here);
results are written into given arrays: nothing here allocates."""

from __future__ import annotations

import math

from numba import njit


@njit(cache=True)
def matvec(A, rows, cols, x, out):
    """out = A @ x."""
    for i in range(rows):
        acc = 0.0
        for j in range(cols):
            acc += A[i * cols + j] * x[j]
        out[i] = acc


@njit(cache=True)
def tmatvec(W, rows, cols, v, out):
    """out = W.T @ v (the laws' W_hat^T phi)."""
    for j in range(cols):
        acc = 0.0
        for i in range(rows):
            acc += W[i * cols + j] * v[i]
        out[j] = acc


@njit(cache=True)
def nominal(K_x, K_r, m, n, q, x, r, out):
    """u_n = -K_x x + K_r r (``Design.nominal``, Eq 2.4)."""
    for i in range(m):
        a = 0.0
        for j in range(n):
            a += K_x[i * n + j] * x[j]
        b = 0.0
        for j in range(q):
            b += K_r[i * q + j] * r[j]
        out[i] = -a + b


@njit(cache=True)
def advance_reference(Ad, Bd, n, q, x_r, r, tmp):
    """x_r <- Ad x_r + Bd r (``ReferenceModel.advance``, Eq 2.2 discretized)."""
    for i in range(n):
        a = 0.0
        for j in range(n):
            a += Ad[i * n + j] * x_r[j]
        b = 0.0
        for j in range(q):
            b += Bd[i * q + j] * r[j]
        tmp[i] = a + b
    for i in range(n):
        x_r[i] = tmp[i]


@njit(cache=True)
def foh_update(value, last, v, a, b0, b1):
    """``FirstOrderLowPass.update``, first-order hold: y+ = a y + b0 v_k + b1 v_{k+1}."""
    for i in range(value.size):
        value[i] = a * value[i] + b0 * last[i] + b1 * v[i]
        last[i] = v[i]


@njit(cache=True)
def zoh_update(value, v, a):
    """``FirstOrderLowPass.update``, zero-order hold: y+ = a y + (1 - a) v."""
    for i in range(value.size):
        value[i] = a * value[i] + (1.0 - a) * v[i]


@njit(cache=True)
def rbf(y, centers, dim, inv_two_mu2, out):
    """``RBFBasis``: exp(-||y - c_i||^2 / (2 mu_i^2)) for the (already scaled) inputs y."""
    for c in range(inv_two_mu2.size):
        d2 = 0.0
        for k in range(dim):
            d = centers[c * dim + k] - y[k]
            d2 += d * d
        out[c] = math.exp(-d2 * inv_two_mu2[c])


@njit(cache=True)
def bounded_matrix(W, W_new, rows, cols, max_step):
    """W <- ``step_bound.bounded_step(W, W_new, max_step)``, each column's change bounded in
    norm (max_step <= 0: no bound)."""
    worst = 0.0
    for j in range(cols):
        acc = 0.0
        for i in range(rows):
            d = W_new[i * cols + j] - W[i * cols + j]
            acc += d * d
        worst = max(worst, math.sqrt(acc))
    if max_step <= 0.0 or worst <= max_step:
        for i in range(rows * cols):
            W[i] = W_new[i]
        return
    for j in range(cols):
        acc = 0.0
        for i in range(rows):
            d = W_new[i * cols + j] - W[i * cols + j]
            acc += d * d
        scale = min(1.0, max_step / max(math.sqrt(acc), 1e-300))
        for i in range(rows):
            k = i * cols + j
            W[k] = W[k] + (W_new[k] - W[k]) * scale


@njit(cache=True)
def bounded_vector(w, w_new, max_step):
    """w <- ``bounded_step`` of a vector estimate (each entry bounded by itself)."""
    worst = 0.0
    for i in range(w.size):
        worst = max(worst, abs(w_new[i] - w[i]))
    for i in range(w.size):
        step = w_new[i] - w[i]
        if max_step <= 0.0 or worst <= max_step:
            w[i] = w_new[i]
        else:
            w[i] = w[i] + step * min(1.0, max_step / max(abs(step), 1e-300))


@njit(cache=True)
def projected_column(theta, y, rows, cols, j, dt, v, eps, out):
    """Column j of out = ``projection.projected_step`` of column j: theta + dt Proj(theta, y)
    (Eq 2.21, 2.22), put back on the boundary of Omega_1 (radius v + eps) if outside."""
    scale = 2.0 * eps * v + eps * eps
    tt = 0.0
    gy = 0.0
    gg = 0.0
    for i in range(rows):
        tt += theta[i * cols + j] * theta[i * cols + j]
    f = (tt - v * v) / scale
    for i in range(rows):
        g = 2.0 * theta[i * cols + j] / scale
        gy += g * y[i * cols + j]
        gg += g * g
    shrink = f > 0.0 and gy > 0.0
    factor = gy * f / gg if shrink else 0.0
    norm2 = 0.0
    for i in range(rows):
        k = i * cols + j
        p = y[k] - (2.0 * theta[k] / scale) * factor if shrink else y[k]
        out[k] = theta[k] + dt * p
        norm2 += out[k] * out[k]
    norm = math.sqrt(norm2)
    outer = v + eps
    if norm > outer:
        for i in range(rows):
            out[i * cols + j] *= outer / norm


@njit(cache=True)
def rank_one_solve(g_v, v, c, Y, rows, cols, out):
    """``learning_rate.rank_one_solve`` with g_v = G v given: for every column j,
    out_j = Y_j - g_v c_j (v^T Y_j) / (1 + c_j v^T G v)."""
    vgv = 0.0
    for i in range(rows):
        vgv += v[i] * g_v[i]
    for j in range(cols):
        vy = 0.0
        for i in range(rows):
            vy += v[i] * Y[i * cols + j]
        coef = c[j] * vy / (1.0 + c[j] * vgv)
        for i in range(rows):
            out[i * cols + j] = Y[i * cols + j] - g_v[i] * coef


@njit(cache=True)
def cholesky_solve(A, n, B, cols):
    """Solve A X = B in place for SPD A (n x n; the ``dposv`` of ``information_step``): A's
    lower triangle becomes its Cholesky factor, B (n x cols) becomes X. False unless A is
    positive definite."""
    for j in range(n):
        d = A[j * n + j]
        for k in range(j):
            d -= A[j * n + k] * A[j * n + k]
        if not d > 0.0:
            return False
        d = math.sqrt(d)
        A[j * n + j] = d
        for i in range(j + 1, n):
            acc = A[i * n + j]
            for k in range(j):
                acc -= A[i * n + k] * A[j * n + k]
            A[i * n + j] = acc / d
    for c in range(cols):
        for i in range(n):
            acc = B[i * cols + c]
            for k in range(i):
                acc -= A[i * n + k] * B[k * cols + c]
            B[i * cols + c] = acc / A[i * n + i]
        for i in range(n - 1, -1, -1):
            acc = B[i * cols + c]
            for k in range(i + 1, n):
                acc -= A[k * n + i] * B[k * cols + c]
            B[i * cols + c] = acc / A[i * n + i]
    return True
