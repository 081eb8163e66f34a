"""Derived forms checked against the state space they came from.

A SISO model's zeros, poles and gain (and the polynomial and second-order-section views
built from them) are *derived* from its state space, which is the source of truth. Every
derived form is compared with the state space when it is built, at check points where
the response matters: for a discrete model ``z = 1`` (the DC gain) and points on the unit
circle from ``1e-4 pi`` to ``0.999 pi`` plus the angle and the natural frequency of every
pole (the resonances of lightly damped and slow poles); for a continuous one the
corresponding ``s = j w``. The error measure is

    e = max_k |H_derived(x_k) - H_ss(x_k)| / max(|H_ss(x_k)|, FLOOR * max_j |H_ss(x_j)|)

(relative, pointwise, with a floor relative to the peak so that a zero on the circle does
not make the measure meaningless). A derived form is reliable when ``e <= TOL``; where
the state space itself is ill conditioned at a point (its terms cancel by more than
``TOL / eps``) the tolerance at that point grows by that factor, and the check says so.

Routes, best first: the zeros a method knows from its structure (``matched``, the
substitution methods, the z-forms), then the staircase candidates of
:mod:`sdpkit._zeros` (the most infinite zeros deflated that still reproduce the state
space). If no route agrees, the best one is kept, marked unreliable, and a warning says
by how much it disagrees; models then evaluate, simulate and report DC gains on the
state space only.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._zeros import (
    fit_gain,
    markov_zeros,
    pencil_zeros,
    refine_zeros,
    ss_eval,
    staircase,
    zpk_eval,
)

__all__ = [
    "FLOOR",
    "TOL",
    "DerivedCheck",
    "check_points_s",
    "check_points_z",
    "derive_siso_zpk",
    "response_error",
    "sos_eval",
    "ss_poles",
    "substitution_zpk",
]

#: a derived form is reliable when its relative error at the check points is below TOL
TOL = 1e-8
#: the check points are held to TOL / MARGIN, so that TOL holds between them too
MARGIN = 4.0
#: the error at a point is relative to max(|H|, FLOOR * peak |H|)
FLOOR = 1e-4
_EPS = np.finfo(float).eps
_FIXED = np.pi * np.array([1e-4, 1e-3, 1e-2, 0.05, 0.13, 0.3, 0.5, 0.7, 0.85, 0.95, 0.999])


@dataclass(frozen=True)
class DerivedCheck:
    """How well a derived form (zpk, sos) reproduces the state space.

    ``error``: the relative error measure at ``points`` check points (see the module);
    ``tolerance``: the bound it was held to; ``reliable``: ``error <= tolerance``;
    ``route``: how the form was obtained (``"method"``, ``"staircase"``, ...);
    ``deflated``: infinite zeros deflated by the staircase.
    """

    error: float
    tolerance: float
    reliable: bool
    route: str
    points: int
    deflated: int = 0

    def describe(self) -> str:
        state = "agrees with" if self.reliable else "DISAGREES with"
        return (f"{self.route} form {state} the state space: relative error {self.error:.2g} "
                f"(tolerance {self.tolerance:.2g}, {self.points} check points)")


def _natural(poles: np.ndarray) -> np.ndarray:
    p = poles[np.abs(poles) > 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        lg = np.log(p.astype(complex))
    return np.concatenate([np.abs(lg.imag), np.abs(lg)])


def check_points_z(poles: np.ndarray, zeros: np.ndarray | None = None) -> np.ndarray:
    """Check points on the unit circle (and z = 1) for a discrete model with these poles."""
    th = [np.zeros(1), _FIXED, np.linspace(0.0, np.pi, 25), _natural(np.asarray(poles, complex))]
    if zeros is not None and len(zeros):
        th.append(np.abs(np.angle(np.asarray(zeros, complex))))
    t = np.concatenate(th)
    t = t[np.isfinite(t)]
    t = _unique(np.clip(t, 0.0, np.pi * 0.999))
    return _away_from_poles(np.exp(1j * _thin(t, 64)), poles)


def check_points_s(poles: np.ndarray, zeros: np.ndarray | None = None) -> np.ndarray:
    """Check points on the imaginary axis (and s = 0) for a continuous system."""
    p = np.asarray(poles, complex)
    r = np.abs(p[np.abs(p) > 0])
    scale = float(np.max(r, initial=1.0))
    lo = float(np.min(r, initial=1.0))
    parts = [np.zeros(1), np.geomspace(lo * 1e-2, scale * 1e2, 9), np.abs(p.imag), r]
    if zeros is not None and len(zeros):
        parts.append(np.abs(np.asarray(zeros, complex)))
    w = _unique(np.concatenate(parts))
    return _away_from_poles(1j * _thin(w[np.isfinite(w)], 48), p)


def _away_from_poles(pts: np.ndarray, poles: np.ndarray, rel: float = 1e-6) -> np.ndarray:
    """The check points not within ``rel`` (relative) of a pole: there the response is set by
    how the pole itself rounds (a pole at z = 1 to the last bit in one form and 1 + 1e-16 in
    the other), not by the form, so comparing there says nothing about the form."""
    p = np.asarray(poles, complex)
    if not len(p) or not len(pts):
        return pts
    d = np.abs(pts[:, None] - p[None, :])
    keep = np.all(d > rel * np.maximum(1.0, np.abs(p))[None, :], axis=1)
    return pts[keep] if np.any(keep) else pts


def _unique(x: np.ndarray) -> np.ndarray:
    """``np.unique`` of a 1-D array without NaNs (the same sort and the same test), without
    its first call's import of numpy.ma (30 ms of a ``sdp discretize``)."""
    x = np.sort(x)
    return x[np.concatenate(([True], x[1:] != x[:-1]))] if len(x) else x


