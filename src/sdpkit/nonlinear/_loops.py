"""The integration loops of the nonlinear simulator, over the shared tables, resumable.

The loops are *templates*: plain functions that call a global ``rhs(x, u, p, out)``.
:mod:`sdpkit.nonlinear._codegen` compiles them with numba next to each model's ``rhs``
(in a generated module, so numba's on-disk cache works), or runs them as plain Python.

Every loop advances a buffer ``X`` whose rows ``0..p`` already hold the states of the
absolute frames ``k0 - p .. k0`` (``p`` past states, the last one the current state) and
writes the frames after it; ``U`` is aligned with ``X`` (``U[r]`` is held over the frame
that starts at row ``r``) and the derivative history ``F`` (row ``j`` = ``x'(k - j)``)
is read and updated in place. A run from rest is the case ``p = 0, k0 = 0``; a
continuation passes the state a previous run left (:class:`sdpkit.nonlinear.NonlinearState`),
so simulating frames ``0..k`` and then ``k..n`` performs the same operations, in the
same order, as one run over ``0..n`` (identical bits). The start-up of methods with
history is part of the loop (a frame ``k < nhist`` is a start-up frame), so a split
inside the start-up continues it too.

Each loop checks every new state: a non-finite value or one outside ``[lo, hi]`` stops
the run (the report's overflow guard) and the loop returns the row of the last good
frame; ``X.shape[0] - 1`` means the run completed. ``cnt[0]`` counts the right-hand-side
evaluations.

Start-up codes (:data:`sdpkit.integration.STARTUPS`): 0 ``rk4`` (classical RK4 first
frames), 1 ``repeat`` (history ``f(x(0), u(0))``), 2 ``euler``, 3 ``zero`` (zero history).
"""

from __future__ import annotations

import math
from fractions import Fraction as Fr
from typing import Any

import numpy as np

from ..integration import Multistep, PredictorCorrector, RungeKutta

__all__ = ["KERNEL_TEMPLATES", "weights", "lmm_arrays", "plan", "history_rows"]


def _k_ok(x, lo, hi):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        v = x[i]
        if not (v >= lo[i] and v <= hi[i]):  # also false for NaN
            return False
        if v - v != 0.0:  # inf
            return False
    return True


def _k_rk4_step(x, u, P, T, k1, k2, k3, k4, xt, xn):  # pragma: no cover - compiled
    """Classical RK4 (the start-up step): bit for bit the tableau loop with rk4's table."""
    nx = x.shape[0]
    rhs(x, u, P, k1)  # noqa: F821
    for i in range(nx):
        xt[i] = x[i] + T * (0.5 * k1[i])
    rhs(xt, u, P, k2)  # noqa: F821
    for i in range(nx):
        xt[i] = x[i] + T * (0.5 * k2[i])
    rhs(xt, u, P, k3)  # noqa: F821
    for i in range(nx):
        xt[i] = x[i] + T * (1.0 * k3[i])
    rhs(xt, u, P, k4)  # noqa: F821
    for i in range(nx):
        xn[i] = x[i] + T * 1.0 / 6.0 * (1.0 * k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + 1.0 * k4[i])


def _k_rk(x0, U, P, T, a, w, gnum, gden, lo, hi, X):  # pragma: no cover - compiled
    """Explicit tableau ``a`` (s x s), weights ``b = (gnum / gden) * w``; input held.

    One-step methods keep no history: a continuation is a run from its last state.
    """
    n = X.shape[0] - 1
    nx = x0.shape[0]
    s = w.shape[0]
    K = np.empty((s, nx))
    xt = np.empty(nx)
    kk = np.empty(nx)
    gT = T * gnum / gden
    for i in range(nx):
        X[0, i] = x0[i]
    for k in range(n):
        for st in range(s):
            for i in range(nx):
                acc = 0.0
                for j in range(st):
                    if a[st, j] != 0.0:
                        acc += a[st, j] * K[j, i]
                xt[i] = X[k, i] + T * acc if st > 0 else X[k, i]
            rhs(xt, U[k], P, kk)  # noqa: F821
            for i in range(nx):
                K[st, i] = kk[i]
        _k_advance(X, k, w, K, gT)
        if not _k_ok(X[k + 1], lo, hi):
            return k
    return n


