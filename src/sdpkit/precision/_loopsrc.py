"""The one simulation loop of :mod:`sdpkit.precision` (linear systems and user models).

This file is a template: :mod:`sdpkit.precision._loop` imports a copy of it from the
private model cache folder, named by a hash of this file, the rounding kernels and the
ops, with ``CACHE = True``, so numba's on-disk cache is right whenever any of them
changes. The derivative is the global ``_deriv(P, x, u, t, ops, out)``: here the linear
one (``P = (A, B)``); for a user model ``f(x, u, t, ops)`` the loop is rebound to an
adapter (not cached: numba cannot cache a user's function).

The method program is ``prog = (kind, pa, pc, ca, cc, vT, gT, T, tol)`` (see
``_simulate._program``): kind 0 explicit multistep, 1 PECE, 2 implicit (fixed-point
iteration to ``tol``), 3 Runge-Kutta (``aT, w, sc``; for kinds 0..2 RK4's, used by the
``start`` 0 start-up). The history travels in ``Xh`` (``Xh[q] = x(k - q)``, the virtual
past before k = 0) and ``F`` (``F[q] = f(k - 1 - q)``), so a run can stop after any step
and go on where it stopped (``k0`` is the global index of the first step).
"""

import math

import numpy as np
from numba import njit

CACHE = False  # the generated copy (sdpkit.precision._loop) is cached on disk


@njit(cache=CACHE, error_model="numpy")
def _lin_deriv(P, x, u, t, ops, out):
    """``out = A x + B u`` row by row, left to right, ``B u`` last; every operation via ops."""
    A, B = P
    n = A.shape[0]
    m = B.shape[1]
    for i in range(n):
        acc = ops.mul(A[i, 0], x[0])
        for j in range(1, n):
            acc = ops.add(acc, ops.mul(A[i, j], x[j]))
        for j in range(m):
            acc = ops.add(acc, ops.mul(B[i, j], u[j]))
        out[i] = acc


_deriv = _lin_deriv


@njit(cache=CACHE, error_model="numpy")
def store_all(ops, a, out):
    """``out[i] = ops.store(a[i])`` (the storage rounding of the model path)."""
    for i in range(a.size):
        out[i] = ops.store(a[i])


@njit(cache=CACHE, inline="always", error_model="numpy")
def _comb(ops, al, Xh, i):
    """``sum_q al[q] x(k - q)`` for state i, in order (unit coefficients not multiplied)."""
    acc = 0.0
    first = True
    for q in range(al.size):
        if al[q] != 0.0:
            v = Xh[q, i]
            term = v if al[q] == 1.0 else ops.mul(al[q], v)
            acc = term if first else ops.add(acc, term)
            first = False
    return acc


@njit(cache=CACHE, inline="always", error_model="numpy")
def _dsum(ops, c, F, i, lag):
    """``sum_q c[q] F[q - lag]`` for state i, in order (``c`` premultiplied by T)."""
    d = ops.mul(c[lag], F[0, i])
    for q in range(lag + 1, c.size):
        d = ops.add(d, ops.mul(c[q], F[q - lag, i]))
    return d


@njit(cache=CACHE, inline="always", error_model="numpy")
def _stage(V, Vc, code, k):
    """The input (or time) of a stage: code -1 at k, -2 at k + 1, else the stage offset's."""
    if code == -1:
        return V[k]
    if code == -2:
        return V[k + 1]
    return Vc[code, k]


