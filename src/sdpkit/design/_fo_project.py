"""``[design.fo]`` in project files: FO designs, their comparison and report section.

Keys of ``[design.fo]`` (all optional except ``T``)::

    T = 0.3141592653589793          # design period (s)
    grid = "0.35:7:20"              # rad/s: "start:stop:count", "log:start:stop:count" or a list
    weights = "relative"            # or a list, one per frequency (default: equal)
    zeros = 2                       # defaults for every case: NZ, NP, NCP, r, ...
    poles = 2
    complex_poles = 0
    pole_radius = 0.9
    exact_poles = false
    min_phase = false
    optimizer = "lbfgsbjit"         # lbfgsbjit (default), lbfgsb, dfp, bfgs, slsqp, trf
    starts = 8
    hops = 8
    seed = 0
    compare = ["tustin", "zoh", "matched"]   # methods (names or {method=..., label=..., options})
    inputs = [{kind = "step"}, {kind = "ramp"}, {kind = "sine", amplitude = 1, frequency = 1}]
    indices = ["mse", "max"]
    t_final = 10.0
    run_at = [0.1]                  # run the designed coefficients at other frame times (Fig. 1-6)

    [[design.fo.cases]]             # one design per case (default: one case from the keys above)
    label = "1-8"
    zeros = 2
    poles = 2
    pole_radius = 0.730403

A case takes ``label`` and any of the design keys above (``zeros`` .. ``seed``, ``grid``,
``weights``); it inherits the rest from ``[design.fo]``.
"""

from __future__ import annotations

import math
import warnings
from typing import Any, Mapping, Sequence

from .._schema import MISSING, TableReader
from .._validate import as_list
from ..methods import discretize
from ..report import Answer, FigureItem, Section, Table
from ..scoring import canonical_index
from ..signals import signal_from_spec
from ..study import method_specs
from . import _plots_fo as plots
from .fo import at_period, compare_responses, fo, frequency_error, frequency_grid

__all__ = ["fo_sections"]

_DESIGN_KEYS = ("zeros", "poles", "complex_poles", "pole_radius", "exact_poles", "min_phase", "optimizer",
                "starts", "hops", "seed", "grid", "weights")
_TOP_KEYS = set(_DESIGN_KEYS) | {"T", "compare", "inputs", "indices", "t_final", "run_at", "cases"}
_CASE_KEYS = set(_DESIGN_KEYS) | {"label"}
_DEFAULT_INPUTS = ({"kind": "step"}, {"kind": "ramp"}, {"kind": "sine", "amplitude": 1.0, "frequency": 1.0})


def _factor_text(f: tuple[float, ...]) -> str:
    terms = ["1"]
    for k, c in enumerate(f[1:], start=1):
        if c == 0:
            continue
        sign = "-" if c < 0 else "+"
        terms.append(f"{sign} {abs(c):.6g} z^-{k}" if k > 1 else f"{sign} {abs(c):.6g} z^-1")
    return "(" + " ".join(terms) + ")"


def _factors_text(fs: tuple[tuple[float, ...], ...]) -> str:
    return " ".join(_factor_text(f) for f in fs) if fs else "1"


def _design(sys, T: float, spec: Mapping[str, Any], progress_key: str):
    kw = {k: spec[k] for k in _DESIGN_KEYS if k in spec and k not in ("zeros", "poles", "complex_poles")}
    return fo(sys, T, spec.get("zeros"), spec.get("poles"), spec.get("complex_poles"), **kw)


def _design_keys(r: TableReader, T: float) -> dict[str, Any]:
    """The design keys present in ``r`` (``[design.fo]`` or one of its cases), checked."""
    from .optimizers import OPTIMIZERS

    got = {
        "zeros": r.integer("zeros", lo=0, hi=MAX_FACTORS), "poles": r.integer("poles", lo=0, hi=MAX_FACTORS),
        "complex_poles": r.integer("complex_poles", lo=0, hi=MAX_FACTORS),
        "pole_radius": r.number("pole_radius", positive=True, hi=1),
        "exact_poles": r.boolean("exact_poles"), "min_phase": r.boolean("min_phase"),
        "optimizer": r.choice("optimizer", OPTIMIZERS), "starts": r.integer("starts", lo=1, hi=MAX_STARTS),
        "hops": r.integer("hops", lo=0, hi=MAX_STARTS), "seed": r.integer("seed", lo=0),
        "grid": r.value("grid", lambda v: (frequency_grid(v, T), v)[1]),
        "weights": r.value("weights", _weights_value),
    }
    return {k: v for k, v in got.items() if v is not MISSING}


