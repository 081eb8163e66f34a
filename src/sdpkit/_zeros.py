"""Zeros of a SISO state space, with infinite and near-infinite zeros deflated.

The zeros of ``(A, b, c, d)`` are the finite generalized eigenvalues of the Rosenbrock
pencil ``([[A, b], [c, d]], [[I, 0], [0, 0]])``. When ``d`` is zero the pencil has an
infinite eigenvalue, and when ``d`` is merely *rounding noise* (a discretized system whose
exact ``d`` or first Markov parameters vanish) the eigensolver returns it as a spurious
finite zero of large modulus. Thresholding the eigenvalues cannot tell such a zero from a
genuine large one, and fixing the gain at a point beyond it spoils the gain.

Here the infinite zeros are deflated one at a time by the SISO staircase reduction of
Emami-Naeini and Van Dooren (Automatica 18, 1982): with ``d = 0``, an orthogonal ``Q``
with ``Q^T b = [0; beta]`` splits the state into ``[x1; x2]``; ``x2`` can be driven
freely, so the zeros of ``(A, b, c, 0)`` are those of the reduced system
``(A11, a12, c1, c2)`` of one order less. Each step gives a *candidate*: the ``n - j``
finite zeros of the reduced pencil after ``j`` deflations (the one infinite eigenvalue
left out). :mod:`sdpkit._derived` fixes each candidate's gain where the response is well
conditioned and keeps the candidate that reproduces the state space, with the most
infinite zeros deflated. Nothing here forms a polynomial.
"""

from __future__ import annotations

import numpy as np

from ._lazy import sla  # scipy.linalg, imported on first use (about 0.4 s)

__all__ = ["fit_gain", "pencil_zeros", "refine_zeros", "ss_eval", "staircase", "zpk_eval"]


