"""Sweeps over methods x sampling periods x inputs, fitted orders of accuracy, result tables.

:func:`sweep` discretizes the system once per (method, period), computes the exact
reference once per (period, input) and simulates every combination with the compiled
kernels. The result is a tidy table (one :class:`SweepRecord` per measurement) with the
fitted order of accuracy per method, input and index: the slope of log(error) against
log(T) by least squares, divided by 2 for the squared indices (``mse``, ``ise``) so it
reads as the order of the error itself.

What is studied (``system``):

- a SISO continuous system;
- a MIMO state space: every channel (input i -> output j) is studied on its own, the MIMO
  system discretized as a whole, plus a ``"total"`` channel whose indices are those of every
  channel's error together (see :mod:`sdpkit.metrics`);
- a :class:`sdpkit.loops.ClosedLoop`: channels ``"r->y"`` and/or ``"d->y"``.

Stability is judged against the plant (:func:`sdpkit.diagnostics.judge`): a flagged record
(``flag`` set) is left out of the fit and marked in tables. For an unstable plant every index
is computed relative to the exact response's envelope (:func:`sdpkit.metrics.relative_to_envelope`,
``SweepResult.relative``). Values at or below the round-off floor are labelled ``"exact"`` or
``"at round-off"`` (``level``) and not fitted; an order fit with no other points carries that label.
Diagnostics (aliasing, large T, short horizon, poles moved, stability) are issued once each as
:class:`sdpkit.diagnostics.SdpkitWarning` and kept in ``SweepResult.notes``.
"""

from __future__ import annotations

import csv
import io
import json
import math
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from . import diagnostics as dg
from ._blas import blas_single_threaded
from ._channels import TOTAL, _evaluate, _Plan
from ._progress import with_progress
from ._repr import notebook_repr
from .errors import LimitError
from .methods import check_period, get_method
from .scoring import canonical_index
from .signals import Signal, signal_from_spec
from .systems import LTISystem
from .table import Table, Tidy

__all__ = ["SQUARED_INDICES", "MethodSpec", "OrderFit", "SweepRecord", "SweepResult", "method_specs", "sweep"]

SQUARED_INDICES = ("mse", "ise")


@dataclass(frozen=True)
class MethodSpec:
    """A method with options under a label (e.g. ``tustin-1`` = tustin prewarped at 1 rad/s)."""

    label: str
    method: str
    options: Mapping[str, Any] = field(default_factory=dict)


def method_specs(methods: Iterable[Any]) -> list[MethodSpec]:
    """Normalize method names, ``MethodSpec``s and dicts ``{"method": ..., "label": ..., **options}``."""
    if isinstance(methods, (str, Mapping)):
        raise TypeError(f"methods must be a list of names or tables, got {methods!r} (write [{methods!r}])")
    out = []
    for m in methods:
        if isinstance(m, MethodSpec):
            spec = m
        elif isinstance(m, str):
            spec = MethodSpec(m.strip(), get_method(m).name)
        elif isinstance(m, Mapping):
            d = dict(m)
            if "method" not in d:
                raise ValueError(f"a method entry needs a 'method' name: {m!r}")
            name = get_method(d.pop("method")).name
            label = str(d.pop("label", name))
            spec = MethodSpec(label, name, d)
        else:
            raise TypeError(f"a method is a name, a MethodSpec or a dict, got {m!r}")
        get_method(spec.method)
        out.append(spec)
    labels = [s.label for s in out]
    if len(set(labels)) != len(labels):
        raise ValueError(f"method labels must be unique, got {labels}")
    if not out:
        raise ValueError("no methods given")
    return out


#: options ``discretize`` takes for every method (besides the method's own)
_COMMON_OPTIONS = ("frame_delay", "phase_at")


def check_method_options(specs: Iterable[MethodSpec], periods: Iterable[float]) -> None:
    """Refuse, as configuration errors, options a method does not have, and values its
    checks refuse at any of ``periods`` (e.g. a prewarp frequency above pi/T), before a
    sweep would record them as unstable models."""
    Ts = list(periods)
    for spec in specs:
        m = get_method(spec.method)
        known = {o.name for o in m.options}
        unknown = sorted(set(spec.options) - known - set(_COMMON_OPTIONS))
        if unknown:
            valid = ", ".join(sorted(known)) or "none"
            raise ValueError(f"method {spec.label!r} ({m.name}): unknown options {unknown}; its options: {valid}")
        own = {k: v for k, v in spec.options.items() if k in known}
        for T in Ts:
            try:
                m.resolve_options(T, own)
            except ValueError as exc:
                raise ValueError(f"method {spec.label!r} at T = {T:g} s: {exc}") from None