def _weights_value(v: Any) -> Any:
    if v == "relative" or (isinstance(v, list) and v and all(_real(x) for x in v)):
        return v
    raise ValueError(f"must be \"relative\" or a list of numbers (one per frequency), got {v!r}")


def _index_names(v: Any) -> list[str]:
    names = [str(x) for x in as_list(v, "indices")]
    for x in names:
        canonical_index(x)  # an unknown name is refused here, naming the valid ones
    return names


def _real(x: Any) -> bool:
    return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)


#: the most z^-1 factors of a design, the most starts (or hops) of its search
MAX_FACTORS, MAX_STARTS = 60, 10_000


def fo_settings(table: Mapping[str, Any], ctx) -> dict[str, Any]:
    """The checked ``[design.fo]`` table: ``T``, the cases ``[(label, spec)]`` and the
    comparison settings (one schema reader: errors ``FILE: [design.fo.KEY] problem``)."""
    r = TableReader(table, "design.fo", ctx.error)
    r.only(_TOP_KEYS)
    T = r.number("T", positive=True, required="the design period T (seconds)")
    base = _design_keys(r, T)
    cases = []
    readers = r.subs("cases", most=100) or [None]
    for i, c in enumerate(readers):
        spec = dict(base)
        label = "fo" if len(readers) == 1 else f"fo-{i + 1}"
        if c is not None:
            c.only(_CASE_KEYS)
            spec.update(_design_keys(c, T))
            label = c.string("label", default=label, what="a case label")
        cases.append((label, spec))
    labels = [c[0] for c in cases]
    if len(set(labels)) != len(labels):
        raise r.fail("cases", f"case labels must be unique, got {labels}")
    compare = r.value("compare", lambda v: method_specs(as_list(v, "compare")) if v else [], default=None)
    return {
        "T": T, "cases": cases,
        "compare": method_specs(["tustin", "zoh", "matched"]) if compare is None else compare,
        "inputs": r.value("inputs", lambda v: [signal_from_spec(x, ctx.base_dir) for x in as_list(v, "inputs")],
                          default=[signal_from_spec(x) for x in _DEFAULT_INPUTS]),
        "indices": r.value("indices", _index_names, default=["mse", "max"]),
        "t_final": r.number("t_final", positive=True, default=10.0),
        "run_at": ([r.number("run_at", positive=True)] if _real(table.get("run_at")) else
                   r.numbers("run_at", positive=True, most=100, default=[], what="frame times in seconds")),
        "grid": frequency_grid(table.get("grid"), T),
    }