def _thin(x: np.ndarray, most: int) -> np.ndarray:
    if len(x) <= most:
        return x
    keep = _unique(np.linspace(0, len(x) - 1, most).round().astype(int))
    return x[keep]


def response_error(h_test: np.ndarray, h_ref: np.ndarray, scale: np.ndarray | None = None,
                   peak: float | None = None):
    """The module's relative error measure: ``(error, tolerance)``; reliable if error <= tolerance.

    ``scale`` (the ``|C||X| + |D|`` of :func:`sdpkit._zeros.ss_eval`) raises the
    tolerance at a point where the state space is ill conditioned, to ``1e3 eps scale / |H|``
    when that exceeds TOL; ``tolerance`` is the bound at the worst point. ``peak`` (default:
    the largest ``|h_ref|`` given) sets the floor ``FLOOR * peak``.
    """
    ok = np.isfinite(h_ref)
    if not np.any(ok):
        return 0.0, TOL
    h_ref, h_test = h_ref[ok], h_test[ok]
    peak = float(np.max(np.abs(h_ref))) if peak is None else float(peak)
    den = np.maximum(np.abs(h_ref), FLOOR * peak) if peak > 0 else np.ones(len(h_ref))
    with np.errstate(invalid="ignore", over="ignore"):
        e = np.abs(h_test - h_ref) / den
    e = np.where(np.isfinite(e), e, np.inf)
    allow = np.full(len(e), TOL) if scale is None else np.maximum(TOL, 1e3 * _EPS * scale[ok] / den)
    allow = allow / MARGIN
    ratio = float(np.max(e / allow))
    emax = float(np.max(e))
    if not np.isfinite(ratio):
        return float("inf"), TOL
    return emax, (emax / ratio if ratio > 0 else TOL)


