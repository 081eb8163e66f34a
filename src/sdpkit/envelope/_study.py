"""The envelope study: every point trimmed, linearized and swept; worst cases; one T for all.

:func:`envelope_study` runs, for every point of the envelope (:mod:`._point`), one task:
trim, exact linearization, the linear system from the chosen model inputs (``controls``)
to the chosen states (``outputs``), and a :func:`sdpkit.sweep` over methods x periods x
inputs. The tasks run on any executor of :mod:`sdpkit.executor` with the same results.

- The worst case per method and period: the largest value of each index over every
  point, input and channel, and the point giving it (a flagged model, one that does not
  behave like the plant, counts as infinitely bad).
- With a ``budget`` (:func:`sdpkit.budget.parse_budget`): per method the largest T at
  which every point meets it, found as :func:`sdpkit.recommend` does for one system
  (the largest grid period meeting it, then a geometric bisection to a relative width
  :data:`sdpkit.budget.RTOL`, then a check at ``STEP x T``) except that every trial
  period re-evaluates every point: the found T meets the budget at every point, and
  ``STEP x T`` (5 % more) fails at the ``limiting`` point.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..budget import MAX_HALVINGS, RTOL, STEP, parse_budget
from ..diagnostics import HORIZON_PERIODS
from ..errors import InputError
from ..executor import map_tasks
from ._point import OperatingPoint, operating_point

__all__ = ["EnvelopeStudy", "EnvelopeRecord", "WorstCase", "EnvelopeBudget", "envelope_study", "check_wordlength",
           "WORDLENGTH_INDEX"]


@dataclass(frozen=True)
class EnvelopeRecord:
    """One measurement at one point (``point`` is its index in ``EnvelopeStudy.points``)."""

    point: int
    method: str
    T: float
    input: str
    channel: str
    index: str
    value: float
    flag: str


@dataclass(frozen=True)
class WorstCase:
    """The largest ``index`` of ``method`` at ``T`` over the envelope, and where."""

    method: str
    T: float
    index: str
    value: float
    point: int
    input: str
    channel: str
    flag: str


@dataclass(frozen=True)
class EnvelopeBudget:
    """The largest ``T`` at which ``method`` meets the budget at every point.

    ``status``: ``"met"`` (``T_above`` = STEP x T fails at ``limiting``), ``"met up to the
    limit"`` (T = t_final / 5, the largest allowed) or ``"not met"`` (T None). ``ratio``:
    the largest index / bound over the envelope at T (<= 1), ``ratio_above`` at
    ``T_above`` at the limiting point (> 1); ``evaluations``: point evaluations made."""

    method: str
    T: float | None
    status: str
    limiting: int | None
    ratio: float
    T_above: float | None
    ratio_above: float
    evaluations: int


@dataclass(frozen=True, eq=False)
class EnvelopeStudy:
    """The result of :func:`envelope_study`."""

    model: str
    points: tuple[OperatingPoint, ...]
    controls: tuple[str, ...]
    outputs: tuple[str, ...]
    methods: tuple[str, ...]
    periods: tuple[float, ...]
    inputs: tuple[str, ...]
    indices: tuple[str, ...]
    t_final: float
    records: tuple[EnvelopeRecord, ...]
    worst: tuple[WorstCase, ...]
    budget: Mapping[str, float] | None = None
    budgets: tuple[EnvelopeBudget, ...] = ()
    notes: tuple[str, ...] = ()
    executor: str = ""

    def worst_case(self, method: str, T: float, index: str | None = None) -> WorstCase:
        """The worst case of ``method`` at ``T`` for ``index`` (default: the first index, or
        the word-length index for a word-length label such as ``"ab2 @ sdp23"``)."""
        found = [w for w in self.worst if w.method == method and w.T == T]
        for w in found:
            if w.index == (index or self.indices[0]):
                return w
        if index is None and found:
            return found[0]
        raise KeyError(f"no worst case for {method!r} at T = {T} ({index or self.indices[0]})")

    @property
    def best(self) -> EnvelopeBudget | None:
        """The method with the largest T meeting the budget everywhere (None if none)."""
        ok = [b for b in self.budgets if b.T is not None]
        return max(ok, key=lambda b: b.T if b.T is not None else -1.0) if ok else None

    def to_dict(self) -> dict[str, Any]:
        return {
            "model": self.model, "controls": list(self.controls), "outputs": list(self.outputs),
            "methods": list(self.methods), "periods": list(self.periods), "inputs": list(self.inputs),
            "indices": list(self.indices), "t_final": self.t_final,
            "points": [{"values": dict(p.values), "x": p.x.tolist(), "u": p.u.tolist(), "trim_residual": p.residual,
                        "eigenvalues": [[e.real, e.imag] for e in p.eigenvalues]} for p in self.points],
            "worst": [w.__dict__ for w in self.worst],
            "budget": dict(self.budget) if self.budget else None,
            "budgets": [b.__dict__ for b in self.budgets],
            "notes": list(self.notes),
        }


def _system(A, B, controls_idx, outputs_idx):
    from ..systems import ss

    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)[:, controls_idx]
    C = np.eye(A.shape[0])[outputs_idx, :]
    return ss(A, B, C, np.zeros((len(outputs_idx), len(controls_idx))))


def _sweep_point(system, methods, periods, inputs, indices, t_final, reference):
    from ..study import sweep

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        res = sweep(system, methods, periods, inputs, indices=indices, t_final=t_final, reference_method=reference)
    notes = sorted({str(w.message) for w in caught})
    return res, notes


def _point_task(task) -> dict[str, Any]:
    """Trim, linearize and sweep one point (an executor task; JSON-able result)."""
    model, values, ci, oi, methods, periods, inputs, indices, t_final, reference, tol, wl = task
    op = operating_point(model, values, tolerance=tol)
    res, notes = _sweep_point(_system(op.A, op.B, ci, oi), methods, periods, inputs, indices, t_final, reference)
    records = [[r.method, r.T, r.input, r.channel, r.index, r.value, r.flag] for r in res.records]
    if wl is not None:
        records += _wordlength_records(op.A, op.B[:, ci], oi, periods, t_final, wl)
    return {"x": op.x.tolist(), "u": op.u.tolist(), "p": op.p.tolist(), "residual": op.residual,
            "A": op.A.tolist(), "B": op.B.tolist(), "notes": notes, "records": records}


#: the error index of the word-length dimension: sdpkit.precision's error measure (mean
#: |x(k) - x(kT)| over the steps / the state's range), averaged over the output states
WORDLENGTH_INDEX = "wordlength"
_WL_KEYS = {"formats", "methods", "rounding", "amplitude", "startup"}


def check_wordlength(spec: Mapping[str, Any] | None) -> dict[str, Any] | None:
    """The ``wordlength`` option checked: ``formats`` (names of :func:`sdpkit.precision.formats`),
    ``methods`` (its integrators, default ``["ab2"]``), ``rounding`` (default nearest),
    ``amplitude`` of the step on every control (default 1), ``startup`` (default rk4)."""
    if spec is None:
        return None
    from .._validate import as_list
    from ..precision import get_format, get_integrator
    from ..precision._formats import canonical_rounding

    if not isinstance(spec, Mapping):
        raise InputError(f"wordlength must be a table (formats, methods, rounding, amplitude), got {spec!r}")
    bad = set(spec) - _WL_KEYS
    if bad:
        raise InputError(f"wordlength: unknown keys {sorted(bad)}; valid keys: {sorted(_WL_KEYS)}")
    if "formats" not in spec:
        raise InputError("wordlength needs formats = [...] (e.g. [\"binary32\", \"sdp23\"])")
    formats = [get_format(f).name for f in as_list(spec["formats"], "wordlength.formats")]
    methods = [get_integrator(m).name for m in as_list(spec.get("methods", ["ab2"]), "wordlength.methods")]
    if not formats or not methods:
        raise InputError("wordlength.formats and wordlength.methods must each name at least one entry")
    amp = spec.get("amplitude", 1.0)
    if isinstance(amp, bool) or not isinstance(amp, (int, float)) or not math.isfinite(amp) or amp == 0:
        raise InputError(f"wordlength.amplitude must be a non-zero finite number, got {amp!r}")
    return {"formats": formats, "methods": methods, "rounding": canonical_rounding(spec.get("rounding", "nearest")),
            "amplitude": float(amp), "startup": str(spec.get("startup", "rk4"))}


def _wordlength_records(A, B, oi, periods, t_final, wl) -> list[list[Any]]:
    """Per integrator x format x period: the step response of ``dx' = A dx + B du`` run in
    the format's arithmetic (:func:`sdpkit.precision.simulate_linear`) against the exact one."""
    from ..precision import error_measure, simulate_linear
    from ..reference import uniform_states as step_states

    amp = wl["amplitude"]
    with np.errstate(over="ignore", invalid="ignore"):
        fine = step_states(A, B, amp, t_final / 4000, 4000)
        ranges = fine.max(axis=0) - fine.min(axis=0)
    out = []
    for m in wl["methods"]:
        for f in wl["formats"]:
            for T in periods:
                N = max(1, int(round(t_final / T)))
                with np.errstate(over="ignore", invalid="ignore"):
                    sim = simulate_linear(A, B, amp, T, N, method=m, format=f, rounding=wl["rounding"],
                                          startup=wl["startup"])
                    e = error_measure(sim.x, step_states(A, B, amp, T, N), ranges)[oi]
                v = float(np.mean(e))
                flag = "" if math.isfinite(v) else "diverged"
                out.append([f"{m} @ {f}", T, f"step({amp:g})", "", WORDLENGTH_INDEX, v, flag])
    return out


