"""Min/max decimation of a long line for drawing only (the data files keep every sample).

One rule for the static figures (:mod:`feeddrive_mj.paper.figures`) and the interactive pages
(:mod:`feeddrive_mj.viz.html.plots`): per bucket of consecutive samples, its smallest and its
largest sample, in time order. Every extreme of the line survives, so a drawn envelope or
peak is the data's. numpy only.
"""

from __future__ import annotations

import numpy as np


def min_max(t: np.ndarray, x: np.ndarray, buckets: int) -> tuple[np.ndarray, np.ndarray]:
    """At most ``2 * buckets`` samples of the line: per bucket its minimum and maximum.

    Lines of at most ``3 * buckets`` samples are returned as they are.
    """
    n = len(x)
    if n <= 3 * buckets:
        return t, x
    starts = np.linspace(0, n, buckets + 1).astype(int)[:-1]
    sizes = np.diff(np.append(starts, n))
    # per bucket, the first sample equal to its minimum (as np.argmin) and to its maximum
    i = _first_in_buckets(x == np.repeat(np.minimum.reduceat(x, starts), sizes), starts)
    j = _first_in_buckets(x == np.repeat(np.maximum.reduceat(x, starts), sizes), starts)
    idx = np.column_stack((np.minimum(i, j), np.maximum(i, j))).ravel()
    return t[idx], x[idx]


def _first_in_buckets(hit: np.ndarray, starts: np.ndarray) -> np.ndarray:
    """Index of the first True of ``hit`` at or after each bucket start (each bucket has one)."""
    pos = np.flatnonzero(hit)
    return pos[np.searchsorted(pos, starts)]
