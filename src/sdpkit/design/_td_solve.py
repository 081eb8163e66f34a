"""Solvers of the time-domain design for a response that is linear in the free coefficients.

With the denominator fixed, the simulated response is ``y = P theta`` (``P`` stacks the
regressors of every design input, each row scaled by its class weight / scale) and the
error ``e = P theta - r`` is affine in ``theta``. Then

- min-max (eqs. 1-15..1-17): ``min eta  s.t.  -eta <= P theta - r <= eta`` is a linear
  program (the narrowest zone that holds both responses at every instant);
- L1 (eq. 1-19): ``min sum t_k  s.t.  -t <= P theta - r <= t`` is a linear program;
- L2: ``min ||P theta - r||^2`` is a linear least-squares problem;

each with an optional linear equality ``g @ theta = val`` (the gain rule). The LPs are
solved by HiGHS (``scipy.optimize.linprog``) in an orthonormal basis of the columns of
``P`` (its SVD), so an ill-conditioned regressor (smooth, shifted copies of one signal)
never reaches the LP solver; the result is mapped back exactly.

:func:`epigraph_nlp` solves the same min-max problem as a general nonlinear program
(SLSQP on the epigraph form, no use of linearity): the slow, independent check.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    import scipy.linalg as sla
    import scipy.optimize as opt
    import scipy.sparse as sp
else:  # imported on first use: a project that only names a designer method pays nothing
    from .._lazy import lazy_module

    sla = lazy_module("scipy.linalg")
    sp = lazy_module("scipy.sparse")
    opt = lazy_module("scipy.optimize")

__all__ = ["LinearSolution", "CRITERIA", "solve_linear", "epigraph_nlp", "criterion_value", "constrained_lstsq"]

#: the design criteria (error measures over the sampling instants)
CRITERIA = ("minmax", "l1", "l2")

_HIGHS = {"primal_feasibility_tolerance": 1e-10, "dual_feasibility_tolerance": 1e-10}


@dataclass(frozen=True, eq=False)
class LinearSolution:
    """``theta`` minimizing the criterion of ``P theta - r``; ``value`` is that minimum
    (max |e|, sum |e| or sum e^2), ``solver`` what found it."""

    theta: np.ndarray
    value: float
    solver: str
    iterations: int = 0


def criterion_value(e: np.ndarray, criterion: str) -> float:
    """max |e| (minmax), sum |e| (l1) or sum e^2 (l2); inf if e is not finite."""
    e = np.asarray(e, float)
    if not np.all(np.isfinite(e)):
        return float("inf")
    if criterion == "minmax":
        return float(np.max(np.abs(e))) if e.size else 0.0
    if criterion == "l1":
        return float(np.sum(np.abs(e)))
    if criterion == "l2":
        return float(np.sum(e * e))
    raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")


def _basis(P: np.ndarray):
    """SVD basis: P = U S V^T; returns (U_r, map_r, V_0) with theta = map_r @ c + V_0 @ z."""
    U, s, Vt = np.linalg.svd(P, full_matrices=False)
    tol = max(P.shape) * np.finfo(float).eps * (s[0] if s.size else 0.0)
    r = int(np.sum(s > tol))
    Ur = U[:, :r]
    Mr = Vt[:r].T / s[:r]
    # directions of theta that do not change the response (rank deficiency)
    if Vt.shape[0] == P.shape[1]:
        V0 = Vt[r:].T
    else:
        V0 = sla.null_space(Vt[:r]) if r else np.eye(P.shape[1])
    return Ur, Mr, V0


def constrained_lstsq(P: np.ndarray, r: np.ndarray, eq: tuple[np.ndarray, float] | None = None) -> np.ndarray:
    """``argmin ||P theta - r||`` subject to ``g @ theta = val`` (null-space method)."""
    if eq is None:
        theta, *_ = sla.lstsq(P, r)
        return theta
    g, val = eq
    g = np.asarray(g, float)
    ng = float(np.linalg.norm(g))
    if ng == 0:
        raise ValueError("the gain-rule row is zero; the equality cannot be imposed")
    gn = g / ng
    theta0 = gn * (val / ng)
    Q, _ = np.linalg.qr(np.column_stack([gn, np.eye(len(g))]))
    Z = Q[:, 1:len(g)]
    v, *_ = sla.lstsq(P @ Z, r - P @ theta0)
    return theta0 + Z @ v


def _qr_lstsq(P: np.ndarray, r: np.ndarray, eq) -> np.ndarray:
    """Least squares by Householder QR with no rank truncation (the gain rule by the
    null-space method): its residual is near the least one however ill-conditioned ``P``
    (backward stability), where a truncated solve drops directions at rounding level of the
    largest that still matter at the level of a near-exact fit."""
    p = P.shape[1]
    if eq is None:
        theta0, Z = np.zeros(p), np.eye(p)
    else:
        g = np.asarray(eq[0], float)
        ng = float(np.linalg.norm(g))
        if ng == 0:
            raise ValueError("the gain-rule row is zero; the equality cannot be imposed")
        gn = g / ng
        theta0 = gn * (eq[1] / ng)
        Qg, _ = np.linalg.qr(np.column_stack([gn, np.eye(p)]))
        Z = Qg[:, 1:p]
    Q, R = np.linalg.qr(P @ Z)
    d = np.abs(np.diag(R))
    if not d.size or not np.all(d > 0) or not np.all(np.isfinite(d)):
        return constrained_lstsq(P, r, eq)
    v = sla.solve_triangular(R, Q.T @ (r - P @ theta0))
    return theta0 + Z @ v


def _lp(c, A_ub, b_ub, A_eq, b_eq, bounds):
    res = opt.linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs", options=_HIGHS)
    if res.status != 0:
        raise ValueError(f"the linear program of the design failed: {res.message}")
    return res


#: min-max: samples in the first constraint subset, and at most this many added per round
_SUBSET = 1000
_ADD = 500


def _minmax(P: np.ndarray, r: np.ndarray, eq) -> LinearSolution:
    """The min-max design, solved so that its accuracy does not depend on the horizon.

    Two things limit an LP solved directly over every sample: its feasibility tolerance is
    absolute, so where the optimal error is 1e-7 of the response (20,000 samples of a smooth
    input) the optimum is found to only about 1e-4 of itself; and its size grows with the
    samples. So the LP in the SVD basis of the response comes first (it keeps exact fits
    with small coefficients), a least-squares solution (truncated, or by untruncated QR)
    replaces it where better, and an LP solves for the correction, whose targets (the residual) are then O(1) after scaling; a second pass
    recentres at that answer. Each pass generates constraints: the LP runs over a subset of
    the samples (evenly spaced plus the largest residuals), the full residual is checked,
    and the most violated samples are added until none exceeds the subset's optimum. The
    optimum is exact for the whole horizon (a min-max optimum is fixed by p + 1 active
    samples); ``iterations`` counts the LP solver's iterations over all rounds. The LP is
    posed in the (column-scaled) coefficients, see :func:`_coefficient_lp`.
    """
    M, p = P.shape
    # a candidate replaces the current answer only if it is better by more than rounding
    # (1e3 eps of the targets): at rounding level the SVD-basis answer, whose coefficients
    # stay small, is kept (an exact fit with huge coefficients simulates worse)
    floor = 1e3 * np.finfo(float).eps * float(np.max(np.abs(r)))
    sol, rounds, its = _generated(P, r, eq, lambda Ps, rs, e: _full_lp(Ps, rs, "minmax", e))
    theta, best = sol.theta, sol.value
    for ls in (constrained_lstsq(P, r, eq), _qr_lstsq(P, r, eq)):
        val = criterion_value(P @ ls - r, "minmax")
        if val < best - floor:
            theta, best = ls, val
    eq0 = None if eq is None else (eq[0], 0.0)
    for _pass in range(3):
        res = r - P @ theta
        if not np.max(np.abs(res)) > 0.0:
            break
        try:
            sol, n_r, n_it = _generated(P, res, eq0, _coefficient_lp)
        except ValueError:
            # a correction is a refinement: where the coefficients are too ill-conditioned
            # for the LP solver (about 1e30 at 20 coefficients) the answer so far stands
            break
        rounds, its = rounds + n_r, its + n_it
        cand = theta + sol.theta
        val = criterion_value(P @ cand - r, "minmax")
        if not val < best - floor:
            break
        theta, best = cand, val
    return LinearSolution(theta, best, f"highs-lp (minmax, centred, {rounds} rounds)", its)


def _generated(P: np.ndarray, res: np.ndarray, eq, solve):
    """Constraint generation: ``solve`` (an LP on a subset of rows) over a growing subset
    of the samples until no sample's error exceeds the subset's optimum. Returns the last
    solution (its ``theta`` and its ``value`` over every sample), rounds, LP iterations."""
    M, p = P.shape
    scale = float(np.max(np.abs(res)))
    S = np.unique(np.concatenate([np.linspace(0, M - 1, min(M, _SUBSET)).round().astype(np.int64),
                                  np.argsort(np.abs(res))[-min(M, 4 * p + 4):]]))
    rounds = its = 0
    while True:
        rounds += 1
        sol = solve(P[S], res[S], eq)
        its += sol.iterations
        e = P @ sol.theta - res
        viol = np.nonzero(np.abs(e) > sol.value * (1.0 + 1e-9) + 1e-14 * scale)[0]
        new = np.setdiff1d(viol, S)
        if new.size == 0 or S.size == M:
            return LinearSolution(sol.theta, criterion_value(e, "minmax"), sol.solver, its), rounds, its
        S = np.union1d(S, new[np.argsort(np.abs(e[new]))[-_ADD:]])


def _coefficient_lp(P: np.ndarray, r: np.ndarray, eq) -> LinearSolution:
    """min-max LP in the coefficients themselves (columns scaled to norm sqrt(M), targets
    to max 1): no rank truncation, so directions whose singular values are at rounding
    level of the largest (shifted copies of one smooth response) stay available to the
    correction, where they matter at the level of the optimal error."""
    M, p = P.shape
    cn = np.linalg.norm(P, axis=0)
    cn[cn == 0] = 1.0
    cs = math.sqrt(M)
    Ps = P / cn * cs
    rs = float(np.max(np.abs(r))) or 1.0
    rr = r / rs
    one = np.ones((M, 1))
    A_ub = sp.csr_matrix(np.vstack([np.hstack([Ps, -one]), np.hstack([-Ps, -one])]))
    b_ub = np.concatenate([rr, -rr])
    cost = np.zeros(p + 1)
    cost[-1] = 1.0
    A_eq = b_eq = None
    if eq is not None:
        g = np.asarray(eq[0], float) / cn * cs
        gs = float(np.max(np.abs(g))) or 1.0
        A_eq = np.concatenate([g / gs, [0.0]]).reshape(1, -1)
        b_eq = np.array([eq[1] / gs / rs])
    res = _lp(cost, A_ub, b_ub, A_eq, b_eq, [(None, None)] * p + [(0.0, None)])
    theta = res.x[:p] / cn * cs * rs
    it = int(getattr(res, "nit", 0) or 0)
    return LinearSolution(theta, criterion_value(P @ theta - r, "minmax"), "highs-lp (minmax, coefficients)", it)


def solve_linear(P: np.ndarray, r: np.ndarray, criterion: str, eq: tuple[np.ndarray, float] | None = None) -> LinearSolution:
    """Minimize the criterion of ``P theta - r`` (optionally with ``g @ theta = val``) exactly."""
    P = np.asarray(P, float)
    r = np.asarray(r, float).ravel()
    if P.ndim != 2 or P.shape[0] != r.shape[0]:
        raise ValueError(f"regressor of shape {P.shape} does not match {r.shape[0]} targets")
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(r))):
        raise ValueError("the design regressors or targets are not finite")
    if criterion not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {criterion!r}")
    if criterion == "l2":
        theta = constrained_lstsq(P, r, eq)
        return LinearSolution(theta, criterion_value(P @ theta - r, "l2"), "lstsq")
    if criterion == "minmax":
        return _minmax(P, r, eq)
    return _full_lp(P, r, criterion, eq)


def _full_lp(P: np.ndarray, r: np.ndarray, criterion: str, eq) -> LinearSolution:
    """The LP over every row of ``P`` (min-max or L1), in the scaled SVD basis."""
    M, p = P.shape
    Ur, Mr, V0 = _basis(P)
    k, k0 = Ur.shape[1], V0.shape[1]
    # well-scaled LP data: orthonormal columns times sqrt(M) (entries O(1)), targets / max|r|
    cs = math.sqrt(M)
    rs = float(np.max(np.abs(r))) or 1.0
    Q = Ur * cs
    rr = r / rs
    if eq is not None:
        g, val = eq
        g = np.asarray(g, float)
        geq = np.concatenate([g @ Mr * cs, g @ V0]) if k0 else g @ Mr * cs
        gscale = float(np.max(np.abs(geq))) or 1.0
        geq = geq / gscale
        val = val / gscale
    I = sp.identity(M, format="csr")
    if criterion == "minmax":
        # variables [c (k), z (k0), eta]
        Qs = sp.csr_matrix(Q)
        Z0 = sp.csr_matrix((M, k0))
        one = sp.csr_matrix(np.ones((M, 1)))
        A_ub = sp.vstack([sp.hstack([Qs, Z0, -one]), sp.hstack([-Qs, Z0, -one])], format="csr")
        b_ub = np.concatenate([rr, -rr])
        cost = np.zeros(k + k0 + 1)
        cost[-1] = 1.0
        A_eq = b_eq = None
        if eq is not None:
            A_eq = np.concatenate([geq, [0.0]]).reshape(1, -1)
            b_eq = np.array([val / rs])
        bounds = [(None, None)] * (k + k0) + [(0.0, None)]
        res = _lp(cost, A_ub, b_ub, A_eq, b_eq, bounds)
        x = res.x
        coef, z = x[:k], x[k:k + k0]
    else:  # l1: variables [c (k), z (k0), t (M)]
        Qs = sp.csr_matrix(Q)
        Z0 = sp.csr_matrix((M, k0))
        A_ub = sp.vstack([sp.hstack([Qs, Z0, -I]), sp.hstack([-Qs, Z0, -I])], format="csr")
        b_ub = np.concatenate([rr, -rr])
        cost = np.concatenate([np.zeros(k + k0), np.ones(M)])
        A_eq = b_eq = None
        if eq is not None:
            A_eq = np.concatenate([geq, np.zeros(M)]).reshape(1, -1)
            b_eq = np.array([val / rs])
        bounds = [(None, None)] * (k + k0) + [(0.0, None)] * M
        res = _lp(cost, A_ub, b_ub, A_eq, b_eq, bounds)
        x = res.x
        coef, z = x[:k], x[k:k + k0]
    theta = (Mr @ coef) * (rs * cs)
    if k0:
        theta = theta + V0 @ z * rs
    it = int(getattr(res, "nit", 0) or 0)
    return LinearSolution(theta, criterion_value(P @ theta - r, criterion), f"highs-lp ({criterion})", it)


def epigraph_nlp(P: np.ndarray, r: np.ndarray, eq: tuple[np.ndarray, float] | None = None,
                 theta0: np.ndarray | None = None, *, maxiter: int = 500, ftol: float = 1e-12) -> LinearSolution:
    """The min-max design as a general nonlinear program: SLSQP on the epigraph form
    ``min eta  s.t.  eta - (P theta - r) >= 0,  eta + (P theta - r) >= 0`` (eqs. 1-16, 1-17).

    It does not exploit linearity beyond handing SLSQP the constraint Jacobian; it is the
    slow, independent check of :func:`solve_linear` (and the benchmark's baseline).
    ``theta0`` defaults to zero; eta starts at the error of ``theta0``.
    """
    P = np.asarray(P, float)
    r = np.asarray(r, float).ravel()
    M, p = P.shape
    # same column scaling for SLSQP's sake (a diagonal change of variables only)
    cn = np.linalg.norm(P, axis=0)
    cn[cn == 0] = 1.0
    Ps = P / cn
    rs = float(np.max(np.abs(r))) or 1.0
    rr = r / rs
    th0 = np.zeros(p) if theta0 is None else np.asarray(theta0, float) * cn / rs
    x0 = np.concatenate([th0, [float(np.max(np.abs(Ps @ th0 - rr)))]])
    ones = np.ones((M, 1))
    J = np.vstack([np.hstack([-Ps, ones]), np.hstack([Ps, ones])])
    cons = [{"type": "ineq",
             "fun": lambda x: np.concatenate([x[-1] - (Ps @ x[:-1] - rr), x[-1] + (Ps @ x[:-1] - rr)]),
             "jac": lambda x: J}]
    if eq is not None:
        g, val = eq
        gs = np.asarray(g, float) / cn
        cons.append({"type": "eq", "fun": lambda x: np.array([gs @ x[:-1] - val / rs]),
                     "jac": lambda x: np.concatenate([gs, [0.0]]).reshape(1, -1)})
    cost = np.zeros(p + 1)
    cost[-1] = 1.0
    res = opt.minimize(lambda x: x[-1], x0, jac=lambda x: cost, constraints=cons, method="SLSQP",
                   options={"maxiter": maxiter, "ftol": ftol})
    theta = res.x[:-1] / cn * rs
    return LinearSolution(theta, criterion_value(P @ theta - r, "minmax"), f"slsqp-epigraph ({res.message})",
                          int(res.nit))
