"""The pieces of the cascade form (eq. 1-2) that do not need the parameterization: count
checks, factor kinds, roots of a quadratic factor and the steady-state gain rule
(:func:`steady_state_target`).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import whole_number
from ..systems import LTISystem

# factor kinds (internal)
_NUM_QUAD, _NUM_LIN, _DEN_PAIR, _DEN_REAL = 0, 1, 2, 3


def _count(v: Any, what: str) -> int:
    return whole_number(v, what, 0)


def steady_state_target(system: LTISystem, T: float, tol: float = 1e-12) -> tuple[int, float, str]:
    """The steady-state condition for a model of ``system`` at period ``T``.

    Returns ``(m, S, what)``: ``m`` = (poles at s = 0) - (zeros at s = 0), so the model
    keeps ``m`` poles (or ``-m`` zeros) at ``z = 1``; ``S = T^m lim_{s->0} s^m H(s)`` is
    the value of ``A R(1)`` (see the module docstring); ``what`` says in words what is
    matched.
    """
    if not system.is_siso:
        raise ValueError("the steady-state gain rule needs a SISO system")
    zs = np.asarray(system.zeros)
    ps = np.asarray(system.poles)
    z0 = np.abs(zs) <= tol
    p0 = np.abs(ps) <= tol
    m = int(p0.sum() - z0.sum())
    # lim s^m H(s) = k prod(-z_i, z_i != 0) / prod(-p_i, p_i != 0) (common roots at 0 cancel)
    K = float(np.real(system.gain * np.prod(-zs[~z0]) / np.prod(-ps[~p0])))
    S = K * T**m
    if m == 0:
        what = f"DC gain: Hd(1) = H(0) = {K:.6g}"
    elif m > 0:
        lim = "s H(s)" if m == 1 else f"s^{m} H(s)"
        dz = "(z-1)/T" if m == 1 else f"((z-1)/T)^{m}"
        what = (f"{m} pole(s) at s = 0 kept at z = 1; lim {dz} Hd(z) = lim {lim} = {K:.6g}"
                + (" (velocity constant)" if m == 1 else ""))
    else:
        q = -m
        what = f"{q} zero(s) at s = 0 kept at z = 1; lim Hd(z)/((z-1)/T)^{q} = lim H(s)/s^{q} = {K:.6g}"
    return m, S, what


def _quad_roots(c1: float, c2: float) -> list[complex]:
    """Roots in z of ``z^2 + c1 z + c2`` (exact conjugates when complex)."""
    disc = c1 * c1 - 4 * c2
    if disc >= 0:
        s = math.sqrt(disc)
        # numerically stable pair
        q = -0.5 * (c1 + math.copysign(s, c1)) if (c1 != 0 or s != 0) else 0.0
        if q == 0:
            return [0j, 0j] if c2 == 0 else [complex(math.sqrt(-c2)), complex(-math.sqrt(-c2))]
        return [complex(q), complex(c2 / q)]
    re = -0.5 * c1
    im = 0.5 * math.sqrt(-disc)
    return [complex(re, im), complex(re, -im)]
