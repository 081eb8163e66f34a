"""The report's ARSO study (§1.2.4, Tables 1.1 - 1.5) for any model with two maneuvers.

Protocol (what :func:`arso_study` does):

1. References: the accurate solution (see :mod:`._reference`; ``convention`` ``"held"``
   or ``"continuous"`` input) of each maneuver at the frame time ``T`` and at the
   comparison frame time ``T_compare``.
2. ARSO-k on maneuver one, for k in ``terms`` (nested): k coefficients. ``restarts``
   independent runs per level (in parallel worker processes, seeds from
   ``SeedSequence(seed)``) from several starting points: the level below padded with a
   zero (ARSO-1: forward difference, ``[1]``) -- with the vector criterion a run from
   there can only end at a point that improves every element of its start --; then,
   with ``classical_starts``, the Adams-Bashforth coefficients with k terms (AB-2 ..
   AB-5); then the nested start moved by a uniform jitter of +-``jitter`` per
   coefficient (the report: "several different sets may be used"). The level keeps a
   run that is not dominated by the level below (never worse in every element),
   preferring runs at least as good in every element, and among those one that
   dominates the others, else the smallest ``sum(J / range)``. A level whose kept run
   had no success reports its start honestly: :attr:`ARSOLevel.label` names it (the
   padded level below, or the classical method it started from), not an ARSO result.
3. Maneuver two: the maneuver-one coefficients are evaluated on it (Table 1.2), then
   re-optimized on it starting from those coefficients, as the report did (and from
   the same other starting points) (Table 1.3), and the re-optimized ones are run on
   maneuver one (Table 1.4).
4. Forward difference and AB-2 at ``T``; the ``compare`` methods (Milne-Reynolds,
   Hamming) at ``T_compare``; a stability check of the ``check`` methods at both frame
   times: the spectral radius of each method for the non-zero eigenvalues of the
   linearization at trim (the zero modes, range and altitude, give 1 for every
   consistent method), and whether the simulation of maneuver one completes.
5. Table 1.5: ARSO-2's J on maneuver one as a percentage of each state's dynamic range.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .._progress import with_progress
from .._random import UNSET, take_rng
from .._repr import notebook_repr
from ..table import Tidy
from ._arso import KeptRun, MultiStartResult, arso_multistart, dominates
from ._integrators import Trajectory, integrator, simulate, spectral_radius
from ._performance import OperatorObjective, Performance, performance
from ._reference import CONVENTIONS, reference_solution

__all__ = ["ARSOLevel", "StabilityRow", "ARSOStudy", "arso_study", "nested_levels", "DEFAULT_ARSO_OPTIONS"]

#: ARSO settings of the study (and the CLI), tuned for the aircraft at T = 0.5 s
DEFAULT_ARSO_OPTIONS: dict[str, Any] = {
    "sigma0": 0.01,
    "n_reset": 20,
    "n_stop": 5000,
    "max_trials": 60000,
    "bounds": (-3.0, 3.0),
    "mean_rule": "scan",
}


@notebook_repr
@dataclass(frozen=True, eq=False)
class ARSOLevel(KeptRun):
    """ARSO with ``terms`` coefficients on one maneuver: all runs and the one kept."""

    terms: int
    maneuver: str
    start: np.ndarray
    search: MultiStartResult
    chosen: int
    start_labels: tuple[str, ...] = ()  # what each run started from, e.g. "ARSO-1 + 0", "AB-2", "jittered"
    below_J: np.ndarray | None = None  # J of the level below (of forward difference for k = 1)
    below_label: str = ""

    @property
    def result(self):
        return self.search.runs[self.chosen]

    @property
    def is_arso_result(self) -> bool:
        """True when the kept run moved: at least one trial improved every element."""
        return self.result.successes > 0

    @property
    def kept_start(self) -> str:
        return self.start_labels[self.chosen] if self.start_labels else "start"

    @property
    def label(self) -> str:
        """What the level's column is: an ARSO result, or the start it could not improve."""
        r = self.result
        runs = self.search.runs
        effort = f"{len(runs)} run{'s' if len(runs) > 1 else ''}, {self.search.trials} trials, " \
                 f"{self.search.successes} success{'' if self.search.successes == 1 else 'es'}"
        if self.is_arso_result:
            return f"ARSO-{self.terms} (ARSO result from {self.kept_start}: {r.successes} of {r.trials} trials; {effort})"
        return f"ARSO-{self.terms} = {self.kept_start} (start kept: no trial improved every element; {effort})"

    @property
    def dominated_by_below(self) -> bool:
        """True if the level below is better in every element (never, for a nested search)."""
        return self.below_J is not None and dominates(self.below_J, self.J)



