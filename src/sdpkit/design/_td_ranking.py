"""The report's examples ranked (:func:`ranking`) and the error zone of one model (:func:`zone`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from ..model import DiscreteModel
from ..reference import reference
from ..scoring import canonical_index, score_model
from ..systems import LTISystem, as_system
from ._td_inputs import _classes, _criterion, input_class
from ._td_result import TDDesign, TDResult
from ._td_solve import CRITERIA


# ---- the report's examples ranked ------------------------------------------------------------
@dataclass(frozen=True, eq=False)
class Ranking:
    """MSE, MAE and max error of several models on several inputs (one system, one T).

    ``rows`` are ``(model, input, mse, mae, max)``; :meth:`table` lays them out one row
    per model, three columns per input; :meth:`order` ranks the models on one input.
    """

    system: LTISystem
    T: float
    t_final: float
    inputs: tuple[str, ...]
    models: tuple[str, ...]
    rows: tuple[tuple[str, str, float, float, float], ...]
    notes: Mapping[str, str] = field(default_factory=dict)

    def value(self, model: str, input: str, index: str = "mse") -> float:
        k = {"mse": 2, "mae": 3, "max": 4}.get(canonical_index(index))
        if k is None:
            raise ValueError(f"a ranking holds mse, mae and max, not {index!r}")
        for r in self.rows:
            if r[0] == model and r[1] == input:
                return r[k]
        raise KeyError(f"no row for model {model!r} on input {input!r}")

    def order(self, input: str, index: str = "mse") -> list[str]:
        """Models from best to worst on ``input`` by ``index`` (mse, mae or max)."""
        return sorted(self.models, key=lambda m: self.value(m, input, index))

    def columns_rows(self) -> tuple[tuple[str, ...], tuple[tuple[Any, ...], ...]]:
        """The ranking as a table: one row per model, MSE, MAE and max per input (a report
        table: :func:`sdpkit.design._td_report.ranking_table`)."""
        cols = ["model"] + [f"{i} {inp}" for inp in self.inputs for i in ("MSE", "MAE", "max")]
        rows = []
        for m in self.models:
            row: list[Any] = [m]
            for inp in self.inputs:
                row += [self.value(m, inp, "mse"), self.value(m, inp, "mae"), self.value(m, inp, "max")]
            rows.append(tuple(row))
        return tuple(cols), tuple(rows)

    def as_text(self, fmt: str = "{:.3e}") -> str:
        """The table as aligned plain text."""
        columns, rows = self.columns_rows()
        cells = [list(columns)] + [[r[0]] + [fmt.format(v) for v in r[1:]] for r in rows]
        w = [max(len(str(c[j])) for c in cells) for j in range(len(columns))]
        return "\n".join("  ".join(str(c[j]).rjust(w[j]) if j else str(c[j]).ljust(w[j]) for j in range(len(c)))
                         for c in cells)


def ranking(system: Any, T: float, t_final: float, *, inputs: Any = ("step", "ramp", "sine"),
            methods: Sequence[str] = ("tustin", "sage"), include_fo: bool = True,
            fo_options: Mapping[str, Any] | None = None, criteria: Sequence[str] = CRITERIA,
            combined: bool = True, zeros: int | None = None, poles: int | None = None,
            exact_poles: bool = False, pole_radius: float | None = None, max_iter: int = 200,
            results: Mapping[str, TDResult] | None = None) -> Ranking:
    """The report's examples ranked: MSE / MAE / max of registry methods (default Tustin
    and Sage), the FO design and the time-domain designs on each input.

    Each TD row ``td-<criterion>`` uses, on each input, the prototype designed for that
    input (the designer's choice per class); ``td-minmax weighted`` (with ``combined``)
    is the one min-max model designed for all inputs together. Every number comes from
    simulating the model (``DiscreteModel.simulate``) against :func:`sdpkit.reference`.
    ``results`` (criterion -> :class:`TDResult` on the same inputs and horizon) reuses
    designs already made instead of designing them again.
    """
    sys = as_system(system)
    classes = _classes(inputs)
    labels = tuple(s.label for s in classes)
    T = float(T)
    refs = {s.label: reference(sys, s, T=T, t_final=t_final) for s in classes}
    rows: list[tuple[str, str, float, float, float]] = []
    names: list[str] = []
    notes: dict[str, str] = {}

    def add(name: str, per_input: Mapping[str, DiscreteModel]) -> None:
        names.append(name)
        for s in classes:
            e = score_model(per_input[s.label], sys, s, t_final, ("mse", "mae", "max"), ref=refs[s.label])[2]
            rows.append((name, s.label, e["mse"], e["mae"], e["max"]))

    for m in methods:
        import warnings as _w

        from ..methods import discretize

        with _w.catch_warnings():
            _w.simplefilter("ignore", UserWarning)
            mod = discretize(sys, T, m)
        add(m, {s.label: mod for s in classes})
    if include_fo:
        from .fo import fo

        f = fo(sys, T, **dict(fo_options or {}))
        add("fo", {s.label: f.model for s in classes})
        notes["fo"] = f"FO (eq. 1-1), E = {f.cost:.4g}"
    from .td import td

    given = dict(results or {})
    for crit in [_criterion(c) for c in criteria]:
        r = given.get(crit)
        if r is None or r.class_labels != labels or not math.isclose(r.t_final, float(t_final)):
            r = td(sys, T, zeros, poles, inputs=classes, criterion=crit, exact_poles=exact_poles,
                   pole_radius=pole_radius, t_final=t_final, combined=bool(combined and crit == "minmax"),
                   max_iter=max_iter)
        add(f"td-{crit}", {p.label: p.model for p in r.prototypes})
        notes[f"td-{crit}"] = "; ".join(f"{p.label}: {p.solver}" for p in r.prototypes)
        if r.weighted is not None:
            add(f"td-{crit} weighted", {s.label: r.weighted.model for s in classes})
    return Ranking(sys, T, float(t_final), labels, tuple(names), tuple(rows), notes)


# ---- the error zone (the report's Fig. 1-7) --------------------------------------------------
@dataclass(frozen=True, eq=False)
class Zone:
    """The zone ``exact - half_width <= simulated <= exact + half_width`` of a design on
    one input (eqs. 1-16, 1-17 with ``g_1k = g_2k = 1``): the sample times, both
    responses, and the half-width (the max error; the narrowest zone that holds both)."""

    t: np.ndarray
    exact: np.ndarray
    simulated: np.ndarray
    half_width: float
    label: str
    input: str


def zone(design: TDDesign | DiscreteModel, system: Any, input: Any, t_final: float) -> Zone:
    """The error zone of a design (or any discrete model) on one input class."""
    model = design.model if isinstance(design, TDDesign) else design
    sys = as_system(system)
    s = input_class(input)
    r, ref, sc = score_model(model, sys, s, t_final, ("max",))
    y = np.asarray(r.y, float)
    hw = sc["max"]
    lab = design.label if isinstance(design, TDDesign) else model.method
    return Zone(np.asarray(ref.t), np.asarray(ref.y), y, hw, lab, s.label)
