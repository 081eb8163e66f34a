"""Fixed-step integrators for nonlinear models ``x' = f(x, u)``: the loops over the shared tables.

The methods are the records of :mod:`sdpkit.integration` (one spelling each, with
aliases: ``ab2`` = ``ab-2`` = ``AB2``; ``euler`` = ``forward-difference``; ``milne`` =
``milne-reynolds``; ``rk4`` = ``rk-4`` ...): explicit multistep formulas (Euler, AB-2..5,
delayed Tustin, the report's operator family ``x(k+1) = x(k) + T sum_j lam[j] x'(k-j)``,
eq. 1-23, newest derivative first), implicit ones (trapezoid, AM-3, AM-4; solved by
Newton's method with a finite-difference Jacobian to full precision every frame),
predictor-correctors in PECE mode (Milne, Hamming) and explicit Runge-Kutta tableaus
(rk2, rk2-midpoint, rk3, rk4). Every method advances the state over one frame ``T``
with the input held at its sample ``u(k)`` (the report's frame-rate sampled input, a
zero-order hold), implicit terms and RK stages included.

Start-up of methods with history (``startup``, the same choices as everywhere, see
:mod:`sdpkit.integration`): ``"rk4"`` (default; the first frames are classical RK4
steps), ``"repeat"`` (alias ``"steady"``: the history is ``f(x(0), u(0))``, exact from
trim), ``"euler"`` (forward-Euler first frames), ``"zero"`` (zero derivative history,
past states equal to x(0)).

The loops below are *templates*: plain functions that call a global ``rhs(x, u, p, out)``.
:mod:`sdpkit.nonlinear._codegen` compiles them with numba next to each model's ``rhs``
(in a generated module, so numba's on-disk cache works), or runs them as plain Python.
Each loop checks every new state: a non-finite value or one outside ``[lo, hi]`` stops
the run (the report's overflow guard) and the loop returns the index of the last good
frame; ``n`` means the run completed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .. import integration as integ
from .._repr import notebook_repr
from ..integration import Multistep, PredictorCorrector, RungeKutta

__all__ = [
    "Integrator",
    "Trajectory",
    "simulate",
    "INTEGRATORS",
    "START_MODES",
    "integrator",
    "operator",
    "amplification",
    "spectral_radius",
    "operator_order",
]

#: start-up modes -> code used by the loops (the shared :data:`sdpkit.integration.STARTUPS`)
START_MODES: dict[str, int] = dict(integ.STARTUPS)

#: an integration record of :mod:`sdpkit.integration`
Integrator = integ.Integrator

#: the methods this simulator runs: the whole shared registry
INTEGRATORS: dict[str, Any] = dict(integ.REGISTRY)


def integrator(method: "str | Any | Sequence[float]") -> Any:
    """The record of a method name (any accepted spelling), a record, or operator coefficients.

    An unknown name raises ``ValueError`` listing the valid ones.
    """
    return integ.get(method)


def operator(lambdas: Sequence[float], name: str | None = None) -> Multistep:
    """The operator ``x(k+1) = x(k) + T sum_j lambdas[j] x'(k-j)`` (newest first)."""
    return integ.operator(lambdas, name)


def operator_order(lambdas: Sequence[float], tol: float = 1e-9) -> int:
    """Order of accuracy of the operator (0 when it is not consistent, sum lambda != 1)."""
    return integ.operator(lambdas).order


def spectral_radius(method: Any, T: float, eigenvalues: Sequence[complex]) -> float:
    """Largest :func:`amplification` over the modes ``s`` in ``eigenvalues`` at step ``T``."""
    ev = np.atleast_1d(np.asarray(eigenvalues, dtype=complex))
    return max((amplification(method, T * s) for s in ev), default=0.0)


