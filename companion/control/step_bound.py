"""A per-step bound on the change of an adaptive law's estimates (issue: one sample, one bound).

Every adaptive law integrates its data: one implausible sample (a glitched or spoofed rate of
10 rad/s) enters the errors, the filters and the information integrals, and through them the
weights, in a single step. ``bounded_step`` caps that step: each column of the change
W+ - W (each entry of a vector estimate such as Lambda_hat's diagonal) is scaled down to a
Euclidean norm of at most ``max_step``, keeping its direction. The bounded point lies on the
segment between W and W+, so an estimate kept inside a convex projection set stays there.
When no column exceeds the bound W+ is returned unchanged (bit for bit).
"""

from __future__ import annotations

import numpy as np

from .validation import require_positive


def check_max_step(max_step: float | None) -> float | None:
    """None (no bound) or a positive finite bound."""
    return None if max_step is None else require_positive("max_weight_step", max_step)


def bounded_step(W: np.ndarray, W_new: np.ndarray, max_step: float | None) -> np.ndarray:
    """``W_new`` with each column's change from ``W`` at most ``max_step`` in norm."""
    if max_step is None:
        return W_new
    step = W_new - W
    norms = np.abs(step) if step.ndim == 1 else np.sqrt(np.einsum("ij,ij->j", step, step))
    if norms.max(initial=0.0) <= max_step:
        return W_new
    return W + step * np.minimum(1.0, max_step / np.maximum(norms, 1e-300))
