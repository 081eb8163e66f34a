"""Minimum-cost assignment of rows to distinct columns (what
``scipy.optimize.linear_sum_assignment`` solves), in numpy only.

The pole-mapping diagnostic pairs each continuous pole with one model pole on every
model a sweep builds; a multistep method's parasitic poles make the problem rectangular
(7 x 14 for the autopilot under AB-2), too large to enumerate, and importing
scipy.optimize for it costs 0.15-0.4 s of a run. The Hungarian method with potentials
(shortest augmenting paths, one row at a time, O(n^2 m)) is exact; its inner loop runs
over the columns in numpy.
"""

from __future__ import annotations

import numpy as np

__all__ = ["min_cost_assignment"]


def _rows_le_cols(a: np.ndarray) -> np.ndarray:
    """Column of each row (n <= m), minimizing the total cost."""
    n, m = a.shape
    u = np.zeros(n + 1)
    v = np.zeros(m + 1)
    p = np.zeros(m + 1, dtype=np.intp)  # p[j]: the row (1-based) holding column j; 0 free
    way = np.zeros(m + 1, dtype=np.intp)
    c = np.zeros((n + 1, m + 1))
    c[1:, 1:] = a
    for i in range(1, n + 1):
        p[0] = i
        j0 = 0
        minv = np.full(m + 1, np.inf)
        used = np.zeros(m + 1, dtype=bool)
        while True:
            used[j0] = True
            i0 = p[j0]
            free = ~used
            cur = c[i0] - u[i0] - v
            better = free & (cur < minv)
            minv[better] = cur[better]
            way[better] = j0
            cand = np.where(free, minv, np.inf)
            j1 = int(np.argmin(cand))
            delta = cand[j1]
            u[p[used]] += delta
            v[used] -= delta
            minv[free] -= delta
            j0 = j1
            if p[j0] == 0:
                break
        while j0:
            j1 = way[j0]
            p[j0] = p[j1]
            j0 = j1
    col = np.empty(n, dtype=np.intp)
    for j in range(1, m + 1):
        if p[j]:
            col[p[j] - 1] = j - 1
    return col


def min_cost_assignment(cost) -> tuple[np.ndarray, np.ndarray]:
    """``(rows, cols)`` pairing ``min(n, m)`` rows of the ``n x m`` matrix ``cost`` with
    distinct columns at the least total cost, rows ascending (as
    ``scipy.optimize.linear_sum_assignment``; among equal-cost pairings either may be
    returned). Costs must be finite."""
    a = np.asarray(cost, dtype=float)
    if a.ndim != 2:
        raise ValueError(f"the cost must be a 2-D matrix, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError("the cost matrix must be finite")
    n, m = a.shape
    if n == 0 or m == 0:
        return np.zeros(0, dtype=np.intp), np.zeros(0, dtype=np.intp)
    if n <= m:
        return np.arange(n), _rows_le_cols(a)
    row_of_col = _rows_le_cols(a.T)  # each column's row
    order = np.argsort(row_of_col)
    return row_of_col[order], order.astype(np.intp)