@notebook_repr
@dataclass(frozen=True)
class StabilityRow:
    """One method at one frame time: linear stability at trim and the simulation outcome."""

    method: str
    T: float
    spectral_radius: float
    linear_stable: bool
    completed: bool
    reason: str


@notebook_repr
@dataclass(frozen=True, eq=False)
class ARSOStudy(Tidy):
    """Everything the tables and plots of the study are made from."""

    model_name: str
    states: tuple[str, ...]
    units: tuple[str, ...]
    T: float
    T_compare: float
    maneuvers: tuple[str, ...]
    terms: tuple[int, ...]
    levels: Mapping[tuple[str, int], ARSOLevel]
    perf: Mapping[tuple[str, str, float], Performance]
    references: Mapping[tuple[str, float], Trajectory]
    trajectories: Mapping[tuple[str, str], Trajectory]
    stability: tuple[StabilityRow, ...]
    compare: tuple[str, ...]
    eigenvalues: np.ndarray
    elapsed_s: float
    settings: Mapping[str, Any] = field(default_factory=dict)
    model: Any = field(default=None, repr=False)  # the model studied (to evaluate other coefficients)

    def tidy(self) -> list[dict[str, Any]]:
        """One dict per level (maneuver, terms) and quantity: ``kind`` ``"lambda"`` (``name``
        lambda_N .. lambda_0, newest derivative first) or ``"J"`` (``name`` the state, the RMS
        error in its unit), with ``value`` and the level's ``label`` (:meth:`to_pandas`)."""
        rows = []
        for (man, k), lev in self.levels.items():
            names = [f"lambda_{k - 1 - j}" for j in range(k)]
            rows += [{"maneuver": man, "terms": k, "kind": "lambda", "name": n, "value": float(v), "label": lev.label}
                     for n, v in zip(names, lev.lambdas)]
            rows += [{"maneuver": man, "terms": k, "kind": "J", "name": s, "value": float(v), "label": lev.label}
                     for s, v in zip(self.states, lev.J)]
        return rows

    def objective(self, maneuver: str | None = None) -> OperatorObjective:
        """J as a function of the coefficients on a maneuver, with this study's T, start-up and reference."""
        if self.model is None:
            raise ValueError("this study was built without its model")
        man = self.maneuvers[0] if maneuver is None else maneuver
        return OperatorObjective(self.model, man, self.T, self.settings.get("start", "rk4"),
                                 self.references[(man, self.T)])

    # -------------------------------------------------------------- lookups
    def level(self, terms: int, maneuver: str | None = None) -> ARSOLevel:
        man = self.maneuvers[0] if maneuver is None else maneuver
        key = (man, terms)
        if key not in self.levels:
            raise ValueError(f"no ARSO-{terms} on maneuver {man!r}; levels: {sorted(self.levels)}")
        return self.levels[key]

    def J(self, label: str, maneuver: str, T: float | None = None) -> np.ndarray:
        """J of a method label (``"ARSO-2"``, ``"ARSO-2@two"``, ``"forward-difference"``...)."""
        T = self.T if T is None else T
        return self.perf[(label, maneuver, float(T))].J

    # -------------------------------------------------------------- tables
    def _rowlabels(self):
        return [(f"J{i + 1}", s, u) for i, (s, u) in enumerate(zip(self.states, self.units))]

    def _table(self, cols: Sequence[tuple[str, str, str, float]]):
        """cols: (header, label, maneuver, T)."""
        columns = ["J", "state", "unit"] + [c[0] for c in cols]
        rows = []
        for i, (j, s, u) in enumerate(self._rowlabels()):
            rows.append([j, s, u] + [float(self.perf[(lab, man, T)].J[i]) for _h, lab, man, T in cols])
        return columns, rows

    def _head(self, k: int, man: str) -> str:
        lev = self.levels[(man, k)]
        r = lev.result
        if lev.is_arso_result:
            return f"ARSO-{k} ({r.successes} {'success' if r.successes == 1 else 'successes'} / {r.trials} trials)"
        return f"ARSO-{k} = {lev.kept_start} (0 successes / {r.trials} trials)"

    def table_1_1(self):
        """Maneuver one at T: ARSO-k, forward difference (and AB-2, AB-3), compare methods at T_compare."""
        m1 = self.maneuvers[0]
        cols = [(self._head(k, m1), f"ARSO-{k}", m1, self.T) for k in self.terms]
        cols.append(("forward difference", "forward-difference", m1, self.T))
        cols.append(("AB-2", "ab-2", m1, self.T))
        cols.append(("AB-3", "ab-3", m1, self.T))
        for c in self.compare:
            cols.append((f"{c} (T = {self.T_compare:g})", c, m1, self.T_compare))
        return self._table(cols)

    def _cross(self, coeff_man: str, run_man: str, label_suffix: str):
        ks = [k for k in self.terms if (coeff_man, k) in self.levels and k >= 2]
        cols = [(self._head(k, coeff_man), f"ARSO-{k}{label_suffix}", run_man, self.T) for k in ks]
        return self._table(cols)

    def table_1_2(self):
        """Maneuver two run with the maneuver-one coefficients."""
        return self._cross(self.maneuvers[0], self.maneuvers[1], "")

    def table_1_3(self):
        """Maneuver two with coefficients re-optimized on it."""
        return self._cross(self.maneuvers[1], self.maneuvers[1], f"@{self.maneuvers[1]}")

    def table_1_4(self):
        """Maneuver one run with the maneuver-two coefficients."""
        return self._cross(self.maneuvers[1], self.maneuvers[0], f"@{self.maneuvers[1]}")

    def table_1_5(self, terms: int = 2):
        """ARSO-``terms`` J on maneuver one as a percentage of each state's dynamic range."""
        p = self.perf[(f"ARSO-{terms}", self.maneuvers[0], self.T)]
        columns = ["J", "state", "unit", f"ARSO-{terms}", "dynamic range", "percent"]
        rows = []
        for i, (j, s, u) in enumerate(self._rowlabels()):
            rows.append([j, s, u, float(p.J[i]), float(p.dynamic_range[i]), float(p.percent[i])])
        return columns, rows

    def coefficient_table(self):
        """Every ARSO run: its start, the coefficients found (newest derivative first),
        their sum, the search effort, and whether the level kept it."""
        columns = ["level", "optimized on", "start", "start lambdas", "lambdas", "sum", "trials", "successes",
                   "result", "stop", "kept"]
        rows = []
        order = sorted(self.levels.items(), key=lambda kv: (self.maneuvers.index(kv[0][0]), kv[0][1]))
        for (man, k), lev in order:
            for i, r in enumerate(lev.search.runs):
                start = lev.start_labels[i] if lev.start_labels else ""
                result = "ARSO result" if r.successes > 0 else "start kept (no success)"
                if lev.below_J is not None and dominates(lev.below_J, r.J):
                    result += f"; dominated by {lev.below_label}"
                rows.append([f"ARSO-{k}", man, start, " ".join(f"{v:.6g}" for v in r.x0),
                             " ".join(f"{v:.6g}" for v in r.x), float(np.sum(r.x)), r.trials, r.successes, result,
                             r.stop_reason, "yes" if i == lev.chosen else "no"])
        return columns, rows

    def report_comparison(self):
        """Every entry of the report's Tables 1.1 - 1.5 and coefficients beside ours."""
        from ._report1977 import report_comparison

        return report_comparison(self)

    def conclusions(self):
        """The report's conclusions, each with what this study measured."""
        from ._report1977 import report_conclusions

        return report_conclusions(self)

    def stability_table(self):
        columns = ["method", "T", "spectral radius (trim, non-zero modes)", "linearly stable", "simulation"]
        rows = [[s.method, s.T, s.spectral_radius, "yes" if s.linear_stable else "no",
                 "completed" if s.completed else s.reason] for s in self.stability]
        return columns, rows


