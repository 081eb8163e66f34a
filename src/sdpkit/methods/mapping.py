"""Mapping methods: hold equivalents, impulse invariance, the bilinear family, matched z.

- ``zoh``: zero-order-hold (step-invariant) equivalent, ``expm([[A, B], [0, 0]] T)``.
- ``foh``: triangle-hold (non-causal first-order hold, ramp-invariant) equivalent
  (Franklin, Powell and Workman, Digital Control of Dynamic Systems, 3rd ed., 6.3.2).
- ``impulse``: impulse invariance scaled by T, ``h_d[k] = T h(kT)`` with ``h(0^+)``
  at k = 0 (scipy's convention); needs a strictly proper system.
- ``tustin``, ``forward-euler``, ``backward-euler``, ``gbt``: one generalized bilinear
  transform ``s = (z - 1) / (T' (alpha z + 1 - alpha))`` applied to the state space,
  with ``T' = T`` or, for prewarping at ``w0``, ``T' = 2 tan(w0 T / 2) / w0`` so that
  the discrete response equals the continuous one at ``w0``.
- ``matched``: poles and finite zeros mapped by ``z = exp(s T)``, optional zeros at
  ``z = -1`` for the zeros at infinity, gain matched at DC (or, with poles or zeros at
  s = 0, the leading low-frequency behaviour ``lim H(s)/s^m`` against
  ``lim Hd(z)/((z-1)/T)^m``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from .._derived import substitution_zpk
from .._lazy import sla  # scipy.linalg, imported on first use (about 0.4 s)
from .._linalg import lu_factor, lu_solve
from ..model import DiscreteModel
from ..systems import LTISystem, zpk_to_ss
from . import Method, Option, register


def _zoh(sys: LTISystem, T: float, o: Mapping[str, Any]) -> DiscreteModel:
    n, m = sys.order, sys.n_inputs
    M = np.zeros((n + m, n + m))
    M[:n, :n] = sys.A
    M[:n, n:] = sys.B
    E = sla.expm(M * T)
    return DiscreteModel(E[:n, :n], E[:n, n:], sys.C, sys.D, T, "zoh", o, system=sys)


def _foh(sys: LTISystem, T: float, o: Mapping[str, Any]) -> DiscreteModel:
    n, m = sys.order, sys.n_inputs
    em = np.zeros((n + 2 * m, n + 2 * m))
    em[:n, :n] = sys.A * T
    em[:n, n:n + m] = sys.B * T
    em[n:n + m, n + m:] = np.eye(m)
    ms = sla.expm(em)
    ms11, ms12, ms13 = ms[:n, :n], ms[:n, n:n + m], ms[:n, n + m:]
    Bd = ms12 - ms13 + ms11 @ ms13
    Dd = sys.D + sys.C @ ms13
    return DiscreteModel(ms11, Bd, sys.C, Dd, T, "foh", o, system=sys)


def _impulse(sys: LTISystem, T: float, o: Mapping[str, Any]) -> DiscreteModel:
    if not np.allclose(sys.D, 0):
        raise ValueError("the impulse method needs a strictly proper system (D = 0, fewer zeros than poles)")
    Ad = sla.expm(sys.A * T)
    return DiscreteModel(Ad, Ad @ sys.B * T, sys.C, sys.C @ sys.B * T, T, "impulse", o, system=sys)


def prewarped_period(T: float, w0: float | None) -> float:
    """``T' = 2 tan(w0 T / 2) / w0`` (``T`` without prewarping). For ``w0 T`` below 1e-4
    the series ``T (1 + (w0 T)^2 / 12)`` is used: the closed form loses digits there and
    is 0/0 when ``w0 T / 2`` underflows (``w0 = 5e-324``), and prewarping at a frequency
    near zero is plain Tustin."""
    if not w0:
        return T
    x = w0 * T
    if abs(x) < 1e-4:
        return T * (1.0 + x * x / 12.0)
    return 2.0 * math.tan(x / 2.0) / w0


def gbt(sys: LTISystem, T: float, alpha: float, name: str, o: Mapping[str, Any], prewarp: float | None = None) -> DiscreteModel:
    """Generalized bilinear transform of the state space (scipy's 'gbt' layout)."""
    Tp = prewarped_period(T, prewarp)
    n = sys.order
    ima = np.eye(n) - alpha * Tp * sys.A
    try:
        lu = lu_factor(ima)
    except ValueError:
        raise ValueError(f"{name}: I - alpha T A is singular at T = {T}; the method is not defined here") from None
    if n and np.any(np.abs(np.diag(lu[0])) < 1e-14 * max(1.0, np.abs(ima).max())):
        raise ValueError(f"{name}: I - alpha T A is singular at T = {T}; the method is not defined here")
    Ad = lu_solve(lu, np.eye(n) + (1.0 - alpha) * Tp * sys.A)
    Bd = lu_solve(lu, Tp * sys.B)
    Cd = lu_solve(lu, sys.C.T, trans=1).T
    Dd = sys.D + alpha * sys.C @ Bd
    info = {}
    if name == "tustin" and sys.is_siso:
        info["listing"] = tustin_listing(sys, T, prewarp)
    zpk = substitution_zpk(sys.zeros, sys.poles, sys.gain, T, [1.0, -1.0], [alpha * Tp / T, (1.0 - alpha) * Tp / T]) \
        if sys.is_siso and sys.zeros is not None else None
    z, p, k = zpk if zpk is not None else (None, None, None)
    return DiscreteModel(Ad, Bd, Cd, Dd, T, name, o, zeros=z, poles=p, gain=k, system=sys, info=info)


def tustin_listing(sys: LTISystem, T: float, prewarp: float | None = None) -> dict[str, np.ndarray]:
    """The report's Tustin listing: ascending-z polynomials of N and D after
    s = (2/T')(z-1)/(z+1), multiplied through by (z+1)^n (n = denominator degree).

    Uses the coefficients as the user gave them (not normalized).
    """
    num, den = sys.source_tf if sys.source_tf is not None else (sys.num, sys.den)
    n = len(den) - 1
    Tp = prewarped_period(T, prewarp)
    c = 2.0 / Tp

    def sub(p_desc: np.ndarray) -> np.ndarray:
        asc = np.asarray(p_desc, float)[::-1]
        out = np.zeros(n + 1)
        for i, a in enumerate(asc):  # a * s^i
            term = np.array([a * c**i])
            for _ in range(i):
                term = np.convolve(term, [1.0, -1.0])
            for _ in range(n - i):
                term = np.convolve(term, [1.0, 1.0])
            out[n + 1 - len(term):] += term
        return out[::-1]  # ascending powers of z

    return {"num": sub(num), "den": sub(den)}


def _prewarp_check(w0: float, T: float) -> str | None:
    if not math.isfinite(w0) or w0 <= 0:
        return f"must be a frequency in rad/s > 0, got {w0}"
    if w0 >= math.pi / T:
        return f"{w0} rad/s is at or above the Nyquist frequency pi/T = {math.pi / T:.6g} rad/s"
    return None


def _tustin(sys, T, o):
    return gbt(sys, T, 0.5, "tustin", o, o.get("prewarp"))


def _fe(sys, T, o):
    return gbt(sys, T, 0.0, "forward-euler", o)


def _be(sys, T, o):
    return gbt(sys, T, 1.0, "backward-euler", o)


def _gbt(sys, T, o):
    return gbt(sys, T, o["alpha"], "gbt", o, o.get("prewarp"))


def _alpha_check(a: float, T: float) -> str | None:
    return None if 0.0 <= a <= 1.0 else f"must lie in [0, 1], got {a}"


_EXCESS = ("none", "all", "all-but-one")


def _matched(sys: LTISystem, T: float, o: Mapping[str, Any]) -> DiscreteModel:
    zs, ps, k = sys._zpk("matched")
    # roots in w = (z - 1) / T = expm1(s T) / T: accurate where z crowds 1 (small s T)
    wz = np.expm1(zs * T) / T
    wp = np.expm1(ps * T) / T
    excess = len(ps) - len(zs)
    mode = o["excess_zeros"]
    n_extra = excess if mode == "all" else max(excess - 1, 0) if mode == "all-but-one" else 0
    wz = np.concatenate([wz, np.full(n_extra, -2.0 / T)])
    # gain: match lim H(s)/s^m (s->0) with lim Hd(z)/((z-1)/T)^m (z->1)
    tol = 1e-12
    z0 = np.abs(zs) <= tol
    p0 = np.abs(ps) <= tol
    mult = int(z0.sum() - p0.sum())
    hc = k * np.prod(-zs[~z0]) / np.prod(-ps[~p0])
    dz0 = np.abs(wz) * T <= 1e-12
    dp0 = np.abs(wp) * T <= 1e-12
    # in w: Hd = kw prod(w - wz) / prod(w - wp), and (z - 1)/T = w, so at w -> 0
    # Hd / w^m -> kw prod(-wz) / prod(-wp) over the nonzero roots (m = #z0 - #p0)
    hw_unit = np.prod(-wz[~dz0]) / np.prod(-wp[~dp0])
    kw = float(np.real(hc / hw_unit))
    Aw, Bw, Cw, Dw = zpk_to_ss(wz, wp, kw)
    n = Aw.shape[0]
    A, B, C, D = np.eye(n) + T * Aw, T * Bw, Cw, Dw
    zz, pz = 1.0 + T * wz, 1.0 + T * wp
    kd = kw * T ** (len(wp) - len(wz))
    info = {"gain_matched": "dc" if mult == 0 else f"lim H(s)/s^{mult}"}
    return DiscreteModel(A, B, C, D, T, "matched", o, zeros=zz, poles=pz, gain=kd, system=sys, info=info)


register(Method("zoh", "mapping", "zero-order-hold equivalent (step invariant)", _zoh, order=1,
                preserves=("step-invariance", "dc-gain"), reference="Franklin, Powell, Workman 3rd ed. 6.3.1"))
register(Method("foh", "mapping", "triangle-hold equivalent (non-causal first-order hold, ramp invariant)", _foh,
                aliases=("triangle",), order=2, preserves=("ramp-invariance", "dc-gain"),
                reference="Franklin, Powell, Workman 3rd ed. 6.3.2"))
register(Method("impulse", "mapping", "impulse invariance, h_d[k] = T h(kT)", _impulse, aliases=("impulse-invariant",),
                order=1, preserves=("impulse-invariance",)))
register(Method("tustin", "mapping", "bilinear transform s = (2/T)(z-1)/(z+1), optional prewarp (rad/s)", _tustin,
                options=(Option("prewarp", float, None, "prewarp frequency in rad/s, below pi/T", _prewarp_check),),
                aliases=("bilinear", "trapezoid-map"), order=2, preserves=("dc-gain", "stability")))
register(Method("forward-euler", "mapping", "forward difference s = (z-1)/T", _fe, aliases=("euler-map", "forward-diff"), order=1,
                preserves=("dc-gain",)))
register(Method("backward-euler", "mapping", "backward difference s = (z-1)/(T z)", _be, aliases=("backward-diff",), order=1,
                preserves=("dc-gain", "stability")))
register(Method("gbt", "mapping", "generalized bilinear transform with weight alpha in [0, 1]", _gbt,
                options=(Option("alpha", float, 0.5, "weight in [0, 1]: 0 forward, 1/2 Tustin, 1 backward", _alpha_check),
                         Option("prewarp", float, None, "prewarp frequency in rad/s, below pi/T", _prewarp_check)),
                order=None))
register(Method("matched", "mapping", "matched pole-zero mapping z = exp(sT), gain matched at DC", _matched,
                options=(Option("excess_zeros", str, "none",
                                "zeros at z = -1 for the zeros at infinity: none, all or all-but-one",
                                lambda v, T: None if v in _EXCESS else f"must be one of {', '.join(_EXCESS)}, got {v!r}"),),
                aliases=("matched-z", "mpz"), order=1, siso_only=True, preserves=("dc-gain", "pole-mapping")))
