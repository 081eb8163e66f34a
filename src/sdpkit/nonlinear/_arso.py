"""ARSO: the report's adaptive random search (eqs. 1-24 .. 1-34), ask/tell and wrappers.

The algorithm, exactly as implemented (``docs/nonlinear.md`` has the derivation):

1. The first ``ask()`` returns the starting point ``x0``; its J becomes the best so far
   ``J*`` at ``X* = x0``. The last five best points ``c(1..5)`` (most recent first)
   all start as ``x0``; the perturbation mean is ``mu = mu0`` and its standard deviation
   ``sigma = sigma0``.
2. Each later ``ask()`` draws, for every parameter independently,
   ``dX_i = mu_i + sqrt(3) sigma_i (2 RND - 1)`` with RND uniform on [0, 1] (a uniform
   variable of mean ``mu_i`` and variance ``sigma_i^2``, eq. 1-25) and returns
   ``X = X* + dX`` (eq. 1-24). A trial outside the bounds is drawn again (up to 100
   times, then clipped onto the bounds) or, with ``bound_handling="clip"``, clipped.
3. ``tell(X, J)``: with the report's ``criterion="vector"`` the trial succeeds only if
   **every** element improves, ``J_i < J*_i`` (an element whose best is exactly 0 must
   stay 0); with ``criterion="scalar"`` it succeeds if ``sum(w_i J_i) < sum(w_i J*_i)``.
   A non-finite J (an aborted run) always fails.
4. After a success: ``X* = X``, ``J* = J``, ``c`` shifts (``c(1) = X``),
   ``m_i = c_i(1)/2 + c_i(2)/4 + c_i(3)/8 + c_i(4)/16 + c_i(5)/16`` (eq. 1-27),
   ``mu_i = X*_i - m_i`` (eq. 1-26 as printed, see ``mean_rule``) and
   ``sigma_i^2 = [mu_i - c_i(2) + c_i(1)]^2 / 3`` (eq. 1-32/1-34: the uniform density
   has one end at the previous best ``c(2)``, so the step that led here can be undone
   and the search reaches as far again beyond).
5. After a failure nothing changes (the next trial is again drawn around ``X*``), except
   that after ``n_reset`` consecutive failures ``mu`` and ``sigma`` are reset to the fixed
   values ``mu0`` and ``sigma_reset`` (default ``sigma0``) "to explore"; the count of
   failures for the next reset restarts.
6. Stop reasons: ``"stalled"`` after ``n_stop`` consecutive failures (no improvement),
   ``"max-trials"``, ``"target"`` (optional target reached). "Restart elsewhere" is
   :func:`arso_multistart`: several independent runs from several starting points, in
   parallel processes, seeds from ``numpy.random.SeedSequence(seed).spawn``.

``mean_rule``: ``"scan"`` (default) is eq. 1-26 as the scan prints it,
``mu_i = X*_i - m_i``: the mean points along the direction of recent progress (X* lies
beyond the weighted mean m of the last five bests), and the variance rule of step 4
then makes the previous best ``c(2)`` one end of the uniform density, as eqs. 1-28 ..
1-34 and Fig. 1-10 describe. ``"reversed"`` uses ``mu = m - X*`` (an earlier
transcription of the report had the sign reversed): the mean then points back toward
older bests and, with the same variance rule, the interval shrinks to a sliver between
``c(2)`` and ``X*`` (sigma is about 1/28 of the last step for steady progress), so the
search crawls; it is kept as the alternative reading. ``"forward"`` and ``"literal"``
are accepted as the former names of ``"scan"`` and ``"reversed"``.
"""

from __future__ import annotations

import math
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np

from .._random import UNSET, take_rng

__all__ = ["ARSO", "ARSOResult", "ARSOHistory", "MultiStartResult", "arso", "arso_multistart", "dominates"]