@notebook_repr
@dataclass(frozen=True)
class SweepRecord:
    """One measurement: a method's error index at one period for one input (and channel).

    ``stable``: the model's own poles inside the unit circle and the run finite; ``flag``: why
    the model does not behave like the plant ('' when it does); ``level``: ``"exact"`` or
    ``"at round-off"`` for values at the round-off floor."""

    method: str
    T: float
    input: str
    index: str
    value: float
    stable: bool
    note: str = ""
    channel: str = ""
    flag: str = ""
    level: str = ""

    @property
    def ok(self) -> bool:
        """True when the model behaves like the plant (no flag)."""
        return not self.flag

    def as_dict(self) -> dict[str, Any]:
        d = {"method": self.method, "T": self.T, "input": self.input, "index": self.index,
             "value": self.value if math.isfinite(self.value) else None, "stable": self.stable}
        if self.channel:
            d["channel"] = self.channel
        d["flag"] = self.flag
        d["level"] = self.level
        if self.note:
            d["note"] = self.note
        return d


@dataclass(frozen=True)
class OrderFit:
    """Fitted order of accuracy: slope of log(error) against log(T) (halved for squared indices).

    ``label`` is ``"exact"`` or ``"at round-off"`` when every point is at that level (then
    ``order`` is NaN: there is nothing to fit)."""

    method: str
    input: str
    index: str
    order: float
    slope: float
    n_points: int
    channel: str = ""
    label: str = ""

    def describe(self) -> str:
        if self.label:
            return self.label
        return f"{self.order:.2f}" if math.isfinite(self.order) else "n/a"


