"""Design functions: Lyapunov P (Eq 2.3), LQR gains, the matching condition (Assumption 2.1),
left pseudo-inverses, a D with B^T D = 0 (5.1), the CCF transform (7.3.1), and the validated
``Design`` every law is configured by.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import scipy.linalg as sla

from .validation import require_finite, require_spd


def _matrix(name: str, M, rows: int | None = None, cols: int | None = None) -> np.ndarray:
    M = np.atleast_2d(require_finite(name, M))
    if M.ndim != 2:
        raise ValueError(f"{name} must be a matrix, got {M.ndim} dimensions")
    if rows is not None and M.shape[0] != rows:
        raise ValueError(f"{name} must have {rows} rows, got shape {M.shape}")
    if cols is not None and M.shape[1] != cols:
        raise ValueError(f"{name} must have {cols} columns, got shape {M.shape}")
    return M


def require_hurwitz(name: str, A: np.ndarray) -> np.ndarray:
    eig = np.linalg.eigvals(A)
    if np.max(eig.real) >= 0.0:
        raise ValueError(f"{name} is not Hurwitz: eigenvalue {eig[np.argmax(eig.real)]:.4g}")
    return A


def lyapunov_P(A_r: np.ndarray, Q: np.ndarray) -> np.ndarray:
    """The P = P^T > 0 solving A_r^T P + P A_r = -Q (Eq 2.3) for Hurwitz A_r, Q > 0."""
    A_r = _matrix("A_r", A_r)
    require_hurwitz("A_r", A_r)
    Q = require_spd("Q", Q)
    P = sla.solve_continuous_lyapunov(A_r.T, -Q)
    return 0.5 * (P + P.T)


def lqr(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray) -> np.ndarray:
    """The LQR gain K = R^-1 B^T X with X the stabilizing Riccati solution (u = -K x)."""
    A = _matrix("A", A)
    B = _matrix("B", B, rows=A.shape[0])
    Q = np.atleast_2d(np.asarray(Q, dtype=float))
    if Q.shape != A.shape or np.linalg.eigvalsh(0.5 * (Q + Q.T)).min() < -1e-12:
        raise ValueError(f"LQR Q must be {A.shape} positive semi-definite")
    R = require_spd("LQR R", R)
    X = sla.solve_continuous_are(A, B, Q, R)
    return np.linalg.solve(R, B.T @ X)


def left_pinv(B: np.ndarray) -> np.ndarray:
    """B^+ = (B^T B)^-1 B^T for a full column rank B (Eq 2.13)."""
    B = _matrix("B", B)
    if np.linalg.matrix_rank(B) < B.shape[1]:
        raise ValueError(f"B {B.shape} must have full column rank for a left pseudo-inverse")
    return np.linalg.solve(B.T @ B, B.T)


def null_complement(B: np.ndarray) -> np.ndarray:
    """An orthonormal D (n x (n-m)) with B^T D = 0: the unmatched directions of 5.1."""
    B = _matrix("B", B)
    return sla.null_space(B.T)


def check_matching(A, B, A_r, B_r, K_x, K_r, E_r=None, tol: float = 1e-8) -> None:
    """Raise ValueError unless A_r = A - B K_x and B_r = B K_r + E_r (Assumption 2.1).

    ``E_r`` is the matrix through which the command enters the *plant* directly, as with the
    integrator states of 3.5.4 (B_r = [0; I]); it is zero for the standard problem.
    """
    A, B, A_r, B_r = (np.atleast_2d(np.asarray(M, dtype=float)) for M in (A, B, A_r, B_r))
    K_x, K_r = np.atleast_2d(K_x), np.atleast_2d(K_r)
    E_r = np.zeros_like(B_r) if E_r is None else np.atleast_2d(E_r)
    scale = max(1.0, np.abs(A).max(), np.abs(A_r).max())
    err_a = np.abs(A - B @ K_x - A_r).max()
    if err_a > tol * scale:
        raise ValueError(f"matching condition violated: max|A - B K_x - A_r| = {err_a:.3g}")
    err_b = np.abs(B @ K_r + E_r - B_r).max()
    if err_b > tol * max(1.0, np.abs(B_r).max()):
        raise ValueError(f"matching condition violated: max|B K_r + E_r - B_r| = {err_b:.3g}")


def ccf_transform(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """T with x = T x_p putting (A, B) in controllable canonical form (7.3.1, Eq 7.28).

    For m inputs and n = k m states (equal controllability indices k, which covers single-input
    systems and the lateral case of 7.3), the rows C = [0 .. 0 I] [B AB .. A^{k-1} B]^-1 give
    T = [c_1; c_1 A; ..; c_1 A^{k-1}; c_2; ..]. Then T A T^-1 is a chain of integrators per
    input (each k-th row free) and T B has a 1 in the last row of each chain and zeros
    elsewhere, as B_0 in Eq 7.28.
    """
    A = _matrix("A", A)
    n = A.shape[0]
    B = _matrix("B", B, rows=n)
    m = B.shape[1]
    if n % m:
        raise ValueError(f"CCF transform needs equal controllability indices: n={n}, m={m}")
    k = n // m
    ctrb = np.hstack([np.linalg.matrix_power(A, i) @ B for i in range(k)])
    if np.linalg.matrix_rank(ctrb) < n:
        raise ValueError("(A, B) is not controllable with equal controllability indices")
    C = np.linalg.solve(ctrb.T, np.vstack([np.zeros(((k - 1) * m, m)), np.eye(m)])).T
    return np.vstack([C[j] @ np.linalg.matrix_power(A, i) for j in range(m) for i in range(k)])


@dataclass(frozen=True)
class Design:
    """Everything a model reference law needs, checked on construction.

    Plant ``x' = A x + B [u + Delta] + E_r r``; reference model ``x_r' = A_r x_r + B_r r``;
    nominal control ``u_n = -K_x x + K_r r`` (Eq 2.4); ``P`` solves Eq 2.3 with ``Q``.
    """

    A: np.ndarray
    B: np.ndarray
    K_x: np.ndarray
    K_r: np.ndarray
    Q: np.ndarray
    E_r: np.ndarray | None = None
    A_r: np.ndarray = field(init=False)
    B_r: np.ndarray = field(init=False)
    P: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        A = _matrix("A", self.A)
        n = A.shape[0]
        if A.shape != (n, n):
            raise ValueError(f"A must be square, got {A.shape}")
        B = _matrix("B", self.B, rows=n)
        m = B.shape[1]
        K_x = _matrix("K_x", self.K_x, rows=m, cols=n)
        K_r = _matrix("K_r", self.K_r, rows=m)
        q = K_r.shape[1]
        E_r = np.zeros((n, q)) if self.E_r is None else _matrix("E_r", self.E_r, n, q)
        A_r = A - B @ K_x
        require_hurwitz("A_r = A - B K_x", A_r)
        for name, value in (("A", A), ("B", B), ("K_x", K_x), ("K_r", K_r), ("E_r", E_r)):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "A_r", A_r)
        object.__setattr__(self, "B_r", B @ K_r + E_r)
        object.__setattr__(self, "P", lyapunov_P(A_r, self.Q))
        left_pinv(B)  # full column rank, or a clear error

    @classmethod
    def from_reference(cls, A, B, A_r, B_r, Q, E_r=None) -> Design:
        """Solve the matching condition for K_x, K_r given a reference model (least squares)
        and refuse a reference model the plant cannot match."""
        A, B = _matrix("A", A), _matrix("B", B)
        A_r = _matrix("A_r", A_r, *A.shape)
        B_r = _matrix("B_r", B_r, rows=A.shape[0])
        E_r_ = np.zeros_like(B_r) if E_r is None else _matrix("E_r", E_r, *B_r.shape)
        Bp = left_pinv(B)
        K_x = Bp @ (A - A_r)
        K_r = Bp @ (B_r - E_r_)
        check_matching(A, B, A_r, B_r, K_x, K_r, E_r_)
        return cls(A, B, K_x, K_r, Q, E_r)

    @property
    def n(self) -> int:
        return self.A.shape[0]

    @property
    def m(self) -> int:
        return self.B.shape[1]

    @property
    def q(self) -> int:
        return self.K_r.shape[1]

    @cached_property
    def B_pinv(self) -> np.ndarray:
        """B^+ (Eq 2.13), computed once."""
        return left_pinv(self.B)

    def nominal(self, x: np.ndarray, r: np.ndarray) -> np.ndarray:
        """u_n = -K_x x + K_r r (Eq 2.4)."""
        return -self.K_x @ x + self.K_r @ r
