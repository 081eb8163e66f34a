"""Compiled loops for batched simulation: many lanes (inputs or models) in one call.

Each lane runs the same arithmetic, in the same order, as the one-lane loop
:func:`sdpkit.kernels.ss_filter_final`: ``y = C x + D u`` then ``x+ = A x + sum_s B_s u``,
each sum accumulated left to right from 0.0, no fused multiply-add. Terms whose matrix
entry is exactly zero are skipped: with a finite state they add a signed zero to a sum that
started at +0.0, which never changes it (round to nearest: x + (+-0) = x for x != 0, and
+0 + (+-0) = +0; such a sum is never -0), so a batch equals its lanes simulated one by one
to the last bit, and models with structure (block-triangular sections, multistep history
shifts: a quarter to two thirds of the entries zero) cost only their nonzeros.

Layout: one combined matrix (:func:`plan`) whose rows are the outputs then the next
states, over the columns ``z = [x; u]`` (the input stages of Runge-Kutta models, held
over the frame, are columns of the same input). The lanes are the innermost, contiguous
axis, taken in chunks whose ``z`` fits the first-level cache; a row's terms are taken four
at a time in one pass over the chunk's lanes (``d = d + v0 z0 + v1 z1 + v2 z2 + v3 z3``,
evaluated left to right), so the compiler vectorizes across lanes and each pass reads and
writes the row's sums once per four terms, without reordering any lane's sums.

Two consecutive rows with the same columns (the state space of a cascade of sections is
block triangular in pairs of rows) are taken in one pass, reading each ``z`` once.

Arrays: ``U`` (N, m, b), ``X0`` (n, b); ``Y`` (N, p, b) and ``X`` (N, n, b) (or (0, n, b))
are filled in place. ``val`` is (nnz, 1) for a shared model, (nnz, b) for a batch of
models. Returns ``(bad (b,), xout (n, b))``: ``bad[l]`` is the first sample whose state
left ``[-LIMIT, LIMIT]`` (or -1); from there on that lane's outputs (and states) are NaN
and ``xout`` holds the state that diverged, as in the one-lane loop.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from .kernels import LIMIT

__all__ = ["chunk_for", "plan", "ss_lanes"]


def plan(models, n: int, m: int):
    """``(ptr, idx, val, grp)``: the rows ``[C D; A B_1 .. B_q]`` of ``models`` (one structure) in
    compressed form over ``z = [x; u]``; an entry is kept where it is nonzero in any model.
    Within a row the kept entries are in the one-lane loop's order of summation (state
    columns, then stage by stage the inputs); ``val`` is (nnz, len(models)). ``grp`` (G, 2):
    ``(first row, rows)``, two consecutive rows with the same columns taken in one pass
    (a pass then reads each ``z`` value once for both)."""
    rows = []
    for md in models:
        Bs = [md.B] if not md.stages else [Bc for _, Bc in md.stages]
        pad = np.zeros((md.C.shape[0], (len(Bs) - 1) * m))
        rows.append(np.vstack([np.hstack([md.C, md.D, pad]), np.hstack([md.A, *Bs])]))
    M = np.stack(rows, axis=-1).astype(float)  # (p + n, n + q m, lanes)
    nz = np.any(M != 0.0, axis=2)
    r, c = np.nonzero(nz)
    ptr = np.zeros(M.shape[0] + 1, dtype=np.int64)
    np.add.at(ptr, r + 1, 1)
    ptr = np.cumsum(ptr)
    # a column past the states is (stage, input): every stage reads the held input
    col = np.where(c < n, c, n + (c - n) % max(m, 1))
    val = np.ascontiguousarray(M[r, c, :].reshape(len(r), M.shape[2]))
    col = col.astype(np.int64)
    grp = []
    i, R = 0, M.shape[0]
    while i < R:
        two = i + 1 < R and np.array_equal(col[ptr[i]:ptr[i + 1]], col[ptr[i + 1]:ptr[i + 2]])
        grp.append((i, 2 if two else 1))
        i += 2 if two else 1
    return ptr, col, val, np.array(grp, dtype=np.int64).reshape(-1, 2)


def chunk_for(n: int, m: int, p: int, b: int) -> int:
    """Lanes per chunk: the chunk's ``z`` and next values in about 256 kB (the second-level
    cache), 64..1024 lanes (a longer pass over the lanes costs less loop overhead per lane)."""
    w = int(max(64, min(1024, (32768 // max(2 * n + m + p, 1)) // 16 * 16)))
    return min(w, b)


@njit(cache=True, fastmath=False)
def _row(d, r, z, idx, val, e0, e1, lw, c0, per_lane):  # pragma: no cover - compiled
    """d[r, l] = sum over the row's entries e0..e1 of val * z[idx, l], left to right."""
    for l in range(lw):
        d[r, l] = 0.0
    e = e0
    if per_lane:
        while e + 4 <= e1:
            j0, j1, j2, j3 = idx[e], idx[e + 1], idx[e + 2], idx[e + 3]
            for l in range(lw):
                d[r, l] = (d[r, l] + val[e, c0 + l] * z[j0, l] + val[e + 1, c0 + l] * z[j1, l]
                           + val[e + 2, c0 + l] * z[j2, l] + val[e + 3, c0 + l] * z[j3, l])
            e += 4
        while e < e1:
            j0 = idx[e]
            for l in range(lw):
                d[r, l] = d[r, l] + val[e, c0 + l] * z[j0, l]
            e += 1
        return
    while e + 4 <= e1:
        j0, j1, j2, j3 = idx[e], idx[e + 1], idx[e + 2], idx[e + 3]
        v0, v1, v2, v3 = val[e, 0], val[e + 1, 0], val[e + 2, 0], val[e + 3, 0]
        for l in range(lw):
            d[r, l] = d[r, l] + v0 * z[j0, l] + v1 * z[j1, l] + v2 * z[j2, l] + v3 * z[j3, l]
        e += 4
    if e + 2 <= e1:
        j0, j1 = idx[e], idx[e + 1]
        v0, v1 = val[e, 0], val[e + 1, 0]
        for l in range(lw):
            d[r, l] = d[r, l] + v0 * z[j0, l] + v1 * z[j1, l]
        e += 2
    if e < e1:
        j0 = idx[e]
        v0 = val[e, 0]
        for l in range(lw):
            d[r, l] = d[r, l] + v0 * z[j0, l]