@notebook_repr
@dataclass(frozen=True, eq=False)
class SweepResult(Tidy):
    """The tidy result of a sweep, with fitted orders, table views and diagnostics."""

    system: LTISystem
    methods: tuple[MethodSpec, ...]
    periods: tuple[float, ...]
    inputs: tuple[Signal, ...]
    indices: tuple[str, ...]
    t_final: float
    records: tuple[SweepRecord, ...]
    orders: tuple[OrderFit, ...]
    channels: tuple[str, ...] = ("",)
    notes: tuple[str, ...] = ()
    relative: bool = False
    reference_method: str = "exact"
    loop: Any = None
    _plan: Any = field(default=None, repr=False)

    @property
    def input_labels(self) -> list[str]:
        return [s.label for s in self.inputs]

    def _default_channel(self, channel: str | None) -> str:
        if channel is None:
            return TOTAL if TOTAL in self.channels else self.channels[0]
        if channel not in self.channels:
            raise KeyError(f"no channel {channel!r}; channels: {list(self.channels)}")
        return channel

    def _select(self, input, index, channel):
        return (input or self.input_labels[0], index or self.indices[0], self._default_channel(channel))

    def record(self, method: str, T: float, input: str | None = None, index: str | None = None,
               channel: str | None = None) -> SweepRecord:
        input, index, channel = self._select(input, index, channel)
        for r in self.records:
            if (r.method == method and r.input == input and r.index == index and r.channel == channel
                    and math.isclose(r.T, T, rel_tol=1e-12)):
                return r
        raise KeyError(f"no record for method={method!r}, T={T}, input={input!r}, index={index!r}, channel={channel!r}")

    def value(self, method: str, T: float, input: str | None = None, index: str | None = None,
              channel: str | None = None) -> float:
        """The value of one measurement (first input/index, the total channel by default)."""
        return self.record(method, T, input, index, channel).value

    def _grid(self, input, index, channel, what: Callable[[SweepRecord], Any], fill, dtype):
        input, index, channel = self._select(input, index, channel)
        out = np.full((len(self.methods), len(self.periods)), fill, dtype=dtype)
        pos = {m.label: i for i, m in enumerate(self.methods)}
        per = {T: j for j, T in enumerate(self.periods)}
        for r in self.records:
            if r.input == input and r.index == index and r.channel == channel:
                out[pos[r.method], per[r.T]] = what(r)
        return out

    def table(self, input: str | None = None, index: str | None = None, channel: str | None = None) -> Table:
        """Values as a labelled :class:`sdpkit.Table` (an ndarray) of shape (methods, periods)."""
        input, index, channel = self._select(input, index, channel)
        if input not in self.input_labels:
            raise KeyError(f"no input {input!r}; inputs: {self.input_labels}")
        if index not in self.indices:
            raise KeyError(f"no index {index!r}; indices: {list(self.indices)}")
        return Table(self._grid(input, index, channel, lambda r: r.value, np.nan, float),
                     [m.label for m in self.methods], self.periods, row_name="method", column_name="T",
                     value_name=index, title=f"{index} for input {input}" + (f", channel {channel}" if channel else ""))

    def _repr_html_(self) -> str:
        """The fields, then the first index's table for every input."""
        from ._repr import html_fields

        tabs = [self.table(i, self.indices[0])._repr_html_() for i in self.input_labels]
        return html_fields(self) + "".join(tabs)

    def tidy(self) -> list[dict[str, Any]]:
        """One dict per record: method, T, input, channel, index, value (NaN where not
        finite), stable, flag, level, note (:meth:`to_pandas` makes them a DataFrame)."""
        return [{"method": r.method, "T": r.T, "input": r.input, "channel": r.channel, "index": r.index,
                 "value": r.value, "stable": r.stable, "flag": r.flag, "level": r.level, "note": r.note}
                for r in self.records]

    def stable_table(self, input: str | None = None, channel: str | None = None) -> np.ndarray:
        """Whether each (method, period) model behaves like the plant (no flag)."""
        return self._grid(input, None, channel, lambda r: r.ok, False, bool)

    def flag_table(self, input: str | None = None, channel: str | None = None) -> np.ndarray:
        """The flag of each (method, period) ('' when the model behaves like the plant)."""
        return self._grid(input, None, channel, lambda r: r.flag, "", object)

    def level_table(self, input: str | None = None, index: str | None = None, channel: str | None = None) -> np.ndarray:
        """``"exact"``, ``"at round-off"`` or '' for each (method, period)."""
        return self._grid(input, index, channel, lambda r: r.level, "", object)

    def order_fit(self, method: str, input: str | None = None, index: str | None = None,
                  channel: str | None = None) -> OrderFit:
        input, index, channel = self._select(input, index, channel)
        for o in self.orders:
            if o.method == method and o.input == input and o.index == index and o.channel == channel:
                return o
        raise KeyError(f"no order fit for method={method!r}, input={input!r}, index={index!r}, channel={channel!r}")

    def order(self, method: str, input: str | None = None, index: str | None = None, channel: str | None = None) -> float:
        return self.order_fit(method, input, index, channel).order

    def frequency_indices(self, w: float, channel: str | None = None) -> list[dict[str, Any]]:
        """Frequency-domain indices at ``w`` (rad/s) for every method and period of the sweep:
        ``rel`` = |H(jw) - Hd(e^{jwT})| / |H(jw)|, ``phase_deg`` (arg Hd - arg H), ``delay_s``
        (-phase / w; positive when the model lags). Periods with w at or above pi/T, and
        sampled-data loops (no continuous counterpart), give no row."""
        from .metrics import frequency_errors

        w = float(w)
        if not (math.isfinite(w) and w > 0):
            raise ValueError(f"the frequency of interest must be > 0 rad/s, got {w}")
        plan = self._plan
        chans = [c for c in plan.channels if channel is None or c.label == channel]
        if channel is not None and not chans:
            raise KeyError(f"no channel {channel!r}; channels: {[c.label for c in plan.channels]}")
        rows = []
        for ch in chans:
            if ch.system is None:
                continue
            for spec in self.methods:
                for T in self.periods:
                    if w >= math.pi / T:
                        continue
                    try:
                        m = plan.model(spec, T, ch)
                    except ValueError:
                        continue
                    fe = frequency_errors(ch.system, m, [w])
                    rows.append({"method": spec.label, "T": T, "channel": ch.label, "w": w, "rel": float(fe["rel"][0]),
                                 "abs": float(fe["abs"][0]), "phase_deg": float(fe["phase"][0]),
                                 "delay_s": float(fe["delay"][0])})
        return rows

    def recommend(self, budget: Mapping[str, float], **kwargs):
        """The largest T meeting ``budget`` (e.g. ``{"mse": 1e-4}``) per method and input, and
        the method with the largest; see :func:`sdpkit.budget.recommend`."""
        from .budget import recommend

        return recommend(self, budget, **kwargs)

    def to_records(self) -> list[dict[str, Any]]:
        return [r.as_dict() for r in self.records]

    def to_csv(self) -> str:
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["method", "T", "input", "index", "value", "stable", "channel", "flag", "level"])
        for r in self.records:
            w.writerow([r.method, repr(r.T), r.input, r.index, repr(r.value) if math.isfinite(r.value) else "",
                        r.stable, r.channel, r.flag, r.level])
        return buf.getvalue()

    def to_json(self) -> str:
        from .report import to_jsonable

        return json.dumps(to_jsonable({
            "records": self.to_records(),
            "orders": [o.__dict__ for o in self.orders],
            "notes": list(self.notes),
            "relative": self.relative,
        }), indent=2)