def _qualifies(J: np.ndarray, J_prev: np.ndarray) -> bool:
    return bool(np.all(np.isfinite(J)) and np.all(J <= J_prev * (1 + 1e-9) + 1e-300))


def _starts(start, start_label, terms, restarts, jitter, rng, bounds, classical):
    """Starting points of one level and what each is: the nested start, then (with
    ``classical``) the Adams-Bashforth coefficients with as many terms, then jittered
    nested starts."""
    lo, hi = bounds
    starts = [np.asarray(start, dtype=float)]
    labels = [start_label]
    if classical and restarts > 1 and 2 <= terms <= 5:
        ab = np.asarray(integrator(f"ab-{terms}").lambdas)
        if np.all(ab >= lo) and np.all(ab <= hi):
            starts.append(ab)
            labels.append(f"AB-{terms}")
    while len(starts) < restarts:
        starts.append(np.clip(start + jitter * (2 * rng.random(start.size) - 1), lo, hi))
        labels.append(f"{start_label} jittered by +-{jitter:g}")
    return starts, labels


def _choose(runs, prev_J, weights) -> int:
    """The run a level keeps: not dominated by the level below (``prev_J``), preferring
    runs at least as good in every element; among those one that dominates the others,
    else the smallest ``sum(weights * J)``. Run 0 (the nested start) is the fallback."""
    good = [i for i, r in enumerate(runs) if _qualifies(r.J, prev_J)]
    if not good:
        good = [i for i, r in enumerate(runs) if np.all(np.isfinite(r.J)) and not dominates(prev_J, r.J)] or [0]
    best = good[0]
    for i in good:
        ri, rb = runs[i].J, runs[best].J
        if dominates(ri, rb) or (not dominates(rb, ri) and np.sum(ri * weights) < np.sum(rb * weights)):
            best = i
    return best