def ss_eval(A, B, C, D, pts) -> tuple[np.ndarray, np.ndarray]:
    """``C (x I - A)^-1 B + D`` at the points ``pts`` (SISO), and a cancellation measure.

    Returns ``(h, s)``: the values and ``s = (|C| |X| + |D|) kappa`` (X the solved
    column, kappa an estimate of the condition number of ``x I - A``): ``eps s / |h|``
    bounds the relative rounding error of ``h`` at that point. Singular points give ``inf``.
    """
    pts = np.atleast_1d(np.asarray(pts, dtype=complex))
    n = A.shape[0]
    d = complex(D[0, 0])
    if n == 0:
        return np.full(len(pts), d), np.full(len(pts), abs(d))
    Ac = np.asarray(A, dtype=complex)
    b = np.asarray(B, dtype=complex).reshape(n)
    c = np.asarray(C, dtype=complex).reshape(n)
    h = np.empty(len(pts), dtype=complex)
    s = np.empty(len(pts))
    eye = np.eye(n)
    probe = np.cos(np.arange(n) * 2.39996323) + 0.5  # fixed, generic direction
    pn = float(np.linalg.norm(probe))
    anorm = float(np.linalg.norm(A, 1))
    step = max(1, 4_000_000 // max(n * n, 1))
    for i0 in range(0, len(pts), step):
        p = pts[i0:i0 + step]
        M = p[:, None, None] * eye - Ac
        rhs = np.empty((len(p), n, 2), dtype=complex)
        rhs[:, :, 0] = b
        rhs[:, :, 1] = probe
        try:
            X2 = np.linalg.solve(M, rhs)
        except np.linalg.LinAlgError:
            X2 = np.empty((len(p), n, 2), dtype=complex)
            for k, Mk in enumerate(M):
                try:
                    X2[k] = np.linalg.solve(Mk, rhs[k])
                except np.linalg.LinAlgError:
                    X2[k] = np.inf
        X = X2[:, :, 0]
        with np.errstate(invalid="ignore", over="ignore"):
            h[i0:i0 + step] = X @ c + d
            # |C||X| + |D| times an estimate of cond(x I - A): the size of the rounding
            inv = np.maximum(np.linalg.norm(X2[:, :, 1], axis=1) / pn,
                             np.linalg.norm(X, axis=1) / max(float(np.linalg.norm(b)), 1e-300))
            cond = np.maximum(1.0, (np.abs(p) + anorm) * inv)
            s[i0:i0 + step] = (np.abs(X) @ np.abs(c) + abs(d)) * cond
    bad = ~np.isfinite(h)
    h[bad] = np.inf
    s[bad] = np.inf
    return h, s


def zpk_eval(zeros, poles, gain, pts) -> np.ndarray:
    """``gain * prod(x - zeros) / prod(x - poles)`` at the points ``pts``."""
    pts = np.atleast_1d(np.asarray(pts, dtype=complex))
    num = np.ones_like(pts)
    for z in np.asarray(zeros, dtype=complex):
        num = num * (pts - z)
    den = np.ones_like(pts)
    for p in np.asarray(poles, dtype=complex):
        den = den * (pts - p)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        return gain * num / den


def staircase(A, B, C, D, max_steps: int | None = None):
    """The reduced systems ``(A_j, b_j, c_j, d_j)``, j = 0, 1, ..., of the SISO staircase.

    Step j + 1 treats ``d_j`` as zero and deflates one infinite zero. The sequence ends
    at order 0 or where ``b_j`` vanishes (no further input path).
    """
    A = np.array(A, dtype=float)
    b = np.array(B, dtype=float).reshape(-1)
    c = np.array(C, dtype=float).reshape(-1)
    d = float(D[0, 0])
    A, b, c = _balance(A, b, c, d)
    out = [(A, b, c, d)]
    steps = A.shape[0] if max_steps is None else min(max_steps, A.shape[0])
    for _ in range(steps):
        n = A.shape[0]
        nb = float(np.linalg.norm(b))
        if n == 0 or nb == 0.0 or nb <= 1e-300:
            break
        # Householder reflector H = I - 2 v v^T / (v^T v) with H b = -sign(b_n) ||b|| e_n
        v = b.copy()
        v[-1] += np.copysign(nb, b[-1]) if b[-1] != 0 else nb
        vv = float(v @ v)
        Ah = A - np.outer(v, (2.0 / vv) * (v @ A))
        Ah = Ah - np.outer((2.0 / vv) * (Ah @ v), v)
        ch = c - (2.0 / vv) * (c @ v) * v
        A, b, c, d = Ah[:-1, :-1], Ah[:-1, -1], ch[:-1], float(ch[-1])
        A, b, c = _balance(A, b, c, d)
        out.append((A, b, c, d))
    return out


def _balance(A, b, c, d):
    """Diagonal similarity that balances the system matrix ``[[A, b], [c, d]]``.

    A discretized cascade is graded (its last states are many integrations from the
    input, with entries like T^8 that are accurate relative to themselves); balancing
    first keeps the orthogonal steps from burying them in rounding of the large ones.
    """
    n = A.shape[0]
    if n == 0:
        return A, b, c
    S = np.zeros((n + 1, n + 1))
    S[:n, :n] = A
    S[:n, n] = b
    S[n, :n] = c
    S[n, n] = d
    _, (t, _) = sla.matrix_balance(S, permute=False, separate=True)
    t = t / t[n]
    ts = t[:n]
    return A * ts[None, :] / ts[:, None], b / ts, c * ts


def pencil_zeros(A, b, c, d, count: int) -> np.ndarray | None:
    """The ``count`` smallest-modulus generalized eigenvalues of the Rosenbrock pencil.

    The pencil of an order-n system has n + 1 eigenvalues, at least one infinite; the
    caller says how many it takes as finite (``n`` when ``d`` counts as nonzero).
    """
    n = A.shape[0]
    if count <= 0 or n == 0:
        return np.zeros(0, complex)
    # scale input and output to unit norm and balance A (a state similarity): neither
    # changes the zeros, both keep the eigensolver's backward error relative to each block
    _, (sc, _) = sla.matrix_balance(A, permute=False, separate=True)
    A = A * sc[None, :] / sc[:, None]
    b = b / sc
    c = c * sc
    nb, nc = float(np.linalg.norm(b)), float(np.linalg.norm(c))
    nb = nb if nb > 0 else 1.0
    nc = nc if nc > 0 else 1.0
    M = np.zeros((n + 1, n + 1))
    M[:n, :n] = A
    M[:n, n] = b / nb
    M[n, :n] = c / nc
    M[n, n] = d / (nb * nc)
    N = np.zeros_like(M)
    N[:n, :n] = np.eye(n)
    alpha, beta = sla.eigvals(M, N, homogeneous_eigvals=True)
    # sort by |beta| / |alpha| descending (finite and small first)
    with np.errstate(divide="ignore", invalid="ignore"):
        key = np.where(np.abs(alpha) > 0, np.abs(beta) / np.abs(alpha), np.inf)
    order = np.argsort(-key, kind="stable")[:count]
    a, bt = alpha[order], beta[order]
    if np.any(np.abs(bt) == 0):
        return None  # fewer finite eigenvalues than asked for
    return a / bt


def fit_gain(zeros, poles, h, pts, weight, floor: float = 1e-4) -> float:
    """The real gain k that best fits ``h ~ k * prod(x - z) / prod(x - p)`` at ``pts``.

    Least squares in the check's own measure: the residual at a point is relative to
    ``max(|h|, floor * peak |h|)`` and weighted by ``weight`` (e.g. 1 where the state space
    is well conditioned, 0 where it is not). A point where the response is far below its
    peak (next to a zero) then fixes the gain only as much as it matters there: the
    ratio ``h / g`` of two small numbers carries the rounding of the zeros near it, and
    an unweighted mean of such ratios put a 1e-2 error of one point into the gain.
    """
    g = zpk_eval(zeros, poles, 1.0, pts)
    ok = np.isfinite(g) & np.isfinite(h) & (np.abs(g) > 0) & (weight > 0)
    if not np.any(ok):
        return float("nan")
    hv, gv, w = h[ok], g[ok], weight[ok]
    den = np.maximum(np.abs(hv), floor * float(np.max(np.abs(hv))))
    den = np.where(den > 0, den, 1.0)
    a, b = gv / den, hv / den
    with np.errstate(over="ignore", invalid="ignore"):
        k = float(np.sum(w * (np.conj(a) * b).real) / np.sum(w * np.abs(a) ** 2))
    return k


def refine_zeros(A, B, C, D, zeros, iters: int = 3) -> np.ndarray:
    """Newton steps ``z <- z - H(z) / H'(z)`` on each zero, ``H' = -C (z I - A)^-2 B``.

    The steps use the state space itself, so a zero the eigensolver placed less
    accurately than the state space determines it is pulled onto the state space's
    zero. Conjugate pairs stay exact (the upper one is refined and mirrored); a step
    that does not shrink ``|H|`` is not taken.
    """
    z = np.array(zeros, dtype=complex)
    n = A.shape[0]
    if n == 0 or len(z) == 0:
        return z
    up = z.imag >= 0
    zu = z[up].copy()
    b = np.asarray(B, complex).reshape(n)
    c = np.asarray(C, complex).reshape(n)
    d = complex(D[0, 0])
    eye = np.eye(n)

    def hval(x):
        M = x[:, None, None] * eye - np.asarray(A, complex)
        try:
            X = np.linalg.solve(M, np.broadcast_to(b, (len(x), n))[..., None])
            Y = np.linalg.solve(M, X)
        except np.linalg.LinAlgError:
            return None, None
        return X[..., 0] @ c + d, -(Y[..., 0] @ c)

    h, dh = hval(zu)
    if h is None:
        return z
    for _ in range(iters):
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            step = np.where(np.abs(dh) > 0, h / dh, 0.0)
        small = np.isfinite(step) & (np.abs(step) <= 0.1 * np.maximum(np.abs(zu), 1e-3))
        cand = np.where(small, zu - step, zu)
        cand = np.where(np.abs(zu.imag) <= 1e-14 * np.maximum(1.0, np.abs(zu)), cand.real + 0j, cand)
        h2, dh2 = hval(cand)
        if h2 is None:
            break
        better = np.isfinite(h2) & (np.abs(h2) < np.abs(h))
        zu = np.where(better, cand, zu)
        h = np.where(better, h2, h)
        dh = np.where(better, dh2, dh)
        if not np.any(better):
            break
    out = z.copy()
    out[up] = zu
    lo = np.flatnonzero(~up)
    # mirror: each lower zero takes the conjugate of its nearest refined upper partner
    for i in lo:
        j = int(np.argmin(np.abs(zu - np.conj(z[i]))))
        out[i] = np.conj(zu[j])
    return out


def markov_zeros(A, B, C, D, r: int) -> np.ndarray | None:
    """The zeros for relative degree ``r``, as eigenvalues of the output-zeroing closed loop.

    With ``h_r = C A^(r-1) B`` (``D`` for r = 0) the feedback ``u = -C A^r x / h_r`` keeps
    the output at zero; ``A - B C A^r / h_r`` has ``r`` eigenvalues at 0 (left
    eigenvectors in the span of ``C, CA, ..., CA^(r-1)``) and the ``n - r`` zeros. The
    Markov parameter is formed by matrix-vector products, so a graded state space (a
    discretized cascade whose ``h_r`` is tiny next to ``|C| |B|`` but exact to its own
    precision) keeps it; the eigensolver's balancing then resolves the zeros.
    """
    n = A.shape[0]
    if r > n:
        return None
    if r == 0:
        d = float(D[0, 0])
        if d == 0.0:
            return None
        return np.linalg.eigvals(A - B @ C / d)
    v = np.asarray(B, float).reshape(n)
    for _ in range(r - 1):
        v = A @ v
    c = np.asarray(C, float).reshape(n)
    hr = float(c @ v)
    if hr == 0.0 or not np.isfinite(hr):
        return None
    w = c
    for _ in range(r):
        w = w @ A
    M = A - np.outer(np.asarray(B, float).reshape(n), w / hr)
    if not np.all(np.isfinite(M)):
        return None
    ev = np.linalg.eigvals(M)
    keep = np.argsort(np.abs(ev), kind="stable")[r:]
    return ev[keep]

