"""Frequency-domain optimal discrete models: the report's FO method (Part I §1.1.1).

:func:`fo` fits a discrete model in the cascade form of eq. 1-2 (see
:mod:`sdpkit.design.cascade`) to the continuous frequency response by minimizing
(eq. 1-1, with optional weights ``v_m``)::

    E = sum_m v_m | H(j w_m) - Hd(e^{j w_m T}) |^2

over the zero coefficients and the pole radii/angles, with the gain fixed by the
steady-state condition, the poles either mapped exactly (``z = e^{s T}``, eq. 1-5) or
kept inside the circle ``|z| <= r`` (eq. 1-6; default ``r = e^{T Re(s)}`` of the slowest
pole), and optionally minimum-phase zeros. Gradients are analytic; the optimizer of the
search is by default ``"lbfgsbjit"``, a projected L-BFGS compiled with numba together
with the error kernel (no Python per iteration), polished by scipy's L-BFGS-B; the
report's Fletcher-Powell (DFP) with ``optimizer="dfp"``. Several starts (one from the mapped poles, the others with random
poles, each with its numerator fitted by linear least squares) make the result
independent of a lucky start.

Frequency grids (:func:`frequency_grid`): ``"start:stop:count"`` (uniform),
``"log:start:stop:count"`` (logarithmic) or an explicit list, in rad/s, all at or
below the Nyquist frequency ``pi/T``. The default is the report's proportion: 20 points
uniform from ``0.035 pi/T`` to ``0.7 pi/T`` (0.35 .. 7 rad/s at ``T = pi/10``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from ..methods import check_period
from ..model import DiscreteModel
from ..systems import LTISystem, as_system, pair_conjugates
from ._fo_kernels import fo_cost_grad
from .cascade import Cascade, _count, steady_state_target
from .optimizers import OPTIMIZERS, minimize

__all__ = ["fo", "FOResult", "frequency_grid", "frequency_error", "at_period", "compare_responses", "ModelResponse",
           "DEFAULT_STARTS", "DEFAULT_HOPS", "DEFAULT_MAX_STARTS",
           "default_pole_radius", "DEFAULT_GRID_COUNT"]

#: number of starts of the multi-start search (one informed, the rest random)
DEFAULT_STARTS = 8
#: number of hops: restarts from random perturbations of the best point so far
DEFAULT_HOPS = 8
#: the search goes on (random starts and hops in turn) until the best point has been
#: reached by ``confirm`` runs or this many runs in all
DEFAULT_MAX_STARTS = 48
#: first-order optimality test: max_j |projected dE/dtheta_j| max(1, |theta_j|) <= CONVERGENCE * E
#: (a change of 1% of any parameter changes E by at most about 1e-4 of itself, to first order)
CONVERGENCE = 1e-2
#: ... or below this fraction of sum v |H|^2 (the error of the zero model): fits so close
#: that the gradient is at the resolution of the evaluation
GRADIENT_FLOOR = 1e-9
#: points of the default grid (the report's 20 points, 0.035..0.7 of the Nyquist frequency)
DEFAULT_GRID_COUNT = 20
#: rounds of the trf / L-BFGS-B final polish while neither stops on its own test
POLISH_ROUNDS = 4
_INIT = ("informed", "random")
_SEARCH = ("full", "projected")


# ---------------------------------------------------------------------------------------------
# frequency grids
# ---------------------------------------------------------------------------------------------
def _num(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{what}: {text!r} is not finite")
    return v


def _int_count(text: Any, what: str) -> int:
    try:
        v = float(text)
    except (TypeError, ValueError):
        raise ValueError(f"{what}: the point count {text!r} is not a whole number") from None
    if not math.isfinite(v) or v != int(v) or v < 1:
        raise ValueError(f"{what}: the point count must be a whole number >= 1, got {text!r}")
    return int(v)


def frequency_grid(spec: Any = None, T: float | None = None) -> np.ndarray:
    """Frequencies (rad/s) of an FO grid.

    ``spec``: ``"start:stop:count"`` (uniform, ``numpy.linspace``), ``"log:start:stop:count"``
    (logarithmic, ``start > 0``), a list of numbers (or a string of numbers separated by
    commas or spaces), or None for the default (20 points from ``0.035 pi/T`` to
    ``0.7 pi/T``; needs ``T``). With ``T`` given, a frequency above the Nyquist
    frequency ``pi/T`` is rejected.
    """
    if spec is None:
        if T is None:
            raise ValueError("grid: the default grid needs the sampling period T")
        T = check_period(T)
        wn = math.pi / T
        w = np.linspace(0.7 * wn / DEFAULT_GRID_COUNT, 0.7 * wn, DEFAULT_GRID_COUNT)
    elif isinstance(spec, str):
        text = spec.strip()
        if not text:
            raise ValueError("grid is empty; give 'start:stop:count', 'log:start:stop:count' or a list of rad/s")
        if ":" in text:
            parts = [p.strip() for p in text.split(":")]
            log = parts[0].lower() == "log"
            if log:
                parts = parts[1:]
            if len(parts) != 3:
                raise ValueError(
                    f"grid {spec!r}: expected 'start:stop:count' or 'log:start:stop:count' (rad/s)")
            a = _num(parts[0], f"grid {spec!r}")
            b = _num(parts[1], f"grid {spec!r}")
            n = _int_count(parts[2], f"grid {spec!r}")
            if b < a:
                raise ValueError(f"grid {spec!r}: stop {b} is below start {a}")
            if n == 1 and b != a:
                raise ValueError(f"grid {spec!r}: one point needs start == stop")
            if log:
                if a <= 0:
                    raise ValueError(f"grid {spec!r}: a logarithmic grid needs start > 0 rad/s, got {a}")
                w = np.geomspace(a, b, n)
            else:
                w = np.linspace(a, b, n)
        else:
            parts = [p for p in text.replace(",", " ").split() if p]
            w = np.array([_num(p, f"grid {spec!r}") for p in parts], float)
    else:
        try:
            w = np.atleast_1d(np.asarray(spec, dtype=float))
        except (TypeError, ValueError):
            raise ValueError(f"grid must be 'start:stop:count', 'log:start:stop:count' or numbers, got {spec!r}") from None
        if w.ndim != 1:
            raise ValueError(f"grid must be one-dimensional, got shape {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError("grid contains non-finite frequencies")
    if w.size == 0:
        raise ValueError("grid is empty; give at least one frequency (rad/s)")
    if np.any(w < 0):
        raise ValueError(f"grid frequencies must be >= 0 rad/s, got {float(w.min())}")
    if len(np.unique(w)) != len(w):
        raise ValueError("grid has repeated frequencies")
    if T is not None:
        T = check_period(T)
        wn = math.pi / T
        if np.any(w > wn * (1 + 1e-12)):
            bad = float(w.max())
            raise ValueError(
                f"grid frequency {bad:g} rad/s is above the Nyquist frequency pi/T = {wn:.6g} rad/s (T = {T:g} s): "
                "a discrete model cannot be fitted there")
    return w


def _weights(weights: Any, w: np.ndarray, H: np.ndarray) -> np.ndarray:
    if weights is None:
        return np.ones_like(w)
    if isinstance(weights, str):
        key = weights.strip().lower()
        if key == "relative":
            mag = np.abs(H)
            if np.any(mag == 0):
                raise ValueError("weights='relative' needs H(jw) != 0 at every grid frequency")
            return 1.0 / mag**2
        raise ValueError(f"weights must be None, 'relative' or one number >= 0 per grid frequency, got {weights!r}")
    try:
        v = np.atleast_1d(np.asarray(weights, float))
    except (TypeError, ValueError):
        raise ValueError(f"weights must be numbers, got {weights!r}") from None
    if v.shape != w.shape:
        raise ValueError(f"weights has {v.size} entries but the grid has {w.size} frequencies")
    if not np.all(np.isfinite(v)) or np.any(v < 0) or not np.any(v > 0):
        raise ValueError("weights must be finite, >= 0 and not all zero")
    return v


# ---------------------------------------------------------------------------------------------
# result
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class FOResult:
    """An FO design: the discrete model, its eq. 1-2 parameters and how it was found.

    ``model`` is a :class:`~sdpkit.model.DiscreteModel` (simulate it, sweep it, plot it);
    ``gain`` is ``A`` of eq. 1-2 (equal to ``model.gain``); ``a``/``b`` are the report's
    coefficients (see :meth:`Cascade.report_coefficients`); ``numerator_factors`` and
    ``denominator_factors`` the free factors as ascending ``z^-1`` coefficients;
    ``zeros``/``poles`` the z-plane roots of ``model``; ``cost`` is E at the optimum;
    ``iterations``/``history`` belong to the best start (``history``: E per iteration);
    ``start_costs`` holds the final E of every start and hop, ``evaluations`` counts the
    evaluations of E and its gradient over all of them; ``gradient_norm`` is the largest
    entry of the projected gradient ``|dE/dtheta_j| max(1, |theta_j|)`` at the result (bounds
    that are active left out); ``converged`` means that ``gradient_norm <= 1e-2 E`` (or
    ``<= 1e-9 sum v|H|^2`` for nearly exact fits; :data:`CONVERGENCE`, :data:`GRADIENT_FLOOR`:
    first-order optimality relative to the error) or that the final optimizer stopped on
    its own convergence test (``message`` says which).
    """

    model: DiscreteModel
    system: LTISystem
    T: float
    cascade: Cascade
    params: np.ndarray
    gain: float
    cost: float
    zeros: np.ndarray
    poles: np.ndarray
    a: tuple[float, ...]
    b: tuple[float, ...]
    numerator_factors: tuple[tuple[float, ...], ...]
    denominator_factors: tuple[tuple[float, ...], ...]
    grid: np.ndarray
    weights: np.ndarray
    radius: float
    exact_poles: bool
    min_phase: bool
    steady_state: str
    optimizer: str
    iterations: int
    evaluations: int
    converged: bool
    message: str
    history: tuple[float, ...]
    start_costs: tuple[float, ...]
    seconds: float
    gradient_norm: float = 0.0

    def __post_init__(self) -> None:
        for k in ("params", "zeros", "poles", "grid", "weights"):
            v = np.array(getattr(self, k))
            v.setflags(write=False)
            object.__setattr__(self, k, v)

    @property
    def num(self) -> np.ndarray:
        """Numerator in descending powers of z (padded to the length of ``den``)."""
        return self.model.num

    @property
    def den(self) -> np.ndarray:
        """Denominator in descending powers of z, ``den[0] == 1``."""
        return self.model.den

    @property
    def spectral_radius(self) -> float:
        return self.model.spectral_radius

    def at_period(self, T: float) -> DiscreteModel:
        """The same difference equation run at frame time ``T`` (see :func:`at_period`)."""
        return at_period(self.model, T)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (``num``/``den`` descending in z, ``den[0] == 1``)."""
        return {
            "num": self.num.tolist(), "den": self.den.tolist(), "gain": self.gain, "cost": self.cost,
            "poles": [complex(p) for p in self.poles], "zeros": [complex(z) for z in self.zeros],
            "a": list(self.a), "b": list(self.b), "T": self.T, "radius": self.radius,
            "exact_poles": self.exact_poles, "min_phase": self.min_phase, "steady_state": self.steady_state,
            "optimizer": self.optimizer, "iterations": self.iterations, "evaluations": self.evaluations,
            "converged": self.converged, "grid": self.grid.tolist(), "start_costs": list(self.start_costs),
        }

    def __repr__(self) -> str:
        return (f"<FOResult T={self.T:g} NZ={self.cascade.n_zeros} NP={self.cascade.n_poles} "
                f"NCP={self.cascade.n_complex_poles} cost={self.cost:.6g} gain={self.gain:.6g}>")