def _run_level(obj, start, start_label, prev_J, prev_label, terms, man, *, restarts, jitter, ss, workers, executor,
               progress, options, classical=True):
    jitter_ss, run_ss = ss.spawn(2)
    rng = np.random.default_rng(jitter_ss)
    starts, labels = _starts(start, start_label, terms, restarts, jitter, rng, options.get("bounds", (-np.inf, np.inf)),
                             classical)
    search = arso_multistart(obj, starts, rng=run_ss, workers=workers, executor=executor,
                             progress=progress, **options)
    best = _choose(search.runs, prev_J, obj.weights)
    return ARSOLevel(terms, man, np.asarray(start, dtype=float), search, best, tuple(labels),
                     np.asarray(prev_J, dtype=float), prev_label)


def nested_levels(obj, terms: Sequence[int], *, ss: np.random.SeedSequence | None = None, restarts: int = 1,
                  jitter: float = 0.02, workers: int = 1, executor=None, progress=None,
                  options: Mapping[str, Any] | None = None, classical: bool = True,
                  seeds: Sequence[np.random.SeedSequence] | None = None) -> list[ARSOLevel]:
    """ARSO-k for k in ``terms`` (ascending) on one objective, nested: each level starts from
    the level below padded with zeros (the first from forward difference, ``[1]``), plus
    the other starts of :func:`_starts`, and keeps a run not dominated by the level below.

    ``seeds``: one SeedSequence per level (default: spawned from ``ss``).
    """
    terms = sorted({int(k) for k in terms})
    if not terms or terms[0] < 1 or terms[-1] > 10:
        raise ValueError(f"terms must be integers from 1 to 10, got {terms}")
    if not isinstance(restarts, int) or restarts < 1:
        raise ValueError(f"restarts must be a positive integer, got {restarts!r}")
    opts = dict(DEFAULT_ARSO_OPTIONS if options is None else options)
    if seeds is None:
        seeds = (ss if ss is not None else np.random.SeedSequence()).spawn(len(terms))
    tick = progress if progress is not None else (lambda: None)
    prev_x = np.array([1.0])
    prev_J = obj(prev_x)
    prev_label = "forward difference"
    out = []
    for k, level_ss in zip(terms, seeds):
        startv = np.zeros(k)
        n = min(k, prev_x.size)
        startv[:n] = prev_x[:n]
        pad = k - prev_x.size
        start_label = prev_label + (f" + {pad} zero{'s' if pad > 1 else ''}" if pad > 0 else "")
        lev = _run_level(obj, startv, start_label, prev_J, prev_label, k, obj.maneuver.name, restarts=restarts,
                         jitter=jitter, ss=level_ss, workers=workers, executor=executor, progress=tick, options=opts,
                         classical=classical)
        out.append(lev)
        prev_x, prev_J, prev_label = lev.lambdas, lev.J, f"ARSO-{k}"
    return out