def _k_advance(X, r, w, M, g):  # pragma: no cover - compiled
    """``X[r + 1] = X[r] + g * sum_j w[j] M[j]`` (summed in order j = 0, 1, ...: the RK
    weights over the stages, the operator's lambdas over the history)."""
    for i in range(X.shape[1]):
        acc = 0.0
        for j in range(w.shape[0]):
            acc += w[j] * M[j, i]
        X[r + 1, i] = X[r, i] + g * acc


def _k_scratch(nx):  # pragma: no cover - compiled
    """The work rows of the multistep loops: x'(k), the four RK4 start-up stages and a
    trial state (``d, k1, k2, k3, k4, xt = _k_scratch(nx)``)."""
    W = np.empty((6, nx))
    return W[0], W[1], W[2], W[3], W[4], W[5]


def _k_start_frame(X, F, r, a, nhist, start, U, P, T, d, k1, k2, k3, k4, xt, cnt):  # pragma: no cover - compiled
    """One start-up frame (absolute frame ``a < nhist``, row ``r``): x'(a) goes to F row
    ``nhist - a`` and X[r + 1] is an RK4 (start 0) or Euler (start 2) step."""
    nx = X.shape[1]
    rhs(X[r], U[r], P, d)  # noqa: F821
    for i in range(nx):
        F[nhist - a, i] = d[i]
    if start == 0:
        _k_rk4_step(X[r], U[r], P, T, k1, k2, k3, k4, xt, X[r + 1])
        cnt[0] += 5
    else:
        for i in range(nx):
            X[r + 1, i] = X[r, i] + T * d[i]
        cnt[0] += 1


def _k_fill(X, F, r, start, U, P, d, cnt):  # pragma: no cover - compiled
    """Frame 0 of the repeat / zero start-ups: every history row f(x0, u0) (repeat) or 0."""
    rhs(X[r], U[r], P, d)  # noqa: F821
    cnt[0] += 1
    for j in range(F.shape[0]):
        for i in range(X.shape[1]):
            F[j, i] = d[i] if start == 1 else 0.0


def _k_frame(X, F, r, a, nhist, start, U, P, T, d, k1, k2, k3, k4, xt, cnt):  # pragma: no cover - compiled
    """The history part of frame ``a`` (row ``r``) of a method with history: a start-up
    frame (returns True, X[r + 1] written), or x'(a) pushed onto F (returns False)."""
    if a < nhist:
        _k_start_frame(X, F, r, a, nhist, start, U, P, T, d, k1, k2, k3, k4, xt, cnt)
        return True
    if a == 0 and (start == 1 or start == 3):
        _k_fill(X, F, r, start, U, P, d, cnt)
    rhs(X[r], U[r], P, d)  # noqa: F821
    cnt[0] += 1
    nx = X.shape[1]
    if a > nhist or start == 1 or start == 3:
        for j in range(F.shape[0] - 1, 0, -1):
            for i in range(nx):
                F[j, i] = F[j - 1, i]
    for i in range(nx):
        F[0, i] = d[i]
    return False


def _k_opc(X, F, p, k0, U, P, T, lam, start, lo, hi, cnt):  # pragma: no cover - compiled
    """Explicit Adams form ``x(k+1) = x(k) + T sum_j lam[j] f(k-j)`` from row ``p``: the
    multistep loop's operator mode (the ARSO inner loop)."""
    z, one = np.zeros(1), np.ones(2)
    return _k_lmm(X, F, p, k0, U, P, T, z, one, lam, one, z, one, z, one, 3, lam.shape[0] - 1, start, lo, hi, cnt)


def _k_operator(x0, U, P, T, lam, start, lo, hi, X):  # pragma: no cover - compiled
    """The operator loop from rest (the ARSO inner loop)."""
    for i in range(x0.shape[0]):
        X[0, i] = x0[i]
    F = np.zeros((lam.shape[0], x0.shape[0]))
    cnt = np.zeros(1, dtype=np.int64)
    return _k_opc(X, F, 0, 0, U, P, T, lam, start, lo, hi, cnt)


def _k_past(X, F, k, j, i, T):  # pragma: no cover - compiled
    """x_i(k - j); before t = 0 the start-up's past (x0 moved back along F's oldest row)."""
    if k - j >= 0:
        return X[k - j, i]
    return X[0, i] - (j - k) * T * F[F.shape[0] - 1, i]


