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
from dataclasses import dataclass, fields
from dataclasses import replace as _replace
from typing import Any, Sequence

import numpy as np

from .._blas import single_threaded_blas
from .._progress import with_progress
from .._repr import notebook_repr
from .._validate import number_in, positive_number
from ..methods import check_period
from ..systems import as_system
from ._fo_grid import DEFAULT_GRID_COUNT, _weights, frequency_grid
from ._fo_objective import (
    _fit_numerator,
    _informed_poles,
    _Objective,
    _PoleObjective,
    _projected_gradient,
)
from ._fo_result import FOResult, at_period, frequency_error
from ._structure import default_pole_radius, design_counts
from .cascade import Cascade, _count
from .optimizers import OPTIMIZERS, minimize

__all__ = ["fo", "FOOptions", "FOResult", "frequency_grid", "frequency_error", "at_period", "compare_responses", "ModelResponse",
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
#: rounds of the trf / L-BFGS-B final polish while neither stops on its own test
POLISH_ROUNDS = 4
_INIT = ("informed", "random")
_SEARCH = ("full", "projected")


def _count_arg(v: Any, what: str) -> int | None:
    """``None`` (use the default) or a whole number >= 0 (the cascade's own check)."""
    return None if v is None else _count(v, what)


@notebook_repr
@dataclass(frozen=True, eq=False)
class FOOptions:
    """The options of :func:`fo` (every one checked when the object is made).

    Attributes
    ----------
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
    rng : seed (int) or ``numpy.random.Generator`` for the random starts and hops
        (default 0: a design is reproducible unless asked otherwise).
    init : ``"informed"`` (first start from the mapped poles, default) or ``"random"``
        (every start random).
    max_iter, gtol, ftol : per-run limits of the optimizer (on E scaled to 1 at the
        informed start).
    max_restarts : restarts of the final polish while it stops short of
        ``gradient_norm <= 1e-2 E`` and still improves.
    """

    grid: Any = None
    weights: Any = None
    pole_radius: float | None = None
    exact_poles: bool = False
    min_phase: bool = False
    optimizer: str = "lbfgsbjit"
    polish: str | None = None
    starts: int = DEFAULT_STARTS
    hops: int = DEFAULT_HOPS
    max_starts: int = DEFAULT_MAX_STARTS
    confirm: int = 3
    max_restarts: int = 10
    hop_scale: float = 0.25
    search: str = "full"
    rng: int | np.random.Generator | None = 0
    init: str = "informed"
    max_iter: int = 1000
    gtol: float = 1e-10
    ftol: float = 1e-14

    def __post_init__(self) -> None:
        def put(name: str, value: Any) -> None:
            object.__setattr__(self, name, value)

        for name in ("exact_poles", "min_phase"):
            if not isinstance(getattr(self, name), (bool, np.bool_)):
                raise ValueError(f"{name} must be true or false, got {getattr(self, name)!r}")
            put(name, bool(getattr(self, name)))
        opt_key = str(self.optimizer).strip().lower().replace("-", "")
        if opt_key not in OPTIMIZERS:
            raise ValueError(f"optimizer must be one of {', '.join(OPTIMIZERS)}, got {self.optimizer!r}")
        put("optimizer", opt_key)
        starts = _count_arg(self.starts, "starts")
        if starts is None or starts < 1:
            raise ValueError(f"starts must be a whole number >= 1, got {self.starts!r}")
        hops = _count_arg(self.hops, "hops")
        if hops is None:
            raise ValueError("hops must be a whole number >= 0, got None")
        max_starts = _count_arg(self.max_starts, "max_starts")
        confirm = _count_arg(self.confirm, "confirm")
        if max_starts is None or confirm is None or confirm < 1:
            raise ValueError(f"max_starts and confirm must be whole numbers >= 1, got {self.max_starts!r} and {self.confirm!r}")
        max_restarts = _count_arg(self.max_restarts, "max_restarts")
        max_iter = _count_arg(self.max_iter, "max_iter")
        if max_restarts is None or max_iter is None or max_iter < 1:
            raise ValueError(f"max_restarts (>= 0) and max_iter (>= 1) must be whole numbers, got "
                             f"{self.max_restarts!r} and {self.max_iter!r}")
        for name, v in (("starts", starts), ("hops", hops), ("max_starts", max_starts), ("confirm", confirm),
                        ("max_restarts", max_restarts), ("max_iter", max_iter)):
            put(name, v)
        for name in ("hop_scale", "gtol", "ftol"):
            put(name, positive_number(getattr(self, name), name))
        if self.polish is not None:
            polish_key = str(self.polish).strip().lower().replace("-", "")
            if polish_key not in OPTIMIZERS:
                raise ValueError(f"polish must be None or one of {', '.join(OPTIMIZERS)}, got {self.polish!r}")
            put("polish", polish_key)
        if self.search not in _SEARCH:
            raise ValueError(f"search must be one of {', '.join(_SEARCH)}, got {self.search!r}")
        if self.init not in _INIT:
            raise ValueError(f"init must be one of {', '.join(_INIT)}, got {self.init!r}")
        if self.pole_radius is not None:
            put("pole_radius", number_in(self.pole_radius, "pole_radius", 0, 1))
        rng = self.rng
        if not (rng is None or isinstance(rng, np.random.Generator)
                or (isinstance(rng, (int, np.integer)) and not isinstance(rng, bool) and rng >= 0)):
            raise ValueError(f"rng must be a seed (a whole number >= 0), a numpy Generator or None, got {rng!r}")

    def replace(self, **changes: Any) -> "FOOptions":
        """A copy with some options changed (unknown names raise ``TypeError``)."""
        return _replace(self, **changes)


_OPTION_NAMES = frozenset(f.name for f in fields(FOOptions))


@with_progress
def fo(system: Any, T: float, zeros: int | None = None, poles: int | None = None, complex_poles: int | None = None,
       *, options: FOOptions | None = None, progress: Any = None, **option_values: Any) -> FOResult:
    """Frequency-domain optimal discrete model of ``system`` at period ``T`` (report §1.1.1).

    Parameters
    ----------
    system : anything :func:`sdpkit.as_system` accepts (SISO, stable or with poles at s = 0).
    T : sampling period in seconds (> 0).
    zeros, poles : NZ and NP, the numbers of ``z^-1`` factors of numerator and
        denominator (default: the system's order for both).
    complex_poles : NCP, how many of the NP poles are complex (even; default: as many as
        the system has, up to NP).
    options : an :class:`FOOptions`; any of its fields may also be given as a keyword
        (``fo(sys, T, starts=4, rng=1)``), which overrides ``options``. ``seed=`` is
        accepted as the former name of ``rng``.
    progress : see :mod:`sdpkit._progress` (a stage "FO design", one unit per local search).

    The gain follows the steady-state condition (:func:`~.cascade.steady_state_target`):
    the discrete DC gain equals the continuous one; with ``m`` integrators the model
    keeps ``m`` poles at ``z = 1`` and matches ``lim_{s->0} s^m H(s)``.
    """
    if "seed" in option_values:
        if "rng" in option_values:
            raise TypeError("give the randomness once, as rng= (seed= is its former name)")
        option_values["rng"] = option_values.pop("seed")
    unknown = sorted(set(option_values) - _OPTION_NAMES)
    if unknown:
        raise TypeError(f"fo() got unknown option(s) {', '.join(unknown)}; valid: {', '.join(sorted(_OPTION_NAMES))}")
    o = options if options is not None else FOOptions()
    if not isinstance(o, FOOptions):
        raise TypeError(f"options must be an FOOptions, got {type(o).__name__}")
    if option_values:
        o = o.replace(**option_values)
    with single_threaded_blas():
        return _fo(system, T, zeros, poles, complex_poles, o, progress)


def _fo(system: Any, T: float, zeros: Any, poles: Any, complex_poles: Any, o: FOOptions, progress: Any = None
        ) -> FOResult:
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
    grid, weights, exact_poles, min_phase, opt_key = o.grid, o.weights, o.exact_poles, o.min_phase, o.optimizer
    polish, starts, hops, max_starts, confirm = o.polish, o.starts, o.hops, o.max_starts, o.confirm
    max_restarts, hop_scale, search, init = o.max_restarts, o.hop_scale, o.search, o.init
    max_iter, gtol, ftol, seed = o.max_iter, o.gtol, o.ftol, o.rng
    # the compiled search is polished by scipy's L-BFGS-B (then trf where it stalls): one
    # run, where the search makes dozens
    polish_key = polish if polish is not None else ("lbfgsb" if opt_key == "lbfgsbjit" else opt_key)
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)

    k = design_counts(sys, T, NZ, NP, NCP, bool(exact_poles))  # the one structure rule (TD's too)
    NZ, NP, NCP, m, S, ss_what = k.zeros, k.poles, k.complex_poles, k.integrators, k.steady_state, k.steady_state_what
    fixed = np.exp(k.nonzero_poles * T) if exact_poles else np.zeros(0, complex)
    r = default_pole_radius(sys, T) if o.pole_radius is None else o.pole_radius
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
    tick = progress("FO design") if progress else (lambda: None)

    def local(x0: np.ndarray) -> tuple[float, np.ndarray, Any]:
        tick()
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
            alternate = [("trf", {"max_iter": 50 * P, "residuals": obj.residuals}), (polish_key, {"max_iter": max_iter})]
            done = False
            for _ in range(POLISH_ROUNDS):
                for key, kw in alternate:
                    pres = minimize(obj, bth, cascade.bounds, key, gtol=gtol, ftol=ftol, **kw)
                    polished.append(pres)
                    pth = cascade.clip(pres.x)
                    pE = obj.cost(pth)
                    if pE <= bE:
                        bE, bth = pE, pth
                    if pres.converged:
                        done = True
                        break
                if done:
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
@notebook_repr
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
    from ..reference import reference
    from ..scoring import score_model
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
            r, ref, errs = score_model(m, sys, s, t_final, tuple(indices), ref=refs[key])
            out.append(ModelResponse(str(label), s.label, float(m.T), r, ref, errs, bool(m.stable and not r.diverged)))
    return tuple(out)