@with_progress
def arso_study(
    model,
    *,
    maneuvers: Sequence[str] | None = None,
    T: float,
    T_compare: float | None = None,
    terms: Sequence[int] = (1, 2, 3),
    restarts: int = 2,
    rng: int | np.random.SeedSequence | None = None,
    workers: int | None = None,
    start: str = "rk4",
    convention: str = "held",
    jitter: float = 0.02,
    classical_starts: bool = True,
    compare: Sequence[str] = ("milne-reynolds", "hamming"),
    check: Sequence[str] = ("forward-difference", "ab-2", "ab-3", "delayed-tustin", "milne-reynolds", "hamming", "rk-4"),
    progress: Any = None,
    mp_context: str = "spawn",
    executor: Any = None,
    **arso_options: Any,
) -> ARSOStudy:
    """Run the report's ARSO study on ``model`` (see the module docs for the protocol).

    ``maneuvers``: the two maneuver names (default: the model's first two; one is
    enough for Table 1.1 and 1.5). ``convention``: the reference's input, ``"held"``
    (the samples held over each frame, as the simulation sees them) or ``"continuous"``
    (the schedule itself). ``arso_options`` override :data:`DEFAULT_ARSO_OPTIONS`
    (``sigma0``, ``n_reset``, ``n_stop``, ``max_trials``, ``bounds``, ``criterion``...).
    ``progress``: see :mod:`sdpkit._progress` (True, False, None, a Progress or a callable).
    ``T`` (the search's frame time) has no default; ``T_compare`` (the comparison methods'
    frame time) defaults to ``T / 2``, the report's choice (0.5 s and 0.25 s). ``rng``: the
    seed or SeedSequence every run's generator is spawned from (``seed=`` is its
    deprecated former name).
    ``executor``: what runs the restarts (:func:`sdpkit.executor.map_tasks`; default:
    ``workers`` local processes); the study is the same whatever runs them.
    """
    t0 = time.perf_counter()
    seed = take_rng(rng, arso_options.pop("seed", UNSET), "arso_study")
    seed = 0 if seed is None else seed
    if isinstance(seed, np.random.Generator):
        raise ValueError("rng must be an int or a SeedSequence (a Generator cannot be split reproducibly)")
    if T is None:
        raise ValueError("give the frame time T (seconds) of the search")
    if T_compare is None:
        T_compare = float(T) / 2
    names = list(model.maneuvers) if maneuvers is None else list(maneuvers)
    if maneuvers is None:
        names = names[:2]
    if not names:
        raise ValueError(f"model {model.name!r} has no maneuvers")
    for n in names:
        model.maneuver(n)
    if len(names) > 2:
        raise ValueError(f"maneuvers names one or two maneuvers, got {names}")
    terms = tuple(sorted({int(k) for k in terms}))
    if not terms or terms[0] < 1 or terms[-1] > 10:
        raise ValueError(f"terms must be integers from 1 to 10, got {list(terms)}")
    if not isinstance(restarts, int) or restarts < 1:
        raise ValueError(f"restarts must be a positive integer, got {restarts!r}")
    if not (T > 0 and T_compare > 0):
        raise ValueError(f"T and T_compare must be > 0, got {T} and {T_compare}")
    if convention not in CONVENTIONS:
        raise ValueError(f"convention must be one of {list(CONVENTIONS)}, got {convention!r}")
    for mname in (*compare, *check):
        integrator(mname)
    options = dict(DEFAULT_ARSO_OPTIONS)
    options.update(arso_options)
    m1 = names[0]
    m2 = names[1] if len(names) > 1 else None
    reopt = [k for k in terms if k >= 2] if m2 else []
    n_runs = (len(terms) + len(reopt)) * restarts
    advance = progress("ARSO study", n_runs + 2) if progress is not None else (lambda: None)

    refs: dict[tuple[str, float], Trajectory] = {}
    for man in names:
        for TT in {float(T), float(T_compare)}:
            refs[(man, TT)] = reference_solution(model, man, TT, convention=convention)
    objs = {man: OperatorObjective(model, man, T, start, refs[(man, float(T))]) for man in names}
    advance()

    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    level_seeds = iter(ss.spawn(len(terms) + len(reopt)))
    levels: dict[tuple[str, int], ARSOLevel] = {}

    own = executor is None
    if workers is None:
        import os

        workers = min(restarts, os.cpu_count() or 1)
    if own and workers > 1 and restarts > 1:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        executor = ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context(mp_context))
    try:
        for lev in nested_levels(objs[m1], terms, ss=ss, restarts=restarts, jitter=jitter, workers=workers,
                                 executor=executor, progress=advance, options=options, classical=classical_starts,
                                 seeds=[next(level_seeds) for _ in terms]):
            levels[(m1, lev.terms)] = lev
        if m2:
            obj2 = objs[m2]
            for k in reopt:
                startv = levels[(m1, k)].lambdas
                lab = f"ARSO-{k} of {m1!r}"
                lev = _run_level(obj2, startv, lab, obj2(startv), lab, k, m2, restarts=restarts, jitter=jitter,
                                 ss=next(level_seeds), workers=workers, executor=executor, progress=advance,
                                 options=options, classical=classical_starts)
                levels[(m2, k)] = lev
    finally:
        if own and executor is not None:
            executor.shutdown()

    perf: dict[tuple[str, str, float], Performance] = {}
    trajs: dict[tuple[str, str], Trajectory] = {}

    def run(label, method, man, TT):
        sim = simulate(model, method, TT, man, start=start)
        perf[(label, man, float(TT))] = performance(sim, refs[(man, float(TT))])
        if float(TT) == float(T):
            trajs[(label, man)] = sim

    for man in names:
        for (lman, k), lev in levels.items():
            label = f"ARSO-{k}" if lman == m1 else f"ARSO-{k}@{lman}"
            run(label, lev.lambdas, man, T)
        run("forward-difference", "forward-difference", man, T)
        run("ab-2", "ab-2", man, T)
        run("ab-3", "ab-3", man, T)
        for c in compare:
            run(c, c, man, T_compare)

    lin = model.linearize()
    ev = lin.eigenvalues
    modes = ev[np.abs(ev) > 1e-9 * max(1.0, float(np.max(np.abs(ev)) if ev.size else 1.0))]
    rows = []
    for mname in check:
        for TT in (float(T), float(T_compare)):
            rho = spectral_radius(mname, TT, modes)
            sim = simulate(model, mname, TT, m1, start=start)
            rows.append(StabilityRow(mname if isinstance(mname, str) else integrator(mname).name, TT, rho, rho <= 1 + 1e-9, sim.completed, sim.reason))
    for (lman, k), lev in levels.items():
        if lman != m1:
            continue
        rho = spectral_radius(lev.lambdas, T, modes)
        rows.append(StabilityRow(f"ARSO-{k}", float(T), rho, rho <= 1 + 1e-9, True, ""))
    advance()

    settings = dict(options, T=T, T_compare=T_compare, terms=list(terms), restarts=restarts, seed=seed,
                    workers=workers, start=start, convention=convention, jitter=jitter, maneuvers=names, classical_starts=classical_starts)
    settings["bounds"] = list(settings["bounds"])
    return ARSOStudy(
        model_name=model.name,
        states=tuple(model.states),
        units=tuple(model.unit(s) for s in model.states),
        T=float(T),
        T_compare=float(T_compare),
        maneuvers=tuple(names),
        terms=terms,
        levels=levels,
        perf=perf,
        references=refs,
        trajectories=trajs,
        stability=tuple(rows),
        compare=tuple(compare),
        eigenvalues=lin.eigenvalues,
        elapsed_s=time.perf_counter() - t0,
        settings=settings,
        model=model,
    )