def amplification(method: Any, hs: complex) -> float:
    """Spectral radius of one frame of ``method`` on the test equation ``y' = s y``.

    ``hs = T * s``. The method is (linearly) unstable for that mode when the radius
    exceeds 1 while ``Re(s) <= 0``. Includes the parasitic roots of multistep methods
    (the frame map of the formula's history, :func:`sdpkit.integration.multistep_state_space`).
    """
    m = integrator(method)
    hs = complex(hs)
    if isinstance(m, RungeKutta):
        r = integ.stability_polynomial(m.a, m.b)
        return abs(sum(float(c) * hs**q for q, c in enumerate(r)))
    from ..integration._linear import multistep_state_space

    one = np.ones((1, 1))
    Ad = multistep_state_space(np.array([[hs]]), one, one, one, 1.0, m)[0]
    return float(np.max(np.abs(np.linalg.eigvals(Ad)))) if Ad.size else 0.0


# ---------------------------------------------------------------------------------------
# Loop templates. They call the global ``rhs`` bound by _codegen; never call them here.
# Order matters: helpers first (the generated module defines them in this order).
# ---------------------------------------------------------------------------------------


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
    """Explicit tableau ``a`` (s x s), weights ``b = (gnum / gden) * w``; input held."""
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
        for i in range(nx):
            acc = 0.0
            for st in range(s):
                acc += w[st] * K[st, i]
            X[k + 1, i] = X[k, i] + gT * acc
        if not _k_ok(X[k + 1], lo, hi):
            return k
    return n


def _k_start(x0, U, P, T, nhist, start, lo, hi, X, F):  # pragma: no cover - compiled
    """Fill X[0..nhist] and the derivative history F (row j = x'(nhist - j)).

    Returns the index of the last good frame (nhist when the start-up succeeded).
    With start == 1 (repeat) only X[0] is set and F holds f(x0, u0) in every row; with
    start == 3 (zero) F is zero.
    """
    nx = x0.shape[0]
    m = F.shape[0]
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    xt = np.empty(nx)
    d = np.empty(nx)
    for i in range(nx):
        X[0, i] = x0[i]
    if start == 1 or start == 3:
        rhs(X[0], U[0], P, d)  # noqa: F821
        for j in range(m):
            for i in range(nx):
                F[j, i] = d[i] if start == 1 else 0.0
        return 0
    # derivatives at frames 0..nhist-1 go to rows nhist..1
    for k in range(nhist):
        rhs(X[k], U[k], P, d)  # noqa: F821
        for i in range(nx):
            F[nhist - k, i] = d[i]
        if start == 0:
            _k_rk4_step(X[k], U[k], P, T, k1, k2, k3, k4, xt, X[k + 1])
        else:
            for i in range(nx):
                X[k + 1, i] = X[k, i] + T * d[i]
        if not _k_ok(X[k + 1], lo, hi):
            return k
    return nhist


def _k_operator(x0, U, P, T, lam, start, lo, hi, X):  # pragma: no cover - compiled
    """Explicit Adams form ``x(k+1) = x(k) + T sum_j lam[j] f(k-j)`` (the ARSO inner loop)."""
    n = X.shape[0] - 1
    nx = x0.shape[0]
    m = lam.shape[0]
    nhist = m - 1
    if start == 1 or start == 3:
        nhist = 0
    if nhist > n:
        nhist = n
    F = np.empty((m, nx))
    d = np.empty(nx)
    good = _k_start(x0, U, P, T, nhist, start, lo, hi, X, F)
    if good < nhist:
        return good
    # F rows 1..m-1 hold x'(k-1), x'(k-2), ... for k = nhist (row 0 is filled below)
    for k in range(nhist, n):
        rhs(X[k], U[k], P, d)  # noqa: F821
        if k > nhist or start == 1 or start == 3:
            for j in range(m - 1, 0, -1):
                for i in range(nx):
                    F[j, i] = F[j - 1, i]
        for i in range(nx):
            F[0, i] = d[i]
        for i in range(nx):
            s = 0.0
            for j in range(m):
                s += lam[j] * F[j, i]
            X[k + 1, i] = X[k, i] + T * s
        if not _k_ok(X[k + 1], lo, hi):
            return k
    return n


def _k_past(X, F, k, j, i, T):  # pragma: no cover - compiled
    """x_i(k - j); before t = 0 the start-up's past (x0 moved back along F's oldest row)."""
    if k - j >= 0:
        return X[k - j, i]
    return X[0, i] - (j - k) * T * F[F.shape[0] - 1, i]


