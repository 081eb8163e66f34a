"""The time-domain design problem on a weighted set of input classes: the exact numerator
solve for fixed poles and the nonlinear searches over the free poles (min-max epigraph
SLSQP, L2 and smoothed L1 by L-BFGS-B).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Mapping, Sequence

import numpy as np

if TYPE_CHECKING:
    import scipy.signal as sig
else:  # imported on first use (about 1 s; only the nonlinear pole searches filter with it)
    from .._lazy import lazy_module

    sig = lazy_module("scipy.signal")

from .. import kernels
from ..model import DiscreteModel
from ..systems import LTISystem, pair_conjugates, zpk_to_ss
from ._td_solve import solve_linear
from ._zpk2sos import zpk2sos_nearest
from .cascade import Cascade


# ---- the design problem on a weighted set of classes ---------------------------------------
@dataclass(frozen=True, eq=False)
class _Data:
    """Per design input: samples, exact response and row scale (weight / RMS)."""

    u: tuple[np.ndarray, ...]
    r: tuple[np.ndarray, ...]
    scale: tuple[float, ...]

    @property
    def target(self) -> np.ndarray:
        return np.concatenate([s * r for r, s in zip(self.r, self.scale)])


def _data(targets: Sequence[tuple[np.ndarray, np.ndarray]], weights: Sequence[float], normalize: bool) -> _Data:
    us, rs, sc = [], [], []
    for (u, r), w in zip(targets, weights):
        rms = float(np.sqrt(np.mean(r * r))) if normalize else 1.0
        us.append(u)
        rs.append(r)
        sc.append(float(w) / max(rms, 1e-300))
    return _Data(tuple(us), tuple(rs), tuple(sc))


def _poly_roots(b: np.ndarray) -> np.ndarray:
    """Roots in z of ``b[0] z^d + ... + b[d]`` (``b`` ascending in ``x = z^-1``).

    Leading coefficients below ``1e-12 max|b|`` are zeros at infinity (dropped). When
    the leading coefficient is the smaller end, the roots are found in ``x`` (reversed
    polynomial) and inverted, so a small ``b[0]`` never spoils the O(1) roots.
    """
    b = np.asarray(b, float)
    big = float(np.max(np.abs(b))) if b.size else 0.0
    if big == 0.0:
        raise ValueError("the design gave a zero numerator (the exact responses are zero); nothing to model")
    k = 0
    while abs(b[k]) <= 1e-12 * big:
        k += 1
    b = b[k:]
    if len(b) <= 1:
        return np.zeros(0, complex)
    if abs(b[0]) >= abs(b[-1]):
        return np.roots(b).astype(complex)
    # roots in x = 1/z; x = 0 cannot occur (b[0] != 0 after trimming)
    xr = np.roots(b[::-1]).astype(complex)
    return 1.0 / xr


def _numerator_params(c: Cascade, beta: np.ndarray) -> np.ndarray:
    """Cascade parameters of the free numerator ``beta`` (ascending z^-1, ``beta[0] = A``).

    A (nearly) vanishing ``beta[0]`` is a zero at infinity, which eq. 1-2 cannot hold:
    it is kept as a far zero (``1e-10`` relative leading coefficient) in the parameters;
    the model itself is built from ``beta`` (:func:`_model_from`).
    """
    nzf = c.n_free_zeros
    if nzf == 0:
        return np.zeros(0)
    beta = np.array(beta, float)
    big = float(np.max(np.abs(beta)))
    if abs(beta[0]) < 1e-10 * big:
        beta[0] = math.copysign(1e-10 * big, beta[0] if beta[0] != 0 else 1.0)
    return c.zero_params(pair_conjugates(_poly_roots(beta), "zeros", tol=1e-7))


def _full_numerator(c: Cascade, beta: np.ndarray) -> np.ndarray:
    """Free numerator times the fixed factors (fixed zeros, zeros at z = 1), ascending x."""
    nfix = np.real(np.poly(c.fixed_zeros)) if len(c.fixed_zeros) else np.array([1.0])
    for _ in range(max(-c.integrators, 0)):
        nfix = np.convolve(nfix, [1.0, -1.0])
    return np.convolve(np.asarray(beta, float), nfix)


def _model_from(c: Cascade, theta: np.ndarray, beta: np.ndarray, T: float, sys: LTISystem, method: str,
                options: Mapping[str, Any], info: Mapping[str, Any]) -> DiscreteModel:
    """The DiscreteModel of the exact numerator polynomial and the cascade's poles.

    Built from the polynomial the design solved for (not from ``theta``), so a zero at
    infinity, which eq. 1-2 cannot hold, costs no accuracy.
    """
    b = _full_numerator(c, beta)
    poles = np.asarray(c.roots(theta)[1], complex)
    zs = _poly_roots(b)
    L = max(c.n_zeros, c.n_poles)
    big = float(np.max(np.abs(b)))
    k = 0
    while abs(b[k]) <= 1e-12 * big:
        k += 1
    zeros = np.concatenate([zs, np.zeros(L - c.n_zeros, complex)])
    poles = np.concatenate([poles, np.zeros(L - c.n_poles, complex)])
    zeros = pair_conjugates(zeros, "zeros", tol=1e-7)
    poles = pair_conjugates(poles, "poles", tol=1e-7)
    gain = float(b[k])
    A, B, C, D = zpk_to_ss(zeros, poles, gain)
    return DiscreteModel(A, B, C, D, float(T), method, dict(options), zeros=zeros, poles=poles, gain=gain,
                         system=sys, info=dict(info))


def _with_numerator(c: Cascade, theta: np.ndarray, beta: np.ndarray) -> np.ndarray:
    th = np.array(theta, float)
    th[:c.n_free_zeros] = _numerator_params(c, beta)
    if c.gain == "free":
        th[-1] = float(beta[0])
    return th


def _gain_row(c: Cascade, theta: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The steady-state rule as ``g @ beta = S`` for the free numerator ``beta``."""
    if c.gain != "steady-state":
        return None
    th0 = np.array(theta, float)
    th0[:c.n_free_zeros] = 0.0          # free numerator factors all 1
    A0 = c.gain_of(th0)                 # = S / rho, rho = R(1) without the free numerator
    if not (math.isfinite(A0) and A0 != 0):
        raise ValueError("the steady-state gain rule cannot be met: the denominator vanishes at z = 1 "
                         "(a free pole at z = 1); lower pole_radius below 1")
    rho = c.steady_state / A0
    return np.full(c.n_free_zeros + 1, rho), c.steady_state