def at_period(model: DiscreteModel, T: float) -> DiscreteModel:
    """The same discrete coefficients run at another frame time ``T`` (report Fig. 1-6).

    A difference equation designed at one period and run at another is the same
    ``A, B, C, D`` with another ``T``; compare it against the exact reference on the new
    grid to see what the change of frame time costs.
    """
    T = check_period(T)
    if model.stages:
        raise ValueError("at_period needs a z-form model (this one evaluates the input inside the step)")
    info = dict(model.info)
    info["designed_for_T"] = model.T
    return DiscreteModel(model.A, model.B, model.C, model.D, T, model.method, dict(model.options),
                         zeros=model.zeros, poles=model.poles, gain=model.gain, system=model.system, info=info)


def frequency_error(model: DiscreteModel | FOResult, system: Any, grid: Any = None, weights: Any = None) -> float:
    """E of eq. 1-1 for any discrete model of ``system`` on ``grid`` (default: the FO
    default for the model's T; for an :class:`FOResult`, its own grid and weights)."""
    if isinstance(model, FOResult):
        if grid is None:
            grid, weights = model.grid, model.weights if weights is None else weights
        model = model.model
    sys = as_system(system)
    w = frequency_grid(grid, model.T)
    H = sys.freqresp(w)
    v = _weights(weights, w, H)
    Hd = model.freqresp(w)
    return float(np.sum(v * np.abs(H - Hd) ** 2))


