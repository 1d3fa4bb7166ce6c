"""The campaign's plots: each metric against each varied axis, one line per law."""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path


def _number(text: str) -> float:
    try:
        return float(text)
    except (TypeError, ValueError):
        return math.nan


def plot_summary(rows: Sequence[dict[str, str]], axes: Sequence[str], metrics: Sequence[str],
                 out_dir: Path) -> list[Path]:
    """``<metric>_vs_<axis>.png``: each metric against each varied axis, one line per law (the
    mean over the other axes at each value, the cases as dots); ``<metric>_by_law.png`` when no
    axis varies."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = sorted({r["law"] for r in rows})
    varied = [a for a in axes if len({r[a] for r in rows}) > 1]
    paths: list[Path] = []
    for metric in metrics:
        for axis in varied or [None]:
            fig, ax = plt.subplots(figsize=(6, 4))
            for i, law in enumerate(laws):
                pts = sorted((_number(r[axis]) if axis else float(i), _number(r[metric]))
                             for r in rows if r["law"] == law)
                xs = [p[0] for p in pts]
                ys = [p[1] for p in pts]
                ax.plot(xs, ys, "o", alpha=0.35, color=f"C{i}")
                ux = sorted(set(xs))
                means = [float(sum(y for x, y in pts if x == u and math.isfinite(y))
                               / max(1, sum(1 for x, y in pts if x == u and math.isfinite(y))))
                         if any(x == u and math.isfinite(y) for x, y in pts) else math.nan
                         for u in ux]
                ax.plot(ux, means, "-", color=f"C{i}", label=law)
            ax.set_xlabel(axis or "law")
            if axis is None:
                ax.set_xticks(range(len(laws)), laws)
            ax.set_ylabel(metric)
            ax.grid(True, alpha=0.3)
            ax.legend()
            fig.tight_layout()
            path = out_dir / (f"{metric}_vs_{axis}.png" if axis else f"{metric}_by_law.png")
            fig.savefig(path, dpi=90)
            plt.close(fig)
            paths.append(path)
    return paths