def _k_formula(X, F, k, i, T, aw, asc, bw, fnew, use_new):  # pragma: no cover - compiled
    """``(acc, s)`` for state i: ``acc = asc[0] * (sum_q aw[q] x(k-q)) / asc[1]`` and
    ``s = [bw[0] fnew] + sum_{q>=1} bw[q] f(k+1-q)`` in order; the formula is
    ``acc + (T * g) * s`` with the integer weights aw, bw of the table (see lmm_arrays)."""
    acc = 0.0
    for q in range(aw.shape[0]):
        if aw[q] != 0.0:
            acc += aw[q] * _k_past(X, F, k, q, i, T)
    if not (asc[0] == 1.0 and asc[1] == 1.0):
        acc = acc * asc[0] / asc[1]
    s = 0.0
    if use_new:
        s += bw[0] * fnew
    for q in range(1, bw.shape[0]):
        s += bw[q] * F[q - 1, i]
    return acc, s


def _k_newton(X, F, r, U, P, T, c, tb, d, xp, fx, fp, Jm, cnt):  # pragma: no cover - compiled
    """Solve ``x = c + tb f(x, u)`` for X[r + 1] by Newton (FD Jacobian) from an Euler guess."""
    nx = X.shape[1]
    for i in range(nx):
        xp[i] = X[r, i] + T * d[i]
    ok = False
    prev = math.inf
    for _it in range(60):
        rhs(xp, U[r], P, fx)  # noqa: F821
        cnt[0] += 1
        for j in range(nx):
            h = 1.4901161193847656e-08 * max(abs(xp[j]), 1.0)
            keep = xp[j]
            xp[j] = keep + h
            rhs(xp, U[r], P, fp)  # noqa: F821
            xp[j] = keep
            for i in range(nx):
                Jm[i, j] = -tb * (fp[i] - fx[i]) / h
            Jm[j, j] += 1.0
        cnt[0] += nx
        res = np.empty(nx)
        for i in range(nx):
            res[i] = xp[i] - c[i] - tb * fx[i]
        dx = np.linalg.solve(Jm, res)
        nd = 0.0
        nxp = 0.0
        for i in range(nx):
            xp[i] -= dx[i]
            if not (abs(dx[i]) <= nd):
                nd = abs(dx[i])
            if abs(xp[i]) > nxp:
                nxp = abs(xp[i])
        big = nd / max(nxp, 1e-300)
        if big <= 1e-15 or (big <= 1e-11 and big >= 0.5 * prev):
            ok = True
            break
        prev = big
    for i in range(nx):
        X[r + 1, i] = xp[i]
    return ok


def _k_lmm(X, F, p, k0, U, P, T, pa, pas, pb, pbs, ca, cas, cb, cbs, mode, nhist, start, lo, hi, cnt):  # pragma: no cover - compiled
    """General multistep loop from row ``p``: ``mode`` 0 explicit formula (pa, pb); 1 PECE
    with predictor (pa, pb) and corrector (ca, cb); 2 implicit formula (ca, cb),
    Newton-solved each frame; 3 the operator form ``x(k+1) = x(k) + T sum_j pb[j] f(k-j)``
    (float lambdas, :func:`_k_opc`). Each table is integer weights and its scale
    (``*s = (num, den)``), see :func:`lmm_arrays`. ``F`` has :func:`history_rows` rows.
    """
    n = X.shape[0] - 1
    nx = X.shape[1]
    if start == 1 or start == 3:
        nhist = 0
    d, k1, k2, k3, k4, xt = _k_scratch(nx)
    fp, xp, c, fx, _, _ = _k_scratch(nx)
    Jm = np.empty((nx, nx))
    gp = T * pbs[0] / pbs[1]
    gc = T * cbs[0] / cbs[1]
    for r in range(p, n):
        a = r - p + k0
        if _k_frame(X, F, r, a, nhist, start, U, P, T, d, k1, k2, k3, k4, xt, cnt):
            if not _k_ok(X[r + 1], lo, hi):
                return r
            continue
        if mode == 3:
            _k_advance(X, r, pb, F, T)
        elif mode == 0:
            for i in range(nx):
                acc, s = _k_formula(X, F, r, i, T, pa, pas, pb, 0.0, False)
                X[r + 1, i] = acc + gp * s
        elif mode == 1:
            for i in range(nx):
                acc, s = _k_formula(X, F, r, i, T, pa, pas, pb, 0.0, False)
                xp[i] = acc + gp * s
            rhs(xp, U[r], P, fp)  # noqa: F821
            cnt[0] += 1
            for i in range(nx):
                acc, s = _k_formula(X, F, r, i, T, ca, cas, cb, fp[i], True)
                X[r + 1, i] = acc + gc * s
        else:
            for i in range(nx):
                acc, s = _k_formula(X, F, r, i, T, ca, cas, cb, 0.0, False)
                c[i] = acc + gc * s
            if not _k_newton(X, F, r, U, P, T, c, gc * cb[0], d, xp, fx, fp, Jm, cnt):
                return r
        if not _k_ok(X[r + 1], lo, hi):
            return r
    return n