def _ratio_task(task) -> dict[str, float]:
    """The largest index / bound at one point for each (method label -> T) asked (a task)."""
    A, B, ci, oi, methods, at, inputs, budget, t_final, reference = task
    system = _system(A, B, ci, oi)
    out = {}
    for m in methods:
        label = m["label"] if isinstance(m, Mapping) else m
        if label not in at:
            continue
        res, _ = _sweep_point(system, [m], [at[label]], inputs, list(budget), t_final, reference)
        out[label] = max((math.inf if r.flag else r.value / budget[r.index]) for r in res.records)
    return out


def _label(m: Any) -> str:
    from ..study import method_specs

    return method_specs([m])[0].label


def _worst(records: Sequence[EnvelopeRecord], methods, periods, indices) -> list[WorstCase]:
    best: dict[tuple, EnvelopeRecord] = {}
    for r in records:
        k = (r.method, r.T, r.index)
        v = math.inf if r.flag else r.value
        cur = best.get(k)
        if cur is None or v > (math.inf if cur.flag else cur.value):
            best[k] = r
    out = []
    for m in methods:
        for T in periods:
            for i in indices:
                r = best[(m, T, i)]
                out.append(WorstCase(m, T, i, r.value, r.point, r.input, r.channel, r.flag))
    return out


