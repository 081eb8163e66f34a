"""Projected L-BFGS for box bounds, compiled with numba (the ``"lbfgsbjit"`` optimizer).

The whole local run (two-loop recursion, line search, memory update, stopping tests)
is one compiled call that evaluates the FO error kernel (:func:`fo_fg`, a wrapper of
:func:`._fo_kernels.fo_cost_grad` taking its array arguments as a tuple) directly: no
Python per iteration. The kernel is a module global rather than an argument, so numba
caches the compiled loop on disk. The same source also runs uncompiled, with a Python
objective ``fun(x, g) -> f`` in place of the kernel (:func:`_python_core`), for
objectives that have no compiled form (e.g. the pole-only objective of
``search="projected"``).

Method: a projected-gradient L-BFGS (after Bertsekas' projected Newton method, SIAM J.
Control Optim. 20, 1982, and Kim, Sra and Dhillon's projected quasi-Newton, 2010). At
``x`` the variables within ``eps_act`` of a bound whose gradient pushes outwards are
held: they take the (scaled) projected-gradient step, and the sufficient-decrease test
``f_t <= f + c1 t g'd`` counts that step before the projection cuts it (stricter than
``g'(x_t - x)``; it keeps steps short near active bounds). The L-BFGS two-loop recursion
(memory ``m``, default 20 like ``maxcor`` of the scipy runs; initial scaling
``s'y/y'y``) on the other variables gives the direction ``d``; where it is no descent
direction the memory is cleared and ``d = -g``. The step follows the projected path
``P(x + t d)`` (no step cap) with a strong-Wolfe line search (``c1 = 1e-4``, ``c2 = 0.9``; Nocedal and
Wright, algorithms 3.5/3.6, expansion by 4, safeguarded quadratic/bisection zoom), the
first trial ``t = 1`` (``1/||d||`` with an empty memory). Pairs with ``s'y <= eps y'y``
are skipped. A failed line search clears the memory and retries along the projected
steepest descent; it stops only when that fails too. Stops when
``max |P(x - g) - x| <= gtol`` or ``(f_k - f_{k+1}) <= ftol max(|f_k|, |f_{k+1}|, 1)``
(the tests of L-BFGS-B), the second only when it holds again right after the memory
has been cleared (a short quasi-Newton step can stall far from a minimum).
"""

from __future__ import annotations

import types

import numpy as np
from numba import njit

from ._fo_kernels import fo_cost_grad

__all__ = ["plbfgs", "fo_fg", "STATUS_MESSAGES"]

STATUS_MESSAGES = {
    0: "maximum number of iterations reached",
    1: "projected gradient below tolerance",
    2: "relative reduction of the objective below tolerance",
    3: "line search failed along the projected steepest descent",
    4: "the objective is not finite at the start",
    5: "no decrease resolvable along the projected steepest descent (at the rounding level of the objective)",
}


@njit(cache=True, error_model="numpy")
def fo_fg(theta, g, data):  # pragma: no cover - compiled
    """The FO kernel (:func:`._fo_kernels.fo_cost_grad`) in the ``fg(x, g, data)`` form;
    ``data`` = the kernel's array arguments and the scale, as a tuple."""
    kind, sign, pfactor, min_phase, free_gain, S, fixed_one, x, fixed, H, v, scale = data
    return fo_cost_grad(theta, kind, sign, pfactor, min_phase, free_gain, S, fixed_one, x, fixed, H, v,
                        True, g, scale)



def _trial_src(data, x, g, d, lo, hi, a, xt, gt):
    """f at P(x + a d) (into xt, gradient into gt), the slope of f along the path there,
    and the first-order change ``g'(P(x + a d) - x)``."""
    n = x.size
    gs = 0.0
    for i in range(n):
        xi = x[i] + a * d[i]
        if xi < lo[i]:
            xi = lo[i]
        if xi > hi[i]:
            xi = hi[i]
        xt[i] = xi
        gs += g[i] * (xi - x[i])
    ft = _FG(xt, gt, data)
    dt = 0.0
    for i in range(n):
        if xt[i] > lo[i] and xt[i] < hi[i]:
            dt += gt[i] * d[i]
        elif (xt[i] <= lo[i] and d[i] > 0.0) or (xt[i] >= hi[i] and d[i] < 0.0):
            dt += gt[i] * d[i]
    return ft, dt, gs


