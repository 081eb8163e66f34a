"""The FO objective (eq. 1-1 with analytic gradients), the least-squares numerator fit for
given poles, the informed start and the reduced (pole-space) objective.
"""

from __future__ import annotations

import math

import numpy as np

from ..systems import LTISystem, pair_conjugates
from ._fo_kernels import fo_cost_grad
from .cascade import Cascade


# ---------------------------------------------------------------------------------------------
# the design
# ---------------------------------------------------------------------------------------------
class _Objective:
    """E(theta) and its gradient on a fixed grid, scaled by ``scale``.

    ``compiled=True`` uses the numba kernel (:mod:`._fo_kernels`); ``False`` the NumPy
    evaluation of :class:`~.cascade.CascadeGrid` (the reference implementation).
    """

    def __init__(self, cascade: Cascade, w: np.ndarray, H: np.ndarray, v: np.ndarray, T: float,
                 compiled: bool = True) -> None:
        self.cascade = cascade
        self.grid = cascade.prepare(np.exp(-1j * w * T))
        self.H = np.ascontiguousarray(H, dtype=complex)
        self.v = np.ascontiguousarray(v, dtype=float)
        self.scale = 1.0
        self.nfev = 0
        self.compiled = compiled
        self._args = (np.ascontiguousarray(cascade._kind, dtype=np.int64),
                      np.ascontiguousarray(cascade._sign, dtype=float),
                      np.ascontiguousarray(cascade._pfactor, dtype=np.int64),
                      bool(cascade.min_phase), cascade.gain == "free", float(cascade.steady_state),
                      float(self.grid.fixed_one), np.ascontiguousarray(self.grid.x),
                      np.ascontiguousarray(self.grid.fixed, dtype=complex), self.H, self.v)
        self._g = np.zeros(cascade.n_params)
        x = self.grid.x
        self.powers = x[:, None] ** np.arange(cascade.n_zeros + 1)[None, :]
        self.sqrt_v = np.sqrt(self.v)
        self.h_real = np.concatenate([self.sqrt_v * self.H.real, self.sqrt_v * self.H.imag])

    def cost(self, theta: np.ndarray) -> float:
        """E (unscaled), no gradient."""
        if self.compiled:
            return float(fo_cost_grad(np.ascontiguousarray(theta, dtype=float), *self._args, False, self._g, 1.0))
        e = self.grid.evaluate(theta) - self.H
        E = float(np.sum(self.v * (e.real**2 + e.imag**2)))
        return E if math.isfinite(E) else math.inf

    def residuals(self, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Residuals ``r`` (real and imaginary parts of ``sqrt(v scale) (Hd - H)``, so that
        ``r @ r`` is the scaled E) and their Jacobian (2M, P), for Gauss-Newton."""
        self.nfev += 1
        Hd, J = self.grid.evaluate(theta, grad=True)
        sw = self.sqrt_v * math.sqrt(self.scale)
        e = sw * (Hd - self.H)
        Jw = J * sw[None, :]
        r = np.concatenate([e.real, e.imag])
        Jr = np.vstack([Jw.real.T, Jw.imag.T])
        if not (np.all(np.isfinite(r)) and np.all(np.isfinite(Jr))):
            r = np.full_like(r, 1e150)
            Jr = np.zeros_like(Jr)
        return r, Jr

    def jit_objective(self):
        """``(fg, data)`` for the compiled optimizers (:mod:`._plbfgs`): ``fg(theta, g, data)``
        is the numba kernel returning the scaled E and filling ``g``; None when not compiled."""
        if not self.compiled:
            return None
        from ._plbfgs import fo_fg

        return fo_fg, (*self._args, float(self.scale))

    def __call__(self, theta: np.ndarray) -> tuple[float, np.ndarray]:
        """(scaled E, scaled gradient)."""
        self.nfev += 1
        if self.compiled:
            g = np.empty(theta.shape[0])
            return fo_cost_grad(theta, *self._args, True, g, self.scale), g
        Hd, J = self.grid.evaluate(theta, grad=True)
        e = Hd - self.H
        E = float(np.sum(self.v * (e.real**2 + e.imag**2)))
        g = 2.0 * np.real(J @ (self.v * np.conj(e)))
        if not (math.isfinite(E) and np.all(np.isfinite(g))):
            return math.inf, np.zeros(len(theta))
        return E * self.scale, g * self.scale


def _ls_numerator(cascade: Cascade, theta: np.ndarray, obj: "_Objective", grad: bool = False):
    """Least-squares numerator for the poles in ``theta`` (steady-state rule as a linear
    constraint ``sum b_k = c``): ``b`` (ascending ``z^-1``, ``b[0] = A``), and with
    ``grad`` also ``(E, dE/dpoles)`` of the projected error (scaled by ``obj.scale``).

    The numerator enters ``Hd = Q(x) sum_k b_k x^k`` linearly (``Q`` = fixed factors over
    the free denominator), so for fixed poles the best ``b`` solves a linear least-squares
    problem; with ``b_0 = c - sum_{k>0} b_k`` it is unconstrained in ``b_1..b_NZ'``, and at
    its solution ``dE/db = 0``: the derivative of the projected error with respect to a
    pole parameter is the partial derivative at fixed ``b_1..b_NZ'`` (Danskin), i.e.
    ``dHd/dtheta = -Hd (c1' x + c2' x^2)/F(x) + Q dc/dtheta`` with
    ``dc/dtheta = c (c1' + c2')/F(1)``.
    Returns None when the fit is singular or not finite.
    """
    nzf = cascade.n_free_zeros
    c1, c2, d1, d2 = cascade.factor_coefficients(theta)
    den_f = cascade._sign < 0
    x, x2 = obj.grid.x, obj.grid.x2
    F = 1.0 + c1[den_f, None] * x + c2[den_f, None] * x2
    Dx = np.prod(F, axis=0) if den_f.any() else np.ones_like(x)
    Q = obj.grid.fixed / Dx
    Vc = Q[:, None] * obj.powers[:, : nzf + 1]                    # (M, NZ'+1)
    sw = obj.sqrt_v
    Vr = np.vstack([sw[:, None] * Vc.real, sw[:, None] * Vc.imag])
    hr = obj.h_real
    free = cascade.gain == "free"
    try:
        if free:
            bvec = np.linalg.lstsq(Vr, hr, rcond=None)[0]
            csum = 0.0
        else:
            F1 = 1.0 + c1[den_f] + c2[den_f]
            csum = cascade.steady_state * float(np.prod(F1)) / obj.grid.fixed_one
            if nzf:
                Vred = Vr[:, 1:] - Vr[:, :1]
                tail = np.linalg.lstsq(Vred, hr - Vr[:, 0] * csum, rcond=None)[0]
            else:
                tail = np.zeros(0)
            bvec = np.concatenate([[csum - tail.sum()], tail])
    except np.linalg.LinAlgError:
        return None
    if not np.all(np.isfinite(bvec)):
        return None
    if not grad:
        return bvec
    Hd = Vc @ bvec
    e = Hd - obj.H
    E = float(np.sum(obj.v * (e.real**2 + e.imag**2)))
    nzp = nzf + (0 if not free else 0)
    P = cascade.n_params
    idx = np.arange(nzp, P - (1 if free else 0))          # pole parameters
    fj = cascade._pfactor[idx]
    # position of each factor among the denominator factors
    den_pos = np.cumsum(den_f) - 1
    Fj = F[den_pos[fj]]
    dH = -Hd[None, :] * (d1[idx, None] * x + d2[idx, None] * x2) / Fj
    if not free:
        F1j = 1.0 + c1[fj] + c2[fj]
        dH = dH + Q[None, :] * (csum * (d1[idx] + d2[idx]) / F1j)[:, None]
    g = 2.0 * np.real(dH @ (obj.v * np.conj(e)))
    if not (math.isfinite(E) and np.all(np.isfinite(g))):
        return None
    return bvec, E * obj.scale, g * obj.scale


def _numerator_params(cascade: Cascade, theta: np.ndarray, bvec: np.ndarray, min_phase: bool) -> np.ndarray | None:
    """``theta`` with the numerator ``b`` (ascending ``z^-1``) in cascade form."""
    nzf = cascade.n_free_zeros
    th = np.array(theta, float)
    if cascade.gain == "free":
        th[-1] = float(bvec[0])
    if nzf == 0:
        return th
    b = np.array(bvec, float)
    big = float(np.max(np.abs(b)))
    if big == 0:
        return None
    if abs(b[0]) < 1e-6 * big:
        b[0] = math.copysign(1e-6 * big, b[0] if b[0] != 0 else 1.0)
    zeros = np.roots(b)
    if len(zeros) != nzf:  # pragma: no cover - leading coefficient kept nonzero above
        return None
    if min_phase:
        zeros = np.where(np.abs(zeros) > 1, 1 / np.conj(zeros), zeros)
        zeros = np.where(np.abs(zeros) > 0.98, 0.98 * zeros / np.maximum(np.abs(zeros), 1e-300), zeros)
    try:
        zeros = pair_conjugates(zeros, "zeros", tol=1e-7)
    except ValueError:
        return None
    th[:nzf] = cascade.zero_params(zeros)
    return cascade.clip(th)


def _fit_numerator(cascade: Cascade, theta: np.ndarray, obj: "_Objective", min_phase: bool) -> np.ndarray:
    """``theta`` with its numerator (and free gain) from the least-squares fit for its
    poles; ``theta`` unchanged where the fit fails."""
    if cascade.n_free_zeros == 0 and cascade.gain != "free":
        return theta
    b = _ls_numerator(cascade, theta, obj)
    if b is None:
        return theta
    th = _numerator_params(cascade, theta, b, min_phase)
    return theta if th is None else th


def _informed_poles(cascade: Cascade, system: LTISystem, T: float, fixed: np.ndarray) -> np.ndarray:
    """Free poles for the informed start: the system's poles mapped by z = e^{sT} (those
    not held fixed), filled up with spread values where the model has more poles."""
    r = cascade.radius
    p = np.asarray(system.poles)
    p = p[np.abs(p) > 1e-12]
    mapped = np.exp(p * T)
    if fixed.size:
        keep = []
        left = list(fixed)
        for z in mapped:
            j = int(np.argmin(np.abs(np.array(left) - z))) if left else -1
            if left and abs(left[j] - z) < 1e-9:
                left.pop(j)
            else:
                keep.append(z)
        mapped = np.array(keep, complex)
    cands_c = sorted([z for z in mapped if z.imag > 1e-12], key=lambda z: -abs(z))
    cands_r = sorted([z.real for z in mapped if abs(z.imag) <= 1e-12], key=lambda v: -abs(v))
    n_pairs = cascade.n_free_complex // 2
    n_real = cascade.n_free_poles - cascade.n_free_complex
    out: list[complex] = []
    for k in range(n_pairs):
        if k < len(cands_c):
            z = cands_c[k]
        else:
            z = 0.6 * r * np.exp(1j * math.pi * (k + 1) / (n_pairs + 1))
        out += [complex(z), complex(z).conjugate()]
    extra_c = [c.real for c in cands_c[n_pairs:]]
    reals = (cands_r + extra_c)[:n_real]
    spread = [-0.5 * r, 0.0, 0.5 * r, -0.8 * r, 0.8 * r, -0.25 * r, 0.25 * r]
    k = 0
    while len(reals) < n_real:
        reals.append(spread[k % len(spread)] * (1.0 - 0.01 * (k // len(spread))))
        k += 1
    out += [complex(v) for v in reals]
    return np.array(out, complex)


class _PoleObjective:
    """E as a function of the free poles alone, the numerator fitted by linear least
    squares for every pole set (variable projection, Golub and Pereyra 1973); see
    :func:`_ls_numerator` for the gradient. Fewer, better-conditioned variables and
    fewer local minima than the full problem; its optimum is polished in the full eq. 1-2
    parameters afterwards."""

    def __init__(self, obj: "_Objective", cascade: Cascade) -> None:
        self.obj = obj
        self.cascade = cascade
        if cascade.gain != "steady-state":
            raise ValueError("the pole-only objective needs the steady-state gain rule")
        self.nz = cascade.n_free_zeros
        self._th = np.zeros(cascade.n_params)

    def _theta(self, tp: np.ndarray) -> np.ndarray:
        th = self._th.copy()
        th[self.nz:] = tp
        return th

    def full(self, tp: np.ndarray) -> np.ndarray:
        """The full ``theta`` (numerator in cascade form) for the poles ``tp``."""
        return _fit_numerator(self.cascade, self.cascade.clip(self._theta(tp)), self.obj, False)

    def __call__(self, tp: np.ndarray) -> tuple[float, np.ndarray]:
        self.obj.nfev += 1
        r = _ls_numerator(self.cascade, self._theta(np.asarray(tp, float)), self.obj, grad=True)
        if r is None:
            return math.inf, np.zeros(len(tp))
        return r[1], r[2]


def _projected_gradient(obj: _Objective, cascade: Cascade, theta: np.ndarray) -> float:
    """Largest entry of the scaled projected gradient (components pushing against an
    active bound left out), each multiplied by ``max(1, |theta_j|)``."""
    if cascade.n_params == 0:
        return 0.0
    f, g = obj(np.ascontiguousarray(theta, dtype=float))
    if not math.isfinite(f):
        return math.inf
    with np.errstate(invalid="ignore"):
        at_lo = theta <= cascade.lower + 1e-12 * np.maximum(1.0, np.abs(cascade.lower))
        at_hi = theta >= cascade.upper - 1e-12 * np.maximum(1.0, np.abs(cascade.upper))
    pg = np.where((at_lo & (g > 0)) | (at_hi & (g < 0)), 0.0, g) * np.maximum(1.0, np.abs(theta))
    return float(np.max(np.abs(pg)))
