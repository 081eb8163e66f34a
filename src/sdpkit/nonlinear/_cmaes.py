"""CMA-ES (the ``cma`` package) on the same objective as ARSO, for comparison.

CMA-ES needs a scalar: it minimizes ``sum(weights * J)``, by default with the
objective's weights (1 / dynamic range of each state, the scalarized ARSO criterion).
An aborted run (non-finite J) is given a large finite penalty so the ranking still
works. The run is seeded, its output silenced, and every evaluation recorded, so the
number of evaluations (and seconds) to reach a target value can be read off and set
against ARSO's.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .._random import UNSET, take_rng

__all__ = ["CMAESResult", "cmaes", "evaluations_to_reach", "Comparison", "compare_with_arso"]

_PENALTY = 1e30


@dataclass(frozen=True, eq=False)
class CMAESResult:
    """The best point found, its J and scalar value, and the run's history."""

    x: np.ndarray
    J: np.ndarray
    f: float
    evaluations: int
    stop_reason: str
    best_f: np.ndarray  # best scalar value after each evaluation
    seconds: np.ndarray  # wall time after each evaluation
    weights: np.ndarray
    elapsed_s: float

    def __post_init__(self):
        for k in ("x", "J", "best_f", "seconds", "weights"):
            a = np.array(getattr(self, k), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, k, a)


def cmaes(
    objective: Callable[[np.ndarray], Sequence[float]],
    x0: Sequence[float],
    *,
    sigma0: float = 0.1,
    rng: Any = None,
    seed: Any = UNSET,
    weights: Sequence[float] | None = None,
    max_evals: int = 5000,
    target: float | None = None,
    bounds: tuple[float, float] | None = None,
    popsize: int | None = None,
    tol: float = 1e-12,
    scalarization: str = "sum",
) -> CMAESResult:
    """Minimize a scalarization of ``objective(x)`` with CMA-ES from ``x0``.

    ``scalarization="sum"``: ``sum(weights * J)`` (the scalarized ARSO criterion);
    ``"max"``: ``max(weights * J)`` (with ``weights = 1 / J_target`` a value <= 1 means
    J_target is reached in every element, the vector criterion's sense of "as good").
    ``rng`` is a seed (a whole number >= 0, cma's own seeding; default 0) or a numpy Generator (one
    seed is drawn from it); ``seed=`` is its deprecated former name. ``target`` stops the run once
    the best value is at or below it; ``bounds`` are the same for every coordinate.
    """
    if scalarization not in ("sum", "max"):
        raise ValueError(f"scalarization must be 'sum' or 'max', got {scalarization!r}")
    import cma

    x0 = np.asarray(x0, dtype=float).ravel()
    if x0.size == 0 or not np.all(np.isfinite(x0)):
        raise ValueError(f"x0 must be a non-empty vector of finite numbers, got {x0.tolist()}")
    if not (sigma0 > 0 and math.isfinite(sigma0)):
        raise ValueError(f"sigma0 must be > 0, got {sigma0!r}")
    rng = take_rng(rng, seed, "cmaes")
    if rng is None:
        rng = 0
    if isinstance(rng, np.random.Generator):
        rng = int(rng.integers(0, 2**31 - 2))
    if isinstance(rng, bool) or not isinstance(rng, (int, np.integer)) or rng < 0:
        raise ValueError(f"rng must be a whole number >= 0 or a numpy Generator, got {rng!r}")
    if not isinstance(max_evals, (int, np.integer)) or max_evals < 1:
        raise ValueError(f"max_evals must be a positive integer, got {max_evals!r}")
    if weights is None:
        weights = getattr(objective, "weights", None)
    t0 = time.perf_counter()
    best_f: list[float] = []
    secs: list[float] = []
    state = {"f": math.inf, "x": x0.copy(), "J": None}
    w_arr = None if weights is None else np.asarray(weights, dtype=float).ravel()

    def f(x):
        J = np.asarray(objective(np.asarray(x, dtype=float)), dtype=float)
        w = np.ones_like(J) if w_arr is None else w_arr
        if not np.all(np.isfinite(J)):
            val = _PENALTY
        elif scalarization == "sum":
            val = float(np.sum(w * J))
        else:
            val = float(np.max(w * J))
        if val < state["f"]:
            state.update(f=val, x=np.array(x, dtype=float), J=J.copy())
        best_f.append(state["f"])
        secs.append(time.perf_counter() - t0)
        return val

    opts = {
        "seed": int(rng) + 1,  # cma treats 0 as "random"
        "verbose": -9,
        "verb_disp": 0,
        "verb_log": 0,
        "verb_filenameprefix": "",
        "maxfevals": int(max_evals),
        "tolfun": tol,
        "tolx": tol,
    }
    if popsize is not None:
        opts["popsize"] = int(popsize)
    if bounds is not None:
        opts["bounds"] = [float(bounds[0]), float(bounds[1])]
    if target is not None:
        opts["ftarget"] = float(target)
    es = cma.CMAEvolutionStrategy(x0.tolist(), float(sigma0), opts)
    while not es.stop():
        X = es.ask()
        es.tell(X, [f(x) for x in X])
        if target is not None and state["f"] <= target:
            break
        if len(best_f) >= max_evals:
            break
    if target is not None and state["f"] <= target:
        reason = "target"
    elif len(best_f) >= max_evals:
        reason = "max-evals"
    else:
        reason = ",".join(sorted(es.stop())) or "stopped"
    J = state["J"] if state["J"] is not None else np.asarray(objective(x0), dtype=float)
    w_out = np.ones_like(J) if w_arr is None else w_arr
    return CMAESResult(state["x"], J, state["f"], len(best_f), reason, np.array(best_f), np.array(secs), w_out,
                       time.perf_counter() - t0)