@njit(cache=CACHE, nogil=True, error_model="numpy")
def sim(P, ops, U, Uc, tk, tc, prog, aT, w, sc, n_start, start, k0, n_steps, Xh, F, X):
    """``n_steps`` steps from the history ``(Xh, F)`` at global step ``k0``; ``X[j]`` gets
    ``x(k0 + j)``. Returns -1, or the local step where an implicit step did not converge
    (``Xh`` and ``F`` then hold the history of that step)."""
    kind, pa, pc, ca, cc, vT, gT, T, tol = prog
    n = Xh.shape[1]
    R = F.shape[0]
    H = Xh.shape[0]
    s = w.size
    K = np.zeros((s, n))
    f = np.empty(n)
    xs = np.empty(n)
    xp = np.empty(n)
    xn = np.empty(n)
    for i in range(n):
        X[0, i] = Xh[0, i]
    for k in range(n_steps):
        kg = k0 + k
        x = Xh[0]
        _deriv(P, x, U[k], tk[k], ops, f)
        if kg == 0:
            for q in range(R):
                for i in range(n):
                    F[q, i] = f[i] if start != 3 else 0.0
            for q in range(1, H):
                for i in range(n):
                    Xh[q, i] = x[i]
                    if start == 1:
                        Xh[q, i] = ops.add(x[i], ops.mul(vT[q - 1], f[i]))
        else:
            for q in range(R - 1, 0, -1):
                for i in range(n):
                    F[q, i] = F[q - 1, i]
        for i in range(n):
            F[0, i] = f[i]
        if kind == 3 or (kg < n_start and start == 0):
            for i in range(n):
                K[0, i] = f[i]
            for st in range(1, s):
                for i in range(n):
                    acc = 0.0
                    first = True
                    for j in range(st):
                        if aT[st, j] != 0.0:
                            term = ops.mul(aT[st, j], K[j, i])
                            acc = term if first else ops.add(acc, term)
                            first = False
                    xs[i] = ops.add(x[i], acc) if not first else x[i]
                _deriv(P, xs, _stage(U, Uc, sc[st], k), _stage(tk, tc, sc[st], k), ops, K[st])
            for i in range(n):
                acc = 0.0
                first = True
                for st in range(s):
                    if w[st] != 0.0:
                        kv = K[st, i]
                        term = kv if w[st] == 1.0 else (ops.add(kv, kv) if w[st] == 2.0 else ops.mul(w[st], kv))
                        acc = term if first else ops.add(acc, term)
                        first = False
                xn[i] = ops.add(x[i], ops.mul(gT, acc))
        elif kg < n_start:  # Euler start-up
            for i in range(n):
                xn[i] = ops.add(x[i], ops.mul(T, f[i]))
        elif kind == 0:
            for i in range(n):
                xn[i] = ops.add(_comb(ops, pa, Xh, i), _dsum(ops, pc, F, i, 0))
        elif kind == 1:
            for i in range(n):
                xp[i] = ops.add(_comb(ops, pa, Xh, i), _dsum(ops, pc, F, i, 0))
            _deriv(P, xp, U[k + 1], tk[k + 1], ops, xs)
            for i in range(n):
                d = ops.mul(cc[0], xs[i])
                for q in range(1, cc.size):
                    d = ops.add(d, ops.mul(cc[q], F[q - 1, i]))
                xn[i] = ops.add(_comb(ops, ca, Xh, i), d)
        else:
            for i in range(n):
                d = _dsum(ops, cc, F, i, 1) if cc.size > 1 else 0.0
                xp[i] = ops.add(_comb(ops, ca, Xh, i), d)  # the constant part
                xs[i] = x[i]
            done = False
            for _it in range(200):
                _deriv(P, xs, U[k + 1], tk[k + 1], ops, f)
                big = 0.0
                scale = 0.0
                for i in range(n):
                    v = ops.add(xp[i], ops.mul(cc[0], f[i]))
                    big = max(big, abs(v - xs[i]))
                    scale = max(scale, abs(v))
                    xs[i] = v
                if big <= tol * scale:
                    done = True
                    break
            if not done:
                return k
            for i in range(n):
                xn[i] = xs[i]
        for q in range(H - 1, 0, -1):
            for i in range(n):
                Xh[q, i] = Xh[q - 1, i]
        for i in range(n):
            Xh[0, i] = xn[i]
            X[k + 1, i] = xn[i]
    return -1


@njit(cache=CACHE, nogil=True, error_model="numpy")
def run_errors(X, REF, o, R, e):
    """The word-length study's error measure of one run (any arithmetic: compiled once):
    ``e[i]`` the mean over k >= 1 of ``|X[k, i] - REF[o + k, i]|`` (summed in numpy's order
    for a mean over axis 0), divided by ``R[i]`` (> 0), and +inf where that is not finite."""
    N = X.shape[0] - 1
    n = X.shape[1]
    for i in range(n):
        if n == 1:  # numpy reduces a single column as a contiguous array: pairwise
            d = np.empty(N)
            for k in range(N):
                d[k] = abs(X[k + 1, 0] - REF[o + k + 1, 0])
            s = _pairwise(d, 0, N)
        else:  # several columns: row by row
            s = abs(X[1, i] - REF[o + 1, i])
            for k in range(2, N + 1):
                s += abs(X[k, i] - REF[o + k, i])
        v = (s / N) / R[i]
        e[i] = v if math.isfinite(v) else math.inf


@njit(cache=CACHE, inline="always", error_model="numpy")
def _block(a, lo, n):
    """numpy's pairwise sum of ``a[lo:lo + n]`` for ``n <= 128``: eight accumulators."""
    if n < 8:
        res = 0.0
        for i in range(n):
            res += a[lo + i]
        return res
    r = np.empty(8)
    for q in range(8):
        r[q] = a[lo + q]
    i = 8
    while i < n - (n % 8):
        for q in range(8):
            r[q] += a[lo + i + q]
        i += 8
    res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]))
    while i < n:
        res += a[lo + i]
        i += 1
    return res


@njit(cache=CACHE, error_model="numpy")
def _pairwise(a, lo, n):
    """``sum(a[lo:lo + n])`` in numpy's pairwise order: blocks of at most 128 (:func:`_block`),
    a longer range split at ``n2 = n // 2`` rounded down to a multiple of 8 and summed
    ``left + right``. The recursion is unrolled on an explicit stack (numba's disk cache
    and recursive functions do not mix)."""
    los = np.empty(64, dtype=np.int64)
    ns = np.empty(64, dtype=np.int64)
    phase = np.zeros(64, dtype=np.int64)
    left = np.empty(64)
    sp = 0
    los[0] = lo
    ns[0] = n
    ret = 0.0
    while sp >= 0:
        m = ns[sp]
        if m <= 128:
            ret = _block(a, los[sp], m)
            sp -= 1
            continue
        n2 = m // 2
        n2 -= n2 % 8
        if phase[sp] == 0:
            phase[sp] = 1
            los[sp + 1] = los[sp]
            ns[sp + 1] = n2
        elif phase[sp] == 1:
            left[sp] = ret
            phase[sp] = 2
            los[sp + 1] = los[sp] + n2
            ns[sp + 1] = m - n2
        else:
            ret = left[sp] + ret
            phase[sp] = 0
            sp -= 1
            continue
        sp += 1
        phase[sp] = 0
    return ret
