"""Report sections, figures and the project-file handler of the time-domain designer.

- :func:`plot_zone`: the report's Fig. 1-7 idea, the zone of half-width ``eta`` around the
  exact response that holds the simulated one, both responses, and the error against
  ``+-eta`` (a figure from a computed :class:`~sdpkit.design.td.Zone`; no computation);
- :func:`td_section`: one report section for a :class:`~sdpkit.design.td.TDResult`;
- :func:`ranking_section`: the ranking table (:func:`~sdpkit.design.td.ranking`);
- :func:`project_section`: the ``[design.td]`` table of a project file.
"""

from __future__ import annotations

import re
from typing import Any, Mapping

from ..report import Answer, FigureItem, Section, Table
from ._plots_td import degenerate_zone, plot_zone
from .td import Ranking, TDResult, ranking, td, zone

__all__ = ["plot_zone", "td_section", "ranking_section", "project_section", "TD_KEYS"]

#: keys of a ``[design.td]`` table
TD_KEYS = ("T", "zeros", "poles", "complex_poles", "exact_poles", "pole_radius", "criterion", "inputs",
           "t_final", "weights", "combined", "gain_rule", "normalize", "max_iter", "rank", "compare", "fo",
           "title")


def _slug(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.\-]+", "_", text).strip("_") or "x"


def td_section(result: TDResult, title: str | None = None, figure_prefix: str = "td") -> Section:
    """A report section: the designs, the design x class tables, one zone figure per design."""
    c = result.cascade
    cons = ("poles mapped exactly (z = exp(sT))" if result.exact_poles else "every pole free") + (
        f", free poles in |z| <= {result.radius:.6g}" if result.radius is not None else "")
    text = (f"Time-domain {result.criterion} design (report 1.1.2) at T = {result.T:g} s over 0..{result.t_final:g} s: "
            f"cascade of eq. 1-2 with NZ = {c.n_zeros}, NP = {c.n_poles}, NCP = {c.n_complex_poles}; {cons}; "
            f"{result.steady_state}. One prototype per input class"
            + (" and one weighted model for all classes" if result.weighted is not None else "")
            + "; each row of the tables is one design simulated on every class (DiscreteModel.simulate against the "
              "exact response). The designer chooses among them; the smallest worst ratio to each class's best "
              f"max error is the design for {result.choose().label}.")
    coef_rows = []
    for d in result.designs:
        coef_rows.append((d.label, d.solver, d.objective, d.gain, " ".join(f"{v:.6g}" for v in d.num),
                          " ".join(f"{v:.6g}" for v in d.den), float(d.spectral_radius)))
    tables = (
        cross_table(result, "max"),
        cross_table(result, "mse"),
        Table(("design", "solver", "objective", "gain A", "num (desc. z)", "den (desc. z)", "max |pole|"),
              tuple(coef_rows), caption="coefficients of every design (descending powers of z, den[0] = 1)"),
    )
    figs, flat = [], []
    for d in result.designs:
        for inp in d.inputs:
            sig = next(s for s in result.classes if s.label == inp)
            z = zone(d, result.system, sig, result.t_final)
            if degenerate_zone(z):  # the design reduced to a hold equivalent: a line, not a zone
                flat.append(f"{d.label} on {inp} (half-width {z.half_width:.2g})")
                continue
            tag = d.label if d.label == inp else f"{d.label}_on_{inp}"
            name = _slug(f"{figure_prefix}_{result.criterion}_{tag}")
            figs.append(FigureItem(name, plot_zone(z, f"{result.criterion} design for {d.label}: zone on {inp}"),
                                   caption=f"{d.label} design on {inp}: the narrowest zone around the exact response "
                                           f"that holds the simulated one (half-width {z.half_width:.4g})"))
    if flat:
        text += ("\n\nZone figures left out (half-width at round-off: the design reduces to a hold equivalent, "
                 "exact at the samples): " + "; ".join(flat) + ".")
    data = result.as_dict()
    records = tuple({"design": d.label, "criterion": result.criterion, "T": result.T, "input": inp, **errs}
                    for d in result.designs for inp, errs in d.errors.items())
    return Section(title=title or f"Time-domain design ({result.criterion})", text=text, tables=tables,
                   figures=tuple(figs), data=data, records=records,
                   key=f"{figure_prefix}-{result.criterion}", answer=td_answer(result))