# ---------------------------------------------------------------------------------------------
# the design
# ---------------------------------------------------------------------------------------------
def default_pole_radius(system: LTISystem, T: float, tol: float = 1e-12) -> float:
    """``e^{T Re(s)}`` of the slowest pole (eq. 1-6), poles at s = 0 left out (1 if none)."""
    p = np.asarray(system.poles)
    p = p[np.abs(p) > tol]
    if p.size == 0:
        return 1.0
    return float(min(1.0, math.exp(T * float(np.max(p.real)))))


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


def _count_arg(v: Any, what: str) -> int | None:
    """``None`` (use the default) or a whole number >= 0 (the cascade's own check)."""
    return None if v is None else _count(v, what)


def fo(
    system: Any,
    T: float,
    zeros: int | None = None,
    poles: int | None = None,
    complex_poles: int | None = None,
    *,
    grid: Any = None,
    weights: Any = None,
    pole_radius: float | None = None,
    exact_poles: bool = False,
    min_phase: bool = False,
    optimizer: str = "lbfgsbjit",
    polish: str | None = None,
    starts: int = DEFAULT_STARTS,
    hops: int = DEFAULT_HOPS,
    max_starts: int = DEFAULT_MAX_STARTS,
    confirm: int = 3,
    max_restarts: int = 10,
    hop_scale: float = 0.25,
    search: str = "full",
    seed: int | np.random.Generator | None = 0,
    init: str = "informed",
    max_iter: int = 1000,
    gtol: float = 1e-10,
    ftol: float = 1e-14,
) -> FOResult:
    """Frequency-domain optimal discrete model of ``system`` at period ``T`` (report §1.1.1).

    Parameters
    ----------
    system : anything :func:`sdpkit.as_system` accepts (SISO, stable or with poles at s = 0).
    T : sampling period in seconds (> 0).
    zeros, poles : NZ and NP, the numbers of ``z^-1`` factors of numerator and
        denominator (default: the system's order for both).
    complex_poles : NCP, how many of the NP poles are complex (even; default: as many as
        the system has, up to NP).
    grid : frequencies in rad/s: ``"start:stop:count"``, ``"log:start:stop:count"`` or a
        list (default: 20 points from ``0.035 pi/T`` to ``0.7 pi/T``); see
        :func:`frequency_grid`.
    weights : None, ``"relative"`` (``1/|H|^2``) or one weight >= 0 per frequency.
    pole_radius : r in (0, 1]: every free pole has ``|z| <= r`` (default
        :func:`default_pole_radius`, eq. 1-6).
    exact_poles : map the system's poles exactly (``z = e^{sT}``, eq. 1-5); extra model
        poles (NP above the system's order) stay free inside ``r``.
    min_phase : keep every free zero in ``|z| <= 1``.
    optimizer : ``"lbfgsbjit"`` (default; the compiled projected L-BFGS, also spelled
        ``"lbfgsb-jit"``), ``"lbfgsb"`` (scipy's L-BFGS-B), ``"dfp"`` (the report's
        Fletcher-Powell), ``"bfgs"``, ``"slsqp"`` or ``"trf"`` (Gauss-Newton trust region
        on the residuals; see :mod:`sdpkit.design.optimizers`), for every local run.
    polish : the optimizer of the final polish (default: ``optimizer``, except that the
        default ``"lbfgsbjit"`` search is polished by ``"lbfgsb"``; with an ``"lbfgsb"``
        polish, ``"trf"`` follows where L-BFGS-B stops short of the first-order test, in
        turn with L-BFGS-B while trf runs out of evaluations, up to ``POLISH_ROUNDS``).
    starts : number of starts (>= 1): the informed one and random ones (poles uniform in
        their box, numerator fitted by least squares).
    hops : further starts from random perturbations of the best point so far (normal,
        ``hop_scale`` times each bounded parameter's range).
    max_starts, confirm : after ``starts + hops`` runs the search goes on, random starts and
        hops in turn, until ``confirm`` runs have reached the best point (within 1e-6
        relative) or ``max_starts`` runs in all. The best of all is polished in the full
        parameters and kept.
    seed : seed or ``numpy.random.Generator`` for the random starts and hops.
    init : ``"informed"`` (first start from the mapped poles, default) or ``"random"``
        (every start random).
    max_iter, gtol, ftol : per-run limits of the optimizer (on E scaled to 1 at the
        informed start).
    max_restarts : restarts of the final polish while it stops short of
        ``gradient_norm <= 1e-2 E`` and still improves.

    The gain follows the steady-state condition (:func:`~.cascade.steady_state_target`):
    the discrete DC gain equals the continuous one; with ``m`` integrators the model
    keeps ``m`` poles at ``z = 1`` and matches ``lim_{s->0} s^m H(s)``.
    """
    with _single_threaded_blas():
        return _fo(system, T, zeros, poles, complex_poles, grid=grid, weights=weights, pole_radius=pole_radius,
                   exact_poles=exact_poles, min_phase=min_phase, optimizer=optimizer, polish=polish,
                   starts=starts, hops=hops,
                   max_starts=max_starts, confirm=confirm, max_restarts=max_restarts, hop_scale=hop_scale, search=search, seed=seed, init=init, max_iter=max_iter, gtol=gtol, ftol=ftol)