def _wolfe_src(data, x, f, g, d, dg, lo, hi, a1, amax, c1, c2, max_ls, xt, gt):
    """A step along ``P(x + a d)`` satisfying the strong Wolfe conditions (Nocedal and
    Wright, algorithms 3.5 and 3.6, with safeguarded quadratic/bisection zoom), capped at
    ``amax``; at ``amax`` the sufficient decrease alone is accepted. Returns
    ``(a, f(a), evaluations, ok)`` with ``xt, gt`` at the returned step."""
    nfev = 0
    a_prev = 0.0
    f_prev = f
    d_prev = dg
    a = a1 if a1 < amax else amax
    best_a = 0.0
    best_f = f
    lo_a = 0.0
    hi_a = 0.0
    lo_f = f
    hi_f = f
    lo_d = dg
    zoom = False
    a_small = a
    for i in range(max_ls):
        if a < a_small:
            a_small = a
        fa, da, gs = _TRIAL(data, x, g, d, lo, hi, a, xt, gt)
        nfev += 1
        if not (np.isfinite(fa) and np.isfinite(da)):
            a = 0.5 * (a_prev + a)
            if a - a_prev <= 1e-16 * (1.0 + a_prev):
                break
            continue
        armijo = fa <= f + c1 * a * dg
        if armijo and fa < best_f:
            best_a = a
            best_f = fa
        if (not armijo) or (i > 0 and fa >= f_prev):
            lo_a, lo_f, lo_d, hi_a, hi_f = a_prev, f_prev, d_prev, a, fa
            zoom = True
            break
        if abs(da) <= -c2 * dg:
            return a, fa, nfev, True
        if da >= 0.0:
            lo_a, lo_f, lo_d, hi_a, hi_f = a, fa, da, a_prev, f_prev
            zoom = True
            break
        if a >= amax:
            return a, fa, nfev, True
        a_prev, f_prev, d_prev = a, fa, da
        a = 4.0 * a
        if a > amax:
            a = amax
    if zoom:
        for _ in range(max_ls):
            dlt = hi_a - lo_a
            # quadratic interpolation through (lo, f, f') and (hi, f), safeguarded
            den = 2.0 * (hi_f - lo_f - lo_d * dlt)
            aj = lo_a + 0.5 * dlt
            if den > 0.0 and np.isfinite(den):
                q = lo_a - lo_d * dlt * dlt / den
                a_min = lo_a + 0.1 * dlt if dlt > 0 else hi_a - 0.1 * dlt
                a_max = hi_a - 0.1 * dlt if dlt > 0 else lo_a + 0.1 * dlt
                if a_min > a_max:
                    tmp = a_min
                    a_min = a_max
                    a_max = tmp
                if q > a_min and q < a_max:
                    aj = q
            if aj < a_small:
                a_small = aj
            fa, da, gs = _TRIAL(data, x, g, d, lo, hi, aj, xt, gt)
            nfev += 1
            if not (np.isfinite(fa) and np.isfinite(da)):
                hi_a, hi_f = aj, np.inf
                continue
            armijo = fa <= f + c1 * aj * dg
            if armijo and fa < best_f:
                best_a = aj
                best_f = fa
            if (not armijo) or fa >= lo_f:
                hi_a, hi_f = aj, fa
            else:
                if abs(da) <= -c2 * dg:
                    return aj, fa, nfev, True
                if da * (hi_a - lo_a) >= 0.0:
                    hi_a, hi_f = lo_a, lo_f
                lo_a, lo_f, lo_d = aj, fa, da
            if abs(hi_a - lo_a) <= 1e-14 * (1.0 + abs(lo_a)):
                break
    if best_a > 0.0:
        fa, da, gs = _TRIAL(data, x, g, d, lo, hi, best_a, xt, gt)
        nfev += 1
        if np.isfinite(fa) and fa < f:
            return best_a, fa, nfev, True
    return a_small, f, nfev, False