_CRITERIA = ("vector", "scalar")
_MEAN_RULES = ("scan", "reversed")
_MEAN_ALIASES = {"forward": "scan", "literal": "reversed"}
_BOUND_RULES = ("redraw", "clip")
_WEIGHTS = (0.5, 0.25, 0.125, 0.0625, 0.0625)


def _vec(v, p: int, what: str) -> np.ndarray:
    a = np.asarray(v, dtype=float)
    if a.ndim == 0:
        a = np.full(p, float(a))
    a = a.ravel()
    if a.size != p:
        raise ValueError(f"{what} must be a number or have {p} elements, got {a.size}")
    return a


def _rng(rng) -> np.random.Generator:
    if isinstance(rng, np.random.Generator):
        return rng
    if rng is None or isinstance(rng, (int, np.integer, np.random.SeedSequence)):
        return np.random.default_rng(rng)
    raise ValueError(f"rng must be a numpy Generator, a SeedSequence, an int seed or None, got {type(rng).__name__}")


def dominates(a: np.ndarray, b: np.ndarray) -> bool:
    """True if every element of ``a`` is smaller than ``b``'s (the vector criterion).

    An element whose value in ``b`` is exactly 0 must also be 0 in ``a``; a non-finite
    ``a`` never dominates.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if (a < b).all():
        return True
    zb = b == 0
    if not zb.any() or zb.all():
        return False
    return bool(((a < b) | (zb & (a == 0))).all())


@dataclass(frozen=True, eq=False)
class ARSOHistory:
    """Every evaluation in order (row 0: the starting point)."""

    X: np.ndarray  # (evaluations, p) trial points
    J: np.ndarray  # (evaluations, m) their performance vectors
    success: np.ndarray  # (evaluations,) bool; row 0 is True (it defines the first best)
    best_J: np.ndarray  # (evaluations, m) best J after each evaluation
    best_x: np.ndarray  # (evaluations, p)
    sigma: np.ndarray  # (evaluations, p) sigma in force when the trial was drawn
    seconds: np.ndarray  # (evaluations,) wall time since the start

    def __post_init__(self):
        for k in ("X", "J", "success", "best_J", "best_x", "sigma", "seconds"):
            a = np.array(getattr(self, k))
            a.setflags(write=False)
            object.__setattr__(self, k, a)


class KeptRun:
    """``lambdas`` and ``J`` of the ARSO run an outcome keeps (its ``result``)."""

    result: Any

    @property
    def lambdas(self) -> np.ndarray:
        return self.result.x

    @property
    def J(self) -> np.ndarray:
        return self.result.J


@dataclass(frozen=True, eq=False)
class ARSOResult:
    """The outcome of one ARSO run."""

    x: np.ndarray
    J: np.ndarray
    x0: np.ndarray
    J0: np.ndarray
    trials: int  # random trials (not counting the starting point)
    successes: int
    evaluations: int  # objective calls, the starting point included
    stop_reason: str
    criterion: str
    history: ARSOHistory
    elapsed_s: float
    weights: np.ndarray | None = None

    def __post_init__(self):
        for k in ("x", "J", "x0", "J0"):
            a = np.array(getattr(self, k), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, k, a)

    @property
    def scalar(self) -> float:
        """``sum(weights * J)`` (weights 1 when none were given)."""
        w = np.ones_like(self.J) if self.weights is None else self.weights
        return float(np.sum(w * self.J))

    def best_scalar_history(self, weights: np.ndarray | None = None) -> np.ndarray:
        """``sum(w * best_J)`` after each evaluation."""
        w = (np.ones(self.J.size) if self.weights is None else self.weights) if weights is None else np.asarray(weights)
        return np.sum(self.history.best_J * w, axis=1)


class ARSO:
    """Ask/tell ARSO (pycma style): ``x = opt.ask(); opt.tell(x, J)`` until ``opt.stop()``.

    Parameters: ``x0`` starting point; ``sigma0`` initial standard deviation of the
    perturbation (number or per parameter); ``mu0`` its initial mean; ``bounds``
    ``(lower, upper)`` (numbers or per parameter; None: unbounded); ``criterion``
    ``"vector"`` (the report's) or ``"scalar"`` (``sum(weights * J)``); ``weights`` for
    the scalar criterion (default: ones); ``n_reset`` consecutive failures before mu and
    sigma are reset to ``mu0`` and ``sigma_reset``; ``n_stop`` consecutive failures before
    stopping; ``max_trials``; ``target`` (a J vector for the vector criterion, a number
    for the scalar one) to stop early; ``mean_rule`` and ``bound_handling`` as in the
    module docs; ``rng`` a ``numpy.random.Generator`` or a seed; ``J0`` the known J of
    ``x0`` (skips its evaluation).
    """

    def __init__(
        self,
        x0: Sequence[float],
        *,
        sigma0: float | Sequence[float] = 0.05,
        mu0: float | Sequence[float] = 0.0,
        bounds: tuple[Any, Any] | None = None,
        criterion: str = "vector",
        weights: Sequence[float] | None = None,
        n_reset: int = 20,
        sigma_reset: float | Sequence[float] | None = None,
        n_stop: int = 200,
        max_trials: int = 2000,
        target: float | Sequence[float] | None = None,
        mean_rule: str = "scan",
        bound_handling: str = "redraw",
        rng: np.random.Generator | int | None = None,
        J0: Sequence[float] | None = None,
    ):
        x0 = np.asarray(x0, dtype=float).ravel()
        if x0.size == 0 or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be a non-empty vector of finite numbers, got {x0.tolist()}")
        p = x0.size
        self._p = p
        self.sigma0 = _vec(sigma0, p, "sigma0")
        if np.any(self.sigma0 <= 0) or not np.all(np.isfinite(self.sigma0)):
            raise ValueError(f"sigma0 must be > 0 and finite, got {self.sigma0.tolist()}")
        self.mu0 = _vec(mu0, p, "mu0")
        self.sigma_reset = self.sigma0.copy() if sigma_reset is None else _vec(sigma_reset, p, "sigma_reset")
        if np.any(self.sigma_reset <= 0):
            raise ValueError("sigma_reset must be > 0")
        if bounds is None:
            self.lower, self.upper = np.full(p, -np.inf), np.full(p, np.inf)
        else:
            if len(bounds) != 2:
                raise ValueError("bounds must be a pair (lower, upper)")
            self.lower, self.upper = _vec(bounds[0], p, "lower bound"), _vec(bounds[1], p, "upper bound")
            if np.any(self.lower >= self.upper):
                raise ValueError(f"bounds need lower < upper, got {self.lower.tolist()} and {self.upper.tolist()}")
            if np.any(x0 < self.lower) or np.any(x0 > self.upper):
                raise ValueError(f"x0 = {x0.tolist()} lies outside the bounds {self.lower.tolist()} .. {self.upper.tolist()}")
        self._bounded = bool(np.isfinite(self.lower).any() or np.isfinite(self.upper).any())
        if criterion not in _CRITERIA:
            raise ValueError(f"criterion must be one of {list(_CRITERIA)}, got {criterion!r}")
        mean_rule = _MEAN_ALIASES.get(mean_rule, mean_rule)
        if mean_rule not in _MEAN_RULES:
            raise ValueError(f"mean_rule must be one of {list(_MEAN_RULES)}, got {mean_rule!r}")
        if bound_handling not in _BOUND_RULES:
            raise ValueError(f"bound_handling must be one of {list(_BOUND_RULES)}, got {bound_handling!r}")
        for name, v, lo in (("n_reset", n_reset, 1), ("n_stop", n_stop, 1), ("max_trials", max_trials, 0)):
            if not isinstance(v, (int, np.integer)) or v < lo:
                raise ValueError(f"{name} must be an integer >= {lo}, got {v!r}")
        self.criterion = criterion
        self.weights = None if weights is None else np.asarray(weights, dtype=float).ravel()
        self.n_reset, self.n_stop, self.max_trials = int(n_reset), int(n_stop), int(max_trials)
        self.target = target
        self.mean_rule = mean_rule
        self.bound_handling = bound_handling
        self._rng = _rng(rng)
        self.x0 = x0
        self.x_best = x0.copy()
        self.J_best: np.ndarray | None = None
        self.c = np.tile(x0, (5, 1))  # c(1..5), most recent first
        self.mu = self.mu0.copy()
        self.sigma = self.sigma0.copy()
        self.trials = 0
        self.successes = 0
        self._fail_run = 0  # consecutive failures since the last success
        self._fail_reset = 0  # consecutive failures since the last success or reset
        self._stop: str | None = None
        self._draw = None  # cached (base, span) of the uniform draw
        self._t0 = time.perf_counter()
        self._hist: dict[str, list] = {k: [] for k in ("X", "J", "success", "best_J", "best_x", "sigma", "seconds")}
        if J0 is not None:
            self._accept_initial(x0, np.asarray(J0, dtype=float).ravel())

    # ------------------------------------------------------------------ ask / tell
    def ask(self) -> np.ndarray:
        """The next point to evaluate (the first call returns ``x0``)."""
        if self.J_best is None:
            return self.x0.copy()
        rng = self._rng
        # x = X* + mu + sqrt(3) sigma (2 RND - 1) = base + span * RND
        if self._draw is None:
            self._draw = (self.x_best + self.mu - math.sqrt(3.0) * self.sigma, 2.0 * math.sqrt(3.0) * self.sigma)
        base, span = self._draw
        x = base + span * rng.random(self._p)
        if not self._bounded:
            return x
        for _ in range(100):
            if (x >= self.lower).all() and (x <= self.upper).all():
                return x
            if self.bound_handling == "clip":
                break
            x = base + span * rng.random(self._p)
        return np.clip(x, self.lower, self.upper)

    def tell(self, x: Sequence[float], J: Sequence[float]) -> bool:
        """Report the J of ``x``; returns True when the trial succeeded."""
        x = np.array(x, dtype=float).ravel()
        J = np.asarray(J, dtype=float).ravel()
        if x.size != self._p:
            raise ValueError(f"x must have {self._p} elements, got {x.size}")
        if self.J_best is None:
            self._accept_initial(x, J)
            return True
        if J.size != self.J_best.size:
            raise ValueError(f"J must have {self.J_best.size} elements, got {J.size}")
        self.trials += 1
        ok = self._better(J, self.J_best)
        sigma_used = self.sigma  # replaced, never modified in place
        if ok:
            self.successes += 1
            self.x_best, self.J_best = x.copy(), J.copy()
            self.c = np.vstack([x[None, :], self.c[:-1]])
            m = np.asarray(_WEIGHTS) @ self.c
            self.mu = (x - m) if self.mean_rule == "scan" else (m - x)
            a = self.c[1] - self.c[0]
            self.sigma = np.abs(self.mu - a) / math.sqrt(3.0)
            self._fail_run = 0
            self._fail_reset = 0
            self._draw = None
        else:
            self._fail_run += 1
            self._fail_reset += 1
            if self._fail_reset >= self.n_reset:
                self.mu = self.mu0
                self.sigma = self.sigma_reset
                self._fail_reset = 0
                self._draw = None
        self._record(x, J, ok, sigma_used)
        self._check_stop()
        return ok

    def _accept_initial(self, x, J):
        self.x0 = x.copy()
        self.x_best, self.J_best = x.copy(), J.copy()
        self.c = np.tile(x, (5, 1))
        self._draw = None
        if self.weights is not None and self.weights.size != J.size:
            raise ValueError(f"weights must have {J.size} elements (one per element of J), got {self.weights.size}")
        self._record(x, J, True, self.sigma)
        self._check_stop()

    def _scal(self, J):
        w = np.ones_like(J) if self.weights is None else self.weights
        return float(np.sum(w * J))

    def _better(self, J, Jb) -> bool:
        if self.criterion == "vector":
            return dominates(J, Jb)
        if not np.isfinite(J).all():
            return False
        return self._scal(J) < self._scal(Jb)

    def _record(self, x, J, ok, sigma):
        h = self._hist  # best arrays and sigma are replaced on change, never mutated
        h["X"].append(x)
        h["J"].append(J.copy())
        h["success"].append(bool(ok))
        h["best_J"].append(self.J_best)
        h["best_x"].append(self.x_best)
        h["sigma"].append(sigma)
        h["seconds"].append(time.perf_counter() - self._t0)

    def _check_stop(self):
        if self._stop is not None:
            return
        if self.target is not None and self.J_best is not None and np.all(np.isfinite(self.J_best)):
            if self.criterion == "vector":
                tgt = np.broadcast_to(np.asarray(self.target, dtype=float), self.J_best.shape)
                if np.all(self.J_best <= tgt):
                    self._stop = "target"
                    return
            elif self._scal(self.J_best) <= float(self.target):
                self._stop = "target"
                return
        if self._fail_run >= self.n_stop:
            self._stop = "stalled"
        elif self.trials >= self.max_trials:
            self._stop = "max-trials"

    def stop(self) -> str | None:
        """The stop reason, or None while the search should go on."""
        return self._stop

    @property
    def result(self) -> ARSOResult:
        h = self._hist
        if self.J_best is None:
            raise ValueError("no evaluation yet: call ask() and tell() at least once")
        hist = ARSOHistory(
            np.array(h["X"]), np.array(h["J"]), np.array(h["success"], dtype=bool), np.array(h["best_J"]),
            np.array(h["best_x"]), np.array(h["sigma"]), np.array(h["seconds"]),
        )
        return ARSOResult(
            x=self.x_best.copy(), J=self.J_best.copy(), x0=self.x0.copy(), J0=hist.J[0].copy(), trials=self.trials,
            successes=self.successes, evaluations=len(h["X"]), stop_reason=self._stop or "running",
            criterion=self.criterion, history=hist, elapsed_s=time.perf_counter() - self._t0,
            weights=None if self.weights is None else self.weights.copy(),
        )


def arso(
    objective: Callable[[np.ndarray], Sequence[float]],
    x0: Sequence[float],
    *,
    rng: int | np.random.SeedSequence | np.random.Generator | None = None,
    callback: Callable[[ARSO], None] | None = None,
    seed: Any = UNSET,
    **options: Any,
) -> ARSOResult:
    """Run ARSO on ``objective`` (a function of the parameter vector returning J) from ``x0``.

    ``options`` are those of :class:`ARSO` (``sigma0``, ``bounds``, ``criterion``,
    ``weights``, ``n_reset``, ``n_stop``, ``max_trials``, ``target``, ...). With the scalar
    criterion and no ``weights``, the objective's own ``weights`` attribute is used when
    it has one (an :class:`~sdpkit.nonlinear.OperatorObjective`: 1 / dynamic range).
    ``callback(opt)`` is called after every evaluation. ``rng``: a seed, SeedSequence or
    Generator (``seed=`` is its deprecated former name).
    """
    seed = take_rng(rng, seed, "arso")
    if options.get("criterion") == "scalar" and options.get("weights") is None and hasattr(objective, "weights"):
        options["weights"] = objective.weights
    opt = ARSO(x0, rng=_rng(seed), **options)
    while opt.stop() is None:
        x = opt.ask()
        opt.tell(x, objective(x))
        if callback is not None:
            callback(opt)
    return opt.result


@dataclass(frozen=True, eq=False)
class MultiStartResult:
    """Independent ARSO runs from several starting points; ``best`` is picked as below.

    The best run is one whose J dominates every other run's (vector criterion); when no
    run dominates all others, the smallest ``sum(weights * J)``.
    """

    runs: tuple[ARSOResult, ...]
    best_index: int
    seed: int | None = None
    workers: int = 1

    @property
    def best(self) -> ARSOResult:
        return self.runs[self.best_index]

    @property
    def trials(self) -> int:
        return sum(r.trials for r in self.runs)

    @property
    def successes(self) -> int:
        return sum(r.successes for r in self.runs)


def _run_one(objective, x0, seed_seq, options):
    return arso(objective, x0, rng=np.random.default_rng(seed_seq), **options)


def _run_task(task):
    """One restart as an executor task (:func:`sdpkit.executor.map_tasks`)."""
    return _run_one(*task)


def _pick_best(runs: Sequence[ARSOResult], weights) -> int:
    for i, r in enumerate(runs):
        if all(j == i or dominates(r.J, o.J) for j, o in enumerate(runs)):
            return i
    w = np.ones(runs[0].J.size) if weights is None else np.asarray(weights, dtype=float)
    scores = [float(np.sum(w * r.J)) if np.all(np.isfinite(r.J)) else math.inf for r in runs]
    return int(np.argmin(scores))


def arso_multistart(
    objective: Callable[[np.ndarray], Sequence[float]],
    starts: Sequence[Sequence[float]],
    *,
    rng: int | np.random.SeedSequence | None = None,
    workers: int | None = None,
    mp_context: str = "spawn",
    progress: Callable[[], None] | None = None,
    executor: Any = None,
    seed: Any = UNSET,
    **options: Any,
) -> MultiStartResult:
    """ARSO from each of ``starts``, in parallel worker processes.

    Each run gets its own generator from ``numpy.random.SeedSequence(rng).spawn`` (``rng``
    a seed or SeedSequence; ``seed=`` is its deprecated former name), so
    the results do not depend on ``workers`` (1 runs everything in this process). The
    objective is pickled to the workers; an :class:`~sdpkit.nonlinear.OperatorObjective`
    re-creates its compiled model there (from numba's disk cache when available).
    ``mp_context`` is the multiprocessing start method (``"spawn"`` is safe with numba
    and threads; ``"fork"`` starts faster on Linux). ``executor``: what runs the restarts
    instead (:func:`sdpkit.executor.map_tasks`: ``"serial"``, ``"processes"``, a
    ``distributed.Client``, a scheduler address or a ``concurrent.futures`` executor,
    not shut down; then ``workers`` and ``mp_context`` are ignored); the runs are the same
    whatever runs them. ``progress()`` is called once per finished run.
    """
    import multiprocessing
    import os

    starts = [np.asarray(s, dtype=float).ravel() for s in starts]
    if not starts:
        raise ValueError("starts must hold at least one starting point")
    seed = take_rng(rng, seed, "arso_multistart")
    if isinstance(seed, np.random.Generator):
        raise ValueError("rng must be an int or a SeedSequence (a Generator cannot be split reproducibly)")
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    children = ss.spawn(len(starts))
    if workers is None:
        workers = min(len(starts), os.cpu_count() or 1)
    if not isinstance(workers, int) or workers < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    if options.get("criterion") == "scalar" and options.get("weights") is None and hasattr(objective, "weights"):
        options["weights"] = objective.weights
    from ..executor import map_tasks

    tasks = [(objective, s, c, options) for s, c in zip(starts, children)]
    tick = progress if progress is not None else None
    if executor is not None:
        runs = map_tasks(_run_task, tasks, executor=executor, progress=tick)
    elif workers == 1 or len(starts) == 1:
        runs = map_tasks(_run_task, tasks, executor="serial", progress=tick)
    else:
        try:
            ctx = multiprocessing.get_context(mp_context)
        except ValueError:
            raise ValueError(f"unknown mp_context {mp_context!r}; valid: {multiprocessing.get_all_start_methods()}") from None
        with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as ex:
            runs = map_tasks(_run_task, tasks, executor=ex, progress=tick)
    weights = options.get("weights", getattr(objective, "weights", None))
    best = _pick_best(runs, weights)
    return MultiStartResult(tuple(runs), best, seed if isinstance(seed, (int, np.integer)) else None, workers)