def _single_threaded_blas():
    """BLAS limited to one thread while the design runs (threadpoolctl, when installed):
    the optimizers make thousands of tiny BLAS calls, which multithreaded OpenBLAS
    slows down several times; the previous setting is restored afterwards."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # pragma: no cover
        import contextlib

        return contextlib.nullcontext()
    return threadpool_limits(limits=1, user_api="blas")


def _fo(system, T, zeros, poles, complex_poles, *, grid, weights, pole_radius, exact_poles, min_phase, optimizer,
        polish, starts, hops, max_starts, confirm, max_restarts, hop_scale, search, seed, init, max_iter, gtol, ftol) -> FOResult:
    t0 = time.perf_counter()
    sys = as_system(system)
    if not sys.is_siso:
        raise ValueError(f"fo needs a SISO system; this one has {sys.n_inputs} inputs and {sys.n_outputs} outputs")
    T = check_period(T)
    ps = np.asarray(sys.poles)
    if np.any(ps.real > 1e-12):
        raise ValueError("fo needs a stable system (poles with Re(s) <= 0): the frequency response of an unstable "
                         "system is not the response it shows in simulation")
    NZ = _count_arg(zeros, "zeros (NZ)")
    NP = _count_arg(poles, "poles (NP)")
    NCP = _count_arg(complex_poles, "complex_poles (NCP)")
    if not isinstance(exact_poles, (bool, np.bool_)):
        raise ValueError(f"exact_poles must be true or false, got {exact_poles!r}")
    if not isinstance(min_phase, (bool, np.bool_)):
        raise ValueError(f"min_phase must be true or false, got {min_phase!r}")
    opt_key = str(optimizer).strip().lower().replace("-", "")
    if opt_key not in OPTIMIZERS:
        raise ValueError(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {optimizer!r}")
    starts = _count_arg(starts, "starts")
    if starts is None or starts < 1:
        raise ValueError(f"starts must be a whole number >= 1, got {starts!r}")
    hops = _count_arg(hops, "hops")
    if hops is None:
        raise ValueError("hops must be a whole number >= 0, got None")
    max_starts = _count_arg(max_starts, "max_starts")
    confirm = _count_arg(confirm, "confirm")
    if max_starts is None or confirm is None or confirm < 1:
        raise ValueError(f"max_starts and confirm must be whole numbers >= 1, got {max_starts!r} and {confirm!r}")
    try:
        hop_scale = float(hop_scale)
    except (TypeError, ValueError):
        raise ValueError(f"hop_scale must be a number > 0, got {hop_scale!r}") from None
    if not (math.isfinite(hop_scale) and hop_scale > 0):
        raise ValueError(f"hop_scale must be a number > 0, got {hop_scale!r}")
    if polish is None:
        # the compiled search is polished by scipy's L-BFGS-B (then trf where it stalls):
        # one run, where the search makes dozens
        polish_key = "lbfgsb" if opt_key == "lbfgsbjit" else opt_key
    else:
        polish_key = str(polish).strip().lower().replace("-", "")
    if polish_key not in OPTIMIZERS:
        raise ValueError(f"polish must be None or one of {', '.join(OPTIMIZERS)}, got {polish!r}")
    if search not in _SEARCH:
        raise ValueError(f"search must be one of {', '.join(_SEARCH)}, got {search!r}")
    if init not in _INIT:
        raise ValueError(f"init must be one of {', '.join(_INIT)}, got {init!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    n = len(ps)
    nonzero = ps[np.abs(ps) > 1e-12]
    n_cplx_sys = int(np.sum(np.abs(nonzero.imag) > 1e-12))
    m, S, ss_what = steady_state_target(sys, T)
    if NP is None:
        NP = n
    if NZ is None:
        NZ = NP
    fixed = np.exp(nonzero * T) if exact_poles else np.zeros(0, complex)
    if exact_poles and NP < n:
        raise ValueError(f"poles (NP) = {NP}: exact poles need NP >= the system's {n} poles")
    if NCP is None:
        if exact_poles:
            NCP = n_cplx_sys
        else:
            free = max(NP - max(m, 0), 0)
            NCP = min(n_cplx_sys, free - free % 2)
    if pole_radius is None:
        r = default_pole_radius(sys, T)
    else:
        try:
            r = float(pole_radius)
        except (TypeError, ValueError):
            raise ValueError(f"pole_radius must be a number in (0, 1], got {pole_radius!r}") from None
        if not (math.isfinite(r) and 0 < r <= 1):
            raise ValueError(f"pole_radius must lie in (0, 1], got {pole_radius!r}")
    cascade = Cascade(NZ, NP, NCP, radius=r, min_phase=bool(min_phase), fixed_poles=fixed, integrators=m,
                      gain="steady-state", steady_state=S)

    w = frequency_grid(grid, T)
    H = sys.freqresp(w)
    if not np.all(np.isfinite(H)):
        bad = w[~np.isfinite(H)]
        raise ValueError(f"grid: H(jw) is infinite at w = {bad.tolist()} rad/s (a pole on the imaginary axis); "
                         "leave those frequencies out")
    v = _weights(weights, w, H)
    P = cascade.n_params
    if P > 2 * int(np.sum(v > 0)):
        raise ValueError(f"grid has {int(np.sum(v > 0))} weighted frequencies ({2 * int(np.sum(v > 0))} real conditions) "
                         f"for {P} free parameters; give at least {math.ceil(P / 2)} frequencies")
    obj = _Objective(cascade, w, H, v, T)

    # ---- global search: starts and hops in pole space, then a polish of the best -----------
    reduced = search == "projected" and not min_phase and cascade.n_free_poles > 0
    red = _PoleObjective(obj, cascade) if reduced else None
    nzf = cascade.n_free_zeros
    lo, hi = cascade.lower, cascade.upper

    def prepare(th: np.ndarray) -> np.ndarray:
        return _fit_numerator(cascade, cascade.clip(th), obj, bool(min_phase))

    first: list[np.ndarray] = []
    if init == "informed":
        first.append(prepare(cascade.from_roots(np.zeros(nzf), _informed_poles(cascade, sys, T, fixed), margin=1e-3)))
    while len(first) < starts:
        first.append(prepare(cascade.random(rng)))
    E0 = [obj.cost(x) for x in first]
    finite = [e for e in E0 if math.isfinite(e) and e > 0]
    ref = finite[0] if finite else float(np.sum(v * np.abs(H) ** 2))
    obj.scale = 1.0 / ref if ref > 0 else 1.0

    runs: list[tuple[float, np.ndarray, Any]] = []   # (E, theta, OptimizeResult)

    def local(x0: np.ndarray) -> tuple[float, np.ndarray, Any]:
        if P == 0:
            return obj.cost(x0), x0, None
        if reduced:
            res = minimize(red, x0[nzf:], cascade.bounds[nzf:], opt_key, max_iter=max_iter, gtol=gtol, ftol=ftol)
            th = red.full(res.x)
        else:
            res = minimize(obj, x0, cascade.bounds, opt_key, max_iter=max_iter, gtol=gtol, ftol=ftol,
                           residuals=obj.residuals)
            th = cascade.clip(res.x)
        E = obj.cost(th)
        return (E if math.isfinite(E) else math.inf), th, res

    for x0 in first:
        runs.append(local(x0))
    span = np.where(np.isfinite(hi - lo), hi - lo, 0.0)

    def hop() -> tuple[float, np.ndarray, Any]:
        bE, bth, _ = min(runs, key=lambda r: r[0])
        step = rng.normal(0.0, hop_scale, P) * span
        if reduced:
            step[:nzf] = 0.0
        return local(prepare(cascade.clip(bth + step, 0.005)))

    def confirmed() -> bool:
        bE = min(r[0] for r in runs)
        return sum(r[0] <= bE * (1 + 1e-6) + 1e-300 for r in runs) >= confirm

    if P:
        for _ in range(hops):
            runs.append(hop())
        # keep searching (random starts and hops in turn) until the best point has been
        # reached by `confirm` runs, or `max_starts` runs in all
        k = 0
        while len(runs) < max_starts and not confirmed():
            runs.append(local(prepare(cascade.random(rng))) if k % 2 == 0 else hop())
            k += 1
    bE, bth, bres = min(runs, key=lambda r: r[0])
    if not math.isfinite(bE):
        raise ValueError("fo: no start reached a finite error; check the grid and the model orders")
    # polish in the full eq. 1-2 parameters (zeros and poles together), restarting the
    # optimizer (fresh curvature estimate) while it stops short of first-order optimality
    polished: list[Any] = []
    E_zero = float(np.sum(v * np.abs(H) ** 2))
    if P:
        for _ in range(1 + max_restarts):
            pres = minimize(obj, bth, cascade.bounds, polish_key, max_iter=max_iter, gtol=gtol, ftol=ftol,
                            residuals=obj.residuals)
            polished.append(pres)
            pth = cascade.clip(pres.x)
            pE = obj.cost(pth)
            improved = pE < bE * (1 - 1e-12)
            if pE <= bE:
                bE, bth = pE, pth
            pg = _projected_gradient(obj, cascade, bth) / obj.scale
            if pg <= CONVERGENCE * bE + GRADIENT_FLOOR * E_zero or not improved:
                break
        if polish is None and polish_key == "lbfgsb" and pg > CONVERGENCE * bE + GRADIENT_FLOOR * E_zero:
            # E is a sum of squares: where the quasi-Newton polish stalls (nearly exact or
            # nearly singular fits), a Gauss-Newton trust-region polish usually finishes it
            # (in turn with L-BFGS-B while trf runs out of evaluations, a few rounds)
            for _ in range(POLISH_ROUNDS):
                pres = minimize(obj, bth, cascade.bounds, "trf", max_iter=50 * P, gtol=gtol, ftol=ftol,
                                residuals=obj.residuals)
                polished.append(pres)
                pth = cascade.clip(pres.x)
                pE = obj.cost(pth)
                if pE <= bE:
                    bE, bth = pE, pth
                if pres.converged:
                    break
                pres = minimize(obj, bth, cascade.bounds, polish_key, max_iter=max_iter, gtol=gtol, ftol=ftol)
                polished.append(pres)
                pth = cascade.clip(pres.x)
                pE = obj.cost(pth)
                if pE <= bE:
                    bE, bth = pE, pth
                if pres.converged:
                    break
    x, E = cascade.canonical(bth), bE
    pg = _projected_gradient(obj, cascade, x) / obj.scale
    pres = polished[-1] if polished else None
    hist = list(bres.history) if bres is not None else []
    for pr in polished:
        hist += list(pr.history[1:])
    history = tuple(h / obj.scale for h in hist) if hist else (E,)
    iterations = (bres.nit if bres is not None else 0) + sum(pr.nit for pr in polished)
    # first-order optimality relative to the error (the optimizers' own stopping tests
    # are on reductions of f, which a nearly singular fit meets early)
    converged = pres is None or pg <= CONVERGENCE * E + GRADIENT_FLOOR * E_zero or bool(pres.converged)
    message = "no free parameters" if pres is None else pres.message
    start_costs = tuple(r[0] for r in runs)
    opts = {"zeros": NZ, "poles": NP, "complex_poles": NCP, "pole_radius": r, "exact_poles": bool(exact_poles),
            "min_phase": bool(min_phase)}
    coeffs = cascade.report_coefficients(x)
    model = cascade.model(x, T, system=sys, method="fo", options=opts,
                          info={"cost": E, "steady_state": ss_what, "a": coeffs["a"], "b": coeffs["b"],
                                "grid": w.tolist()})
    return FOResult(
        model=model, system=sys, T=T, cascade=cascade, params=x, gain=float(coeffs["A"]), cost=E,
        zeros=np.array(model.zeros), poles=np.array(model.poles), a=tuple(coeffs["a"]), b=tuple(coeffs["b"]),
        numerator_factors=tuple(tuple(f) for f in coeffs["numerator_factors"]),
        denominator_factors=tuple(tuple(f) for f in coeffs["denominator_factors"]),
        grid=w, weights=v, radius=r, exact_poles=bool(exact_poles), min_phase=bool(min_phase),
        steady_state=ss_what, optimizer=opt_key, iterations=iterations,
        evaluations=obj.nfev, converged=bool(converged), message=message, history=history,
        gradient_norm=pg,
        start_costs=start_costs, seconds=time.perf_counter() - t0,
    )


# ---------------------------------------------------------------------------------------------
# time-domain checks of designed models
# ---------------------------------------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class ModelResponse:
    """One model's response to one input against the exact reference on its own grid."""

    label: str
    input: str
    T: float
    response: Any          # DiscreteResponse
    reference: Any         # Response (exact, at the model's T)
    errors: dict[str, float]
    stable: bool


