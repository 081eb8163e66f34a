"""The structure of a cascade design (counts NZ, NP, NCP, the pole constraint and the gain
rule) with the conventions shared by the FO and TD designers.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import whole_number
from ..systems import LTISystem, pair_conjugates
from .cascade import Cascade, steady_state_target

# ---- the structure: cascade counts, constraint, gain rule -----------------------------------
_whole = whole_number


@dataclass(frozen=True, eq=False)
class _Structure:
    cascade: Cascade
    constraint: str            # "exact-poles" or "pole-radius"
    radius: float | None       # the bound on the free poles (None: no free poles)
    start_poles: np.ndarray    # the free poles to start from (mapped, projected)
    gain_rule: str             # what the steady-state rule matches, or "free gain"


def default_pole_radius(system: LTISystem, T: float, tol: float = 1e-12) -> float:
    """The default bound on the free poles, ``e^{T max Re s}`` of the slowest pole (eq. 1-6),
    poles at ``s = 0`` (``|s| <= tol``) left out (1 if none); one rule for FO and TD.

    For a stable system (every ``Re s <= tol``) it is capped at 1; for an unstable one it
    is returned as is (> 1), so a designer can say why its constraint cannot be met.
    ``ValueError`` if it underflows (a pole far to the left at a large ``T``).
    """
    p = np.asarray(system.poles, complex)
    p = p[np.abs(p) > tol]
    if p.size == 0:
        return 1.0
    x = T * float(np.max(p.real))
    if float(np.max(p.real)) > tol:
        return float(math.exp(x))
    r = float(min(1.0, math.exp(x)))
    if r < 1e-300:
        raise ValueError(
            f"the default pole radius e^(T max Re s) = e^({x:.4g}) underflows at T = {T:g} s (the slowest "
            f"pole is at Re s = {float(np.max(p.real)):.4g}/s); give pole_radius in (0, 1] or a smaller T")
    return r


@dataclass(frozen=True)
class Counts:
    """The cascade counts of a design with the shared defaults, and what they rest on."""

    zeros: int
    poles: int
    complex_poles: int
    integrators: int
    steady_state: Any
    steady_state_what: str
    nonzero_poles: np.ndarray   # the system's poles not at s = 0
    n_complex: int              # how many of them are complex


def design_counts(sys: LTISystem, T: float, zeros: int | None, poles: int | None, complex_poles: int | None,
                  exact_poles: bool) -> Counts:
    """The one structure rule of FO and TD: NP defaults to the system's order, NZ to NP,
    NCP to the system's complex poles (``exact_poles``: all of them; otherwise as many
    as fit among the free poles); exact poles need NP >= the order, free poles need NP >=
    the integrators the steady-state rule keeps at z = 1."""
    n = sys.order
    npl = n if poles is None else int(poles)
    nz = npl if zeros is None else int(zeros)
    m, S, what = steady_state_target(sys, T)
    sp_ = np.asarray(sys.poles, complex)
    nonzero = sp_[np.abs(sp_) > 1e-12]
    n_cplx = int(np.sum(np.abs(nonzero.imag) > 1e-12))
    if exact_poles:
        if npl < n:
            raise ValueError(f"poles (NP) = {npl}: exact poles need NP >= the system's {n} poles "
                             "(they are mapped, z = exp(s T))")
        ncp = n_cplx if complex_poles is None else int(complex_poles)
    else:
        free = npl - max(m, 0)
        if free < 0:
            raise ValueError(f"poles (NP) = {npl} is too small: the {m} integrator(s) keep {m} pole(s) at z = 1")
        ncp = min(n_cplx, free - free % 2) if complex_poles is None else int(complex_poles)
    return Counts(nz, npl, ncp, m, S, what, nonzero, n_cplx)


def _start_poles(mapped: np.ndarray, n_free: int, n_complex: int, r: float) -> np.ndarray:
    """Free poles of the linear start: the mapped poles (slowest first: complex pairs for
    the complex slots, the rest as real poles), projected into ``|z| <= r``; spread values
    where the model has more poles than the system."""
    cands_c = sorted([z for z in mapped if z.imag > 1e-12], key=lambda z: -abs(z))
    cands_r = sorted([z.real for z in mapped if abs(z.imag) <= 1e-12], key=lambda v: -abs(v))
    n_pairs, n_real = n_complex // 2, n_free - n_complex
    out: list[complex] = []
    for k in range(n_pairs):
        z = cands_c[k] if k < len(cands_c) else 0.6 * r * np.exp(1j * math.pi * (k + 1) / (n_pairs + 1))
        out += [complex(z), complex(z).conjugate()]
    reals = (cands_r + [c.real for c in cands_c[n_pairs:]])[:n_real]
    spread = [0.0, -0.5 * r, 0.5 * r, -0.8 * r, 0.8 * r]
    k = 0
    while len(reals) < n_real:
        reals.append(spread[k % len(spread)] * (1.0 - 0.01 * (k // len(spread))))
        k += 1
    out += [complex(v) for v in reals]
    z = np.array(out, complex)
    mag = np.abs(z)
    # a mapped pole outside the circle (an unstable system) starts just inside it
    return np.where(mag > r, z / np.maximum(mag, 1e-300) * (0.99 * r), z)


#: the most zeros or poles a time-domain model may have (checked before the LP is built)
MAX_TD_ORDER = 50


def _structure(sys: LTISystem, T: float, zeros: Any, poles: Any, complex_poles: Any, exact_poles: Any,
               pole_radius: Any, gain_rule: bool) -> _Structure:
    """The cascade of a TD design, with the FO designer's conventions (:func:`~.fo.fo`):
    NP defaults to the system's order, NZ to NP, NCP to the system's complex poles (as
    many as fit); ``exact_poles`` fixes the mapped poles (extra ones free in the circle);
    otherwise every pole is free in ``|z| <= pole_radius`` (default ``exp(T max Re s)``)."""
    if not sys.is_siso:
        raise ValueError(f"the time-domain design needs a SISO system; this one has {sys.n_inputs} inputs "
                         f"and {sys.n_outputs} outputs")
    if not isinstance(exact_poles, (bool, np.bool_)):
        raise ValueError(f"exact_poles must be true or false, got {exact_poles!r}")
    npl = None if poles is None else _whole(poles, "poles (NP)")
    nz = None if zeros is None else _whole(zeros, "zeros (NZ)")
    ncp = None if complex_poles is None else _whole(complex_poles, "complex_poles (NCP)")
    from .._validate import check_size

    check_size(sys.order if npl is None else npl, MAX_TD_ORDER, "poles (NP) of the time-domain model")
    check_size((sys.order if npl is None else npl) if nz is None else nz, MAX_TD_ORDER,
               "zeros (NZ) of the time-domain model")
    if pole_radius is not None:
        try:
            r = float(pole_radius)
        except (TypeError, ValueError):
            raise ValueError(f"pole_radius must be a number in (0, 1], got {pole_radius!r}") from None
        if not (math.isfinite(r) and 0 < r <= 1):
            raise ValueError(f"pole_radius must lie in (0, 1], got {pole_radius!r}")
    else:
        r = default_pole_radius(sys, T)
    k = design_counts(sys, T, nz, npl, ncp, bool(exact_poles))
    nz, npl, ncp, m, S, what = k.zeros, k.poles, k.complex_poles, k.integrators, k.steady_state, k.steady_state_what
    nonzero = k.nonzero_poles
    mapped = pair_conjugates(np.exp(nonzero * T), "mapped poles", tol=1e-9) if nonzero.size else np.zeros(0, complex)
    gain = "steady-state" if gain_rule else "free"
    if not gain_rule:
        what = "free gain (no steady-state rule)"
    if exact_poles:
        n_extra = npl - sys.order
        if n_extra and r > 1:
            raise ValueError(f"the {n_extra} poles beyond the mapped ones must lie in |z| <= pole_radius <= 1, but the "
                             f"default radius exp(T max Re s) = {r:.6g} exceeds 1 (an unstable system); "
                             "give pole_radius in (0, 1]")
        c = Cascade(nz, npl, ncp, radius=min(r, 1.0), fixed_poles=mapped, integrators=m, gain=gain, steady_state=S)
        start = _start_poles(np.zeros(0, complex), c.n_free_poles, c.n_free_complex, c.radius)
        return _Structure(c, "exact-poles", c.radius if n_extra else None, start, what)
    if r > 1:
        raise ValueError(f"the pole-radius constraint cannot be met: the default radius exp(T max Re s) = {r:.6g} "
                         "exceeds 1 (the system is unstable); give pole_radius in (0, 1] for a stable model, "
                         "or exact_poles=True to keep its mapped poles")
    c = Cascade(nz, npl, ncp, radius=r, integrators=m, gain=gain, steady_state=S)
    start = _start_poles(mapped, c.n_free_poles, c.n_free_complex, r)
    return _Structure(c, "pole-radius", r, start, what)