class _Search:
    """The per-method state of the envelope's budget search (see the module docs)."""

    def __init__(self, label, grid_ok, grid, T_max):
        self.label, self.T_max = label, T_max
        self.status, self.done = "met", False
        self.lo: float | None = None
        self.hi: float | None = None
        self.phase = "bisect"
        self.halvings = 0
        self.T_above: float | None = None
        good = [T for T in grid if grid_ok[T]]
        if not good:
            self.phase, self.cand_T = "halve", grid[0]
        else:
            self.lo = max(good)
            above = [T for T in grid if T > self.lo]
            self.hi = min(above) if above else None
            if self.hi is None:
                self.phase = "expand"

    def candidate(self) -> float | None:
        """The next period to evaluate (None when the search is over)."""
        while not self.done:
            if self.phase == "halve":
                if self.halvings >= MAX_HALVINGS:
                    self.status, self.done, self.lo = "not met", True, None
                    return None
                return self.cand_T / 2
            lo = self.lo
            assert lo is not None
            if self.phase == "expand":
                cand = min(lo * 2, self.T_max)
                if cand <= lo * (1 + RTOL):
                    self.status, self.done = "met up to the limit", True
                    return None
                return cand
            if self.phase == "bisect":
                assert self.hi is not None
                if self.hi / lo > 1 + RTOL:
                    return math.sqrt(lo * self.hi)
                self.phase = "check"
            if self.phase == "check":
                up = lo * STEP
                return self.T_max if up > self.T_max else up
        return None

    def update(self, T: float, ok: bool) -> None:
        if self.phase == "halve":
            self.halvings += 1
            self.cand_T = T
            if ok:
                self.lo, self.hi, self.phase = T, T * 2, "bisect"
        elif self.phase == "expand":
            if ok:
                self.lo = T
            else:
                self.hi, self.phase = T, "bisect"
        elif self.phase == "bisect":
            if ok:
                self.lo = T
            else:
                self.hi = T
        else:  # check
            assert self.lo is not None
            if T >= self.T_max and self.lo * STEP > self.T_max:
                if ok:
                    self.lo, self.status = T, "met up to the limit"
                self.done = True
            elif not ok:
                self.T_above, self.done = T, True
            else:  # not monotone: continue above
                self.lo = T
                self.phase = "expand" if self.hi is None or self.hi <= T else "bisect"


