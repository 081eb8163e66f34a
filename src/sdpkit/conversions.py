"""Discrete back to continuous (``d2c``) and resampling (``d2d``).

``d2c(model, method)`` inverts the registry's discretizations exactly, on the state space
(so the state coordinates are kept and ``d2c(discretize(G, T, m), m)`` returns G's own
matrices):

- ``zoh``: ``[[A, B], [0, 0]] = logm([[Ad, Bd], [0, I]]) / T`` (principal logarithm), C and
  D unchanged. Refused when Ad has an eigenvalue at z = 0 or on the negative real axis: no
  real continuous system has such a zero-order-hold equivalent (harold's ``undiscretize``
  takes ``logm`` regardless and returns a complex or wrong system there). An eigenvalue
  whose angle is near pi is aliasing: the principal branch is returned with a warning.
- ``foh`` (triangle hold): ``A = logm(Ad)/T``; B and D from the hold's integrals, which are
  linear in B (``Bd = (M1 - M2 + Ad M2) B``, ``Dd = D + C M2 B``).
- ``tustin`` (optional ``prewarp`` in rad/s), ``forward-euler``, ``backward-euler``,
  ``gbt`` (``alpha``): the generalized bilinear transform inverted in closed form:
  with ``E = alpha Ad + (1 - alpha) I``, ``A = (Ad - I) E^-1 / T'``, ``B = E^-1 Bd / T'``,
  ``C = Cd E^-1``, ``D = Dd - alpha C Bd``. E singular (Tustin: an eigenvalue at z = -1;
  backward Euler: an eigenvalue at z = 0, harold's hard case) is refused; E nearly
  singular (condition number above 1e10) warns.
- ``matched`` (SISO): poles and zeros mapped back by ``s = log(z)/T``, the zeros at z = -1
  that ``excess_zeros`` added dropped, the gain chosen so that the forward method's gain
  rule holds. Real poles or zeros at z <= 0 are refused.
- ``sage`` is ``backward-euler`` (the same substitution).

``d2d(model, T_new, method)`` resamples through ``d2c`` and the registry's ``discretize``
with the same method; for ``zoh`` this is exact (``Ad_new = Ad^(T_new/T)`` on the
principal branch).
"""

from __future__ import annotations

import math
import warnings
from typing import Any

import numpy as np

from ._lazy import sla  # scipy.linalg, imported on first use (about 0.4 s)
from ._validate import check_period
from .model import DiscreteModel
from .systems import LTISystem, ss, zpk

__all__ = ["D2C_METHODS", "as_discrete", "d2c", "d2d"]

D2C_METHODS = ("zoh", "foh", "tustin", "matched", "forward-euler", "backward-euler", "gbt", "sage")
_ALIASES = {"bilinear": "tustin", "triangle": "foh", "euler-map": "forward-euler", "forward-diff": "forward-euler",
            "backward-diff": "backward-euler", "matched-z": "matched", "mpz": "matched", "report-sage": "sage"}

#: an eigenvalue of Ad with |z| below this (relative to max(1, ||Ad||)) counts as z = 0
_ZERO_TOL = 1e-12


def as_discrete(obj: Any) -> DiscreteModel:
    """A :class:`DiscreteModel` from a DiscreteModel, a scipy.signal dlti (``dt`` set) or a
    python-control discrete system (``dt > 0``)."""
    if isinstance(obj, DiscreteModel):
        return obj
    mod = type(obj).__module__ or ""
    if mod.startswith("scipy.signal"):
        dt = getattr(obj, "dt", None)
        if dt is None:
            raise ValueError("expected a discrete scipy.signal system (dt set), got a continuous one")
        s = obj.to_ss()
        return DiscreteModel(s.A, s.B, s.C, s.D, check_period(dt), "given")
    if mod.startswith("control"):
        dt = getattr(obj, "dt", 0)
        if dt in (0, None) or dt is True:
            raise ValueError(f"expected a discrete python-control system with a numeric dt > 0, got dt = {dt!r}")
        import control

        s = control.ss(obj)
        return DiscreteModel(s.A, s.B, s.C, s.D, check_period(dt), "given")
    if isinstance(obj, LTISystem):
        raise ValueError("expected a discrete model, got a continuous system (use sdpkit.discretize)")  # noqa: TRY004 (as scipy)
    raise TypeError(f"cannot make a discrete model from {type(obj).__name__}; give a sdpkit DiscreteModel, "
                    "a scipy.signal dlti or a python-control discrete system")


def _method_of(model: DiscreteModel, method: str | None) -> str:
    m = model.method if method is None else str(method).strip().lower().replace("_", "-")
    m = _ALIASES.get(m, m)
    if m not in D2C_METHODS:
        if method is None:
            raise ValueError(f"d2c: the model was made by {model.method!r}, which d2c cannot invert; "
                             f"name the method (one of {', '.join(D2C_METHODS)})")
        raise ValueError(f"d2c: unknown method {method!r}; valid: {', '.join(D2C_METHODS)}")
    return m