def fo_sections(table: Mapping[str, Any], ctx) -> list[Section]:
    """Run the ``[design.fo]`` table of a project; returns its report sections."""
    where = "design.fo"
    st = fo_settings(table, ctx)
    sys = ctx.system()
    T, cases, compare, inputs = st["T"], st["cases"], st["compare"], st["inputs"]
    indices, t_final, run_at, grid = st["indices"], st["t_final"], st["run_at"], st["grid"]

    advance = ctx.progress("FO designs", len(cases) * (1 + len(run_at)))
    results = []
    for label, spec in cases:
        try:
            res = _design(sys, T, spec, label)
        except (ValueError, TypeError) as exc:
            raise ctx.error(f"{where}.cases: {label}", str(exc)) from None
        results.append((label, spec, res))
        advance()

    others = []
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)
        for ms in compare:
            try:
                others.append((ms.label, discretize(sys, T, ms.method, **dict(ms.options))))
            except ValueError as exc:
                raise ctx.error(where, f"compare method {ms.label!r}: {exc}") from None

    # ---- the designs (the report's table) ----
    rows = []
    for label, _spec, r in results:
        c = r.cascade
        rows.append((label, c.n_zeros, c.n_poles, c.n_complex_poles, r.radius, r.gain,
                     _factors_text(r.numerator_factors), _factors_text(r.denominator_factors), r.cost,
                     r.iterations, bool(r.converged), float(r.spectral_radius)))
    design_table = Table(
        ("case", "NZ", "NP", "NCP", "radius r", "K", "numerator factors", "denominator factors", "E",
         "iterations", "converged", "max |pole|"),
        rows, caption=(f"FO designs at T = {T:g} s: Hd(z) = K * numerator / denominator (eq. 1-2); "
                       "E of eq. 1-1 on each case's grid"),
        export="fo_designs")

    # ---- frequency error on the common grid ----
    ferr_rows = [(label, frequency_error(r.model, sys, grid)) for label, _, r in results]
    ferr_rows += [(lab, frequency_error(m, sys, grid)) for lab, m in others]
    ferr_table = Table(("model", "E"), ferr_rows,
                       caption=f"E = sum |H(jw) - Hd(e^(jwT))|^2 on the grid {grid.min():g}..{grid.max():g} rad/s "
                               f"({grid.size} points), T = {T:g} s")

    # ---- time-domain errors at T ----
    models = [(label, r.model) for label, _, r in results] + others
    try:
        recs = compare_responses(sys, models, inputs, t_final, indices)
    except ValueError as exc:
        raise ctx.error(where, str(exc)) from None
    in_labels = [s.label for s in inputs]
    cols = ["model"] + [f"{idx} ({inp})" for inp in in_labels for idx in indices]
    td_table = Table(tuple(cols), _error_rows(models, recs, in_labels, indices), caption=f"time-domain errors at T = {T:g} s against the exact response "
                                                   f"(0..{t_final:g} s)", export="fo_time_errors")
    records = _records(recs, indices)

    # ---- designed at T, run at T' (Fig. 1-6) ----
    off_tables, off_figs, off_data = [], [], {}
    for j, T2 in enumerate(run_at):
        mods = []
        for label, spec, r in results:
            mods.append((f"{label} designed at {T:g}, run at {T2:g}", at_period(r.model, T2)))
            spec2 = dict(spec)
            if spec2.get("pole_radius") is not None:
                # the same continuous decay rate: r = e^{sigma T} -> e^{sigma T2}
                spec2["pole_radius"] = min(1.0, float(spec2["pole_radius"]) ** (T2 / T))
            try:
                r2 = _design(sys, T2, spec2, label)
            except ValueError:  # e.g. the case's grid is above the Nyquist frequency of T2
                r2 = _design(sys, T2, {k: v for k, v in spec2.items() if k != "grid"}, label)
            mods.append((f"{label} designed at {T2:g}", r2.model))
            advance()
        try:
            mods.append((f"tustin at {T2:g}", discretize(sys, T2, "tustin")))
            orec = compare_responses(sys, mods, inputs, t_final, indices)
        except ValueError as exc:
            raise ctx.error(where, f"run_at {T2:g}: {exc}") from None
        off_tables.append(Table(tuple(cols), _error_rows(mods, orec, in_labels, indices), caption=(
            f"the coefficients designed at T = {T:g} s run as a difference equation at T = {T2:g} s, against a "
            f"design at {T2:g} s (radius r^(T'/T), the same continuous decay rate) and Tustin (exact reference at "
            f"the {T2:g} s instants)")))
        first = in_labels[0]
        off_figs.append(FigureItem(f"fo_off_period_{j}", plots.plot_fo_off_period(
            [x for x in orec if x.input == first], f"designed at T = {T:g} s, run at T = {T2:g} s ({first})"),
            f"report Fig. 1-6: error against the exact response, input {first}"))
        off_data[f"{T2:g}"] = [{"model": x.label, "input": x.input, **x.errors} for x in orec]
        records += _records(orec, indices)

    # ---- figures ----
    figs = [FigureItem("fo_bode", plots.plot_fo_bode(sys, models, grid, title=f"FO models at T = {T:g} s"),
                       "Bode magnitude and phase: FO designs, the comparison methods and the continuous system "
                       "(shaded: the FO grid; dotted: Nyquist)")]
    for i, inp in enumerate(in_labels):
        figs.append(FigureItem(f"fo_responses_{i}", plots.plot_fo_responses(recs, inp, f"responses to {inp} at T = {T:g} s"),
                               f"responses to {inp} against the exact response"))
    figs += off_figs
    figs.append(FigureItem("fo_history", plots.plot_fo_history([(lab, r) for lab, _, r in results]),
                           "E per iteration (best start, then the polish)"))

    ss = results[0][2].steady_state
    text = (
        f"Frequency-domain optimal discrete models (report Part I 1.1.1) of {sys.name or 'the system'} at "
        f"T = {T:g} s: the cascade of eq. 1-2 fitted to H(jw) by minimizing E = sum |H(jw) - Hd(e^(jwT))|^2 "
        f"(eq. 1-1) over the zero coefficients and the pole radii/angles, free poles inside |z| <= r "
        f"(eq. 1-6) or mapped exactly (eq. 1-5). The gain follows the steady-state condition ({ss}).\n\n"
        "Each design is the best of several starts (seeded) polished with analytic gradients; the table "
        "gives K and the factors in powers of z^-1 the report's way.")
    data = {"T": T, "grid": grid, "cases": {label: r.as_dict() for label, _, r in results},
            "frequency_error": dict(ferr_rows),
            "time_errors": [{"model": x.label, "input": x.input, **x.errors} for x in recs]}
    if off_data:
        data["run_at"] = off_data
    return [Section(title="Frequency-domain optimal models (FO)", text=text,
                    tables=(design_table, ferr_table, td_table, *off_tables), figures=tuple(figs),
                    data=data, records=tuple(records), key="design.fo",
                    answer=_fo_answer(sys, T, ferr_rows, recs, in_labels, indices, [lab for lab, _, _ in results]))]