@njit(cache=True, fastmath=False)
def _pair(d, r, z, idx, val, e0, e1, f0, lw):  # pragma: no cover - compiled
    """Rows r and r + 1, which have the same columns (entries at e0..e1 and f0..): each z
    value read once for both sums; each sum left to right as in :func:`_row`."""
    for l in range(lw):
        d[r, l] = 0.0
        d[r + 1, l] = 0.0
    e, f = e0, f0
    while e + 4 <= e1:
        j0, j1, j2, j3 = idx[e], idx[e + 1], idx[e + 2], idx[e + 3]
        a0, a1, a2, a3 = val[e, 0], val[e + 1, 0], val[e + 2, 0], val[e + 3, 0]
        b0, b1, b2, b3 = val[f, 0], val[f + 1, 0], val[f + 2, 0], val[f + 3, 0]
        for l in range(lw):
            s0, s1, s2, s3 = z[j0, l], z[j1, l], z[j2, l], z[j3, l]
            d[r, l] = d[r, l] + a0 * s0 + a1 * s1 + a2 * s2 + a3 * s3
            d[r + 1, l] = d[r + 1, l] + b0 * s0 + b1 * s1 + b2 * s2 + b3 * s3
        e += 4
        f += 4
    while e < e1:
        j0 = idx[e]
        a0, b0 = val[e, 0], val[f, 0]
        for l in range(lw):
            s0 = z[j0, l]
            d[r, l] = d[r, l] + a0 * s0
            d[r + 1, l] = d[r + 1, l] + b0 * s0
        e += 1
        f += 1


@njit(cache=True, fastmath=False)
def ss_lanes(ptr, idx, val, grp, U, X0, Y, X, keep, chunk):  # pragma: no cover - compiled
    """The batched state-space loop (see the module docstring)."""
    N, m, b = U.shape
    n = X0.shape[0]
    p = Y.shape[1]
    per_lane = val.shape[1] > 1
    bad = np.full(b, -1, dtype=np.int64)
    xout = np.empty((n, b))
    z = np.empty((n + m, chunk))
    zn = np.empty((p + n, chunk))
    for c0 in range(0, b, chunk):
        lw = min(chunk, b - c0)
        for i in range(n):
            for l in range(lw):
                z[i, l] = X0[i, c0 + l]
        for k in range(N):
            if keep:
                for i in range(n):
                    for l in range(lw):
                        X[k, i, c0 + l] = z[i, l]
            for j in range(m):
                for l in range(lw):
                    z[n + j, l] = U[k, j, c0 + l]
            for g in range(grp.shape[0]):
                r = grp[g, 0]
                if grp[g, 1] == 2 and not per_lane:
                    _pair(zn, r, z, idx, val, ptr[r], ptr[r + 1], ptr[r + 1], lw)
                else:
                    for q in range(r, r + grp[g, 1]):
                        _row(zn, q, z, idx, val, ptr[q], ptr[q + 1], lw, c0, per_lane)
            for i in range(p):
                for l in range(lw):
                    Y[k, i, c0 + l] = zn[i, l]
            ok = 0
            for i in range(n):
                for l in range(lw):
                    v = zn[p + i, l]
                    z[i, l] = v
                    ok += 1 if abs(v) <= LIMIT else 0
            if ok != n * lw:
                for l in range(lw):
                    gone = False
                    for i in range(n):
                        if not (abs(z[i, l]) <= LIMIT):
                            gone = True
                    if gone:
                        # recorded the first time only; the lane's state is then zeroed
                        # (its outputs are NaN from there on) so that it stays finite
                        if bad[c0 + l] < 0:
                            bad[c0 + l] = k + 1
                            for i in range(n):
                                xout[i, c0 + l] = z[i, l]
                        for i in range(n):
                            z[i, l] = 0.0
        for l in range(lw):
            if bad[c0 + l] < 0:
                for i in range(n):
                    xout[i, c0 + l] = z[i, l]
            else:
                for k in range(bad[c0 + l], N):
                    for i in range(p):
                        Y[k, i, c0 + l] = np.nan
                    if keep:
                        for i in range(n):
                            X[k, i, c0 + l] = np.nan
    return bad, xout