def d2c(model: Any, method: str | None = None, *, prewarp: float | None = None, alpha: float | None = None,
        excess_zeros: str | None = None, name: str | None = None) -> LTISystem:
    """The continuous system whose ``method`` discretization at ``model.T`` is ``model``.

    ``method`` defaults to the method that made the model (``zoh`` for a scipy or
    python-control model); ``prewarp``, ``alpha`` and ``excess_zeros`` default to the
    model's own options. See the module docstring for each inverse and its refusals.
    """
    dm = as_discrete(model)
    if method is None and dm.method == "given":
        method = "zoh"
    m = _method_of(dm, method)
    T = dm.T
    opts = dict(dm.options) if m == _ALIASES.get(dm.method, dm.method) else {}
    if prewarp is None:
        prewarp = opts.get("prewarp")
    if alpha is None:
        alpha = opts.get("alpha", 0.5)
    if excess_zeros is None:
        excess_zeros = opts.get("excess_zeros", "none")
    A, B, C, D = (np.array(dm.A), np.array(dm.B), np.array(dm.C), np.array(dm.D))
    label = name if name is not None else (dm.system.name if dm.system is not None else "")
    if m == "matched":
        return _matched_inverse(dm, T, excess_zeros, label)
    if m == "zoh":
        Ac, Bc = _zoh_inverse(A, B, T)
        Cc, Dc = C, D
    elif m == "foh":
        Ac, Bc, Cc, Dc = _foh_inverse(A, B, C, D, T)
    else:
        a = {"tustin": 0.5, "forward-euler": 0.0, "backward-euler": 1.0, "sage": 1.0}.get(m, alpha)
        if not (isinstance(a, (int, float)) and 0.0 <= float(a) <= 1.0):
            raise ValueError(f"d2c gbt: alpha must lie in [0, 1], got {a!r}")
        pw = prewarp if m in ("tustin", "gbt") else None
        Ac, Bc, Cc, Dc = _gbt_inverse(A, B, C, D, T, float(a), pw, m)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # an unstable continuous result is what the model says
        return ss(Ac, Bc, Cc, Dc, name=label)


def _check_log(Ad: np.ndarray, what: str) -> None:
    ev = np.linalg.eigvals(Ad) if Ad.size else np.zeros(0)
    scale = max(1.0, float(np.max(np.abs(Ad), initial=0.0)))
    if np.any(np.abs(ev) <= _ZERO_TOL * scale):
        raise ValueError(f"d2c {what}: the discrete model has an eigenvalue at z = 0 (a pure delay or a deadbeat "
                         "mode); no continuous system has this hold equivalent. Remove the delay states first, "
                         "or use a method that allows it (tustin, forward-euler)")
    neg = (np.abs(ev.imag) <= 1e-12 * np.maximum(1.0, np.abs(ev))) & (ev.real < 0)
    if np.any(neg):
        raise ValueError(f"d2c {what}: the discrete model has a real eigenvalue at z = {ev[neg][0].real:.6g} < 0, "
                         "on the negative real axis; its logarithm is not real, so no real continuous system "
                         "has this hold equivalent")
    ang = np.abs(np.angle(ev))
    if np.any(ang > math.pi * (1 - 1e-6)):
        warnings.warn(f"d2c {what}: an eigenvalue of the discrete model lies at the Nyquist frequency; the "
                      "principal logarithm is returned (the continuous pole is ambiguous)", UserWarning, stacklevel=3)


def _real_logm(M: np.ndarray, what: str) -> np.ndarray:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        L = sla.logm(M)
    L = np.asarray(L)
    if np.iscomplexobj(L):
        if np.max(np.abs(L.imag), initial=0.0) > 1e-8 * max(1.0, float(np.max(np.abs(L.real), initial=0.0))):
            raise ValueError(f"d2c {what}: the matrix logarithm is not real; no real continuous equivalent")
        L = L.real
    if not np.all(np.isfinite(L)):
        raise ValueError(f"d2c {what}: the matrix logarithm failed (an eigenvalue at or near z = 0)")
    return L


def _zoh_inverse(A: np.ndarray, B: np.ndarray, T: float):
    n, m = A.shape[0], B.shape[1]
    _check_log(A, "zoh")
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    M[n:, n:] = np.eye(m)
    L = _real_logm(M, "zoh") / T
    return L[:n, :n], L[:n, n:]


def _foh_inverse(A, B, C, D, T):
    n = A.shape[0]
    _check_log(A, "foh")
    Ac = _real_logm(A, "foh") / T
    em = np.zeros((3 * n, 3 * n))
    em[:n, :n] = Ac * T
    em[:n, n:2 * n] = np.eye(n) * T
    em[n:2 * n, 2 * n:] = np.eye(n)
    ms = sla.expm(em)
    M1, M2 = ms[:n, n:2 * n], ms[:n, 2 * n:]
    G = M1 - M2 + A @ M2
    if n and np.linalg.cond(G) > 1e12:
        raise ValueError("d2c foh: the hold's input map is singular at this T (a pole at a multiple of the "
                         "sampling frequency); the continuous B is not determined")
    Bc = np.linalg.solve(G, B) if n else np.zeros_like(B)
    Dc = D - C @ M2 @ Bc
    return Ac, Bc, C, Dc