def _k_rms(X, R, good, J):  # pragma: no cover - compiled
    """RMS error of each state over frames 1..n; inf for every state if the run aborted."""
    n = R.shape[0] - 1
    nx = R.shape[1]
    if good < n:
        for i in range(nx):
            J[i] = math.inf
        return
    for i in range(nx):
        s = 0.0
        for k in range(1, n + 1):
            e = X[k, i] - R[k, i]
            s += e * e
        J[i] = math.sqrt(s / n) if n > 0 else 0.0


def _k_operator_J(x0, U, P, T, lam, start, lo, hi, R, X, J):  # pragma: no cover - compiled
    good = _k_operator(x0, U, P, T, lam, start, lo, hi, X)
    _k_rms(X, R, good, J)
    return good


def _k_eval(x, u, P):  # pragma: no cover - compiled
    out = np.empty(x.shape[0])
    rhs(x, u, P, out)  # noqa: F821
    return out


# ---- the entry points: every buffer packed in two arrays, so that a call has four
# arguments (a compiled call's cost grows with its argument count: the stepper makes one
# a frame). ``S`` (int64): nx, nu, rows, f_rows, p, k, evaluations, start, nhist, mode,
# past_rows, step, then (offset, length) in ``W`` of each part; ``W`` (float64): the parts
# X (rows x nx), F (f_rows x nx), U (rows x nu), P, lo, hi, T, then the plan's arrays
# (see :func:`pack`). ``step`` 0: run every row from p; 1: one frame with ``u`` held,
# then move the buffer on (the stepper's frame; ``out`` gets the new state).


def _k_part(W, S, j):  # pragma: no cover - compiled
    o = S[12 + 2 * j]
    return W[o:o + S[13 + 2 * j]]


def _k_views(W, S, u):  # pragma: no cover - compiled
    """The buffers of the run from row p (X, U cut after row p + 1 for a step; u in U[p])."""
    nx, nu, p, rows = S[0], S[1], S[4], S[2]
    end = p + 2 if S[11] else rows
    X = _k_part(W, S, 0).reshape((rows, nx))[:end]
    F = _k_part(W, S, 1).reshape((S[3], nx))
    U = _k_part(W, S, 2).reshape((rows, nu))[:end]
    if S[11]:
        for i in range(nu):
            U[p, i] = u[i]
    return X, F, U, _k_part(W, S, 3), _k_part(W, S, 4), _k_part(W, S, 5), _k_part(W, S, 6)[0]


def _k_done(W, S, good, out):  # pragma: no cover - compiled
    """The frames completed (``good - p``). After a completed step the buffer moves on
    (``p`` up to ``past_rows``, then the rows shift) and ``out`` gets the new state; a
    rejected step leaves everything (X[p + 1] holds the rejected state)."""
    nx, p = S[0], S[4]
    if S[11] == 0 or good != p + 1:
        return good - p
    S[5] += 1
    X = _k_part(W, S, 0).reshape((S[2], nx))
    if p < S[10]:
        p += 1
        S[4] = p
    else:
        for r in range(X.shape[0] - 1):
            for i in range(nx):
                X[r, i] = X[r + 1, i]
    for i in range(nx):
        out[i] = X[p, i]
    return 1


def _k_drive_rk(W, S, u, out):  # pragma: no cover - compiled
    X, F, U, P, lo, hi, T = _k_views(W, S, u)
    w = _k_part(W, S, 8)
    a = _k_part(W, S, 7).reshape((w.shape[0], w.shape[0]))
    g = _k_part(W, S, 9)
    good = _k_rk(X[0], U, P, T, a, w, g[0], g[1], lo, hi, X)  # one-step methods: p == 0
    S[6] += w.shape[0] * good
    return _k_done(W, S, good, out)


def _k_drive_opc(W, S, u, out):  # pragma: no cover - compiled
    X, F, U, P, lo, hi, T = _k_views(W, S, u)
    good = _k_opc(X, F, S[4], S[5], U, P, T, _k_part(W, S, 7), S[7], lo, hi, S[6:7])
    return _k_done(W, S, good, out)