def _core_src(data, x0, lo, hi, m, max_iter, gtol, ftol, max_ls, eps_act, hist):
    n = x0.size
    x = np.empty(n)
    for i in range(n):
        xi = x0[i]
        if xi < lo[i]:
            xi = lo[i]
        if xi > hi[i]:
            xi = hi[i]
        x[i] = xi
    g = np.zeros(n)
    f = _FG(x, g, data)
    nfev = 1
    hist[0] = f
    if not np.isfinite(f):
        return x, f, 0, nfev, 4
    S = np.zeros((m, n))
    Y = np.zeros((m, n))
    rho = np.zeros(m)
    alpha = np.zeros(m)
    d = np.zeros(n)
    xt = np.zeros(n)
    gt = np.zeros(n)
    free = np.zeros(n, dtype=np.bool_)
    stored = 0
    head = 0          # slot of the next pair
    gamma = 1.0
    nit = 0
    status = 0
    c1 = 1e-4
    fresh = False     # the memory was cleared after a stalled step
    while nit < max_iter:
        pgn = 0.0
        for i in range(n):
            p = x[i] - g[i]
            if p < lo[i]:
                p = lo[i]
            if p > hi[i]:
                p = hi[i]
            a = abs(p - x[i])
            if a > pgn:
                pgn = a
        if pgn <= gtol:
            status = 1
            break
        # epsilon-active set (Bertsekas): variables at or within eps of a bound, with the
        # gradient pushing outwards, are held out of the quasi-Newton direction
        eps = pgn if pgn < eps_act else eps_act
        for i in range(n):
            free[i] = not ((x[i] - lo[i] <= eps and g[i] > 0.0) or (hi[i] - x[i] <= eps and g[i] < 0.0))
        # two-loop recursion on the free variables
        for i in range(n):
            d[i] = -g[i] if free[i] else 0.0
        for k in range(stored):
            j = (head - 1 - k) % m
            sq = 0.0
            for i in range(n):
                if free[i]:
                    sq += S[j, i] * d[i]
            a = rho[j] * sq
            alpha[j] = a
            for i in range(n):
                if free[i]:
                    d[i] -= a * Y[j, i]
        if stored > 0:
            for i in range(n):
                d[i] *= gamma
        for k in range(stored):
            j = (head - stored + k) % m
            yr = 0.0
            for i in range(n):
                if free[i]:
                    yr += Y[j, i] * d[i]
            b = rho[j] * yr
            for i in range(n):
                if free[i]:
                    d[i] += S[j, i] * (alpha[j] - b)
        for i in range(n):
            if not free[i]:
                # held: the scaled gradient step, cut by the projection (to nothing for a
                # variable already at its bound); the sufficient-decrease test counts it
                # uncut, a stricter test than g'(P(x + t d) - x)
                d[i] = -g[i] * (gamma if stored > 0 else 1.0)
        dg = 0.0
        dn = 0.0
        gn = 0.0
        for i in range(n):
            dg += g[i] * d[i]
            dn += d[i] * d[i]
            if free[i]:
                gn += g[i] * g[i]
        if not (dg < -1e-14 * np.sqrt(dn * gn)):
            # not a descent direction: clear the memory, steepest descent on the free set
            stored = 0
            head = 0
            dg = 0.0
            for i in range(n):
                d[i] = -g[i]
                dg += g[i] * d[i]
        t = 1.0
        if stored == 0:
            gn2 = np.sqrt(-dg)
            if gn2 > 1.0:
                t = 1.0 / gn2
        t, ft, ne, accepted = _SEARCH(data, x, f, g, d, dg, lo, hi, t, 1e20, c1, 0.9, max_ls, xt, gt)
        nfev += ne
        if not accepted:
            if stored == 0:
                # along the projected steepest descent: where even the shortest step tried
                # predicts a decrease below the rounding of f, no progress can be resolved
                af = abs(f)
                status = 5 if -dg * t <= 1e-10 * (af if af > 1e-300 else 1e-300) else 3
                break
            stored = 0
            head = 0
            continue
        # memory update
        sy = 0.0
        yy = 0.0
        for i in range(n):
            si = xt[i] - x[i]
            yi = gt[i] - g[i]
            S[head, i] = si
            Y[head, i] = yi
            sy += si * yi
            yy += yi * yi
        if sy > 2.220446049250313e-16 * yy and yy > 0.0:
            rho[head] = 1.0 / sy
            gamma = sy / yy
            head = (head + 1) % m
            if stored < m:
                stored += 1
        df = f - ft
        af = abs(f)
        if abs(ft) > af:
            af = abs(ft)
        if af < 1.0:
            af = 1.0
        for i in range(n):
            x[i] = xt[i]
            g[i] = gt[i]
        f = ft
        nit += 1
        hist[nit] = f
        if df <= ftol * af:
            if fresh or stored == 0:
                status = 2
                break
            # a stalled quasi-Newton step (often a heavily backtracked one): clear the
            # memory and stop only if a fresh start stalls as well
            stored = 0
            head = 0
            fresh = True
        else:
            fresh = False
    return x, f, nit, nfev, status