def _k_formula(X, F, k, i, T, aw, asc, bw, fnew, use_new):  # pragma: no cover - compiled
    """``(acc, s)`` for state i: ``acc = asc[0] * (sum_q aw[q] x(k-q)) / asc[1]`` and
    ``s = [bw[0] fnew] + sum_{q>=1} bw[q] f(k+1-q)`` in order; the formula is
    ``acc + (T * g) * s`` with the integer weights aw, bw of the table (see _lmm_arrays)."""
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


def _k_lmm(x0, U, P, T, pa, pas, pb, pbs, ca, cas, cb, cbs, mode, nhist, start, lo, hi, X, cnt):  # pragma: no cover - compiled
    """General multistep loop: ``mode`` 0 explicit formula (pa, pb); 1 PECE with predictor
    (pa, pb) and corrector (ca, cb); 2 implicit formula (ca, cb), Newton-solved each frame.
    Each table is integer weights and its scale (``*s = (num, den)``), see _lmm_arrays.

    ``cnt[0]`` receives the number of rhs evaluations.
    """
    n = X.shape[0] - 1
    nx = x0.shape[0]
    R = max(pb.shape[0], cb.shape[0], pa.shape[0] + 1, ca.shape[0] + 1)
    if start == 1 or start == 3:
        nhist = 0
    if nhist > n:
        nhist = n
    F = np.zeros((R, nx))
    d = np.empty(nx)
    fp = np.empty(nx)
    xp = np.empty(nx)
    c = np.empty(nx)
    fx = np.empty(nx)
    Jm = np.empty((nx, nx))
    good = _k_start(x0, U, P, T, nhist, start, lo, hi, X, F)
    cnt[0] += nhist * (5 if start == 0 else 1) + (1 if (start == 1 or start == 3) else 0)
    if good < nhist:
        return good
    for k in range(nhist, n):
        rhs(X[k], U[k], P, d)  # noqa: F821
        cnt[0] += 1
        if k > nhist or start == 1 or start == 3:
            for j in range(R - 1, 0, -1):
                for i in range(nx):
                    F[j, i] = F[j - 1, i]
        for i in range(nx):
            F[0, i] = d[i]
        gp = T * pbs[0] / pbs[1]
        gc = T * cbs[0] / cbs[1]
        if mode == 0:
            for i in range(nx):
                acc, s = _k_formula(X, F, k, i, T, pa, pas, pb, 0.0, False)
                X[k + 1, i] = acc + gp * s
        elif mode == 1:
            for i in range(nx):
                acc, s = _k_formula(X, F, k, i, T, pa, pas, pb, 0.0, False)
                xp[i] = acc + gp * s
            rhs(xp, U[k], P, fp)  # noqa: F821
            cnt[0] += 1
            for i in range(nx):
                acc, s = _k_formula(X, F, k, i, T, ca, cas, cb, fp[i], True)
                X[k + 1, i] = acc + gc * s
        else:
            tb = gc * cb[0]
            for i in range(nx):
                acc, s = _k_formula(X, F, k, i, T, ca, cas, cb, 0.0, False)
                c[i] = acc + gc * s
                xp[i] = X[k, i] + T * d[i]  # Euler guess
            ok = False
            prev = math.inf
            for _it in range(60):
                rhs(xp, U[k], P, fx)  # noqa: F821
                cnt[0] += 1
                for j in range(nx):
                    h = 1.4901161193847656e-08 * max(abs(xp[j]), 1.0)
                    keep = xp[j]
                    xp[j] = keep + h
                    rhs(xp, U[k], P, fp)  # noqa: F821
                    xp[j] = keep
                    for i in range(nx):
                        Jm[i, j] = -tb * (fp[i] - fx[i]) / h
                    Jm[j, j] += 1.0
                cnt[0] += nx
                r = np.empty(nx)
                for i in range(nx):
                    r[i] = xp[i] - c[i] - tb * fx[i]
                dx = np.linalg.solve(Jm, r)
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
                X[k + 1, i] = xp[i]
            if not ok:
                return k
        if not _k_ok(X[k + 1], lo, hi):
            return k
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