def envelope_study(
    model: Any,
    points: Sequence[Mapping[str, float]],
    *,
    outputs: Sequence[str],
    controls: Sequence[str] | None = None,
    methods: Sequence[Any] = ("zoh", "tustin", "matched"),
    periods: Sequence[float] = (0.01, 0.02, 0.05, 0.1),
    inputs: Sequence[Any] = ({"kind": "step"},),
    indices: Sequence[str] = ("mse",),
    t_final: float = 10.0,
    reference: str = "exact",
    budget: Any = None,
    trim_tolerance: float | None = None,
    wordlength: Mapping[str, Any] | None = None,
    executor: Any = "processes",
    workers: int | None = None,
    journal: Any = None,
    stage: str = "envelope",
    progress: Callable[[str, int], Callable[[], None]] | None = None,
) -> EnvelopeStudy:
    """Trim, linearize and sweep ``model`` at every point (see the module docs).

    ``points``: tables name -> value (:func:`.grid_points` builds them from a grid).
    ``outputs``: the states studied; ``controls``: the model inputs driving them (default
    all). ``methods``/``periods``/``inputs``/``indices``/``t_final``/``reference``: as
    for :func:`sdpkit.sweep`. ``budget``: e.g. ``{"mse": 1e-6}`` for the largest T meeting
    it everywhere. ``wordlength`` (:func:`check_wordlength`): word length as one more
    dimension, each point's linearization also run in those formats' arithmetic by those
    integrators at every period (index ``"wordlength"``, methods labelled ``"ab2 @ sdp23"``;
    worst cases, not the budget). ``executor``/``workers``/``journal``: see
    :func:`sdpkit.executor.map_tasks`.
    """
    from ..methods import check_period
    from ..signals import signal_from_spec

    pts = [dict(p) for p in points]
    if not pts:
        raise InputError("the envelope has no points")
    states = list(model.states)
    outs = list(outputs)
    if not outs:
        raise InputError(f"outputs must name at least one state of {states}")
    for o in outs:
        if o not in states:
            raise InputError(f"output {o!r} is not a state of model {model.name!r}; states: {states}")
    ctl = list(model.inputs) if controls is None else list(controls)
    if not ctl:
        raise InputError(f"model {model.name!r} has no inputs to drive the linear system (controls)")
    for c in ctl:
        if c not in model.inputs:
            raise InputError(f"control {c!r} is not an input of model {model.name!r}; inputs: {list(model.inputs)}")
    ci = [list(model.inputs).index(c) for c in ctl]
    oi = [states.index(o) for o in outs]
    Ts = sorted({check_period(T) for T in periods})
    if not Ts:
        raise InputError("no sampling periods given")
    labels = [_label(m) for m in methods]
    sigs = [s if not isinstance(s, Mapping) else signal_from_spec(s) for s in inputs]
    idx = [str(i).strip().lower() for i in indices]
    bud = parse_budget(budget) if budget is not None else None
    if bud is not None:
        idx += [i for i in bud if i not in idx]
    # every check of the sweep (methods, options, horizon, sizes) before the first point runs
    from ..systems import tf

    _sweep_point(tf([1.0], [1.0, 1.0]), list(methods), Ts, sigs, idx, t_final, reference)
    tick = progress("envelope points", len(pts)) if progress is not None else None
    wl = check_wordlength(wordlength)
    if wl is not None:
        from .._validate import check_size

        check_size(float(t_final) / min(Ts), 20_000_000, "wordlength: the steps t_final / T")
    tasks = [(model, p, ci, oi, list(methods), Ts, sigs, idx, float(t_final), reference, trim_tolerance, wl)
             for p in pts]
    from contextlib import ExitStack

    from ..executor import executor_session

    with ExitStack() as stack:  # one pool (or client) for the points and every budget round
        ex = (stack.enter_context(executor_session(executor, workers))
              if isinstance(executor, str) and executor != "serial" else executor)
        raw = map_tasks(_point_task, tasks, executor=ex, workers=workers, journal=journal, stage=f"{stage}.points",
                        progress=tick)
        ops, records, notes = [], [], []
        for k, (p, r) in enumerate(zip(pts, raw)):
            ops.append(OperatingPoint(p, np.array(r["x"]), np.array(r["u"]), np.array(r["p"]), float(r["residual"]),
                                      np.array(r["A"], dtype=float).reshape(len(states), len(states)),
                                      np.array(r["B"], dtype=float).reshape(len(states), len(model.inputs))))
            records += [EnvelopeRecord(k, *rec) for rec in r["records"]]
            notes += r["notes"]
        worst = _worst(records, labels, Ts, idx)
        if wl is not None:
            worst += _worst(records, [f"{m} @ {f}" for m in wl["methods"] for f in wl["formats"]], Ts, [WORDLENGTH_INDEX])
        budgets: list[EnvelopeBudget] = []
        if bud is not None:
            budgets = _budget_search(ops, records, labels, list(methods), Ts, sigs, bud, float(t_final), reference, ci, oi,
                                     ex, workers, journal, stage, progress)
    uniq = list(dict.fromkeys(notes))
    shown = uniq[:10] + ([f"... and {len(uniq) - 10} other notes"] if len(uniq) > 10 else [])
    from ..executor import describe_executor

    if wl is not None:
        labels = labels + [f"{m} @ {f}" for m in wl["methods"] for f in wl["formats"]]
    return EnvelopeStudy(model.name, tuple(ops), tuple(ctl), tuple(outs), tuple(labels), tuple(Ts),
                         tuple(s.label for s in sigs), tuple(idx), float(t_final), tuple(records), tuple(worst),
                         bud, tuple(budgets), tuple(shown), describe_executor(executor))