# compiled: the FO kernel is the objective (a global, so that numba caches the loop)
_FG = fo_fg
_TRIAL = njit(cache=True, error_model="numpy")(_trial_src)
_SEARCH = njit(cache=True, error_model="numpy")(_wolfe_src)
_CORE = njit(cache=True, error_model="numpy")(_core_src)


def _python_core():
    """The same loop uncompiled, the objective a Python callable passed as ``data``
    (``data(x, g) -> f``)."""
    env = dict(globals())
    env["_FG"] = lambda x, g, data: data(x, g)
    env["_TRIAL"] = types.FunctionType(_trial_src.__code__, env, "_trial")
    env["_SEARCH"] = types.FunctionType(_wolfe_src.__code__, env, "_wolfe")
    return types.FunctionType(_core_src.__code__, env, "_core")


def python_search(trial):
    """The line search uncompiled, ``trial(data, x, g, d, lo, hi, a, xt, gt) -> (f, slope,
    change)`` in place of the projected trial (``optimizers.wolfe_line_search``)."""
    env = dict(globals())
    env["_TRIAL"] = trial
    return types.FunctionType(_wolfe_src.__code__, env, "_wolfe")


def plbfgs(fun, x0, lo, hi, *, fo_data=None, m: int = 20, max_iter: int = 500, gtol: float = 1e-9, ftol: float = 1e-13,
           max_ls: int = 30, eps_act: float = 1e-8):
    """Run the projected L-BFGS; returns ``(x, f, nit, nfev, status, history)``.

    ``fo_data``: the FO kernel's arguments (:meth:`.fo._Objective.jit_objective`); the
    whole loop then runs compiled on the kernel. Otherwise ``fun(x, g) -> f`` (fills
    ``g``; inf where not finite) is a Python callable and the same loop runs in Python.
    """
    x0 = np.ascontiguousarray(x0, dtype=float)
    lo = np.ascontiguousarray(lo, dtype=float)
    hi = np.ascontiguousarray(hi, dtype=float)
    hist = np.empty(int(max_iter) + 1)
    if fo_data is not None:
        core, data = _CORE, fo_data
    else:
        core, data = _python_core(), fun
    x, f, nit, nfev, status = core(data, x0, lo, hi, int(m), int(max_iter), float(gtol), float(ftol),
                                   int(max_ls), float(eps_act), hist)
    return x, float(f), int(nit), int(nfev), int(status), hist[: int(nit) + 1]