def _fit_order(Ts: np.ndarray, vals: np.ndarray, index: str) -> tuple[float, float, int]:
    ok = np.isfinite(vals) & (vals > 0)
    if ok.sum() < 2:
        return float("nan"), float("nan"), int(ok.sum())
    slope = float(np.polyfit(np.log(Ts[ok]), np.log(vals[ok]), 1)[0])
    div = 2.0 if index in SQUARED_INDICES else 1.0
    return slope / div, slope, int(ok.sum())


def _orders(specs, sigs, idx, channels, records, Tarr) -> list[OrderFit]:
    by = {}
    for r in records:
        by.setdefault((r.method, r.input, r.index, r.channel), []).append(r)
    out = []
    for spec in specs:
        for s in sigs:
            for ch in channels:
                for i in idx:
                    rs = sorted(by.get((spec.label, s.label, i, ch), []), key=lambda r: r.T)
                    vals = np.array([r.value if (r.ok and not r.level) else np.inf for r in rs])
                    o, sl, npts = _fit_order(Tarr, vals, i)
                    lab = ""
                    usable = [r for r in rs if r.ok]
                    if npts < 2 and usable and all(r.level for r in usable):
                        lab = "exact" if all(r.level == "exact" for r in usable) else "at round-off"
                    out.append(OrderFit(spec.label, s.label, i, o, sl, npts, ch, lab))
    return out


def _with_frame_delay(spec: MethodSpec, frames: int, phase_at: float | None, T: float) -> MethodSpec:
    """``spec`` with the sweep's frame delay (its own options win); the phase only below pi/T."""
    extra: dict[str, Any] = {}
    if frames:
        extra["frame_delay"] = frames
    if phase_at is not None and frames and phase_at < math.pi / T:
        extra["phase_at"] = phase_at
    if not extra:
        return spec
    return MethodSpec(spec.label, spec.method, {**extra, **dict(spec.options)})


def _frame_note(plan: _Plan, spec: MethodSpec, T: float) -> str:
    try:
        fd = plan.base_model(spec, T).info.get("frame_delay")
    except ValueError:
        return ""
    if not fd or "phase_delay_s" not in fd:
        return ""
    return (f"{fd['frames']} frame(s) late; phase error {fd['phase_error_deg']:.4g} deg = "
            f"{fd['phase_delay_s']:.4g} s at {fd['phase_at']:g} rad/s")


def _period(plan: _Plan, specs, T: float, sigs, idx, t_final, reference_method, frame_delay, phase_at
            ) -> tuple[list[SweepRecord], list[dg.Diagnostic]]:
    """Every method's records at one period (and the diagnostics found there)."""
    diags: list[dg.Diagnostic] = []
    records: list[SweepRecord] = []
    diags += dg.check_inputs(sigs, T)
    diags += dg.check_period_for(plan.plant, T)
    for spec in specs:
        spec = _with_frame_delay(spec, frame_delay, phase_at, T)
        res = _evaluate(plan, spec, T, sigs, idx, t_final, reference_method, diags)
        fd_note = _frame_note(plan, spec, T)
        if plan.loop is None or not plan.loop.sampled:
            try:
                for ch in plan.channels:
                    diags += dg.check_pole_mapping(ch.system, plan.model(spec, T, ch), spec.label)
            except ValueError:
                pass
        for s in sigs:
            for ch in plan.channel_labels:
                ev = res[(ch, s.label)]
                note = ev.note if not fd_note else (ev.note + "; " if ev.note else "") + fd_note
                for i in idx:
                    records.append(SweepRecord(spec.label, T, s.label, i, ev.values[i], ev.stable, note, ch,
                                               ev.flag, ev.levels[i]))
    return records, diags