def _difference_basis(nzf: int) -> np.ndarray:
    """``M`` with ``beta = M gamma`` for ``B(x) = sum_i gamma_i (1 - x)^i`` (ascending x)."""
    M = np.zeros((nzf + 1, nzf + 1))
    col = np.array([1.0])
    for i in range(nzf + 1):
        M[:len(col), i] = col
        col = np.convolve(col, [1.0, -1.0])
    return M


def _regressor_sections(c: Cascade, poles: np.ndarray) -> list[np.ndarray | None]:
    """The second-order sections of ``(1 - x)^i Nfix(x) / D(x)``, ``i = 0..NZ'`` (None: the
    identity, no zeros and no poles): the same for every input, so computed once."""
    fz = list(np.asarray(c.fixed_zeros, complex)) + [1.0 + 0j] * max(-c.integrators, 0)
    out: list[np.ndarray | None] = []
    for i in range(c.n_free_zeros + 1):
        zs = np.array(fz + [1.0 + 0j] * i, complex)
        if len(zs) == 0 and len(poles) == 0:
            out.append(None)
        else:
            out.append(np.ascontiguousarray(zpk2sos_nearest(zs, np.asarray(poles, complex), 1.0)))
    return out


def _free_regressors(sections: list[np.ndarray | None], u: np.ndarray) -> np.ndarray:
    """Columns ``(1 - q^-1)^i Nfix(q^-1) / D(q^-1) u``, ``i = 0..NZ'``: the response of
    the free numerator ``(1 - x)^i`` in the difference basis (well conditioned, unlike
    the shifts ``q^-i``), each by its second-order sections (:func:`_regressor_sections`)."""
    V = np.empty((len(u), len(sections)))
    uu = np.ascontiguousarray(u, dtype=float)
    for i, sos in enumerate(sections):
        if sos is None:
            V[:, i] = uu
            continue
        v, bad = kernels.sos_filter(sos, uu)
        if bad >= 0:
            raise ValueError("the fixed denominator makes the design regressors overflow over this horizon "
                             "(poles far outside the unit circle); shorten t_final")
        V[:, i] = v
    return V


def _numerator_problem(c: Cascade, theta: np.ndarray, data: _Data):
    """``(P, r, eq, M)``: for the denominator of ``theta`` the scaled error is
    ``P gamma - r``, the gain rule ``eq = (g, S)`` and the free numerator ``M gamma``."""
    poles = c.roots(theta)[1]
    sections = _regressor_sections(c, poles)
    P = np.vstack([s * _free_regressors(sections, u) for u, s in zip(data.u, data.scale)])
    M = _difference_basis(c.n_free_zeros)
    row = _gain_row(c, theta)
    eq = None if row is None else (row[0] @ M, row[1])
    return P, data.target, eq, M