def td_answer(result: TDResult) -> Answer:
    """The TD study's Summary entry: which design to use on every input class, and why."""
    import numpy as np

    best = result.choose()
    X = result.cross("max_error")
    i = list(result.designs).index(best)
    b = np.min(X, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        worst = float(np.max(np.where(b > 0, X[i] / np.where(b > 0, b, 1.0), 1.0)))
    flagged = tuple(f"designed for {d.label}: unstable (max |pole| {float(d.spectral_radius):.4g})"
                    for d in result.designs if not float(d.spectral_radius) < 1.0)
    per = "; ".join(f"on {c}: {float(X[i][k]):.3g}" for k, c in enumerate(result.class_labels))
    return Answer(
        question=(f"Which {result.criterion} time-domain design at T = {result.T:g} s ({1 / result.T:.4g} Hz) keeps "
                  f"{result.system.name or 'the system'}'s response closest on every input class?"),
        answer=(f"The design for {best.label}: the smallest worst-case ratio of its max error to each class's best "
                + (f"({worst:.3g}); " if worst < 1e3 else "(the prototypes are exact on their own class, so the ratios "
                   "are large for every design); ")
                + f"its max errors: {per}."),
        table=cross_table(result, "max_error"), flagged=flagged, kind=f"TD design ({result.criterion})")


def ranking_section(rank: Ranking, title: str = "Methods ranked (MSE, MAE, max)", key: str = "td-ranking") -> Section:
    """The ranking table of :func:`~sdpkit.design.td.ranking` as a report section."""
    text = ("MSE, MAE and maximum error at the sampling instants of each model on each input, against the exact "
            "response. td-<criterion> rows use, on each input, the prototype designed for that input; the weighted "
            "row is one min-max model for all inputs together. " + "; ".join(f"{k}: {v}" for k, v in rank.notes.items()))
    data = {"T": rank.T, "t_final": rank.t_final, "inputs": list(rank.inputs), "models": list(rank.models),
            "rows": [list(r) for r in rank.rows]}
    return Section(title=title, text=text, tables=(ranking_table(rank),), data=data, key=key)


# ---- project files ----------------------------------------------------------------------------
#: the most z^-1 factors (zeros or poles) and solver iterations a [design.td] table may ask for
MAX_FACTORS, MAX_TD_ITER = 60, 100_000


def td_settings(table: Mapping[str, Any], ctx, where: str = "design.td") -> dict[str, Any]:
    """The checked ``[design.td]`` table (one schema reader: ``FILE: [design.td.KEY] problem``)."""
    from .._schema import TableReader
    from ._td_inputs import _criterion
    from .td import input_class

    r = TableReader(table, where, ctx.error)
    r.only(TD_KEYS)
    crits = r.strings("criterion", default=["minmax"], single=True, most=10, what="criteria")
    r.value("criterion", lambda _: [_criterion(c) for c in crits], default=None)
    return {
        "T": r.number("T", positive=True, required="the sampling period T (seconds)"),
        "criteria": crits,
        "inputs": r.value("inputs", lambda v: [input_class(x, ctx.base_dir) for x in
                                               ([v] if isinstance(v, (str, Mapping)) else _nonempty(v))],
                          default=[input_class("step")]),
        "t_final": r.number("t_final", positive=True, default=10.0),
        "kw": dict(zeros=r.integer("zeros", lo=0, hi=MAX_FACTORS, default=None),
                   poles=r.integer("poles", lo=0, hi=MAX_FACTORS, default=None),
                   complex_poles=r.integer("complex_poles", lo=0, hi=MAX_FACTORS, default=None),
                   exact_poles=r.boolean("exact_poles", default=False),
                   pole_radius=r.number("pole_radius", positive=True, hi=1, default=None),
                   gain_rule=r.boolean("gain_rule", default=True),
                   max_iter=r.integer("max_iter", lo=1, hi=MAX_TD_ITER, default=200)),
        "weights": r.numbers("weights", lo=0, most=100, default=None, what="weights (one per input class)"),
        "combined": r.boolean("combined", default=None), "normalize": r.boolean("normalize", default=True),
        "rank": r.boolean("rank", default=True), "fo": r.boolean("fo", default=True),
        "compare": r.strings("compare", default=["tustin", "sage"], single=True, what="method names"),
        "title": r.string("title", default=None, what="a title"),
    }


def _nonempty(v: Any) -> list:
    if not isinstance(v, list) or not v:
        raise ValueError(f"must be a name (step, ramp, sine), an input table or a non-empty list of them, got {v!r}")
    return v


def project_section(table: Mapping[str, Any], ctx, where: str = "design.td") -> list[Section]:
    """Run the ``[design.td]`` table of a project file; returns its report sections.

    Keys: ``T`` (required), ``zeros``, ``poles``, ``complex_poles``, ``exact_poles``,
    ``pole_radius``, ``criterion`` (a name or a list of names; one section each),
    ``inputs`` (names ``step``/``ramp``/``sine`` or input tables such as
    ``{kind = "sine", frequency = 2}``; default ``["step"]``), ``t_final`` (default 10 s),
    ``weights``/``combined`` (the weighted design), ``gain_rule``, ``normalize``,
    ``max_iter``, ``rank`` (add the ranking table; default true), ``compare`` (registry
    methods of the ranking; default ``["tustin", "sage"]``), ``fo`` (include the FO design
    in the ranking; default true), ``title``.
    """
    st = td_settings(table, ctx, where)
    sys = ctx.system()
    T, crits, inputs, t_final, kw = st["T"], st["criteria"], st["inputs"], st["t_final"], st["kw"]
    weights, combined, title = st["weights"], st["combined"], st["title"]
    sections = []
    advance = ctx.progress("time-domain design", len(crits) + (1 if st["rank"] else 0))
    try:
        done = {}
        for c in crits:
            res = td(sys, T, inputs=inputs, criterion=c, t_final=t_final, weights=weights, combined=combined,
                     normalize=st["normalize"], **kw)
            done[res.criterion] = res
            sections.append(td_section(res, title=(f"{title} ({res.criterion})" if title else None)))
            advance()
        if st["rank"]:
            rk = ranking(sys, T, t_final, inputs=inputs, methods=list(st["compare"]), include_fo=st["fo"],
                         criteria=[str(c) for c in crits], zeros=kw["zeros"], poles=kw["poles"],
                         exact_poles=kw["exact_poles"], pole_radius=kw["pole_radius"], max_iter=kw["max_iter"],
                         combined=bool(combined if combined is not None else weights is not None), results=done)
            sections.append(ranking_section(rk))
            advance()
    except (ValueError, TypeError) as exc:
        raise ctx.error(where, str(exc)) from None
    return sections


def ranking_table(rank: Ranking, caption: str = "") -> Table:
    """:meth:`Ranking.columns_rows` as a report table."""
    cols, rows = rank.columns_rows()
    return Table(cols, rows, caption=caption or (
        f"errors at the samples 0..{rank.t_final:g} s, T = {rank.T:g} s, against the exact response"))


def cross_table(result: TDResult, key: str = "max") -> Table:
    """:meth:`TDResult.cross` as a report table (design x class)."""
    X = result.cross(key)
    rows = [(f"designed for {d.label}", *map(float, X[i])) for i, d in enumerate(result.designs)]
    return Table(("design",) + tuple(f"on {c}" for c in result.class_labels), rows,
                 caption=f"{key} of each {result.criterion} design on each input class (T = {result.T:g} s, "
                         f"0..{result.t_final:g} s); the designer chooses among them")