def _gbt_inverse(A, B, C, D, T, alpha, prewarp, what):
    n = A.shape[0]
    if prewarp:
        if not (math.isfinite(prewarp) and 0 < prewarp < math.pi / T):
            raise ValueError(f"d2c {what}: prewarp must be a frequency in rad/s in (0, pi/T = {math.pi / T:.6g}), "
                             f"got {prewarp}")
        Tp = 2.0 * math.tan(prewarp * T / 2.0) / prewarp
    else:
        Tp = T
    E = alpha * A + (1.0 - alpha) * np.eye(n)
    if n:
        cond = np.linalg.cond(E)
        if not np.isfinite(cond) or cond > 1e14:
            where = {1.0: "z = 0 (backward Euler maps s = (z-1)/(T z): z = 0 is s = infinity)",
                     0.5: "z = -1 (Tustin maps z = -1 to s = infinity)"}.get(alpha, f"z = {-(1 - alpha) / alpha:g}")
            raise ValueError(f"d2c {what}: the discrete model has an eigenvalue at {where}; no continuous system "
                             "maps to it")
        if cond > 1e10:
            warnings.warn(f"d2c {what}: an eigenvalue of the discrete model is close to the point the inverse "
                          f"map sends to infinity (condition {cond:.3g}); the result may be inaccurate",
                          UserWarning, stacklevel=3)
        lu = sla.lu_factor(E)
        Ac = sla.lu_solve(lu, (A - np.eye(n)).T, trans=1).T / Tp  # (Ad - I) E^-1 (they commute)
        Bc = sla.lu_solve(lu, B) / Tp
        Cc = sla.lu_solve(lu, C.T, trans=1).T
    else:
        Ac, Bc, Cc = A, B, C
    Dc = D - alpha * Cc @ B
    return Ac, Bc, Cc, Dc


def _matched_inverse(dm: DiscreteModel, T: float, excess: str, name: str) -> LTISystem:
    if not dm.is_siso:
        raise ValueError("d2c matched needs a SISO model")
    if dm.zeros is None or dm.gain is None:
        raise ValueError("d2c matched: the zeros of this model could not be computed")
    zz = np.array(dm.zeros, dtype=complex)
    pz = np.array(dm.poles, dtype=complex)
    at_m1 = np.flatnonzero(np.abs(zz + 1) <= 1e-9)
    n_extra = len(at_m1) if excess in ("all", "all-but-one") else 0
    zz_all = zz
    zz = np.delete(zz, at_m1[:n_extra])
    for what, r in (("pole", pz), ("zero", zz)):
        bad = (np.abs(r.imag) <= 1e-12 * np.maximum(1.0, np.abs(r))) & (r.real <= 0)
        if np.any(bad):
            raise ValueError(f"d2c matched: a real {what} at z = {r[bad][0].real:.6g} <= 0 has no s = log(z)/T; "
                             "a zero at z = -1 from excess_zeros needs excess_zeros='all' or 'all-but-one'")
    zs, ps = np.log(zz) / T, np.log(pz) / T
    zs = np.where(np.abs(zz.imag) <= 1e-14, zs.real, zs)
    ps = np.where(np.abs(pz.imag) <= 1e-14, ps.real, ps)
    tol = 1e-12
    z0, p0 = np.abs(zs) <= tol, np.abs(ps) <= tol
    mult = int(z0.sum() - p0.sum())
    # the forward rule's discrete side, with the zeros at z = -1 it added
    dz0, dp0 = np.abs(zz_all - 1) <= 1e-12, np.abs(pz - 1) <= 1e-12
    hd_unit = np.prod(1 - zz_all[~dz0]) / np.prod(1 - pz[~dp0]) * T ** mult
    k = float(np.real(dm.gain * hd_unit * np.prod(-ps[~p0]) / np.prod(-zs[~z0])))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return zpk(zs, ps, k, name=name)


def d2d(model: Any, T: float, method: str | None = None, **options: Any) -> DiscreteModel:
    """``model`` resampled to the period ``T`` (s): ``discretize(d2c(model, method), T, method)``.

    ``options`` go to both conversions where they apply (``prewarp``, ``alpha``,
    ``excess_zeros``). For ``zoh`` the result is the exact zero-order-hold model at ``T``.
    """
    from .methods import discretize

    dm = as_discrete(model)
    T = check_period(T)
    m = _method_of(dm, "zoh" if method is None and dm.method == "given" else method)
    inv = {k: options[k] for k in ("prewarp", "alpha", "excess_zeros") if k in options}
    sys = d2c(dm, m, **inv)
    fwd = dict(dm.options) if m == _ALIASES.get(dm.method, dm.method) else {}
    fwd.update(options)
    return discretize(sys, T, m, **fwd)
