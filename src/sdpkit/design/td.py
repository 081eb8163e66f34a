"""Time-domain optimal discrete models (the report's Part I §1.1.2).

A discrete model in the cascade form of eq. 1-2 (``NZ`` zeros, ``NP`` poles, gain ``A``)
is chosen to minimize an error between its simulated response and the exact continuous
response at the sampling instants ``t_k = k T``, ``k = 0..N`` (``t_N <= t_final``):

- ``"minmax"`` (Chebyshev, eqs. 1-15..1-17): ``max_k |e_k|``, the half-width of the
  narrowest zone around the exact response that holds the simulated one at every
  instant (the report's Fig. 1-7);
- ``"l1"`` (eq. 1-19): ``sum_k |e_k|``;
- ``"l2"``: ``sum_k e_k^2`` (reported as its square root, ``l2_error``).

The error depends on the input, so inputs are divided into *classes* (step, ramp, sine
at each frequency, user signals) and a *prototype* model is designed per class;
optionally one more model for a weighted set of classes. Each design is then evaluated
on every class (an independent simulation of the returned model against
:func:`sdpkit.reference`), which is what the designer chooses from.

Structure and constraints are shared with the FO designer (:mod:`sdpkit.design.cascade`):
with the poles mapped exactly (``z = exp(s T)``) the simulated response is linear in the
numerator coefficients, and the design is solved exactly: a linear program (min-max,
L1; HiGHS) or a least-squares problem (L2), with the gain rule (``Hd(1) = H(0)``) as one
linear equality. With the poles only held inside a circle of radius ``r`` the response
is nonlinear in the denominator; the min-max design is then the constrained nonlinear
program in epigraph form (SLSQP on ``min eta s.t. -eta <= e_k(theta) <= eta`` and the
cascade's box), L2 a bounded least-squares search and L1 a bounded search on the
smoothed ``sum sqrt(e_k^2 + eps^2)`` with ``eps`` decreasing (both L-BFGS-B), all with
analytic gradients (``dy/dtheta = (db u - da y)/a`` from
:meth:`Cascade.polynomials`), started from the linear (poles mapped) solution; the
numerator is then re-solved exactly for the final poles, and the start is kept if the
search did not improve on it.

The least-squares reading of Sage's optimum discrete approximation
(``sdpkit.discretize(sys, T, "sage-ls")``, ours, not the report's "1-SAGE") is the special
case "poles mapped, L2 over step and ramp" and runs through :func:`td_model`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from ..systems import as_system
from ._structure import _Structure, _structure, _whole
from ._td_fit import (
    _data,
    _full_numerator,
    _model_from,
    _nlp_minmax,
    _nlp_smooth,
    _numerator_design,
    _numerator_problem,
)
from ._td_inputs import (
    ERROR_KEYS,
    _classes,
    _criterion,
    _errors,
    _horizon,
    _targets,
    evaluate_model,
    input_class,
)
from ._td_ranking import Ranking, Zone, ranking, zone
from ._td_result import TDDesign, TDResult
from ._td_solve import CRITERIA
from .cascade import Cascade

__all__ = [
    "td",
    "td_model",
    "TDResult",
    "TDDesign",
    "CRITERIA",
    "ERROR_KEYS",
    "evaluate_model",
    "input_class",
    "ranking",
    "Ranking",
    "zone",
    "Zone",
    "linear_problem",
    "LinearProblem",
    "MAX_TD_SAMPLES",
]

#: the most sampling instants (over all input classes) a design may fit: the LP has one row
#: pair per instant (1e7 instants ended in std::bad_alloc inside HiGHS); checked before any is computed
MAX_TD_SAMPLES = 1_000_000


# ---- the designers -------------------------------------------------------------------------------
def _weights(weights: Any, k: int) -> tuple[float, ...]:
    if weights is None:
        return (1.0,) * k
    try:
        w = np.atleast_1d(np.asarray(weights, dtype=float))
    except (TypeError, ValueError):
        raise ValueError(f"weights must be {k} numbers >= 0 (one per input class), got {weights!r}") from None
    if w.shape != (k,) or not np.all(np.isfinite(w)) or np.any(w < 0) or not np.any(w > 0):
        raise ValueError(f"weights must be {k} numbers >= 0 (one per input class), not all zero; got {weights!r}")
    return tuple(float(x) for x in w)


def _design(st: _Structure, targets, weights, criterion: str, normalize: bool, max_iter: int):
    """(params, beta, objective, start objective, solver, linear) for one weighted set."""
    c = st.cascade
    data = _data(targets, weights, normalize)
    theta = c.from_roots(np.zeros(c.n_free_zeros), st.start_poles, gain=1.0)
    theta, beta, sol = _numerator_design(c, theta, data, criterion)
    if c.n_free_poles == 0:
        return theta, beta, sol.value, sol.value, sol.solver, True
    start_value = sol.value
    if criterion == "minmax":
        th_nl, how = _nlp_minmax(c, theta, data, max_iter)
    else:
        th_nl, how = _nlp_smooth(c, theta, data, criterion, max_iter)
    try:
        th_pol, beta2, sol2 = _numerator_design(c, th_nl, data, criterion)
    except ValueError:  # the search ended where the gain rule fails (a pole at z = 1)
        th_pol = beta2 = sol2 = None
    if sol2 is not None and sol2.value <= start_value:
        return th_pol, beta2, sol2.value, start_value, f"{how}; numerator re-solved exactly ({sol2.solver})", False
    return theta, beta, start_value, start_value, f"{how} did not improve on the start; start kept ({sol.solver})", False


def _check_constraint(st: _Structure, theta: np.ndarray, poles: np.ndarray) -> None:
    """Never return a pole outside the constraint."""
    c = st.cascade
    fixed = np.asarray(c.fixed_poles, complex)
    free = [p for p in poles if not (np.any(np.abs(fixed - p) <= 1e-9 * max(1.0, abs(p))) or abs(p - 1) <= 1e-12)]
    if not c.feasible(theta, tol=1e-12) or any(abs(p) > c.radius * (1 + 1e-9) for p in free):
        raise ValueError(f"the design cannot meet its pole constraint |z| <= {c.radius:g} "
                         f"(spectral radius {max([abs(p) for p in free], default=0.0):.6g})")


def _signature(system, T, zeros, poles, complex_poles, inputs, weights, criterion, exact_poles, pole_radius,
               t_final, gain_rule, max_iter):
    sys = as_system(system)
    from ..methods import check_period

    T = check_period(T)
    crit = _criterion(criterion)
    classes = _classes(inputs)
    w = _weights(weights, len(classes))
    tf = _horizon(sys, T, t_final)
    from .._validate import check_size

    check_size((tf / T + 1.0) * len(classes), MAX_TD_SAMPLES,
               "the design's samples (t_final / T + 1 per input class)")
    if not isinstance(gain_rule, (bool, np.bool_)):
        raise ValueError(f"gain_rule must be true or false, got {gain_rule!r}")
    st = _structure(sys, T, zeros, poles, complex_poles, exact_poles, pole_radius, bool(gain_rule))
    return sys, T, crit, classes, w, tf, st, _whole(max_iter, "max_iter", 1)


def td_model(system: Any, T: float, zeros: int | None = None, poles: int | None = None,
             complex_poles: int | None = None, *, inputs: Any = ("step",), weights: Any = None,
             criterion: str = "minmax", pole_radius: float | None = None, exact_poles: bool = False,
             t_final: float | None = None, gain_rule: bool = True, normalize: bool = True, max_iter: int = 200,
             evaluate_on: Any = None, method: str = "td", options: Mapping[str, Any] | None = None,
             label: str | None = None, _cache: dict | None = None, _st: _Structure | None = None) -> TDDesign:
    """One time-domain design for a (weighted) set of input classes.

    The error of every design input is weighted by ``weights`` (default all 1) and, with
    ``normalize`` (default), divided by the RMS of that input's exact response, so the
    weights of a step and a ramp compare. ``evaluate_on`` (default: the design inputs)
    lists the classes that :attr:`TDDesign.errors` covers; ``method`` and ``options``
    name the returned model (``sage-ls`` calls this with ``method="sage-ls"``).
    The other arguments are those of :func:`td`, which calls this once per class (and for
    the weighted set).
    """
    sys, T, crit, classes, w, tf, st, mi = _signature(system, T, zeros, poles, complex_poles, inputs, weights,
                                                      criterion, exact_poles, pole_radius, t_final, gain_rule,
                                                      max_iter)
    if _st is not None:
        st = _st
    cache = _cache if _cache is not None else {}
    need = [s for s in classes if s.label not in cache]
    for s, tg in zip(need, _targets(sys, T, need, tf)):
        cache[s.label] = tg
    theta, beta, obj, obj0, solver, linear = _design(st, [cache[s.label] for s in classes], w, crit,
                                                     bool(normalize), mi)
    info = {"criterion": crit, "inputs": [s.label for s in classes], "weights": list(w), "horizon": tf,
            "objective": obj, "solver": solver, "exact_poles": st.constraint == "exact-poles",
            "pole_radius": st.radius, "steady_state": st.gain_rule, "linear": linear}
    model = _model_from(st.cascade, theta, beta, T, sys, method, options or {}, info)
    _check_constraint(st, theta, np.asarray(model.poles))
    ev = _classes(evaluate_on) if evaluate_on is not None else classes
    errors = {}
    for s in ev:
        if s.label not in cache:
            cache[s.label] = _targets(sys, T, [s], tf)[0]
        r = model.simulate(s, tf)
        errors[s.label] = _errors(np.asarray(r.y, float) - cache[s.label][1])
    lab = label if label is not None else (classes[0].label if len(classes) == 1 else "weighted")
    return TDDesign(lab, tuple(s.label for s in classes), w, crit, st.cascade, theta,
                    _full_numerator(st.cascade, beta), model, obj, obj0, errors, solver, linear)


def td(system: Any, T: float, zeros: int | None = None, poles: int | None = None,
       complex_poles: int | None = None, *, inputs: Any = ("step",), criterion: str = "minmax",
       pole_radius: float | None = None, exact_poles: bool = False, t_final: float | None = None,
       weights: Any = None, combined: bool | None = None, gain_rule: bool = True, normalize: bool = True,
       max_iter: int = 200) -> TDResult:
    """Time-domain optimal discrete models of ``system`` at period ``T`` (report §1.1.2).

    Parameters
    ----------
    system : anything :func:`sdpkit.as_system` accepts (SISO).
    T : sampling period in seconds (> 0).
    zeros, poles, complex_poles : NZ, NP and NCP of the eq. 1-2 cascade, as for
        :func:`~sdpkit.design.fo.fo` (default: NP = the system's order, NZ = NP, NCP =
        the system's complex poles, as many as fit).
    inputs : the input classes: signals, ``"step"``, ``"ramp"``, ``"sine"`` (1 rad/s) or
        signal specs (e.g. ``{"kind": "sine", "frequency": 2}``; a sine at several
        frequencies is several classes); one prototype per class (default: a unit step).
    criterion : ``"minmax"`` (default; eqs. 1-15..1-17), ``"l1"`` (eq. 1-19) or ``"l2"``.
    pole_radius : every free pole lies in ``|z| <= pole_radius`` (eq. 1-6, ``0 < r <= 1``;
        default ``exp(T max Re s)``, the slowest pole's radius).
    exact_poles : map the system's poles exactly (``z = exp(s T)``, eq. 1-5): the
        response is then linear in the numerator and the design is solved exactly (LP or
        least squares). Extra model poles (NP above the order) stay free in the circle.
    t_final : the design horizon in seconds (default: 10 slowest time constants); the
        instants are ``0, T, ..., t_final``.
    weights, combined : with ``combined=True`` (implied by ``weights``) one more model is
        designed for all classes together, each class's error times its weight.
    gain_rule : the steady-state rule of the FO designer (``Hd(1) = H(0)``; integrators
        kept at ``z = 1`` with ``lim s^m H(s)`` matched); False leaves ``A`` free.
    normalize : divide each class's error by the RMS of its exact response (it changes
        only the weighted design).
    max_iter : iterations of the nonlinear program (free poles only).

    Returns
    -------
    TDResult
        Frozen: ``.prototypes`` (one per class), ``.weighted``, ``.cross(key)`` (every
        design on every class, from independent simulations), ``.choose()``, and the
        chosen design's ``.model``, ``.num``, ``.den``, ``.gain``, ``.max_error``,
        ``.l1_error``, ``.l2_error``.

    Raises
    ------
    ValueError
        naming the argument and its valid range, and when the pole constraint cannot be
        met (a pole-radius design of an unstable system without ``pole_radius <= 1``).
    """
    sys, T, crit, classes, w, tf, st, mi = _signature(system, T, zeros, poles, complex_poles, inputs, weights,
                                                      criterion, exact_poles, pole_radius, t_final, gain_rule,
                                                      max_iter)
    if combined is None:
        combined = weights is not None
    if not isinstance(combined, (bool, np.bool_)):
        raise ValueError(f"combined must be true or false, got {combined!r}")
    cache = {s.label: tg for s, tg in zip(classes, _targets(sys, T, classes, tf))}
    common = dict(zeros=zeros, poles=poles, complex_poles=complex_poles, criterion=crit, pole_radius=pole_radius,
                  exact_poles=exact_poles, t_final=tf, gain_rule=gain_rule, normalize=normalize, max_iter=mi,
                  evaluate_on=classes, _cache=cache, _st=st)
    protos = tuple(td_model(sys, T, inputs=(s,), label=s.label, **common) for s in classes)
    weighted = td_model(sys, T, inputs=classes, weights=w, label="weighted", **common) if combined else None
    return TDResult(sys, T, crit, tf, st.constraint == "exact-poles", st.radius, st.gain_rule, classes, protos,
                    weighted)


# ---- the linear problem itself (for checks and benchmarks) ------------------------------------
@dataclass(frozen=True, eq=False)
class LinearProblem:
    """The design with every pole fixed, as data: the scaled error is ``P gamma - r``
    (rows: the samples of every design input), ``eq = (g, S)`` the gain rule
    ``g @ gamma = S`` (None with a free gain), and the free numerator is ``basis @ gamma``
    (ascending ``z^-1``). :func:`sdpkit.design._td_solve.solve_linear` solves it exactly;
    :func:`sdpkit.design._td_solve.epigraph_nlp` as a general nonlinear program."""

    P: np.ndarray
    r: np.ndarray
    eq: tuple[np.ndarray, float] | None
    basis: np.ndarray
    cascade: Cascade


def linear_problem(system: Any, T: float, zeros: int | None = None, poles: int | None = None, *,
                   inputs: Any = ("step",), weights: Any = None, t_final: float | None = None,
                   gain_rule: bool = True, normalize: bool = True) -> LinearProblem:
    """The linear program / least-squares data of the design with the poles mapped
    exactly (what :func:`td` solves with ``exact_poles=True`` and NP = the order)."""
    sys, T, _, classes, w, tf, st, _ = _signature(system, T, zeros, poles, None, inputs, weights, "minmax",
                                                  True, None, t_final, gain_rule, 1)
    c = st.cascade
    if c.n_free_poles:
        raise ValueError("linear_problem needs every pole fixed: NP equal to the system's order")
    data = _data(_targets(sys, T, classes, tf), w, bool(normalize))
    theta = c.from_roots(np.zeros(c.n_free_zeros), [], gain=1.0)
    P, r, eq, M = _numerator_problem(c, theta, data)
    return LinearProblem(P, r, eq, M, c)