def sos_eval(sos: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """The response of second-order sections (scipy layout) at the points ``pts``."""
    x = np.asarray(pts, complex)
    h = np.ones_like(x)
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for b0, b1, b2, _, a1, a2 in np.asarray(sos, float):
            h = h * ((b0 * x + b1) * x + b2) / ((x + a1) * x + a2)
    return h


def _pair(z: np.ndarray, tol: float = 1e-7) -> np.ndarray | None:
    from ._realization import pair_conjugates

    try:
        return pair_conjugates(z, "zeros", tol=tol)
    except ValueError:
        return None


def ss_poles(A) -> np.ndarray:
    """The eigenvalues of ``A`` with exact conjugate symmetry where they pair (as found)."""
    poles = np.linalg.eigvals(A) if A.shape[0] else np.zeros(0, complex)
    try:
        from ._realization import pair_conjugates

        poles = pair_conjugates(poles, "poles", tol=1e-7)
    except ValueError:
        pass
    return np.asarray(poles, complex)


def derive_siso_zpk(A, B, C, D, poles=None, given=None, domain: str = "z"):
    """Zeros, poles and gain of a SISO state space, checked against it.

    ``given = (zeros, poles, gain)`` is a method's own zpk, tried first. Returns
    ``(zeros, poles, gain, DerivedCheck, (points, h, scale))``, the last the state
    space's values at the check points (for checking further forms at no cost).
    """
    poles = ss_poles(A) if poles is None else np.asarray(poles, complex)
    pts_fn = check_points_z if domain == "z" else check_points_s
    pts = pts_fn(poles)
    h, s = ss_eval(A, B, C, D, pts)
    fin = np.isfinite(h)
    pts, h, s = pts[fin], h[fin], s[fin]
    if len(h) == 0:  # pragma: no cover - poles everywhere we look
        pts = (np.exp(1j * np.linspace(0.1, 3.0, 7)) * 1.1) if domain == "z" else 1j * np.linspace(0.1, 10, 7)
        h, s = ss_eval(A, B, C, D, pts)
    weight = _weight(h, s)
    best = None
    dense = _Dense(A, B, C, D, poles, domain)
    if given is not None:
        gz, gp, gk = (np.asarray(given[0], complex), np.asarray(given[1], complex), float(given[2]))
        e, tol = response_error(zpk_eval(gz, gp, gk, pts), h, s)
        if e <= tol:
            e, tol = max((e, tol), dense.error(gz, gp, gk), key=lambda et: et[0] / et[1])
        chk = DerivedCheck(e, tol, e <= tol, "method", len(pts))
        if chk.reliable:
            return gz, gp, gk, chk, (pts, h, s)
        best = (gz, gp, gk, chk)
    if np.all(h == 0):
        return np.zeros(0, complex), poles, 0.0, DerivedCheck(0.0, TOL, True, "zero system", len(pts)), (pts, h, s)
    found = staircase_zpk(A, B, C, D, poles, pts, h, s, weight, domain, dense)
    if found is not None:
        zj, k, chk = found
        if chk.reliable:
            if best is not None:
                chk = DerivedCheck(chk.error, chk.tolerance, True, chk.route + " (the method's zpk disagreed)",
                                   chk.points, chk.deflated)
            return zj, poles, k, chk, (pts, h, s)
        if best is None or chk.error / chk.tolerance < best[3].error / best[3].tolerance:
            best = (zj, poles, k, chk)
    if domain == "z":
        got = _deflated(A, B, C, D, pts, h, s, weight, dense)
        if got is not None:
            return (*got, (pts, h, s))
    if best is None:
        return None, poles, None, DerivedCheck(float("inf"), TOL, False, "none", len(pts)), (pts, h, s)
    return (*best, (pts, h, s))


def _weight(h, s):
    """The weight of each check point in the gain fit (:func:`sdpkit._zeros.fit_gain`, a least
    squares fit in the check's relative measure): ``1 / allow^2``, ``allow`` the tolerance
    :func:`response_error` holds that point to (relative to TOL), so that the fit leans on
    the points where the check is strict and not where the state space is ill conditioned."""
    peak = float(np.max(np.abs(h))) if len(h) else 0.0
    den = np.maximum(np.abs(h), FLOOR * peak) if peak > 0 else np.ones(len(h))
    allow = np.maximum(1.0, 1e3 * _EPS * s / (den * TOL))
    return 1.0 / allow**2


def _deflated(A, B, C, D, pts, h, s, weight, dense: _Dense):
    """The retry for a model with a spurious cluster of poles at z = 0 (see :mod:`sdpkit._modal`).

    ``dense`` is the state space the result must agree with on the dense grid (``pts, h,
    s`` are its values at the check points).
    """
    from ._modal import deflate_zero_part, zero_cluster_radii

    for r0 in zero_cluster_radii(A):
        red = deflate_zero_part(A, B, C, D, r0)
        if red is None:
            continue
        Ar, Br, Cr, Dr = red
        p = _pair(np.linalg.eigvals(Ar) if Ar.shape[0] else np.zeros(0, complex))
        if p is None:
            continue
        found = staircase_zpk(Ar, Br, Cr, Dr, p, pts, h, s, weight, "z", dense)
        if found is not None and found[2].reliable:
            zj, k, chk = found
            return zj, p, k, DerivedCheck(chk.error, chk.tolerance, True, "deflated z = 0 part, " + chk.route,
                                          chk.points, chk.deflated)
    return None


def zpk_from_equivalent(A, B, C, D, probe, others, label: str):
    """Zeros, poles and gain of ``(A, B, C, D)`` taken from equivalent state spaces.

    ``others`` are ``(A2, B2, C2, D2, zpk2)`` with the same transfer function from a
    different realization (e.g. :func:`sdpkit._modal.modal_system` discretized by the
    same method), ``zpk2`` that model's own checked zpk or None. A candidate (that zpk,
    or the deflated staircase of ``A2``) is accepted only if it agrees with ``(A, B, C, D)``
    at the check points ``probe = (pts, h, s)`` and on the dense grid. Returns
    ``(zeros, poles, gain, DerivedCheck)`` or None.
    """
    pts, h, s = probe
    dense = _Dense(A, B, C, D, np.linalg.eigvals(A) if A.shape[0] else np.zeros(0, complex), "z")
    for A2, B2, C2, D2, zpk2 in others:
        if zpk2 is not None:
            z2, q2, k2 = zpk2
            e, tol = response_error(zpk_eval(z2, q2, k2, pts), h, s)
            if e <= tol and dense.agrees(z2, q2, k2):
                return z2, q2, k2, DerivedCheck(e, tol, True, label, len(pts))
        p2 = _pair(np.linalg.eigvals(A2)) if A2.shape[0] else np.zeros(0, complex)
        found = None if p2 is None else staircase_zpk(A2, B2, C2, D2, p2, pts, h, s, _weight(h, s), "z", dense)
        if found is not None and found[2].reliable:
            c = found[2]
            return found[0], p2, found[1], DerivedCheck(c.error, c.tolerance, True, label + ", " + c.route,
                                                        len(pts), c.deflated)
        got = _deflated(A2, B2, C2, D2, pts, h, s, _weight(h, s), dense)
        if got is not None:
            return got[0], got[1], got[2], DerivedCheck(got[3].error, got[3].tolerance, True,
                                                        label + ", " + got[3].route, len(pts), got[3].deflated)
    return None


def staircase_zpk(A, B, C, D, poles, pts, h, s, weight, domain: str = "z", dense: _Dense | None = None,
                  shifts: tuple[float, ...] = (0.0, 1.0)):
    """The best staircase candidate: ``(zeros, gain, DerivedCheck)`` or None.

    Candidates: after ``j`` deflations (the first guess is the first non-negligible
    ``d_j``, then its neighbours, then, for ``n <= 24``, every other ``j`` including 0),
    the ``n - j`` zeros by the reduced pencil and by the output-zeroing closed loop,
    Newton-refined on the state space where that helps; for a discrete model whose poles
    cluster near ``z = 1`` the same again on ``A - I`` (zeros shifted back by 1: the
    eigensolver's error is then relative to ``|A - I|``, not to ``|A| ~ 1``). Each gets
    its gain fitted at the check points; the most deflated candidate that agrees wins.
    ``shifts``: the variants ``A - shift I`` tried, in order (a shift only for ``"z"``).
    """
    n = A.shape[0]
    variants = [(np.asarray(A, float) - sh * np.eye(n), sh) for sh in shifts if sh == 0.0 or (domain == "z" and n)]
    cands = []

    def score(j, zj, label):
        if zj is None or not np.all(np.isfinite(zj)) or (zj := _pair(zj)) is None:
            return None
        k = fit_gain(zj, poles, h, pts, weight)
        if not np.isfinite(k) or k == 0.0:
            return None
        e, tol = response_error(zpk_eval(zj, poles, k, pts), h, s)
        return (j, zj, k, e, tol, label)

    for Av, shift in variants:
        stair = staircase(Av, B, C, D)
        # first guess: deflate while d_j is rounding-level next to |b_j| |c_j| (balanced)
        j0 = len(stair) - 1
        for j, (Aj, bj, cj, dj) in enumerate(stair):
            if abs(dj) > 1e-10 * max(float(np.linalg.norm(bj) * np.linalg.norm(cj)), 1e-300) or Aj.shape[0] == 0:
                j0 = j
                break
        order = [j0]
        for dj in range(1, 3 if n > 24 else 5):
            order += [j0 + dj, j0 - dj]
        if n <= 24:
            order += list(range(len(stair)))
        order = list(dict.fromkeys(j for j in order if 0 <= j < len(stair)))
        label = "staircase" if not shift else "staircase (A - I)"

        def trial(j, refine, Av=Av, shift=shift, stair=stair, label=label):
            Aj, bj, cj, dj = stair[j]
            raw = [pencil_zeros(Aj, bj, cj, dj, n - j), markov_zeros(Av, B, C, D, j)]
            got = [c for c in (score(j, None if r is None else r + shift, label) for r in raw) if c is not None]
            if not got:
                return None
            c = min(got, key=lambda c: c[3] / c[4])
            if refine and c[3] > c[4] and n <= 40:
                r = score(j, refine_zeros(A, B, C, D, c[1]), label)
                if r is not None and r[3] / r[4] < c[3] / c[4]:
                    c = r
            return c

        mine: list = []
        for j in order:
            c = trial(j, True)
            if c is None:
                continue
            mine.append(c)
            if c[3] <= c[4]:
                # one more deflation may still agree (a near-infinite zero): prefer it if so
                if j + 1 < len(stair) and j + 1 not in [x[0] for x in mine]:
                    c2 = trial(j + 1, True)
                    if c2 is not None:
                        mine.append(c2)
                got = _accept(mine, poles, dense)
                if got is not None:
                    j, zj, k, e, tol, lab = got
                    return zj, k, DerivedCheck(e, tol, True, lab, len(pts), j)
                # none of them holds between the check points: go on with the other counts
        cands += mine
    if not cands:
        return None
    j, zj, k, e, tol, label = min(cands, key=lambda c: c[3] / c[4])
    return zj, k, DerivedCheck(e, tol, False, label, len(pts), j)


def _accept(cands: list, poles, dense: _Dense | None):
    """The most deflated of ``cands`` that agrees at the check points (and is not much worse
    than the best there) and, where ``dense`` is given, on the dense grid too: a form can
    agree at the check points and still be off between them. A candidate that fails the
    dense grid gets the dense error in its place in ``cands`` (so it is never taken later)."""
    agree = [c for c in cands if c[3] <= c[4]]
    if not agree:
        return None
    emin = min(c[3] for c in agree)
    good = [c for c in agree if c[3] <= max(10.0 * emin, 1e-3 * c[4])]
    for c in sorted(good, key=lambda c: -c[0]):
        if dense is None:
            return c
        de, dtol = dense.error(c[1], poles, c[2])
        if de <= dtol:
            return c
        cands[next(i for i, x in enumerate(cands) if x is c)] = (*c[:3], de, dtol, c[5])
    return None


class _Dense:
    """The state space on a dense grid (400 angles up to 0.999 pi, or 400 frequencies for a
    continuous system), evaluated once and only when a form is about to be accepted, plus
    points next to the form's own zeros that lie near the unit circle (the imaginary
    axis): a zero misplaced by ``dz`` puts an error ``dz / |x - z|`` into the response,
    which peaks over a width of about the zero's distance to the circle, narrower than
    the grid's spacing (a Milne model passed the check points and the 400 angles but was
    off 2.7e-8 between them). The poles are the state space's own, and their angles are
    check points already."""

    def __init__(self, A, B, C, D, poles, domain: str):
        self._args = (A, B, C, D, np.asarray(poles, complex), domain)
        self._val: tuple | None = None

    def _grid(self):
        if self._val is None:
            from ._modal import dense_points

            A, B, C, D, poles, domain = self._args
            pts = _away_from_poles(dense_points(domain, poles), poles)
            h, s = ss_eval(A, B, C, D, pts)
            fin = np.isfinite(h)
            self._val = (pts[fin], h[fin], s[fin])
        return self._val

    def error(self, zeros, poles, gain) -> tuple[float, float]:
        pts, h, s = self._grid()
        # the floor is the grid's (points next to a pole on the circle would raise the peak)
        peak = float(np.max(np.abs(h))) if len(h) else None
        A, B, C, D, own, domain = self._args
        near = _away_from_poles(near_points(zeros, domain), np.concatenate([own, np.asarray(poles, complex)]))
        if len(near):
            h2, s2 = ss_eval(A, B, C, D, near)
            fin = np.isfinite(h2)
            pts, h, s = np.concatenate([pts, near[fin]]), np.concatenate([h, h2[fin]]), np.concatenate([s, s2[fin]])
        if not len(pts):
            return 0.0, TOL
        return response_error(zpk_eval(zeros, poles, gain, pts), h, s, peak)

    def agrees(self, zeros, poles, gain) -> bool:
        e, tol = self.error(zeros, poles, gain)
        return bool(e <= tol)


#: offsets (in units of a root's distance to the circle) of the points placed next to it
_NEAR = np.array([-3.0, -1.5, -0.7, -0.3, 0.0, 0.3, 0.7, 1.5, 3.0])


def near_points(roots: np.ndarray, domain: str = "z", within: float = 0.05, most: int = 24) -> np.ndarray:
    """Points on the unit circle (``domain="z"``) or the imaginary axis next to the ``most``
    roots nearest to it (closer than ``within``; relative to the largest root for ``"s"``):
    at the root's angle (frequency) and ``_NEAR`` times its distance either side."""
    r = np.asarray(roots, complex)
    r = r[np.isfinite(r) & (np.abs(r) > 0)]
    if not len(r):
        return np.zeros(0, complex)
    if domain == "z":
        d, at, top = np.abs(np.abs(r) - 1.0), np.abs(np.angle(r)), 0.999 * np.pi
    else:
        scale = float(np.max(np.abs(r)))
        d, at, top = np.abs(r.real) / scale, np.abs(r.imag), np.inf
    sel = np.flatnonzero(d < within)
    sel = sel[np.argsort(d[sel])][:most]
    if not len(sel):
        return np.zeros(0, complex)
    if domain == "z":
        x = at[sel, None] + _NEAR[None, :] * np.maximum(d[sel], 1e-9)[:, None]
        x = _unique(x[(x >= 0) & (x <= top)])
        return np.exp(1j * x)
    x = at[sel, None] + _NEAR[None, :] * np.maximum(np.abs(r.real[sel]), 1e-12 * scale)[:, None]
    return 1j * _unique(x[x >= 0])


def _trim_front(x: np.ndarray) -> np.ndarray:
    """``np.trim_zeros(x, "f")`` of a 1-D array, without its overhead."""
    nz = np.flatnonzero(x)
    return x[nz[0]:] if len(nz) else x[:0]


def _linear_root(q: np.ndarray) -> np.ndarray | None:
    """``np.roots(q)`` of ``q = [a, b]`` (complex, ``a, b != 0``), bit for bit, without the
    eigensolver: its companion matrix is ``[[-b / a]]``, whose eigenvalue LAPACK returns as
    it is (in the range where it does not scale the matrix); else None (ask np.roots)."""
    if len(q) != 2 or q[1] == 0:
        return None
    w = -q[1:] / q[0]
    m = abs(w[0])
    if not 1e-120 < m < 1e120:
        return None
    return w.real if w[0].imag == 0 else w


def substitution_zpk(zeros, poles, gain, T: float, rho, sigma):
    """The exact zpk of ``H(s)`` under the substitution ``s = rho(z) / (T sigma(z))``.

    ``rho`` and ``sigma`` are real polynomials in z (descending coefficients), e.g. a
    linear multistep integrator ``1/s -> T sigma(z) / rho(z)`` or the bilinear family.
    Each continuous root ``r`` maps to the roots of ``rho(z) - T r sigma(z)``, found in the
    variable ``w = (z - 1) / T`` (where they stay as well conditioned as ``r`` itself);
    the relative degree ``m`` of ``H`` adds ``m`` copies of the roots of ``sigma``. Returns
    ``(zeros, poles, gain)`` or None where a root maps to infinity.
    """
    rho = _trim_front(np.asarray(rho, float))
    sigma = _trim_front(np.asarray(sigma, float))
    K = len(rho) - 1
    if K < 1 or len(sigma) == 0 or len(sigma) - 1 > K:
        return None
    sig_k = np.concatenate([np.zeros(K + 1 - len(sigma)), sigma])  # padded to degree K

    def in_w(p):  # descending z coefficients (degree <= K) -> polynomial in w, z = 1 + T w
        out = np.zeros(K + 1)
        for c in p:  # Horner: out <- out * (1 + T w) + c, fixed length K + 1
            out = np.concatenate([out[1:], [0.0]]) * T + out
            out[-1] += c
        return out

    rho_w = in_w(rho)
    sig_w = in_w(sig_k)

    def mapped(r):
        lead = rho[0] - T * r * sig_k[0]
        if abs(lead) <= 1e-12 * max(1.0, abs(rho[0]), abs(T * r * sig_k[0])):
            return None
        q = _trim_front(rho_w - T * r * sig_w)
        w = _linear_root(q) if K == 1 else None
        if w is None:
            w = np.roots(q) if len(q) > 1 else np.zeros(0, complex)
        if len(w) != K:
            return None
        return 1.0 + T * w, lead

    zs, ps = np.asarray(zeros, complex), np.asarray(poles, complex)
    zo, po = [], []
    k = float(gain)
    lead_ratio = 1.0 + 0j
    for r in zs:
        m = mapped(r)
        if m is None:
            return None
        zo.append(m[0])
        lead_ratio *= m[1]
    for r in ps:
        m = mapped(r)
        if m is None:
            return None
        po.append(m[0])
        lead_ratio /= m[1]
    rel = len(ps) - len(zs)
    sroots = np.roots(sigma) if len(sigma) > 1 else np.zeros(0, complex)
    zo.extend([sroots] * rel)
    k = k * float(np.real(lead_ratio)) * (T * sigma[0]) ** rel
    z = np.concatenate(zo) if zo else np.zeros(0, complex)
    p = np.concatenate(po) if po else np.zeros(0, complex)
    zp, pp = _pair(z, 1e-6), _pair(p, 1e-6)
    if zp is None or pp is None:
        return None
    return zp, pp, k