def compare_responses(system: Any, models: Any, inputs: Sequence[Any], t_final: float,
                      indices: Sequence[str] = ("mse", "max")) -> tuple[ModelResponse, ...]:
    """Simulate every model on every input and score it against the exact response.

    ``models``: a mapping ``label -> DiscreteModel`` or pairs. Each model runs at its own
    ``T`` (e.g. :func:`at_period` models run at another frame time) and is compared with
    the exact reference at that ``T``'s instants. ``inputs``: signals or their specs.
    """
    from ..metrics import error_indices
    from ..reference import reference
    from ..signals import Signal, signal_from_spec

    sys = as_system(system)
    items = list(models.items()) if hasattr(models, "items") else list(models)
    sigs = [s if isinstance(s, Signal) else signal_from_spec(s) for s in inputs]
    if not sigs:
        raise ValueError("no inputs given")
    refs: dict[tuple[float, int], Any] = {}
    out = []
    for label, m in items:
        for i, s in enumerate(sigs):
            key = (float(m.T), i)
            if key not in refs:
                refs[key] = reference(sys, s, T=m.T, t_final=t_final)
            ref = refs[key]
            r = m.simulate(s, t_final)
            errs = error_indices(r.y, ref.y, ref.t, tuple(indices))
            out.append(ModelResponse(str(label), s.label, float(m.T), r, ref, errs, bool(m.stable and not r.diverged)))
    return tuple(out)