def _numerator_design(c: Cascade, theta: np.ndarray, data: _Data, criterion: str):
    """The exact (LP / least-squares) free numerator for the denominator of ``theta``."""
    P, r, eq, M = _numerator_problem(c, theta, data)
    sol = solve_linear(P, r, criterion, eq)
    beta = M @ sol.theta
    return _with_numerator(c, theta, beta), beta, sol


def _stacked_error(c: Cascade, theta: np.ndarray, data: _Data, grad: bool = False):
    """Scaled errors ``s (y - r)`` over all design inputs (and ``d/dtheta``, (M, P))."""
    if grad:
        b, a, db, da = c.polynomials(theta, grad=True)
    else:
        b, a = c.polynomials(theta)
    es, Js = [], []
    for u, r, s in zip(data.u, data.r, data.scale):
        y = sig.lfilter(b, a, u)
        es.append(s * (y - r))
        if grad:
            J = np.empty((len(u), c.n_params))
            for j in range(c.n_params):
                J[:, j] = sig.lfilter(db[j], a, u) - sig.lfilter(da[j], a, y)
            Js.append(s * J)
    e = np.concatenate(es)
    if not grad:
        return e
    return e, np.vstack(Js)


# ---- the nonlinear program (free poles) ------------------------------------------------------
def _nlp_minmax(c: Cascade, theta0: np.ndarray, data: _Data, max_iter: int):
    """min eta s.t. -eta <= s (y(theta) - r) <= eta, theta in the cascade's box (SLSQP, epigraph)."""
    from scipy.optimize import minimize

    e0 = _stacked_error(c, theta0, data)
    sc = float(np.max(np.abs(e0))) or 1.0
    P = c.n_params
    cache: dict[str, Any] = {}

    def ev(x):
        key = x.tobytes()
        if cache.get("key") != key:
            th = c.clip(x[:P])
            with np.errstate(all="ignore"):
                e, J = _stacked_error(c, th, data, grad=True)
            if not (np.all(np.isfinite(e)) and np.all(np.isfinite(J))):
                e = np.full_like(e, 1e6)
                J = np.zeros_like(J)
            cache.update(key=key, e=e / sc, J=J / sc)
        return cache["e"], cache["J"]

    def cons(x):
        e, _ = ev(x)
        return np.concatenate([x[-1] - e, x[-1] + e])

    def cjac(x):
        _, J = ev(x)
        one = np.ones((J.shape[0], 1))
        return np.vstack([np.hstack([-J, one]), np.hstack([J, one])])

    cost = np.zeros(P + 1)
    cost[-1] = 1.0
    x0 = np.concatenate([theta0, [1.0]])
    res = minimize(lambda x: x[-1], x0, jac=lambda x: cost, method="SLSQP",
                   bounds=c.bounds + [(0.0, None)], constraints=[{"type": "ineq", "fun": cons, "jac": cjac}],
                   options={"maxiter": max_iter, "ftol": 1e-12})
    return c.clip(res.x[:P]), f"slsqp-epigraph ({res.nit} iterations: {res.message})"


def _nlp_smooth(c: Cascade, theta0: np.ndarray, data: _Data, criterion: str, max_iter: int):
    """L2: sum e^2; L1: sum sqrt(e^2 + eps^2) with eps decreasing; L-BFGS-B in the box."""
    from . import optimizers

    e0 = _stacked_error(c, theta0, data)
    sc = float(np.max(np.abs(e0))) or 1.0
    th = np.array(theta0, float)
    note = []
    eps_list = (None,) if criterion == "l2" else (1e-2, 1e-3, 1e-4, 1e-5)
    for eps in eps_list:
        def fun(x, eps=eps):
            with np.errstate(all="ignore"):
                e, J = _stacked_error(c, c.clip(x), data, grad=True)
            e = e / sc
            J = J / sc
            if not (np.all(np.isfinite(e)) and np.all(np.isfinite(J))):
                return float("inf"), np.zeros(c.n_params)
            if eps is None:
                return float(e @ e), 2.0 * (J.T @ e)
            q = np.sqrt(e * e + eps * eps)
            return float(np.sum(q - eps)), J.T @ (e / q)

        res = optimizers.minimize(fun, th, c.bounds, "lbfgsb", max_iter=max_iter, gtol=1e-12, ftol=1e-14)
        if np.isfinite(res.fun):
            th = c.clip(res.x)
        note.append(f"{res.nit}")
    what = "l-bfgs-b (sum of squares)" if criterion == "l2" else "l-bfgs-b (smoothed |e|, eps 1e-2..1e-5)"
    return th, f"{what}, {'+'.join(note)} iterations"