def _local_periods(plan: _Plan, specs, Ts, sigs, idx, t_final, reference_method, frame_delay, phase_at,
                   fork: bool, finished, meanwhile=None, derive=False) -> list[tuple[list[SweepRecord], list[dg.Diagnostic]]]:
    """Each period's (records, diagnostics), here in order or (``fork``) over processes
    forked from this one (:func:`sdpkit._forkmap.fork_map`, one per CPU core), which share
    this plan: the models a worker builds come back into it, so the report reads them as
    if the sweep had run here. ``finished(k, records, diagnostics)`` here as each ends."""
    def one(k: int):
        T = Ts[k]
        recs, ds = _period(plan, specs, T, sigs, idx, t_final, reference_method, frame_delay, phase_at)
        if not fork:
            return recs, ds
        models = {key: m for key, m in plan._models.items() if key[1] == T}
        for m in models.values() if derive else ():
            m.derived  # noqa: B018 - derived and checked here, in the worker that built it (silent: built so)
        return recs, ds, (models, {key: c for key, c in plan._ctrl.items() if key[1] == T})

    from ._forkmap import fork_map

    if not fork:
        return fork_map(one, len(Ts), 1, done=lambda k, row: finished(k, *row), meanwhile=meanwhile)
    from .executor import _cpus

    rows = fork_map(one, len(Ts), _cpus(), warm=True, done=lambda k, row: finished(k, row[0], row[1]),
                    meanwhile=meanwhile)
    for _, _, (models, ctrl) in rows:
        plan._models.update(models)
        plan._ctrl.update(ctrl)
    return [(recs, ds) for recs, ds, _ in rows]


@blas_single_threaded
def _period_task(task) -> dict[str, Any]:
    """One period of a sweep as an executor task (:mod:`sdpkit.executor`): JSON-able records
    and diagnostics, computed from the system itself (a plan of its own)."""
    (system, specs, sigs, idx, t_final, reference_method, frame_delay, phase_at), T = task
    plan = _Plan(system)
    specs = [MethodSpec(label, method, options) for label, method, options in specs]
    return _period_json(*_period(plan, specs, T, sigs, idx, t_final, reference_method, frame_delay, phase_at))


def _period_json(recs: list[SweepRecord], diags: list[dg.Diagnostic]) -> dict[str, Any]:
    """One period's records and diagnostics in the JSON-able form a task returns and a
    journal keeps (:func:`_period_from_json` reads it back)."""
    return {"records": [[r.method, r.T, r.input, r.index, r.value, r.stable, r.note, r.channel, r.flag, r.level]
                        for r in recs],
            "diags": [[d.kind, d.message, d.method, d.T, d.subject] for d in diags]}


def _period_from_json(res: dict[str, Any]) -> tuple[list[SweepRecord], list[dg.Diagnostic]]:
    return ([SweepRecord(*r) for r in res["records"]],
            [dg.Diagnostic(getattr(dg, c), m, meth, T, subj) for c, m, meth, T, subj in res["diags"]])


