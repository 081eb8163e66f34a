"""Error budgets: the largest sampling period that meets a budget, per method and input.

A budget is an upper bound per error index, e.g. ``{"mse": 1e-4}`` or ``{"max": 1e-3, "mse": 1e-5}``
(every bound must hold). For each method, input and channel of a sweep, :func:`recommend` finds
the largest T at which the exact error meets the budget and the model behaves like the plant
(no stability flag):

1. on the sweep's grid, the largest period meeting the budget (if none does, the smallest period
   is halved, up to ``MAX_HALVINGS`` times, until one does);
2. the bracket [that period, the next grid period that fails] (if every grid period meets the
   budget, the period is doubled until one fails, up to ``t_final / HORIZON_PERIODS``) is bisected
   geometrically, each trial period evaluated exactly (its own exact reference and simulation),
   until its ends are within a factor ``1 + RTOL``;
3. the found T is checked at ``STEP x T`` (5 % more): if that still meets the budget (the error
   is not monotone in T), the search continues above it; the answer is a T that meets the budget
   with ``STEP x T`` failing.

A method's T is the smallest over its inputs and channels; the recommended method has the
largest T: the longest frame time, hence the cheapest real-time simulation.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from ._blas import blas_single_threaded
from ._repr import notebook_repr
from ._validate import positive_number
from .diagnostics import HORIZON_PERIODS
from .scoring import canonical_index
from .table import Tidy

__all__ = ["MAX_HALVINGS", "RTOL", "STEP", "BudgetEntry", "Recommendation", "parse_budget", "recommend"]

#: the found T meets the budget and STEP x T does not
STEP = 1.05
#: relative width at which the bisection stops
RTOL = 1e-2
#: how many times the smallest grid period is halved when no grid period meets the budget
MAX_HALVINGS = 8


def parse_budget(budget: Any) -> dict[str, float]:
    """``{"mse": 1e-4}`` or text ``"mse=1e-4,max=1e-3"`` -> checked dict of index -> bound."""
    if isinstance(budget, str):
        d = {}
        for part in [p for p in budget.replace(";", ",").split(",") if p.strip()]:
            if "=" not in part:
                raise ValueError(f"a budget is index=bound (e.g. mse=1e-4), got {part.strip()!r}")
            k, v = part.split("=", 1)
            d[k.strip()] = v.strip()
        budget = d
    if not isinstance(budget, Mapping) or not budget:
        raise ValueError("a budget is a non-empty table of error index -> bound, e.g. { mse = 1e-4 }")
    out = {}
    for k, v in budget.items():
        try:
            key = canonical_index(k)
        except ValueError as exc:
            raise ValueError(f"{exc} (in the budget)") from None
        out[key] = positive_number(v, f"budget for {key}")
    return out


@notebook_repr
@dataclass(frozen=True)
class BudgetEntry:
    """The answer for one method, input and channel.

    ``T`` is the largest period found meeting the budget (None if none was found);
    ``status`` is ``"met"`` (``T_above`` = ``STEP x T``, or the limit where that is larger, fails), ``"met up to the limit"`` (every period up
    to ``T`` = the largest allowed meets it) or ``"not met"`` (not even at ``T_tried``, the
    smallest period tried). ``values`` are the indices at ``T``, ``values_above`` at ``T_above``.
    """

    method: str
    input: str
    channel: str
    T: float | None
    status: str
    values: Mapping[str, float]
    values_above: Mapping[str, float]
    evaluations: int
    T_tried: float | None = None
    T_above: float | None = None


@notebook_repr
@dataclass(frozen=True)
class Recommendation(Tidy):
    """Per-method largest T meeting ``budget`` and the best method (largest T)."""

    budget: Mapping[str, float]
    entries: tuple[BudgetEntry, ...]
    method_T: Mapping[str, float | None]
    best: str | None
    t_final: float

    @property
    def best_T(self) -> float | None:
        return None if self.best is None else self.method_T[self.best]

    def rows(self) -> list[dict[str, Any]]:
        return [{"method": e.method, "input": e.input, "channel": e.channel, "T": e.T, "status": e.status,
                 **{f"{k} at T": e.values.get(k) for k in self.budget},
                 "T above": e.T_above,
                 **{f"{k} at T above": e.values_above.get(k) for k in self.budget}} for e in self.entries]

    def tidy(self) -> list[dict[str, Any]]:
        """One dict per (method, input, channel, index of the budget): the budget, T found,
        status, the index at T, the next period tried (T above) and the index there."""
        return [{"method": e.method, "input": e.input, "channel": e.channel, "index": k, "budget": b,
                 "T": e.T, "status": e.status, "value": e.values.get(k), "T_above": e.T_above,
                 "value_above": e.values_above.get(k)} for e in self.entries for k, b in self.budget.items()]

    def as_dict(self) -> dict[str, Any]:
        return {"budget": dict(self.budget), "best": self.best, "best_T": self.best_T,
                "method_T": dict(self.method_T), "entries": self.rows()}

    def summary(self) -> str:
        b = ", ".join(f"{k} <= {v:g}" for k, v in self.budget.items())
        if self.best is None:
            return f"No method meets the budget ({b}) at any period tried."
        T = self.best_T
        return (f"{self.best} meets the budget ({b}) on every input up to T = {T:.6g} s "
                f"({1.0 / T:.4g} Hz), the largest frame time of the methods studied.")


@blas_single_threaded
def recommend(result, budget: Any, *, methods: Any = None, inputs: Any = None) -> Recommendation:
    """The largest T meeting ``budget`` per method, input and channel of a sweep ``result``
    (see the module docstring). ``methods`` / ``inputs`` restrict to some labels."""
    from ._channels import _evaluate

    bud = parse_budget(budget)
    plan = result._plan
    if plan is None:
        raise ValueError("this sweep result carries no study plan; run sdpkit.sweep to get one")
    idx = list(bud)
    specs = [m for m in result.methods if methods is None or m.label in set(methods)]
    sigs = [s for s in result.inputs if inputs is None or s.label in set(inputs)]
    if not specs or not sigs:
        raise ValueError("no methods or inputs left to recommend for")
    t_final = result.t_final
    T_max = t_final / HORIZON_PERIODS
    grid = sorted(T for T in result.periods if T <= T_max) or [min(result.periods)]
    cache: dict = {}

    def at(spec, T, s):
        key = (spec.label, T, s.label)
        if key not in cache:
            cache[key] = _evaluate(plan, spec, T, [s], idx, t_final, result.reference_method)
        return cache[key]

    def meets(spec, T, ch, s):
        ev = at(spec, T, s)[(ch, s.label)]
        return (not ev.flag) and all(ev.values[i] <= bud[i] for i in idx), ev

    entries = []
    for spec in specs:
        for s in sigs:
            for ch in plan.channel_labels:
                n0 = len(cache)
                ok = {T: meets(spec, T, ch, s)[0] for T in grid}
                good = [T for T in grid if ok[T]]
                status = "met"
                if not good:
                    T = grid[0]
                    lo = None
                    for _ in range(MAX_HALVINGS):
                        T = T / 2
                        if meets(spec, T, ch, s)[0]:
                            lo = T
                            break
                    if lo is None:
                        entries.append(BudgetEntry(spec.label, s.label, ch, None, "not met", {}, {}, len(cache) - n0, T))
                        continue
                    hi = lo * 2
                else:
                    lo = max(good)
                    above = [T for T in grid if T > lo]
                    hi = min(above) if above else None
                while True:
                    if hi is None:  # every period tried so far meets it: expand
                        cand = min(lo * 2, T_max)
                        if cand <= lo * (1 + RTOL):
                            status = "met up to the limit"
                            break
                        if meets(spec, cand, ch, s)[0]:
                            lo = cand
                        else:
                            hi = cand
                        continue
                    while hi / lo > 1 + RTOL:
                        mid = math.sqrt(lo * hi)
                        if meets(spec, mid, ch, s)[0]:
                            lo = mid
                        else:
                            hi = mid
                    up = lo * STEP
                    if up > T_max:
                        if meets(spec, T_max, ch, s)[0]:
                            lo, status = T_max, "met up to the limit"
                        break
                    if not meets(spec, up, ch, s)[0]:
                        break
                    lo = up  # not monotone: continue above
                    if hi <= lo:
                        hi = None
                ev_lo = meets(spec, lo, ch, s)[1]
                vals = {i: ev_lo.values[i] for i in idx}
                above, T_above = {}, min(lo * STEP, T_max)
                if T_above > lo:
                    ev_up = meets(spec, T_above, ch, s)[1]
                    above = {i: ev_up.values[i] for i in idx}
                else:
                    T_above = None
                entries.append(BudgetEntry(spec.label, s.label, ch, lo, status, vals, above, len(cache) - n0,
                                           T_above=T_above))
    method_T: dict[str, float | None] = {}
    for spec in specs:
        Ts = [e.T for e in entries if e.method == spec.label]
        method_T[spec.label] = None if any(T is None for T in Ts) else min(Ts)
    cands = {k: v for k, v in method_T.items() if v is not None}
    best = max(cands, key=lambda k: cands[k]) if cands else None
    return Recommendation(bud, tuple(entries), method_T, best, t_final)