def _fo_answer(sys, T, ferr_rows, recs, in_labels, indices, designs) -> Answer:
    """The FO study's Summary entry: the model closest in frequency and per input in time."""
    import math

    idx = indices[0]
    unstable = {x.label for x in recs if not x.stable}
    fin = [(e, lab) for lab, e in ferr_rows if math.isfinite(e) and lab not in unstable]
    rows = []
    for lab, e in ferr_rows:
        cells = [lab, e]
        for inp in in_labels:
            rr = next((x for x in recs if x.label == lab and x.input == inp), None)
            cells.append(rr.errors[idx] if rr is not None else None)
        rows.append(tuple(cells))
    parts = []
    if fin:
        parts.append(f"closest in frequency: {min(fin)[1]} (E = {min(fin)[0]:.3g})")
    for inp in in_labels:
        c = [(x.errors[idx], x.label) for x in recs if x.input == inp and x.stable and math.isfinite(x.errors[idx])]
        if c:
            parts.append(f"lowest {idx.upper()} for {inp}: {min(c)[1]} ({min(c)[0]:.3g})")
    return Answer(
        question=f"Which discrete model of {sys.name or 'the system'} at T = {T:g} s ({1 / T:.4g} Hz) is closest to "
                 f"it: the FO designs ({', '.join(designs)}) or the classical methods?",
        answer=("; ".join(parts) + ".") if parts else "No model gave a finite error.",
        table=Table(("model", "E (frequency)", *[f"{idx.upper()} ({i})" for i in in_labels]), rows,
                    caption=f"frequency-domain error E over the design grid and time-domain {idx.upper()} at T = {T:g} s"),
        flagged=tuple(f"{lab}: unstable model (its errors are not compared)" for lab in sorted(unstable)),
        kind="FO design (frequency-domain optimal)")


def _error_rows(models: list, recs: list, in_labels: list[str], indices: Sequence[str]) -> list[tuple]:
    """One row per model: its label, then each index on each input (the records' values)."""
    rows = []
    for label, _ in models:
        row: list[Any] = [label]
        for inp in in_labels:
            rr = next(x for x in recs if x.label == label and x.input == inp)
            row += [rr.errors[idx] for idx in indices]
        rows.append(tuple(row))
    return rows


def _records(recs: list, indices: Sequence[str]) -> list[dict[str, Any]]:
    return [{"method": x.label, "T": x.T, "input": x.input, "index": idx, "value": x.errors[idx],
             "stable": x.stable} for x in recs for idx in indices]