def evaluations_to_reach(best: np.ndarray, seconds: np.ndarray, target: float) -> tuple[int | None, float | None]:
    """``(evaluations, seconds)`` until a best-so-far history first reaches ``target``."""
    best = np.asarray(best, dtype=float)
    idx = np.nonzero(best <= target)[0]
    if idx.size == 0:
        return None, None
    i = int(idx[0])
    return i + 1, float(np.asarray(seconds)[i])


@dataclass(frozen=True)
class Comparison:
    """Evaluations and seconds ARSO and CMA-ES need to reach the same J.

    ``arso_*``: until ARSO's last success (its final J). ``cma_sum_*``: until CMA-ES on
    ``sum(weights * J)`` reaches ARSO's final value of that sum. ``cma_dominate_*``:
    until CMA-ES on ``max(J / J_arso)`` reaches 1, i.e. finds a point at least as good
    as ARSO's in every element (the vector criterion's sense). None: not reached
    within ``max_evals``. ``ratio_*`` = ARSO evaluations / CMA-ES evaluations.
    """

    terms: int
    arso_evaluations: int
    arso_seconds: float
    arso_scalar: float
    cma_sum_evaluations: int | None
    cma_sum_seconds: float | None
    cma_sum_final: float
    cma_sum_x: tuple[float, ...]
    cma_dominate_evaluations: int | None
    cma_dominate_seconds: float | None
    cma_dominate_x: tuple[float, ...]

    @property
    def ratio_sum(self) -> float | None:
        return None if not self.cma_sum_evaluations else self.arso_evaluations / self.cma_sum_evaluations

    @property
    def ratio_dominate(self) -> float | None:
        return None if not self.cma_dominate_evaluations else self.arso_evaluations / self.cma_dominate_evaluations


def compare_with_arso(objective, arso_result, *, rng: Any = None, sigma0: float = 0.1, max_evals: int = 5000,
                      weights: Sequence[float] | None = None, seed: Any = UNSET) -> Comparison:
    """Run CMA-ES from ARSO's starting point to ARSO's final J (see :class:`Comparison`).

    ``rng``: CMA-ES's seed (see :func:`cmaes`; ``seed=`` is its deprecated former name)."""
    rng = take_rng(rng, seed, "compare_with_arso")
    if isinstance(rng, np.random.Generator):
        rng = int(rng.integers(0, 2**31 - 2))
    r = arso_result
    w = np.asarray(weights if weights is not None else getattr(objective, "weights", np.ones(r.J.size)), dtype=float)
    succ = np.nonzero(r.history.success)[0]
    last = int(succ[-1]) if succ.size else 0
    a_evals, a_secs = last + 1, float(r.history.seconds[last])
    target = float(np.sum(w * r.J))
    c1 = cmaes(objective, r.x0, sigma0=sigma0, rng=rng, weights=w, max_evals=max_evals, scalarization="sum")
    e1, s1 = evaluations_to_reach(c1.best_f, c1.seconds, target)
    Jt = np.where(r.J > 0, r.J, np.inf)
    c2 = cmaes(objective, r.x0, sigma0=sigma0, rng=rng, weights=1.0 / Jt, max_evals=max_evals,
               scalarization="max", target=1.0)
    e2, s2 = evaluations_to_reach(c2.best_f, c2.seconds, 1.0)
    return Comparison(int(r.x.size), a_evals, a_secs, target, e1, s1, float(c1.f), tuple(c1.x.tolist()), e2, s2,
                      tuple(c2.x.tolist()))
