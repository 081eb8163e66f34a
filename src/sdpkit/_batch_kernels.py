"""Compiled loops for batched simulation: many lanes (inputs or models) in one call.

Each lane runs the same arithmetic, in the same order, as the one-lane loop
:func:`sdpkit.kernels.ss_filter_final`: ``y = C x + D u`` then ``x+ = A x + sum_s B_s u``,
each sum accumulated left to right from 0.0, no fused multiply-add. Terms whose matrix
entry is exactly zero are skipped: with a finite state they add a signed zero to a sum that
started at +0.0, which never changes it (round to nearest: x + (+-0) = x for x != 0, and
+0 + (+-0) = +0; such a sum is never -0), so a batch equals its lanes simulated one by one
to the last bit, and models with structure (block-triangular sections, multistep history
shifts: a quarter to two thirds of the entries zero) cost only their nonzeros.

The lanes are the innermost, contiguous axis, taken in chunks that keep the chunk's state
in the first-level cache; the compiler vectorizes across lanes without reordering any
lane's sums.

Arrays: ``U`` (N, m, b), ``X0`` (n, b); the matrices in compressed rows
(:func:`compress`): row pointers, column indices, values ((nnz,) for a shared model,
(nnz, b) for a batch of models). Returns ``(Y (N, p, b), X (N, n, b) or (0, n, b), bad
(b,), xout (n, b))``: ``bad[l]`` is the first sample whose state left ``[-LIMIT, LIMIT]``
(or -1); from there on that lane's outputs (and states) are NaN and ``xout`` holds the state
that diverged, as in the one-lane loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import LIMIT

__all__ = ["compress", "ss_batch"]


def compress(M: np.ndarray, width: int | None = None):
    """Compressed rows of ``M`` (rows x cols, or rows x cols x lanes): an entry is kept
    where it is nonzero (in any lane). The row-major order of the kept entries is the order
    of the one-lane loop's sums. ``width``: the columns are (stage, input) pairs of that
    many inputs, and the index kept is the input's. Values are (nnz, lanes), lanes = 1 for
    a shared matrix."""
    M = np.asarray(M, dtype=float)
    if M.ndim == 2:
        M = M[:, :, None]
    nz = np.any(M != 0.0, axis=2)
    rows, cols = np.nonzero(nz)
    ptr = np.zeros(M.shape[0] + 1, dtype=np.int64)
    np.add.at(ptr, rows + 1, 1)
    ptr = np.cumsum(ptr)
    idx = cols if width is None else cols % width
    vals = M[rows, cols, :].reshape(len(rows), M.shape[2])
    return ptr, idx.astype(np.int64), np.ascontiguousarray(vals)


def chunk_for(n: int) -> int:
    """Lanes per chunk: the chunk's state and next state in about 24 kB."""
    return int(max(16, min(512, (1536 // max(n, 1)) // 8 * 8)))


@njit(cache=True, fastmath=False)
def _row_x(acc, ptr, idx, val, r, x, lw, c0, per_lane):  # pragma: no cover - compiled
    """acc[l] += sum over row r's entries of val * x[j, l] (left to right)."""
    for e in range(ptr[r], ptr[r + 1]):
        j = idx[e]
        if per_lane:
            for l in range(lw):
                acc[l] += val[e, c0 + l] * x[j, l]
        else:
            v = val[e, 0]
            for l in range(lw):
                acc[l] += v * x[j, l]


@njit(cache=True, fastmath=False)
def _row_u(acc, ptr, idx, val, r, U, k, lw, c0, per_lane):  # pragma: no cover - compiled
    """acc[l] += sum over row r's entries of val * U[k, j, c0 + l] (left to right)."""
    for e in range(ptr[r], ptr[r + 1]):
        j = idx[e]
        if per_lane:
            for l in range(lw):
                acc[l] += val[e, c0 + l] * U[k, j, c0 + l]
        else:
            v = val[e, 0]
            for l in range(lw):
                acc[l] += v * U[k, j, c0 + l]


@njit(cache=True, fastmath=False)
def ss_batch(A, B, C, D, U, X0, keep, per_lane, chunk):  # pragma: no cover - compiled
    """The batched state-space loop (see the module docstring); ``A`` .. ``D`` are
    ``(ptr, idx, val)`` triples, ``per_lane`` says whether ``val`` has a lane axis."""
    Ap, Aj, Av = A
    Bp, Bj, Bv = B
    Cp, Cj, Cv = C
    Dp, Dj, Dv = D
    N, m, b = U.shape
    n = X0.shape[0]
    p = Cp.shape[0] - 1
    Y = np.empty((N, p, b))
    X = np.empty((N if keep else 0, n, b))
    bad = np.full(b, -1, dtype=np.int64)
    xout = np.empty((n, b))
    x = np.empty((n, chunk))
    xn = np.empty((n, chunk))
    acc = np.empty(chunk)
    for c0 in range(0, b, chunk):
        lw = min(chunk, b - c0)
        for i in range(n):
            for l in range(lw):
                x[i, l] = X0[i, c0 + l]
        for k in range(N):
            if keep:
                for i in range(n):
                    for l in range(lw):
                        X[k, i, c0 + l] = x[i, l]
            for i in range(p):
                for l in range(lw):
                    acc[l] = 0.0
                _row_x(acc, Cp, Cj, Cv, i, x, lw, c0, per_lane)
                _row_u(acc, Dp, Dj, Dv, i, U, k, lw, c0, per_lane)
                for l in range(lw):
                    Y[k, i, c0 + l] = acc[l]
            ok = 0
            for i in range(n):
                for l in range(lw):
                    acc[l] = 0.0
                _row_x(acc, Ap, Aj, Av, i, x, lw, c0, per_lane)
                _row_u(acc, Bp, Bj, Bv, i, U, k, lw, c0, per_lane)
                for l in range(lw):
                    xn[i, l] = acc[l]
                    ok += 1 if abs(acc[l]) <= LIMIT else 0
            if ok != n * lw:
                for l in range(lw):
                    gone = False
                    for i in range(n):
                        if not (abs(xn[i, l]) <= LIMIT):
                            gone = True
                    if gone:
                        # recorded the first time only; the lane's state is then zeroed
                        # (its outputs are NaN from there on) so that it stays finite
                        if bad[c0 + l] < 0:
                            bad[c0 + l] = k + 1
                            for i in range(n):
                                xout[i, c0 + l] = xn[i, l]
                        for i in range(n):
                            xn[i, l] = 0.0
            for i in range(n):
                for l in range(lw):
                    x[i, l] = xn[i, l]
        for l in range(lw):
            if bad[c0 + l] < 0:
                for i in range(n):
                    xout[i, c0 + l] = x[i, l]
            else:
                for k in range(bad[c0 + l], N):
                    for i in range(p):
                        Y[k, i, c0 + l] = np.nan
                    if keep:
                        for i in range(n):
                            X[k, i, c0 + l] = np.nan
    return Y, X, bad, xout