def _k_drive_lmm(W, S, u, out):  # pragma: no cover - compiled
    X, F, U, P, lo, hi, T = _k_views(W, S, u)
    good = _k_lmm(X, F, S[4], S[5], U, P, T, _k_part(W, S, 7), _k_part(W, S, 8), _k_part(W, S, 9),
                  _k_part(W, S, 10), _k_part(W, S, 11), _k_part(W, S, 12), _k_part(W, S, 13), _k_part(W, S, 14),
                  S[9], S[8], S[7], lo, hi, S[6:7])
    return _k_done(W, S, good, out)


#: the templates, in definition order, compiled next to each model's rhs
KERNEL_TEMPLATES = (_k_ok, _k_rk4_step, _k_rk, _k_advance, _k_scratch, _k_start_frame, _k_fill, _k_frame, _k_opc, _k_operator, _k_past, _k_formula,
                    _k_newton, _k_lmm, _k_rms, _k_operator_J, _k_eval, _k_part, _k_views, _k_done,
                    _k_drive_rk, _k_drive_opc, _k_drive_lmm)


# ---------------------------------------------------------------------------------------
# The arrays a record runs with
# ---------------------------------------------------------------------------------------


def weights(v) -> tuple[np.ndarray, np.ndarray]:
    """A table as integer weights and a scale ``(num, den)``: ``v = num / den * w``.

    Floats (user coefficients) keep their values with the scale ``(1, 1)``. The C export
    writes the same expressions (:mod:`sdpkit.codegen._nonlinear_steps`).
    """
    if not all(isinstance(x, (Fr, int)) for x in v):
        return np.ascontiguousarray([float(x) for x in v]), np.array([1.0, 1.0])
    fr = [Fr(x) for x in v]
    den = 1
    for x in fr:
        den = den * x.denominator // math.gcd(den, x.denominator)
    w = [int(x * den) for x in fr]
    g = math.gcd(*[abs(x) for x in w if x]) or 1
    return np.ascontiguousarray([float(x // g) for x in w]), np.array([float(g), float(den)])


def lmm_arrays(m) -> tuple:
    """The arrays of :func:`_k_lmm`: ``(pa, pas, pb, pbs, ca, cas, cb, cbs, mode)``.

    Each formula is evaluated as ``(sum w_q x) * num / den + (T num' / den') * (sum w'_q f)``
    with integer weights, which for Milne and Hamming is the familiar
    ``x(k-3) + 4T/3 (2 f(k) - f(k-1) + 2 f(k-2))`` operation for operation.
    """
    z = (np.zeros(1), np.array([1.0, 1.0]))
    z2 = (np.zeros(2), np.array([1.0, 1.0]))
    if isinstance(m, PredictorCorrector):
        p, c = m.predictor, m.corrector
        parts = (weights(p.alpha), weights(p.beta), weights(c.alpha), weights(c.beta), 1)
    elif m.implicit:
        parts = (z, z2, weights(m.alpha), weights(m.beta), 2)
    else:
        parts = (weights(m.alpha), weights(m.beta), z, z2, 0)
    (pa, pas), (pb, pbs), (ca, cas), (cb, cbs), mode = parts
    return pa, pas, pb, pbs, ca, cas, cb, cbs, mode


def _is_operator(m) -> bool:
    return isinstance(m, Multistep) and not m.implicit and tuple(float(a) for a in m.alpha) == (1.0,)


class Plan:
    """How a record runs: its loop kind (``"rk"``, ``"operator"``, ``"lmm"``), the arrays
    it needs, the rows of derivative history ``F`` and the past states it reads."""

    __slots__ = ("kind", "args", "f_rows", "past_rows", "nhist", "tail")

    def __init__(self, m: Any):
        self.tail: Any = None  # the plan's arrays packed for the drivers (see :func:`pack`)
        self.nhist = int(getattr(m, "startup_steps", 0))
        if isinstance(m, RungeKutta):
            s = m.stages
            a = np.zeros((s, s))
            for i, row in enumerate(m.a):
                for j, v in enumerate(row):
                    a[i, j] = float(v)
            g, w = m.weights
            self.kind = "rk"
            self.args = (a, np.array(w, dtype=float), float(g.numerator), float(g.denominator))
            self.f_rows = 0
            self.past_rows = 0
        elif _is_operator(m):
            lam = np.ascontiguousarray([float(b) for b in m.beta[1:]])
            self.kind = "operator"
            self.args = (lam,)
            self.f_rows = lam.shape[0]
            self.past_rows = 0
        else:
            arrs = lmm_arrays(m)
            pa, _pas, pb, _pbs, ca, _cas, cb = arrs[:7]
            self.kind = "lmm"
            self.args = arrs
            self.f_rows = max(pb.shape[0], cb.shape[0], pa.shape[0] + 1, ca.shape[0] + 1)
            self.past_rows = max(pa.shape[0], ca.shape[0]) - 1


_PLANS: dict[Any, Plan] = {}


def plan(m: Any) -> Plan:
    """The :class:`Plan` of a record of :mod:`sdpkit.integration` (built once per record:
    the records are frozen, equal records have equal plans)."""
    try:
        return _PLANS[m]
    except KeyError:
        pl = _PLANS[m] = Plan(m)
        if len(_PLANS) > 256:  # user lambdas make new records: keep the memo small
            _PLANS.pop(next(iter(_PLANS)))
        return pl
    except TypeError:  # pragma: no cover - an unhashable record
        return Plan(m)


def history_rows(m: Any) -> int:
    """Rows of derivative history a record's loop keeps."""
    return plan(m).f_rows


#: the loops compiled only into their callers (numba inlines them): a driver or the ARSO
#: loop is then the one compiled copy, not a second one beside a copy of its own
INLINED = frozenset({"_k_rk", "_k_opc", "_k_lmm", "_k_part", "_k_views", "_k_done"})

#: the entry point of each loop kind (:func:`pack` lays out its buffers)
DRIVERS = {"rk": "k_drive_rk", "operator": "k_drive_opc", "lmm": "k_drive_lmm"}


def _plan_parts(pl: Plan) -> list:
    """The plan's arrays in the order the drivers read them (after X, F, U, P, lo, hi, T):
    rk ``a, w, (gnum, gden)``; operator ``lam``; lmm the eight tables of :func:`lmm_arrays`."""
    if pl.kind == "rk":
        a, w, gnum, gden = pl.args
        return [a, w, np.array([gnum, gden])]
    if pl.kind == "operator":
        return [pl.args[0]]
    return list(pl.args[:8])


def pack(pl: Plan, X: np.ndarray, F: np.ndarray, U: np.ndarray, P: np.ndarray, T: float, start: int,
         lo: np.ndarray, hi: np.ndarray, p: int, k0: int, evaluations: int = 0, step: bool = False):
    """The two buffers ``(W, S)`` of a driver (the layout above) and views ``(X, F, U)``
    of W's parts; W starts as copies of the arrays given."""
    if pl.tail is None:  # the plan's arrays, laid out once per plan
        tail = _plan_parts(pl)
        pl.tail = (np.concatenate([np.ravel(a) for a in tail]).astype(float), [int(np.size(a)) for a in tail])
    parts = (X, F, U, P, lo, hi)
    sizes = [a.size for a in parts] + [1] + pl.tail[1]
    head = [X.shape[1], U.shape[1], X.shape[0], F.shape[0], p, k0, evaluations, start, pl.nhist,
            {"rk": 0, "operator": 3}.get(pl.kind, pl.args[-1]), pl.past_rows, int(step)]
    o = 0
    for n in sizes:
        head += (o, n)
        o += n
    W = np.empty(o)
    views = []
    for j, a in enumerate(parts):
        v = W[head[12 + 2 * j]: head[12 + 2 * j] + sizes[j]].reshape(a.shape)
        v[...] = a
        views.append(v)
    W[head[24]] = T
    W[head[26]:] = pl.tail[0]
    return W, np.array(head, dtype=np.int64), tuple(views[:3])


def run(kernels, pl: Plan, X: np.ndarray, F: np.ndarray, p: int, k0: int, U: np.ndarray, P: np.ndarray, T: float,
        start: int, lo: np.ndarray, hi: np.ndarray, cnt: np.ndarray) -> int:
    """Run the loop of plan ``pl`` over the buffers (see the module docstring; ``X`` and
    ``F`` are updated in place); returns the row of the last good frame."""
    W, S, (Xw, Fw, _) = pack(pl, X, F, U, P, T, start, lo, hi, p, k0)
    good = p + int(getattr(kernels, DRIVERS[pl.kind])(W, S, np.zeros(0), np.zeros(0)))
    X[...] = Xw
    F[...] = Fw
    cnt[0] += S[6]
    return good