@with_progress
@blas_single_threaded
def sweep(
    system: Any,
    methods: Sequence[Any],
    periods: Sequence[float],
    inputs: Sequence[Signal | Mapping[str, Any]] | Signal,
    *,
    indices: Sequence[str] = ("mse",),
    t_final: float = 10.0,
    reference_method: str = "exact",
    progress: Any = None,
    frame_delay: int = 0,
    phase_at: float | None = None,
    executor: Any = None,
    journal: Any = None,
    stage: str = "sweep",
    meanwhile: Any = None,
    derive: bool = False,
) -> SweepResult:
    """Error indices of every method at every period for every input.

    ``system``: a continuous system (SISO or MIMO) or a :class:`sdpkit.ClosedLoop`.
    ``methods``: names (``"tustin"``), :class:`MethodSpec` or dicts with options.
    ``periods``: sampling periods in seconds. ``inputs``: signals or their specs.
    ``indices``: names from :data:`sdpkit.scoring.INDICES` (aliases accepted). ``t_final``: horizon in s
    (every period must fit at least twice). ``progress``: see
    :mod:`sdpkit._progress` (one unit per period). ``frame_delay``: every model's
    output used that many frames late (a real-time simulator's computation delay, measured
    with the rest); ``phase_at``: a frequency of interest in rad/s whose phase error (and its
    time delay) each record's note reports (see :func:`sdpkit.delays.add_frame_delay`).
    ``executor``: None (here, in this process), ``"fork"`` (over processes forked from this
    one, Linux, sharing the sweep's models: what ``sdp run`` uses) or what
    :func:`sdpkit.executor.map_tasks` runs the periods on (``"serial"``, ``"processes"``, a ``distributed.Client``, a
    scheduler address, a ``concurrent.futures`` executor): one task per period, the same
    records whatever runs them. ``journal`` (a :class:`sdpkit.executor.Journal`) keeps the
    finished periods under ``stage`` so an interrupted sweep resumes, whatever runs them.
    ``meanwhile()``: work of the caller's that does not need the sweep, run once here while
    forked workers run periods (``"fork"``), else before the periods. ``derive``: with
    ``"fork"``, each model's zpk is derived by the worker that built it (for a caller that reads them all).
    """
    plan = _Plan(system)
    specs = method_specs(methods)
    Ts = [check_period(T) for T in np.atleast_1d(periods)]
    if not Ts:
        raise ValueError("no sampling periods given")
    Ts = sorted(set(Ts))
    if isinstance(inputs, (Signal, Mapping)):
        inputs = [inputs]
    sigs = [s if isinstance(s, Signal) else signal_from_spec(s) for s in inputs]
    if not sigs:
        raise ValueError("no inputs given")
    labels = [s.label for s in sigs]
    if len(set(labels)) != len(labels):
        raise ValueError(f"inputs must differ, got {labels}")
    idx = [canonical_index(i) for i in indices]
    if not idx:
        raise ValueError("no error indices given")
    if len(set(idx)) != len(idx):
        raise ValueError(f"error indices must not repeat, got {idx}")
    t_final = float(t_final)
    if not math.isfinite(t_final) or t_final <= 0:
        raise ValueError(f"t_final must be a number of seconds > 0, got {t_final}")
    if meanwhile is not None and not callable(meanwhile):
        raise TypeError(f"meanwhile must be a function of no arguments or None, got {type(meanwhile).__name__}")
    if max(Ts) * 2 > t_final:
        raise ValueError(f"t_final = {t_final} s is shorter than two of the largest period {max(Ts)} s")
    n_float = t_final / min(Ts) + 1.0
    if not math.isfinite(n_float) or n_float * len(plan.channels) > 50_000_000:
        raise LimitError(f"t_final / T = {n_float:.4g} samples per channel is too many "
                         "(the limit is 50,000,000 samples in all)")
    if plan.loop is not None and plan.loop.sampled and reference_method != "exact":
        raise ValueError("a sampled-data loop's reference is the exact hybrid loop; reference must be 'exact'")
    advance = progress("sweep", len(Ts)) if progress else (lambda: None)

    diags: list[dg.Diagnostic] = list(dg.check_horizon(max(Ts), t_final))
    records: list[SweepRecord] = []
    if executor is None or executor == "fork":
        # a journal's finished periods are read back; the others run here (or forked) and are
        # recorded in it as they finish, in the same form map_tasks' tasks record
        done = journal.done(stage) if journal is not None else {}
        todo = [k for k in range(len(Ts)) if k not in done]
        if journal is not None:
            journal.resumed += len(Ts) - len(todo)
        for _ in range(len(Ts) - len(todo)):
            advance()

        def finished(j: int, recs, ds) -> None:
            if journal is not None:
                journal.record(stage, todo[j], _period_json(recs, ds))
            advance()

        ran = _local_periods(plan, specs, [Ts[k] for k in todo], sigs, idx, t_final, reference_method, frame_delay,
                             phase_at, executor == "fork", finished, meanwhile, derive)
        per = {k: _period_from_json(done[k]) for k in done if k < len(Ts)}
        per.update(zip(todo, ran))
        for k in range(len(Ts)):
            records += per[k][0]
            diags += per[k][1]
    else:
        from .executor import map_tasks

        if meanwhile is not None:
            meanwhile()
        payload = (system, tuple((s.label, s.method, dict(s.options)) for s in specs), tuple(sigs), tuple(idx),
                   t_final, reference_method, frame_delay, phase_at)
        out = map_tasks(_period_task, [(payload, T) for T in Ts], executor=executor, journal=journal, stage=stage,
                        progress=advance)
        for res in out:
            recs, ds = _period_from_json(res)
            records += recs
            diags += ds

    relative = any(plan.growth(ch, max(Ts))[0] == "unstable" for ch in plan.channels)
    plan._refs.clear()
    orders = _orders(specs, sigs, idx, plan.channel_labels, records, np.array(Ts))
    summary = dg.summarize(diags)
    dg.emit(summary, stacklevel=3)
    return SweepResult(plan.plant, tuple(specs), tuple(Ts), tuple(sigs), tuple(idx), t_final, tuple(records),
                       tuple(orders), tuple(plan.channel_labels), tuple(d.message for d in summary), relative,
                       reference_method, plan.loop, plan)

