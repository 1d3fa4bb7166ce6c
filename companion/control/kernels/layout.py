"""Named segments of one flat float64 buffer: the state (or the constants) of a kernel.

A kernel receives the buffer and the segment offsets (``Layout.offsets``) and takes its
segments by index (``seg``; a matrix is its flat row-major segment); Python reads the same
segments as views of their shapes (``Layout.views``), so that a law's internals cost no copy
and a step allocates nothing.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numba import njit


class Layout:
    """Segments ``(name, shape)`` in order; a shape is an int (vector) or (rows, cols)."""

    def __init__(self, segments: Sequence[tuple[str, int | tuple[int, int]]]) -> None:
        self.names = [name for name, _ in segments]
        self.shapes = {name: shape for name, shape in segments}
        sizes = [int(np.prod(shape)) for _, shape in segments]
        self.offsets = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.size = int(self.offsets[-1])

    def index(self, name: str) -> int:
        return self.names.index(name)

    def buffer(self) -> np.ndarray:
        return np.zeros(self.size)

    def views(self, buffer: np.ndarray) -> dict[str, np.ndarray]:
        """Every segment of ``buffer`` as a view of its shape."""
        out = {}
        for i, name in enumerate(self.names):
            view = buffer[self.offsets[i]:self.offsets[i + 1]]
            shape = self.shapes[name]
            out[name] = view.reshape(shape) if isinstance(shape, tuple) else view
        return out

    def pack(self, buffer: np.ndarray, values: dict[str, object]) -> None:
        """Write ``values`` (name -> array or number) into their segments of ``buffer``."""
        views = self.views(buffer)
        for name, value in values.items():
            views[name][...] = np.asarray(value, dtype=float).reshape(views[name].shape)


@njit(cache=True)
def seg(buf, off, i):
    """Segment ``i`` of ``buf`` (a vector view)."""
    return buf[off[i]:off[i + 1]]