def _budget_search(ops, records, labels, methods, Ts, sigs, bud, t_final, reference, ci, oi, executor, workers,
                   journal, stage, progress) -> list[EnvelopeBudget]:
    n = len(ops)
    T_max = t_final / HORIZON_PERIODS
    grid = [T for T in Ts if T <= T_max] or [min(Ts)]
    ratio: dict[tuple[str, float], list[float]] = {}
    for r in records:
        if r.index in bud and r.T in grid:
            lst = ratio.setdefault((r.method, r.T), [0.0] * n)
            v = math.inf if r.flag else r.value / bud[r.index]
            lst[r.point] = max(lst[r.point], v)
    searches = {m: _Search(m, {T: max(ratio[(m, T)]) <= 1.0 for T in grid}, grid, T_max) for m in labels}
    evals = {m: 0 for m in labels}
    rounds = 0
    while True:
        at = {m: c for m, s in searches.items() if (c := s.candidate()) is not None}
        if not at:
            break
        rounds += 1
        tick = progress(f"envelope budget, round {rounds}", n) if progress is not None else None
        tasks = [(op.A.tolist(), op.B.tolist(), ci, oi, methods, at, sigs, bud, t_final, reference) for op in ops]
        res = map_tasks(_ratio_task, tasks, executor=executor, workers=workers, journal=journal,
                        stage=f"{stage}.budget.{rounds}", progress=tick)
        for m, T in at.items():
            vals = [float(r[m]) for r in res]
            ratio[(m, T)] = vals
            evals[m] += n
            searches[m].update(T, max(vals) <= 1.0)
    out = []
    for m in labels:
        s = searches[m]
        if s.lo is None:
            out.append(EnvelopeBudget(m, None, "not met", None, math.nan, None, math.nan, evals[m]))
            continue
        at_T = ratio[(m, s.lo)]
        above = ratio.get((m, s.T_above)) if s.T_above is not None else None
        lim = int(np.argmax(above)) if above is not None else int(np.argmax(at_T))
        out.append(EnvelopeBudget(m, s.lo, s.status, lim, max(at_T), s.T_above,
                                  above[lim] if above is not None else math.nan, evals[m]))
    return out
