"""The cascade form of the report's eq. 1-2: parameters, gain rule, constraints, gradients.

A discrete model in cascade form is, with ``x = z^-1``::

    Hd(z) = A * prod_i N_i(x) * Nfix(x) / ( prod_j D_j(x) * Dfix(x) ) * (1 - x)^(-m)

- ``N_i`` are the free numerator factors: ``floor(NZ'/2)`` quadratics
  ``1 + a_1 x + a_2 x^2`` and, when ``NZ'`` is odd, one linear factor ``1 + a x``
  (``NZ'`` = the free zeros). Their coefficients are free (real or complex zeros, inside
  or outside the unit circle). With ``min_phase=True`` a quadratic is held instead by its
  two reflection (Schur) coefficients ``k_1, k_2`` in ``[-1, 1]``
  (``a_2 = k_2, a_1 = k_1 (1 + k_2)``), which maps the box onto the triangle of
  quadratics with both zeros in the closed unit disc, and a linear factor by
  ``a in [-1, 1]``: minimum phase becomes a simple bound.
- ``D_j`` are the free denominator factors: ``NCP'/2`` complex pairs held by radius and
  angle, ``1 - 2 rho cos(phi) x + rho^2 x^2`` (poles ``rho e^{+-j phi}``,
  ``0 <= rho <= r``, ``0 <= phi <= pi``), and real poles ``1 - p x``
  (``-r <= p <= r``). The pole-radius constraint of eq. 1-6 is then a box.
- ``Nfix``/``Dfix`` are fixed factors ``1 - z_f x`` (e.g. poles mapped exactly,
  ``z = e^{s T}``, eq. 1-5); ``(1 - x)^(-m)`` are ``m`` fixed poles at ``z = 1``
  (``m > 0``, integrators) or ``-m`` fixed zeros there (``m < 0``, differentiators).
- ``A`` is the gain. With ``gain="steady-state"`` (the report's rule) it is not a
  parameter: ``A = S / R(1)``, where ``R`` is everything above except ``A`` and the
  factors at ``z = 1``. For a system without poles or zeros at ``s = 0`` and
  ``S = H(0)`` this makes the discrete DC gain equal to the continuous one. With
  integrators (``m`` poles at ``s = 0``) the model keeps ``m`` poles at ``z = 1`` and
  ``S = T^m lim_{s->0} s^m H(s)`` matches ``lim_{z->1} ((z - 1)/T)^m Hd(z)`` with
  ``lim_{s->0} s^m H(s)`` (the velocity constant for one integrator); likewise for
  zeros at ``s = 0`` with ``m < 0``. With ``gain="free"`` ``A`` is the last parameter.

Relation to the report's symbols (eq. 1-2, where denominator factors are written
``1 + 2 b_{2k} cos(b_{2k-1}) x + b_{2k}^2 x^2`` and ``1 + b_k x``): ``b_{2k} = rho``,
``b_{2k-1} = pi - phi`` and ``b_k = -p``; the numerator ``a``'s are the same.
:meth:`Cascade.report_coefficients` returns them in the report's convention.

Counts: ``n_zeros`` (NZ) and ``n_poles`` (NP) are the degrees in ``z^-1`` of the whole
numerator and denominator, fixed factors included; ``n_complex_poles`` (NCP) counts the
complex poles, fixed ones included. A model with ``NZ < NP`` has ``NP - NZ`` zeros at
``z = 0`` (it is biproper: ``Hd(inf) = A``); one with ``NZ > NP`` has ``NZ - NP`` poles
at ``z = 0`` (pure delays).

Gradients (analytic). Write every free factor as ``F(x) = 1 + c_1 x + c_2 x^2`` with
``s_F = +1`` (numerator) or ``-1`` (denominator). A parameter ``theta_j`` enters one
factor, so ``d log R(x) / d theta_j = s_F (c_1' x + c_2' x^2) / F(x) =: G_j(x)`` with
``c' = dc/dtheta_j``:

- numerator quadratic: ``dc/da_1 = (1, 0)``, ``dc/da_2 = (0, 1)``; reflection form
  ``dc/dk_1 = (1 + k_2, 0)``, ``dc/dk_2 = (k_1, 1)``; linear ``dc/da = (1, 0)``;
- complex pair: ``dc/drho = (-2 cos phi, 2 rho)``, ``dc/dphi = (2 rho sin phi, 0)``;
- real pole: ``dc/dp = (-1, 0)``.

With the steady-state gain ``log A = log S - log R(1)``, hence
``dHd/dtheta_j = Hd(x) (G_j(x) - G_j(1))``; with a free gain
``dHd/dtheta_j = Hd G_j`` and ``dHd/dA = Hd / A``. :meth:`Cascade.polynomials` gives the
same derivatives for the coefficient vectors (for time-domain sensitivities: with
``y = (b/a) u``, ``dy/dtheta = (db/dtheta u - da/dtheta y) / a``).

This module knows nothing about the error criterion: the FO designer (:mod:`.fo`) and the
time-domain designer build their costs on it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from .._repr import notebook_repr
from .._validate import number_in
from ..model import DiscreteModel
from ..systems import LTISystem, pair_conjugates, zpk_to_ss
from ._cascade_base import (
    _DEN_PAIR,
    _DEN_REAL,
    _NUM_LIN,
    _NUM_QUAD,
    _count,
    _quad_roots,
    steady_state_target,
)
from ._cascade_grid import CascadeGrid

__all__ = [
    "Cascade",
    "CascadeGrid",
    "steady_state_target",
    "GAIN_RULES",
]

GAIN_RULES = ("steady-state", "free")


@notebook_repr
@dataclass(frozen=True, eq=False)
class Cascade:
    """The structure of an eq. 1-2 cascade: counts, fixed factors, gain rule, bounds.

    Parameters
    ----------
    n_zeros, n_poles : int
        NZ and NP: degrees in ``z^-1`` of the numerator and denominator (fixed factors and
        roots at ``z = 1`` included).
    n_complex_poles : int
        NCP: complex poles (even; fixed complex poles included).
    radius : float
        Every free pole lies in ``|z| <= radius`` (``0 < radius <= 1``).
    min_phase : bool
        Keep the free zeros in ``|z| <= 1`` (reflection-coefficient parameterization).
    fixed_zeros, fixed_poles : sequence of complex
        Roots held fixed (conjugate pairs complete, none at ``z = 1``).
    integrators : int
        ``m``: fixed poles (``m > 0``) or zeros (``m < 0``) at ``z = 1``.
    gain : str
        ``"steady-state"`` (``A = steady_state / R(1)``) or ``"free"`` (``A`` is the last
        parameter).
    steady_state : float
        ``S`` of the steady-state rule (see :func:`steady_state_target`).

    The parameter vector ``theta`` is laid out as: numerator quadratics (2 each), the
    linear numerator factor (1), complex pole pairs (radius, angle), real poles, and the
    gain when free. :attr:`names` and :attr:`bounds` describe it.
    """

    n_zeros: int
    n_poles: int
    n_complex_poles: int = 0
    radius: float = 1.0
    min_phase: bool = False
    fixed_zeros: Any = ()
    fixed_poles: Any = ()
    integrators: int = 0
    gain: str = "steady-state"
    steady_state: float = 1.0
    # derived (filled in __post_init__)
    n_free_zeros: int = field(init=False)
    n_free_poles: int = field(init=False)
    n_free_complex: int = field(init=False)
    names: tuple[str, ...] = field(init=False)
    lower: np.ndarray = field(init=False, repr=False)
    upper: np.ndarray = field(init=False, repr=False)
    _kind: np.ndarray = field(init=False, repr=False)      # per factor
    _sign: np.ndarray = field(init=False, repr=False)      # per factor: +1 num, -1 den
    _pfactor: np.ndarray = field(init=False, repr=False)   # per parameter: its factor

    def __post_init__(self) -> None:
        nz = _count(self.n_zeros, "zeros (NZ)")
        npl = _count(self.n_poles, "poles (NP)")
        ncp = _count(self.n_complex_poles, "complex_poles (NCP)")
        if ncp % 2:
            raise ValueError(f"complex_poles (NCP) must be even (complex poles come in pairs), got {ncp}")
        if ncp > npl:
            raise ValueError(f"complex_poles (NCP) = {ncp} exceeds poles (NP) = {npl}")
        r = number_in(self.radius, "pole_radius", 0, 1)
        if self.gain not in GAIN_RULES:
            raise ValueError(f"gain must be one of {', '.join(GAIN_RULES)}, got {self.gain!r}")
        m = int(self.integrators)
        S = float(self.steady_state)
        if self.gain == "steady-state" and not (math.isfinite(S) and S != 0):
            raise ValueError(f"steady_state must be finite and nonzero for the steady-state gain rule, got {S}")
        fz = pair_conjugates(np.atleast_1d(np.asarray(self.fixed_zeros, complex)), "fixed zeros") if len(self.fixed_zeros) else np.zeros(0, complex)
        fp = pair_conjugates(np.atleast_1d(np.asarray(self.fixed_poles, complex)), "fixed poles") if len(self.fixed_poles) else np.zeros(0, complex)
        for what, v in (("fixed zeros", fz), ("fixed poles", fp)):
            if np.any(np.abs(v - 1) <= 1e-12):
                raise ValueError(f"{what} at z = 1 are given by 'integrators', not listed")
        nzf = nz - len(fz) - max(-m, 0)
        npf = npl - len(fp) - max(m, 0)
        ncp_fixed = int(np.sum(fp.imag != 0))
        ncf = ncp - ncp_fixed
        if nzf < 0:
            raise ValueError(
                f"zeros (NZ) = {nz} is too small: {len(fz)} fixed zeros and {max(-m, 0)} zeros at z = 1 need NZ >= {nz - nzf}")
        if npf < 0:
            raise ValueError(
                f"poles (NP) = {npl} is too small: {len(fp)} fixed poles and {max(m, 0)} poles at z = 1 need NP >= {npl - npf}")
        if ncf < 0:
            raise ValueError(f"complex_poles (NCP) = {ncp} is smaller than the {ncp_fixed} fixed complex poles")
        if ncf > npf:
            raise ValueError(
                f"complex_poles (NCP) = {ncp} leaves {ncf} free complex poles but only {npf} poles are free")
        for k, v in (("n_zeros", nz), ("n_poles", npl), ("n_complex_poles", ncp), ("radius", r),
                     ("integrators", m), ("steady_state", S), ("min_phase", bool(self.min_phase))):
            object.__setattr__(self, k, v)
        fz.setflags(write=False)
        fp.setflags(write=False)
        object.__setattr__(self, "fixed_zeros", fz)
        object.__setattr__(self, "fixed_poles", fp)
        object.__setattr__(self, "n_free_zeros", nzf)
        object.__setattr__(self, "n_free_poles", npf)
        object.__setattr__(self, "n_free_complex", ncf)

        kinds, signs, pf, names, lo, hi = [], [], [], [], [], []
        inf = np.inf
        for q in range(nzf // 2):
            f = len(kinds)
            kinds.append(_NUM_QUAD), signs.append(1.0)
            pf += [f, f]
            if self.min_phase:
                names += [f"k{2 * q + 1}", f"k{2 * q + 2}"]
                lo += [-1.0, -1.0]
                hi += [1.0, 1.0]
            else:
                names += [f"a{2 * q + 1}", f"a{2 * q + 2}"]
                lo += [-inf, -inf]
                hi += [inf, inf]
        if nzf % 2:
            f = len(kinds)
            kinds.append(_NUM_LIN), signs.append(1.0)
            pf.append(f)
            names.append(f"a{nzf}")
            lo.append(-1.0 if self.min_phase else -inf)
            hi.append(1.0 if self.min_phase else inf)
        for q in range(ncf // 2):
            f = len(kinds)
            kinds.append(_DEN_PAIR), signs.append(-1.0)
            pf += [f, f]
            names += [f"rho{q + 1}", f"phi{q + 1}"]
            lo += [0.0, 0.0]
            hi += [r, math.pi]
        for q in range(npf - ncf):
            f = len(kinds)
            kinds.append(_DEN_REAL), signs.append(-1.0)
            pf.append(f)
            names.append(f"p{q + 1}")
            lo.append(-r)
            hi.append(r)
        if self.gain == "free":
            pf.append(-1)
            names.append("A")
            lo.append(-inf)
            hi.append(inf)
        for k, v in (("_kind", np.array(kinds, int)), ("_sign", np.array(signs)), ("_pfactor", np.array(pf, int)),
                     ("lower", np.array(lo, float)), ("upper", np.array(hi, float))):
            v.setflags(write=False)
            object.__setattr__(self, k, v)
        object.__setattr__(self, "names", tuple(names))

    # ---- layout ---------------------------------------------------------------------
    @property
    def n_params(self) -> int:
        return len(self.names)

    @property
    def bounds(self) -> list[tuple[float | None, float | None]]:
        """Bounds per parameter (None = unbounded), as scipy.optimize takes them."""
        return [(None if not np.isfinite(a) else float(a), None if not np.isfinite(b) else float(b))
                for a, b in zip(self.lower, self.upper)]

    def clip(self, theta: Any, margin: float = 0.0) -> np.ndarray:
        """``theta`` projected into the bounds (``margin``: a fraction of each bounded
        range kept free at both ends, for starting points strictly inside)."""
        th = np.array(theta, dtype=float)
        span = np.where(np.isfinite(self.upper - self.lower), self.upper - self.lower, 0.0)
        return np.clip(th, self.lower + margin * span, self.upper - margin * span)

    def feasible(self, theta: Any, tol: float = 1e-12) -> bool:
        th = np.asarray(theta, float)
        return bool(np.all(th >= self.lower - tol) and np.all(th <= self.upper + tol))

    def _check(self, theta: Any) -> np.ndarray:
        th = np.asarray(theta, dtype=float)
        if th.shape != (self.n_params,):
            raise ValueError(f"theta must have {self.n_params} entries ({', '.join(self.names)}), got shape {th.shape}")
        return th

    # ---- factor coefficients ----------------------------------------------------------
    def factor_coefficients(self, theta: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Per free factor ``(c1, c2)`` of ``1 + c1 x + c2 x^2`` and, per parameter, its
        derivatives ``(dc1, dc2)`` with respect to that parameter (gain: zeros)."""
        th = self._check(theta)
        nf = len(self._kind)
        c1 = np.zeros(nf)
        c2 = np.zeros(nf)
        d1 = np.zeros(self.n_params)
        d2 = np.zeros(self.n_params)
        i = 0
        for f, kind in enumerate(self._kind):
            if kind == _NUM_QUAD:
                if self.min_phase:
                    k1, k2 = th[i], th[i + 1]
                    c1[f], c2[f] = k1 * (1 + k2), k2
                    d1[i], d2[i] = 1 + k2, 0.0
                    d1[i + 1], d2[i + 1] = k1, 1.0
                else:
                    c1[f], c2[f] = th[i], th[i + 1]
                    d1[i], d2[i + 1] = 1.0, 1.0
                i += 2
            elif kind == _NUM_LIN:
                c1[f] = th[i]
                d1[i] = 1.0
                i += 1
            elif kind == _DEN_PAIR:
                rho, phi = th[i], th[i + 1]
                cs, sn = math.cos(phi), math.sin(phi)
                c1[f], c2[f] = -2 * rho * cs, rho * rho
                d1[i], d2[i] = -2 * cs, 2 * rho
                d1[i + 1], d2[i + 1] = 2 * rho * sn, 0.0
                i += 2
            else:
                c1[f] = -th[i]
                d1[i] = -1.0
                i += 1
        return c1, c2, d1, d2

    def gain_of(self, theta: Any) -> float:
        """The gain ``A`` (from the steady-state rule, or the free parameter)."""
        th = self._check(theta)
        if self.gain == "free":
            return float(th[-1])
        c1, c2, _, _ = self.factor_coefficients(th)
        R1 = float(np.prod((1 + c1 + c2) ** self._sign)) * self._fixed_regular_at_one()
        with np.errstate(divide="ignore"):
            return float(self.steady_state / R1) if R1 != 0 else float("inf")

    def _fixed_regular_at_one(self) -> float:
        v = np.prod(1 - self.fixed_zeros) / np.prod(1 - self.fixed_poles)
        return float(np.real(v))

    # ---- frequency response and gradient -------------------------------------------------
    def prepare(self, x: Any) -> "CascadeGrid":
        """An evaluator at fixed points ``x = z^-1`` (complex array), caching what does
        not depend on ``theta``."""
        return CascadeGrid(self, np.asarray(x, dtype=complex))

    def response(self, theta: Any, x: Any, grad: bool = False):
        """``Hd`` at ``x = z^-1`` (and, with ``grad``, ``dHd/dtheta`` of shape (P, M))."""
        return self.prepare(x).evaluate(theta, grad)

    def freqresp(self, theta: Any, w: Any, T: float, grad: bool = False):
        """``Hd(e^{j w T})`` at frequencies ``w`` (rad/s); with ``grad`` also the Jacobian."""
        w = np.atleast_1d(np.asarray(w, float))
        return self.response(theta, np.exp(-1j * w * T), grad)

    # ---- polynomials --------------------------------------------------------------------------
    def polynomials(self, theta: Any, grad: bool = False):
        """Numerator ``b`` and denominator ``a`` in ascending powers of ``z^-1`` (``a[0] = 1``,
        ``b[0] = A``), gain and every fixed factor included; lengths NZ+1 and NP+1.

        With ``grad=True`` also ``db`` (P, NZ+1) and ``da`` (P, NP+1).
        """
        th = self._check(theta)
        c1, c2, d1, d2 = self.factor_coefficients(th)
        polys = [np.array([1.0, c1[f], c2[f]]) if k in (_NUM_QUAD, _DEN_PAIR) else np.array([1.0, c1[f]])
                 for f, k in enumerate(self._kind)]
        m = self.integrators
        nfix = np.real(np.poly(self.fixed_zeros)) if len(self.fixed_zeros) else np.array([1.0])
        dfix = np.real(np.poly(self.fixed_poles)) if len(self.fixed_poles) else np.array([1.0])
        one = np.array([1.0, -1.0])
        for _ in range(max(-m, 0)):
            nfix = np.convolve(nfix, one)
        for _ in range(max(m, 0)):
            dfix = np.convolve(dfix, one)
        num_idx = [f for f in range(len(polys)) if self._sign[f] > 0]
        den_idx = [f for f in range(len(polys)) if self._sign[f] < 0]

        def product(idx, base, skip=-1):
            p = base
            for f in idx:
                if f != skip:
                    p = np.convolve(p, polys[f])
            return p

        N = product(num_idx, nfix)
        D = product(den_idx, dfix)
        A = self.gain_of(th)
        b = A * N
        a = D
        if not grad:
            return b, a
        P = self.n_params
        db = np.zeros((P, len(b)))
        da = np.zeros((P, len(a)))
        if self.gain == "steady-state":
            # dA/dtheta_j = -A G_j(1)
            F1 = 1 + c1 + c2
            fj = self._pfactor
            G1 = self._sign[fj] * (d1 + d2) / F1[fj]
            dA = -A * G1
        else:
            dA = np.zeros(P)
            dA[-1] = 1.0
        for j in range(P):
            f = self._pfactor[j]
            db[j] = dA[j] * N
            if f < 0:
                continue
            dpoly = np.array([0.0, d1[j], d2[j]])[: len(polys[f])]
            if self._sign[f] > 0:
                db[j] += A * np.convolve(product(num_idx, nfix, skip=f), dpoly)
            else:
                da[j] = np.convolve(product(den_idx, dfix, skip=f), dpoly)
        return b, a, db, da

    # ---- roots ------------------------------------------------------------------------------------
    def roots(self, theta: Any) -> tuple[np.ndarray, np.ndarray]:
        """Zeros and poles in the z-plane (free, fixed and at ``z = 1``; not the ones
        at ``z = 0`` that come from ``NZ != NP``)."""
        th = self._check(theta)
        c1, c2, _, _ = self.factor_coefficients(th)
        zs: list[complex] = []
        ps: list[complex] = []
        i = 0
        for f, kind in enumerate(self._kind):
            if kind == _NUM_QUAD:
                zs += _quad_roots(c1[f], c2[f])
                i += 2
            elif kind == _NUM_LIN:
                zs.append(complex(-c1[f]))
                i += 1
            elif kind == _DEN_PAIR:
                rho, phi = th[i], th[i + 1]
                if phi <= 0 or phi >= math.pi or rho == 0:
                    ps += [complex(rho * math.cos(phi)), complex(rho * math.cos(phi))]
                else:
                    p = rho * complex(math.cos(phi), math.sin(phi))
                    ps += [p, p.conjugate()]
                i += 2
            else:
                ps.append(complex(th[i]))
                i += 1
        m = self.integrators
        zs += list(self.fixed_zeros) + [1.0 + 0j] * max(-m, 0)
        ps += list(self.fixed_poles) + [1.0 + 0j] * max(m, 0)
        return np.array(zs, complex), np.array(ps, complex)

    def zpk(self, theta: Any) -> tuple[np.ndarray, np.ndarray, float]:
        """The model as ``k prod(z - z_i) / prod(z - p_i)`` (proper: zeros or poles at
        ``z = 0`` added where ``NZ != NP``); ``k = A``."""
        zs, ps = self.roots(theta)
        d = self.n_poles - self.n_zeros
        if d > 0:
            zs = np.concatenate([zs, np.zeros(d, complex)])
        elif d < 0:
            ps = np.concatenate([ps, np.zeros(-d, complex)])
        return zs, ps, self.gain_of(theta)

    def model(self, theta: Any, T: float, *, system: LTISystem | None = None, method: str = "cascade",
              options: dict | None = None, info: dict | None = None) -> DiscreteModel:
        """The :class:`~sdpkit.model.DiscreteModel` of ``theta`` at period ``T``."""
        zs, ps, k = self.zpk(theta)
        zs = pair_conjugates(zs, "zeros", tol=1e-10)
        ps = pair_conjugates(ps, "poles", tol=1e-10)
        A, B, C, D = zpk_to_ss(zs, ps, k)
        return DiscreteModel(A, B, C, D, float(T), method, dict(options or {}), zeros=zs, poles=ps, gain=k,
                             system=system, info=dict(info or {}))

    def report_coefficients(self, theta: Any) -> dict[str, Any]:
        """The eq. 1-2 coefficients the report's way: ``a`` (numerator, ``a_1..a_NZ'``),
        ``b`` (``b_1..b_NP'``: per complex pair angle ``pi - phi`` then radius, then
        ``-p`` per real pole) and ``A``; plus each free factor as ascending ``z^-1``
        coefficients."""
        th = self._check(theta)
        c1, c2, _, _ = self.factor_coefficients(th)
        a: list[float] = []
        b: list[float] = []
        num_f: list[list[float]] = []
        den_f: list[list[float]] = []
        i = 0
        for f, kind in enumerate(self._kind):
            if kind == _NUM_QUAD:
                a += [float(c1[f]), float(c2[f])]
                num_f.append([1.0, float(c1[f]), float(c2[f])])
                i += 2
            elif kind == _NUM_LIN:
                a.append(float(c1[f]))
                num_f.append([1.0, float(c1[f])])
                i += 1
            elif kind == _DEN_PAIR:
                b += [float(math.pi - th[i + 1]), float(th[i])]
                den_f.append([1.0, float(c1[f]), float(c2[f])])
                i += 2
            else:
                b.append(float(-th[i]))
                den_f.append([1.0, float(c1[f])])
                i += 1
        return {"A": self.gain_of(th), "a": a, "b": b, "numerator_factors": num_f, "denominator_factors": den_f}

    def canonical(self, theta: Any) -> np.ndarray:
        """The same model with its interchangeable factors in a fixed order: numerator
        quadratics by ``a_2`` (or ``k_2``) descending, complex pole pairs by radius
        descending, real poles descending."""
        th = np.array(self._check(theta), float)
        nq = self.n_free_zeros // 2
        if nq > 1:
            blocks = th[: 2 * nq].reshape(nq, 2)
            th[: 2 * nq] = blocks[np.argsort(-blocks[:, 1], kind="stable")].ravel()
        i = self.n_free_zeros
        npair = self.n_free_complex // 2
        if npair > 1:
            blocks = th[i: i + 2 * npair].reshape(npair, 2)
            th[i: i + 2 * npair] = blocks[np.argsort(-blocks[:, 0], kind="stable")].ravel()
        i += 2 * npair
        nr = self.n_free_poles - self.n_free_complex
        if nr > 1:
            th[i: i + nr] = np.sort(th[i: i + nr])[::-1]
        return th

    # ---- from roots, random ----------------------------------------------------------------------
    def zero_params(self, zeros: Sequence[complex]) -> np.ndarray:
        """The numerator entries of ``theta`` (the first ``n_free_zeros``) for the free
        zeros given (``n_free_zeros`` roots, conjugate pairs complete); minimum-phase
        coordinates are clipped to their bounds."""
        z = pair_conjugates(np.asarray(zeros, complex), "zeros") if len(zeros) else np.zeros(0, complex)
        if len(z) != self.n_free_zeros:
            raise ValueError(f"expected {self.n_free_zeros} free zeros, got {len(z)}")
        zc = [c for c in z if c.imag > 0]
        zr = sorted(float(c.real) for c in z if c.imag == 0)
        quads: list[tuple[float, float]] = [(-2 * c.real, abs(c) ** 2) for c in zc]
        while len(zr) >= 2 and len(quads) < self.n_free_zeros // 2:
            r1, r2 = zr.pop(), zr.pop(0)
            quads.append((-(r1 + r2), r1 * r2))
        th: list[float] = []
        for c1, c2 in quads:
            if self.min_phase:
                k2 = c2
                k1 = c1 / (1 + k2) if abs(1 + k2) > 1e-12 else 0.0
                th += [k1, k2]
            else:
                th += [c1, c2]
        if self.n_free_zeros % 2:
            th.append(-zr.pop())
        n = self.n_free_zeros
        return np.clip(np.array(th, float), self.lower[:n], self.upper[:n])

    def from_roots(self, zeros: Sequence[complex], poles: Sequence[complex], gain: float | None = None,
                   margin: float = 0.0) -> np.ndarray:
        """``theta`` for the free zeros and poles given (conjugate pairs complete).

        ``zeros``: exactly ``n_free_zeros`` roots; ``poles``: ``n_free_complex`` complex
        ones (in pairs) and ``n_free_poles - n_free_complex`` real ones. Values outside
        the bounds are projected (``margin`` as in :meth:`clip`). ``gain`` is used when
        the gain is free (default 1).
        """
        th = list(self.zero_params(zeros))
        p = pair_conjugates(np.asarray(poles, complex), "poles") if len(poles) else np.zeros(0, complex)
        pc = [c for c in p if c.imag > 0]
        pr = [float(c.real) for c in p if c.imag == 0]
        if 2 * len(pc) != self.n_free_complex or len(pr) != self.n_free_poles - self.n_free_complex:
            raise ValueError(
                f"expected {self.n_free_complex} complex and {self.n_free_poles - self.n_free_complex} real free poles, "
                f"got {2 * len(pc)} complex and {len(pr)} real")
        for c in pc:
            th += [abs(c), float(np.angle(c))]
        th += pr
        if self.gain == "free":
            th.append(1.0 if gain is None else float(gain))
        return self.clip(np.array(th, float), margin)

    def random(self, rng: np.random.Generator, zero_radius: float = 2.0, margin: float = 0.02) -> np.ndarray:
        """A random ``theta``: poles uniform in their box (``margin`` kept free), zeros
        with random real or complex roots of modulus up to ``zero_radius`` (inside the unit
        circle when minimum phase)."""
        fin = np.isfinite(self.lower) & np.isfinite(self.upper)
        span = np.where(fin, self.upper - self.lower, 0.0)
        lo = np.where(fin, self.lower + margin * span, 0.0)
        th = lo + (span * (1 - 2 * margin)) * rng.random(self.n_params)
        rz = min(zero_radius, 1.0 - margin) if self.min_phase else zero_radius
        i = 0
        for kind in self._kind:
            if kind == _NUM_QUAD:
                if rng.random() < 0.5:
                    r1, r2 = rng.uniform(-rz, rz, 2)
                    c1, c2 = -(r1 + r2), r1 * r2
                else:
                    rho, phi = rz * rng.random(), math.pi * rng.random()
                    c1, c2 = -2 * rho * math.cos(phi), rho * rho
                if self.min_phase:
                    th[i], th[i + 1] = (c1 / (1 + c2) if abs(1 + c2) > 1e-12 else 0.0), c2
                else:
                    th[i], th[i + 1] = c1, c2
                i += 2
            elif kind == _NUM_LIN:
                th[i] = rng.uniform(-rz, rz)
                i += 1
            elif kind == _DEN_PAIR:
                i += 2
            else:
                i += 1
        if self.gain == "free":
            th[-1] = 1.0
        return self.clip(th)


