"""Decimation for plotting: at most ``n`` points per line, keeping each bucket's minimum and
maximum (so spikes and saturation stay visible); metrics always use every sample."""

from __future__ import annotations

import numpy as np

PLOT_POINTS = 4000
"""Points per plotted line in the report (a 1-hour 50 Hz series is 180 k samples)."""
BROWSER_POINTS = 1000
"""Points per field kept for the message browser's on-demand plots."""


def decimate(t: np.ndarray, v: np.ndarray, n: int = PLOT_POINTS) -> tuple[np.ndarray, np.ndarray]:
    """(t, v) with at most ``n`` points: the min and max of ``n // 2`` equal-count buckets, in
    time order; shorter series unchanged."""
    t, v = np.asarray(t), np.asarray(v, float)
    if t.size <= n:
        return t, v
    buckets = max(n // 2, 1)
    edges = np.linspace(0, t.size, buckets + 1).astype(np.int64)
    starts = edges[:-1]
    finite = np.where(np.isfinite(v), v, np.nan)
    width = int(np.max(np.diff(edges)))
    idx = np.minimum(starts[:, None] + np.arange(width)[None, :], edges[1:, None] - 1)
    block = finite[idx]
    ok = ~np.all(np.isnan(block), axis=1)
    filled_lo = np.where(np.isnan(block), np.inf, block)
    filled_hi = np.where(np.isnan(block), -np.inf, block)
    lo_idx = idx[np.arange(buckets), np.argmin(filled_lo, axis=1)]
    hi_idx = idx[np.arange(buckets), np.argmax(filled_hi, axis=1)]
    pick = np.sort(np.unique(np.concatenate([lo_idx[ok], hi_idx[ok], starts[~ok]])))
    return t[pick], v[pick]
