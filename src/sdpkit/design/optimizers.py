"""Optimizers for the designs, behind one interface.

:func:`minimize` takes ``fun(x) -> (f, g)`` (value and analytic gradient), a start and
box bounds, and returns an :class:`OptimizeResult` with the iteration history. Methods:

- ``"dfp"``: the report's optimizer, Fletcher-Powell (Davidon-Fletcher-Powell, 1963):
  a quasi-Newton method whose inverse-Hessian estimate is updated by
  ``H += s s'/(s'y) - H y y' H/(y' H y)``, here with a line search satisfying the strong
  Wolfe conditions (Nocedal and Wright, Numerical Optimization, 2nd ed., algorithms
  3.5 and 3.6; the one line search of the package, :mod:`._plbfgs`'s, with safeguarded
  quadratic interpolation), the initial matrix scaled by ``s'y/y'y`` after the
  first step (Shanno and Phua), and a restart along the steepest descent when the
  direction stops being a descent direction. Box bounds are handled by Box's
  transformation ``x = c + h sin(u)`` (M. J. Box, 1966), which makes the problem
  unconstrained and reaches a bound exactly; one-sided bounds use ``x = l + u^2``.
- ``"bfgs"``: the same code with the BFGS update (for comparison).
- ``"lbfgsb"``: scipy's L-BFGS-B with the bounds and the analytic gradient.
- ``"lbfgsbjit"`` (also spelled ``"lbfgsb-jit"``): a projected L-BFGS for box bounds
  (memory 20, as ``"lbfgsb"`` here, projected backtracking Armijo line search; :mod:`._plbfgs`) compiled with
  numba. Where ``fun`` has a compiled form (``fun.jit_objective() -> (fg, data)``, with
  ``fg(x, g, data) -> f`` an ``njit`` function, as the FO objective has) the whole loop
  runs compiled, calling ``fg`` directly: no Python per iteration. Otherwise the same
  algorithm runs in Python on ``fun``. The evaluations of a compiled run are added to
  ``fun.nfev`` where ``fun`` has that counter.
- ``"slsqp"``: scipy's SLSQP with the bounds and the analytic gradient.
- ``"trf"``: for least-squares objectives ``f = sum r_i^2`` only (pass ``residuals``):
  scipy's trust-region reflective Gauss-Newton (``scipy.optimize.least_squares``) with
  the bounds and the analytic Jacobian of the residuals.

All report the history of the objective, one value per iteration (the start included).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .._repr import notebook_repr

__all__ = ["OptimizeResult", "minimize", "OPTIMIZERS", "dfp", "wolfe_line_search"]

OPTIMIZERS = ("lbfgsb", "lbfgsbjit", "dfp", "bfgs", "slsqp", "trf")

FunGrad = Callable[[np.ndarray], tuple[float, np.ndarray]]


@notebook_repr
@dataclass(frozen=True)
class OptimizeResult:
    """The outcome of one local optimization."""

    x: np.ndarray
    fun: float
    nit: int
    nfev: int
    converged: bool
    message: str
    history: tuple[float, ...]
    method: str
    seconds: float


def _bounds_arrays(bounds, n: int) -> tuple[np.ndarray, np.ndarray]:
    if bounds is None:
        return np.full(n, -np.inf), np.full(n, np.inf)
    lo = np.array([-np.inf if b[0] is None else float(b[0]) for b in bounds], float)
    hi = np.array([np.inf if b[1] is None else float(b[1]) for b in bounds], float)
    if len(lo) != n:
        raise ValueError(f"bounds has {len(lo)} entries for {n} variables")
    if np.any(lo > hi):
        raise ValueError("a lower bound exceeds its upper bound")
    return lo, hi


class _BoxTransform:
    """Box's transformation: ``x = c + h sin(u)`` on two-sided bounds, ``x = l + u^2`` or
    ``x = h - u^2`` on one-sided ones, ``x = u`` where unbounded."""

    def __init__(self, lo: np.ndarray, hi: np.ndarray) -> None:
        self.lo, self.hi = lo, hi
        self.two = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
        self.fixed = np.isfinite(lo) & np.isfinite(hi) & (hi == lo)
        self.low = np.isfinite(lo) & ~np.isfinite(hi)
        self.up = ~np.isfinite(lo) & np.isfinite(hi)
        self.c = np.zeros(lo.shape)
        self.h = np.ones(lo.shape)
        self.c[self.two] = 0.5 * (lo[self.two] + hi[self.two])
        self.h[self.two] = 0.5 * (hi[self.two] - lo[self.two])

    def to_u(self, x: np.ndarray) -> np.ndarray:
        x = np.clip(x, self.lo, self.hi)
        u = x.copy()
        t = self.two
        u[t] = np.arcsin(np.clip((x[t] - self.c[t]) / self.h[t], -1.0, 1.0))
        u[self.low] = np.sqrt(x[self.low] - self.lo[self.low])
        u[self.up] = np.sqrt(self.hi[self.up] - x[self.up])
        u[self.fixed] = 0.0
        return u

    def to_x(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """x(u) and dx/du."""
        x = u.copy()
        dx = np.ones_like(u)
        t = self.two
        x[t] = self.c[t] + self.h[t] * np.sin(u[t])
        dx[t] = self.h[t] * np.cos(u[t])
        x[self.low] = self.lo[self.low] + u[self.low] ** 2
        dx[self.low] = 2 * u[self.low]
        x[self.up] = self.hi[self.up] - u[self.up] ** 2
        dx[self.up] = -2 * u[self.up]
        x[self.fixed] = self.lo[self.fixed]
        dx[self.fixed] = 0.0
        # exact bounds (sin may overshoot by an ulp)
        return np.clip(x, self.lo, self.hi), dx


def wolfe_line_search(phi: Callable[[float], tuple[float, float, Any]], f0: float, d0: float,
                      alpha1: float = 1.0, c1: float = 1e-4, c2: float = 0.9,
                      alpha_max: float = 1e10, max_iter: int = 30):
    """A step ``alpha`` satisfying the strong Wolfe conditions along a descent direction.

    ``phi(alpha) -> (f, f', extra)``; ``f0 = phi(0)``, ``d0 = phi'(0) < 0``. Returns
    ``(alpha, f, extra, n_evaluations)`` or ``(None, f0, None, n)`` on failure.
    Non-finite values count as "too far". The search is the projected L-BFGS's
    (:mod:`._plbfgs`: Nocedal and Wright's algorithms 3.5/3.6, expansion by 4,
    safeguarded quadratic/bisection zoom) run in Python on ``phi``: one line search in
    the package, compiled there, interpreted here.
    """
    from ._plbfgs import python_search

    last: list = [None, None]

    def trial(data, x, g, d, lo, hi, a, xt, gt):
        f, s, ex = phi(a)
        last[0], last[1] = a, ex
        return f, s, 0.0

    z = np.zeros(0)
    a, f, n, ok = python_search(trial)(None, z, f0, z, z, d0, z, z, alpha1, alpha_max, c1, c2, max_iter, z, z)
    if not ok:
        return None, f0, None, n
    if last[0] != a:  # pragma: no cover - the search ends with a trial at its step
        f, _, ex = phi(a)
        return a, f, ex, n + 1
    return a, f, last[1], n


def dfp(fun: FunGrad, x0: Sequence[float], bounds=None, *, max_iter: int = 500, gtol: float = 1e-9,
        ftol: float = 1e-13, update: str = "dfp", c2: float | None = None,
        restart: int | None = None) -> OptimizeResult:
    """Fletcher-Powell (DFP) quasi-Newton with a strong-Wolfe line search and Box's
    transformation for bounds; ``update="bfgs"`` swaps in the BFGS update.

    ``c2``: the curvature constant of the line search (default 0.1 for DFP, which needs a
    nearly exact line search, 0.9 for BFGS); ``restart``: reset the matrix every that many
    updates (default never).
    """
    t0 = time.perf_counter()
    x0 = np.asarray(x0, float)
    n = x0.size
    lo, hi = _bounds_arrays(bounds, n)
    tr = _BoxTransform(lo, hi)
    nfev = 0
    if c2 is None:
        c2 = 0.9 if update == "bfgs" else 0.1

    def fu(u):
        nonlocal nfev
        x, dx = tr.to_x(u)
        f, g = fun(x)
        nfev += 1
        return float(f), np.asarray(g, float) * dx, x

    u = tr.to_u(x0)
    f, g, x = fu(u)
    history = [f]
    if not np.isfinite(f):
        return OptimizeResult(x, f, 0, nfev, False, "the objective is not finite at the start", tuple(history),
                              update, time.perf_counter() - t0)
    H = np.eye(n)
    fresh = True
    since = 0
    message, converged = "maximum number of iterations reached", False
    nit = 0
    for nit in range(1, max_iter + 1):
        gn = float(np.max(np.abs(g))) if n else 0.0
        if gn <= gtol:
            message, converged = "gradient below tolerance", True
            nit -= 1
            break
        d = -H @ g
        dg = float(g @ d)
        if not dg < -1e-14 * np.linalg.norm(g) * np.linalg.norm(d):
            H = np.eye(n)
            fresh = True
            d = -g
            dg = float(g @ d)

        def phi(a, u=u, d=d):
            fa, ga, xa = fu(u + a * d)
            return fa, float(ga @ d), (ga, xa)

        a1 = min(1.0, 1.0 / max(gn, 1e-300)) if fresh else 1.0
        alpha, f_new, ex, _ = wolfe_line_search(phi, f, dg, alpha1=a1, c2=c2)
        if alpha is None:
            if fresh:
                message = "line search failed along the steepest descent"
                converged = gn <= 1e3 * gtol
                nit -= 1
                break
            H = np.eye(n)
            fresh = True
            continue
        g_new, x_new = ex
        s = alpha * d
        y = g_new - g
        sy = float(s @ y)
        if sy > 1e-300:
            if fresh:
                H = (sy / float(y @ y)) * np.eye(n)
            Hy = H @ y
            if update == "bfgs":
                rho = 1.0 / sy
                V = np.eye(n) - rho * np.outer(s, y)
                H = V @ H @ V.T + rho * np.outer(s, s)
            else:
                yHy = float(y @ Hy)
                H = H + np.outer(s, s) / sy - (np.outer(Hy, Hy) / yHy if yHy > 0 else 0.0)
            fresh = False
            since += 1
            if restart and since >= restart:
                fresh, since = True, 0
        df = f - f_new
        u, f, g, x = u + s, f_new, g_new, x_new
        history.append(f)
        if df <= ftol * max(abs(f), abs(f + df), 1.0):
            message, converged = "relative reduction of the objective below tolerance", True
            break
    return OptimizeResult(x, f, nit, nfev, converged, message, tuple(history), update, time.perf_counter() - t0)


def _scipy(fun: FunGrad, x0, bounds, method: str, max_iter: int, gtol: float, ftol: float) -> OptimizeResult:
    import scipy.optimize as so

    t0 = time.perf_counter()
    history: list[float] = []
    cache: dict[str, Any] = {"n": 0}

    def fg(x):
        cache["n"] += 1
        f, g = fun(x)
        if not math.isfinite(f):
            return 1e300, np.zeros_like(x)
        return f, g

    def cb(intermediate_result):
        history.append(float(intermediate_result.fun))

    x0 = np.asarray(x0, float)
    f0, _ = fg(x0)
    history.append(f0)
    if method == "lbfgsb":
        res = so.minimize(fg, x0, jac=True, method="L-BFGS-B", bounds=bounds, callback=cb,
                          options={"maxiter": max_iter, "gtol": gtol, "ftol": ftol, "maxcor": 20})
    else:
        res = so.minimize(fg, x0, jac=True, method="SLSQP", bounds=bounds, callback=cb,
                          options={"maxiter": max_iter, "ftol": ftol})
    x = np.asarray(res.x, float)
    f = float(res.fun)
    return OptimizeResult(x, f, int(res.nit), int(cache["n"]), bool(res.success), str(res.message), tuple(history),
                          method, time.perf_counter() - t0)


def _lbfgsb_jit(fun: FunGrad, x0, bounds, max_iter: int, gtol: float, ftol: float, m: int = 20) -> OptimizeResult:
    from ._plbfgs import STATUS_MESSAGES, fo_fg, plbfgs

    t0 = time.perf_counter()
    x0 = np.asarray(x0, float)
    lo, hi = _bounds_arrays(bounds, x0.size)
    spec = fun.jit_objective() if callable(getattr(fun, "jit_objective", None)) else None
    fo_data = None
    if spec is not None:
        fg, fo_data = spec
        if fg is not fo_fg:
            raise ValueError("jit_objective: only the FO kernel (_plbfgs.fo_fg) runs compiled")
    compiled = fo_data is not None

    def pyfg(x, g):
        f, gr = fun(np.array(x))
        f = float(f)
        gr = np.asarray(gr, float)
        if not (math.isfinite(f) and np.all(np.isfinite(gr))):
            g[:] = 0.0
            return math.inf
        g[:] = gr
        return f

    x, f, nit, nfev, status, hist = plbfgs(pyfg, x0, lo, hi, fo_data=fo_data, m=m, max_iter=max_iter, gtol=gtol,
                                           ftol=ftol)
    if compiled and hasattr(fun, "nfev"):
        fun.nfev += nfev
    return OptimizeResult(x, f, nit, nfev, status in (1, 2), STATUS_MESSAGES[status], tuple(float(h) for h in hist),
                          "lbfgsbjit", time.perf_counter() - t0)


def _trf(residuals, x0, bounds, max_iter: int, gtol: float, ftol: float) -> OptimizeResult:
    import scipy.optimize as so

    t0 = time.perf_counter()
    x0 = np.asarray(x0, float)
    lo, hi = _bounds_arrays(bounds, x0.size)
    cache: dict[str, Any] = {"x": None, "n": 0}
    history: list[float] = []

    def both(x):
        if cache["x"] is None or not np.array_equal(cache["x"], x):
            r, J = residuals(x)
            cache["n"] += 1
            cache["x"], cache["r"], cache["J"] = x.copy(), r, J
            f = float(r @ r)
            if not history or f < history[-1]:
                history.append(f)
        return cache["r"], cache["J"]

    x0 = np.clip(x0, lo, hi)
    fin = np.isfinite(lo) & np.isfinite(hi)
    inside = x0.copy()
    span = hi[fin] - lo[fin]
    inside[fin] = np.clip(x0[fin], lo[fin] + 1e-12 * span, hi[fin] - 1e-12 * span)
    res = so.least_squares(lambda x: both(x)[0], inside, jac=lambda x: both(x)[1], bounds=(lo, hi), method="trf",
                           x_scale="jac", ftol=max(ftol, 1e-15), xtol=1e-15, gtol=max(gtol, 1e-15),
                           max_nfev=max_iter)
    x = np.asarray(res.x, float)
    r, _ = residuals(x)
    f = float(r @ r)
    return OptimizeResult(x, f, int(res.nfev), int(cache["n"]), bool(res.success), str(res.message), tuple(history),
                          "trf", time.perf_counter() - t0)


def minimize(fun: FunGrad, x0: Sequence[float], bounds=None, method: str = "lbfgsb", *, max_iter: int = 500,
             gtol: float = 1e-9, ftol: float = 1e-13, residuals=None) -> OptimizeResult:
    """Minimize ``fun(x) -> (f, g)`` from ``x0`` within box ``bounds`` (pairs, None = open).

    ``method``: one of :data:`OPTIMIZERS`. ``gtol`` bounds the largest gradient entry at
    convergence, ``ftol`` the relative reduction of ``f`` per iteration. ``residuals(x) ->
    (r, J)`` (with ``f = r @ r``) is needed by ``"trf"`` and ignored otherwise.
    """
    key = str(method).strip().lower().replace("-", "")
    if key not in OPTIMIZERS:
        raise ValueError(f"unknown optimizer {method!r}; valid optimizers: {', '.join(OPTIMIZERS)}")
    if not (isinstance(max_iter, (int, np.integer)) and max_iter >= 1):
        raise ValueError(f"max_iter must be a whole number >= 1, got {max_iter!r}")
    if key == "trf":
        if residuals is None:
            raise ValueError("the trf optimizer needs the residuals and their Jacobian (residuals=...)")
        return _trf(residuals, x0, bounds, int(max_iter), gtol, ftol)
    if key == "lbfgsbjit":
        return _lbfgsb_jit(fun, x0, bounds, int(max_iter), gtol, ftol)
    if key in ("dfp", "bfgs"):
        return dfp(fun, x0, bounds, max_iter=int(max_iter), gtol=gtol, ftol=ftol, update=key)
    return _scipy(fun, x0, bounds, key, int(max_iter), gtol, ftol)
