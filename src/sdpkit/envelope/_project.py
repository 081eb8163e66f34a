"""The ``[envelope]`` table of a project file -> an envelope study -> report sections.

Keys: ``model`` (a model file, relative to the project file), ``grid`` (name -> list of
values; every combination) and/or ``points`` (a list of tables name -> value), ``outputs``
(states), ``controls`` (model inputs; default all), ``methods``, ``periods``, ``inputs``,
``indices``, ``t_final``, ``reference`` (as in ``[study]``), ``budget`` (e.g.
``{ max = 1e-5 }``), ``trim_tolerance``, ``wordlength`` (a table: ``formats``, ``methods``,
``rounding``, ``amplitude``: word length as one more dimension of the envelope).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Mapping
from typing import Any

from .._validate import as_list
from ..errors import ConfigError, InputError
from ..report import Answer, Section, Table
from ._point import grid_points
from ._study import EnvelopeStudy, envelope_study

__all__ = ["KEYS", "study_from_table", "study_sections", "project_section"]

KEYS = {"model", "grid", "points", "outputs", "controls", "methods", "periods", "inputs", "indices", "t_final",
        "reference", "budget", "trim_tolerance", "wordlength"}


def study_from_table(table: Mapping[str, Any], ctx) -> EnvelopeStudy:
    """Run the study an ``[envelope]`` table describes (on ``ctx.executor``, journaled in ``ctx.journal``)."""
    from .._workbench import parse_periods
    from ..nonlinear import load_model
    from ..signals import signal_from_spec

    t = dict(table)
    unknown = set(t) - KEYS
    if unknown:
        raise ctx.error("envelope", f"unknown keys {sorted(unknown)}; valid keys: {sorted(KEYS)}")
    try:
        if not isinstance(t.get("model"), str):
            raise InputError("needs model = \"model-file.toml\" (a model file, relative to the project file)")
        path = ctx.resolve(t["model"])
        if not path.is_file():
            raise InputError(f"model file {str(path)!r} does not exist")
        model = load_model(path)
        grid = t.get("grid")
        if grid is not None and not isinstance(grid, Mapping):
            raise InputError(f"grid must be a table name -> list of values, got {grid!r}")
        points = as_list(t["points"], "points") if "points" in t else None
        pts = grid_points(grid, points)
        tol = t.get("trim_tolerance")
        if tol is not None and (isinstance(tol, bool) or not isinstance(tol, (int, float)) or not tol > 0
                                or not math.isfinite(tol)):
            raise InputError(f"trim_tolerance must be a number > 0, got {tol!r}")
        if "outputs" not in t:
            raise InputError(f"needs outputs = [state names] (the states studied; states: {list(model.states)})")
        study = envelope_study(
            model, pts,
            outputs=[str(s) for s in as_list(t["outputs"], "outputs")],
            controls=None if "controls" not in t else [str(s) for s in as_list(t["controls"], "controls")],
            methods=as_list(t.get("methods", ["zoh", "tustin", "matched"]), "methods"),
            periods=parse_periods(t.get("periods", [0.01, 0.02, 0.05, 0.1]), "periods"),
            inputs=[signal_from_spec(s, ctx.base_dir) for s in as_list(t.get("inputs", [{"kind": "step"}]), "inputs")],
            indices=[str(i) for i in as_list(t.get("indices", ["mse"]), "indices")],
            t_final=float(t.get("t_final", 10.0)),
            reference=str(t.get("reference", "exact")),
            budget=t.get("budget"),
            trim_tolerance=tol,
            wordlength=t.get("wordlength"),
            executor=ctx.executor if ctx.executor is not None else "processes",
            journal=ctx.journal,
            stage="envelope." + hashlib.sha256(path.read_bytes()).hexdigest()[:16],
            progress=ctx.progress,
        )
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise ctx.error("envelope", str(exc)) from None
    return study


def _g(v: Any) -> str:
    return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.4g}"


def study_sections(study: EnvelopeStudy) -> list[Section]:
    """The report: the envelope, the worst cases, the budget (when given)."""
    n = len(study.points)
    names = list(study.points[0].values) if n else []
    text = (f"Model {study.model!r}: {n} points, each trimmed and linearized exactly (the Jacobian of the model "
            f"equations), from {', '.join(study.controls)} to {', '.join(study.outputs)}; swept over "
            f"{len(study.methods)} methods x {len(study.periods)} periods x {len(study.inputs)} inputs "
            f"(run by {study.executor}).")
    pt_rows = [(k, *[p.values.get(nm) for nm in names], _g(p.residual),
                _g(max((abs(e) for e in p.eigenvalues), default=0.0))) for k, p in enumerate(study.points)]
    pts = Table(("point", *names, "trim residual", "max |eigenvalue| (rad/s)"), tuple(pt_rows),
                caption="The envelope's points", export="envelope_points.csv")
    wrows = [(w.method, w.T, w.index, _g(w.value) if not w.flag else w.flag, w.point,
              study.points[w.point].label(), w.input + (f" [{w.channel}]" if w.channel else ""))
             for w in study.worst]
    worst = Table(("method", "T (s)", "index", "worst value", "point", "at", "input"), tuple(wrows),
                  caption="The worst case of each method and period over the envelope, and the point giving it",
                  export="envelope_worst.csv")
    secs = [Section(title="Envelope", text=text, tables=(pts, worst), key="envelope", data=study.to_dict(),
                    answer=envelope_answer(study),
                    records=tuple({"point": r.point, "method": r.method, "T": r.T, "input": r.input,
                                   "channel": r.channel, "index": r.index, "value": r.value, "flag": r.flag}
                                  for r in study.records))]
    if study.budget:
        b = ", ".join(f"{k} <= {v:g}" for k, v in study.budget.items())
        rows = [(e.method, _g(e.T), e.status, "-" if e.limiting is None else study.points[e.limiting].label(),
                 _g(e.ratio), _g(e.T_above), _g(e.ratio_above), e.evaluations) for e in study.budgets]
        best = study.best
        summary = (f"{best.method} meets the budget ({b}) at every point of the envelope up to T = {best.T:.6g} s."
                   if best is not None and best.T is not None else f"No method meets the budget ({b}) over the envelope.")
        secs.append(Section(title="Envelope budget", text=summary, key="envelope_budget",
                            tables=(Table(("method", "T (s)", "status", "limiting point", "largest index/bound at T",
                                           "T above (s)", "index/bound there", "point evaluations"), tuple(rows),
                                          caption="The largest T meeting the budget at every point; every point "
                                                  "re-evaluated at each trial T", export="envelope_budget.csv"),)))
    if study.notes:
        secs.append(Section(title="Envelope notes", text="\n\n".join(study.notes), key="envelope_notes"))
    return secs


def envelope_answer(study: EnvelopeStudy) -> Answer:
    """The envelope's Summary entry: the method whose worst case over every point is the
    smallest at each period, the budget's answer where one is given, and what was flagged."""
    n = len(study.points)
    Ts = sorted({w.T for w in study.worst})
    idx = study.worst[0].index if study.worst else ""
    q = (f"Which method follows {study.model!r} closest over its whole envelope ({n} trim points), judged by its "
         f"worst case, at the periods studied" + (f" (T = {Ts[0]:.4g} to {Ts[-1]:.4g} s; index {idx.upper()})" if Ts else "")
         + ("; and up to which T does one meet the budget at every point?" if study.budget else "?"))
    rows: list[tuple[str, str, str, str]] = []
    wins: dict[str, int] = {}
    for T in Ts:
        ok = [w for w in study.worst if w.T == T and w.index == idx and not w.flag and math.isfinite(w.value)]
        if not ok:
            rows.append((_g(T), "none usable", "", ""))
            continue
        b = min(ok, key=lambda w: w.value)
        wins[b.method] = wins.get(b.method, 0) + 1
        rows.append((_g(T), b.method, _g(b.value), study.points[b.point].label()))
    order = sorted(wins, key=lambda m: -wins[m])
    text = (f"Smallest worst-case {idx.upper()}: {order[0]} at {wins[order[0]]} of {len(Ts)} periods."
            if order else "No method gave a finite worst case.")
    if study.budget:
        b_txt = ", ".join(f"{k} <= {v:g}" for k, v in study.budget.items())
        best = study.best
        text += "\n\n" + (f"{best.method} meets the budget ({b_txt}) at every point of the envelope up to T = "
                           f"{best.T:.6g} s." if best is not None and best.T is not None
                           else f"No method meets the budget ({b_txt}) over the envelope.")
    flagged = tuple(f"{w.method} at T = {w.T:g} s: {w.flag} (at {study.points[w.point].label()})"
                    for w in study.worst if w.flag)
    table = Table(("T (s)", f"smallest worst-case {idx.upper()}", "value", "at the point"), tuple(rows),
                  caption="each period's method with the smallest worst case over the envelope; flagged models are "
                          "not considered")
    return Answer(question=q, answer=text, table=table, flagged=flagged, kind="Envelope study")


def project_section(table: Mapping[str, Any], ctx) -> list[Section]:
    return study_sections(study_from_table(table, ctx))