#: the templates, in definition order, compiled next to each model's rhs
KERNEL_TEMPLATES = (_k_ok, _k_rk4_step, _k_rk, _k_start, _k_operator, _k_past, _k_formula, _k_lmm, _k_rms, _k_operator_J, _k_eval)


# ---------------------------------------------------------------------------------------
# Simulation API
# ---------------------------------------------------------------------------------------


@notebook_repr
@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated (or reference) run at the frame instants.

    ``X[k]`` is the state at ``t[k] = k T`` and ``U[k]`` the input held over frame k.
    ``completed`` is False when the run was aborted (a state became non-finite or left
    the model's limits, or an implicit step did not converge); then only
    ``X[:last_good + 1]`` is meaningful and ``reason`` says which state failed at which
    time. ``evaluations`` counts the right-hand-side evaluations of the run.
    """

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    states: tuple[str, ...]
    method: str
    T: float
    completed: bool = True
    last_good: int = -1
    reason: str = ""
    evaluations: int = 0
    startup: str = integ.DEFAULT_STARTUP

    def __post_init__(self):
        for k in ("t", "X", "U"):
            a = np.array(getattr(self, k), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, k, a)
        if self.last_good < 0:
            object.__setattr__(self, "last_good", self.t.size - 1)

    def state(self, name: str) -> np.ndarray:
        if name not in self.states:
            raise ValueError(f"unknown state {name!r}; states: {list(self.states)}")
        return self.X[:, self.states.index(name)]

    @property
    def dynamic_range(self) -> np.ndarray:
        """max - min of each state over the good frames."""
        Xg = self.X[: self.last_good + 1]
        return Xg.max(axis=0) - Xg.min(axis=0)


def _start_code(start: Any) -> int:
    return integ.startup_code(start)


def _weights(v) -> tuple[np.ndarray, np.ndarray]:
    """A table as integer weights and a scale ``(num, den)``: ``v = num / den * w``."""
    from fractions import Fraction as Fr

    if not all(isinstance(x, (Fr, int)) for x in v):
        return np.ascontiguousarray([float(x) for x in v]), np.array([1.0, 1.0])
    fr = [Fr(x) for x in v]
    den = 1
    for x in fr:
        den = den * x.denominator // math.gcd(den, x.denominator)
    w = [int(x * den) for x in fr]
    g = math.gcd(*[abs(x) for x in w if x]) or 1
    return np.ascontiguousarray([float(x // g) for x in w]), np.array([float(g), float(den)])


def _lmm_arrays(m) -> tuple:
    """The arrays of :func:`_k_lmm`: ``(pa, pas, pb, pbs, ca, cas, cb, cbs, mode)``.

    Each formula is evaluated as ``(sum w_q x) * num / den + (T num' / den') * (sum w'_q f)``
    with integer weights, which for Milne and Hamming is the familiar
    ``x(k-3) + 4T/3 (2 f(k) - f(k-1) + 2 f(k-2))`` operation for operation (the C export
    writes the same expressions).
    """
    z = (np.zeros(1), np.array([1.0, 1.0]))
    z2 = (np.zeros(2), np.array([1.0, 1.0]))
    if isinstance(m, PredictorCorrector):
        p, c = m.predictor, m.corrector
        parts = (_weights(p.alpha), _weights(p.beta), _weights(c.alpha), _weights(c.beta), 1)
    elif m.implicit:
        parts = (z, z2, _weights(m.alpha), _weights(m.beta), 2)
    else:
        parts = (_weights(m.alpha), _weights(m.beta), z, z2, 0)
    (pa, pas), (pb, pbs), (ca, cas), (cb, cbs), mode = parts
    return pa, pas, pb, pbs, ca, cas, cb, cbs, mode


def run_method(kernels, m, x0, U, P, T, lo, hi, start: Any = None) -> tuple[np.ndarray, int, int]:
    """Run one method with compiled ``kernels``; returns ``(X, last_good, evaluations)``."""
    n = U.shape[0] - 1
    X = np.full((n + 1, x0.size), np.nan)
    code = _start_code(start)
    x0 = np.ascontiguousarray(x0, dtype=float)
    U = np.ascontiguousarray(U, dtype=float)
    P = np.ascontiguousarray(P, dtype=float)
    lo = np.ascontiguousarray(lo, dtype=float)
    hi = np.ascontiguousarray(hi, dtype=float)
    if isinstance(m, RungeKutta):
        s = m.stages
        a = np.zeros((s, s))
        for i, row in enumerate(m.a):
            for j, v in enumerate(row):
                a[i, j] = float(v)
        g, w = m.weights
        good = kernels.k_rk(x0, U, P, float(T), a, np.array(w, dtype=float), float(g.numerator), float(g.denominator),
                            lo, hi, X)
        return X, int(good), s * int(good)
    if isinstance(m, Multistep) and not m.implicit and tuple(float(a) for a in m.alpha) == (1.0,):
        lam = np.ascontiguousarray([float(b) for b in m.beta[1:]])
        good = kernels.k_operator(x0, U, P, float(T), lam, code, lo, hi, X)
        h = 0 if code in (1, 3) else min(m.startup_steps, n)
        evals = (int(good) - h) + (5 * h if code == 0 else h) + (1 if code in (1, 3) else 0)
        return X, int(good), max(evals, 0)
    pa, pas, pb, pbs, ca, cas, cb, cbs, mode = _lmm_arrays(m)
    cnt = np.zeros(1, dtype=np.int64)
    good = kernels.k_lmm(x0, U, P, float(T), pa, pas, pb, pbs, ca, cas, cb, cbs, mode, int(m.startup_steps), code,
                         lo, hi, X, cnt)
    return X, int(good), int(cnt[0])


def simulate(
    model,
    method: Any = "euler",
    T: float | None = None,
    maneuver=None,
    *,
    startup: Any = None,
    start: Any = None,
) -> Trajectory:
    """Simulate ``model`` over a maneuver with a fixed-step method at frame time ``T``.

    ``method`` is any name of :mod:`sdpkit.integration` (aliases accepted), a record, or
    a coefficient vector of the operator family (newest derivative first).
    ``maneuver`` is a name, a :class:`~sdpkit.nonlinear.Maneuver`, or None (the model's
    first maneuver). ``startup`` is the multistep start-up (``"rk4"`` default,
    ``"repeat"`` = ``"steady"``, ``"euler"``, ``"zero"``); ``start`` is its former name.
    """
    from ._inputs import Maneuver

    if start is not None:
        if startup is not None and integ.resolve_startup(start) != integ.resolve_startup(startup):
            raise ValueError("give startup= only (start= is its former name)")
        startup = start
    su = integ.resolve_startup(startup)
    m = integrator(method)
    man = maneuver if isinstance(maneuver, Maneuver) else model.maneuver(maneuver)
    if T is None:
        raise ValueError("give the frame time T (seconds)")
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise ValueError(f"T must be a positive number of seconds, got {T!r}") from None
    if not (T > 0 and math.isfinite(T)):
        raise ValueError(f"T must be a positive number of seconds, got {T!r}")
    t, U = man.sample(T, model.inputs, model.nominal_inputs)
    X, good, evals = run_method(model.kernels, m, model.initial, U, model.parameter_vector, T, model.lower, model.upper, su)
    n = t.size - 1
    reason = ""
    if good < n:
        bad = X[good + 1]
        which = [
            s for s, v, lo, hi in zip(model.states, bad, model.lower, model.upper)
            if not (np.isfinite(v) and lo <= v <= hi)
        ]
        what = ", ".join(which) or "a state"
        if not which and getattr(m, "implicit", False):
            what = "the implicit step (Newton did not converge)"
        reason = f"aborted at t = {t[good + 1]:g} s: {what} non-finite or outside its limits"
    return Trajectory(t, X, U, model.states, m.name, T, good == n, good, reason, evals, su)
