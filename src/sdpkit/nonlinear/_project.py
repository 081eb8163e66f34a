"""The ``[nonlinear]`` table of a project file: the ARSO study, as report sections.

Keys (all optional except ``model`` and ``T``)::

    [nonlinear]
    model = "aircraft_model.toml"   # model file, relative to the project file
    maneuvers = ["one", "two"]      # default: the model's first two
    T = 0.5                         # frame time of the search (s), required
    T_compare = 0.25                # frame time of the comparison methods (default T / 2)
    terms = [1, 2, 3]               # ARSO-k levels
    restarts = 2                    # runs per level (in parallel worker processes)
    workers = 2                     # default: min(restarts, CPU count)
    seed = 0
    start = "steady"                # multistep start-up: rk4 | steady | euler
    classical_starts = true         # a restart from the Adams-Bashforth coefficients with as many terms
    jitter = 0.02                   # further restarts start this far (uniform, per coefficient) from the nested start
    compare = ["milne-reynolds", "hamming"]
    check = ["forward-difference", "ab-2", "delayed-tustin", "milne-reynolds", "hamming"]
    cmaes = true                    # also compare with CMA-ES (table arso_vs_cmaes)
    sigma0 = 0.01                   # ARSO settings (see sdpkit.nonlinear.ARSO)
    n_reset = 20
    n_stop = 5000
    max_trials = 60000
    bounds = [-3.0, 3.0]
    criterion = "vector"            # vector | scalar
    mean_rule = "scan"              # scan (mu = lambda* - m, as printed) | reversed (mu = m - lambda*)
    convention = "held"             # reference input: held (as the simulation sees it) | continuous

Tables exported as CSV: ``table_1_1`` .. ``table_1_5``, ``arso_coefficients``,
``arso_stability``, ``arso_vs_cmaes``.
"""

from __future__ import annotations

from typing import Any, Mapping

from .._schema import MISSING, TableReader
from ..report import Answer, FigureItem, Section, Table

__all__ = ["project_section", "PROJECT_KEYS", "settings_from_table", "tuning_settings"]

PROJECT_KEYS = {
    "model", "maneuvers", "T", "T_compare", "terms", "restarts", "workers", "seed", "start", "jitter",
    "compare", "check", "cmaes", "classical_starts", "sigma0", "n_reset", "n_stop", "max_trials", "bounds", "criterion",
    "mean_rule", "convention",
}
_ARSO_KEYS = ("sigma0", "n_reset", "n_stop", "max_trials", "bounds", "criterion", "mean_rule")


def settings_from_table(table: Mapping[str, Any], error) -> dict[str, Any]:
    """Check the ``[nonlinear]`` keys (except ``model``) and return the study settings.

    ``error(key, problem)`` builds the exception to raise. Used by the project and the CLI.
    """
    r = TableReader(table, "nonlinear", error)
    r.only(PROJECT_KEYS)
    out: dict[str, Any] = {}
    for key, lo in (("T", 1e-12), ("T_compare", 1e-12), ("sigma0", 1e-15), ("jitter", 0.0)):
        out[key] = r.number(key, lo=lo)
    for key, lo in (("restarts", 1), ("workers", 1), ("seed", 0), ("n_reset", 1), ("n_stop", 1), ("max_trials", 0)):
        out[key] = r.integer(key, lo=lo)
    terms = r.numbers("terms", integer=True, lo=1, hi=10, most=10, what="integers from 1 to 10")
    out["terms"] = MISSING if terms is MISSING else tuple(terms)
    for key in ("maneuvers", "compare", "check"):
        v = r.strings(key)
        out[key] = MISSING if v is MISSING else tuple(v)
    if "bounds" in r:
        b = r.numbers("bounds", most=2, what="numbers [lower, upper]")
        if len(b) != 2 or not b[0] < b[1]:
            raise r.fail("bounds", f"expected [lower, upper] with lower < upper, got {table['bounds']!r}")
        out["bounds"] = (b[0], b[1])
    for key, valid in (("start", ("rk4", "steady", "euler")), ("criterion", ("vector", "scalar")),
                       ("mean_rule", ("scan", "reversed", "forward", "literal")),
                       ("convention", ("held", "continuous"))):
        out[key] = r.choice(key, valid)
    for key in ("cmaes", "classical_starts"):
        out[key] = r.boolean(key)
    return {k: v for k, v in out.items() if v is not MISSING}


def tuning_settings(path: Any) -> dict[str, Any]:
    """The study settings of a project file's ``[nonlinear]`` table (empty for a model
    file or a file without one). Bad values raise ``ValueError`` as ``FILE: [TABLE.KEY] problem``."""
    import tomllib
    from pathlib import Path

    path = Path(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError):
        return {}
    nl = doc.get("nonlinear")
    if "model" in doc or not isinstance(nl, dict):
        return {}

    def err(key, problem):
        from ..errors import ConfigError

        return ConfigError(f"{path}: [{key}] {problem}")

    return settings_from_table({k: v for k, v in nl.items() if k != "model"}, err)


def _table(study, name, caption, export):
    cols, rows = getattr(study, name)()
    return Table(tuple(cols), tuple(tuple(r) for r in rows), caption=caption, export=export)


def project_section(table: Mapping[str, Any], ctx) -> list[Section]:
    """Run the ARSO study a ``[nonlinear]`` table describes; return its report sections."""
    from ._expr import ModelFileError
    from ._modelfile import load_model
    from ._study import arso_study

    if not isinstance(table, Mapping):
        raise ctx.error("nonlinear", "expected a table")
    if "model" not in table:
        raise ctx.error("nonlinear", "missing 'model' (the model file, relative to the project file)")
    settings = settings_from_table({k: v for k, v in table.items() if k != "model"}, ctx.error)
    if not isinstance(table["model"], str):
        raise ctx.error("nonlinear.model", f"expected the name of a model file, got {table['model']!r}")
    try:
        model = load_model(ctx.resolve(table["model"]))
    except ModelFileError as exc:
        raise ctx.error("nonlinear.model", str(exc)) from None

    if "T" not in settings:
        raise ctx.error("nonlinear.T", "missing: the frame time of the search in seconds (for example 0.5); "
                        "there is no default")
    want_cma = settings.pop("cmaes", True)
    if "seed" in settings:
        settings["rng"] = settings.pop("seed")
    study_kw = {k: settings[k] for k in ("maneuvers", "T", "T_compare", "terms", "restarts", "workers", "rng",
                                          "start", "jitter", "compare", "check", "classical_starts",
                                          "convention")
                if k in settings}
    arso_kw = {k: settings[k] for k in _ARSO_KEYS if k in settings}
    try:
        ex = getattr(ctx, "executor", None)
        study = arso_study(model, progress=ctx.progress, **study_kw, **arso_kw, **({"executor": ex} if ex else {}))
    except ValueError as exc:
        raise ctx.error("nonlinear", str(exc)) from None

    comparisons = []
    if want_cma:
        from ._cmaes import compare_with_arso
        from ._performance import OperatorObjective

        m1 = study.maneuvers[0]
        obj = OperatorObjective(model, m1, study.T, study.settings["start"], study.references[(m1, study.T)])
        for k in study.terms:
            run0 = study.level(k).search.runs[0]  # the run from the nested start (the search from forward difference)
            if k >= 2 and run0.successes > 0:
                comparisons.append(compare_with_arso(obj, run0, rng=int(study.settings["seed"])))

    return sections_from_study(study, model, comparisons)


def sections_from_study(study, model, comparisons=()) -> list[Section]:
    """Report sections (tables, figures, data) of a finished :class:`ARSOStudy`."""
    from ._plots import plot_study

    m1 = study.maneuvers[0]
    m2 = study.maneuvers[1] if len(study.maneuvers) > 1 else None
    T, Tc = study.T, study.T_compare
    tables = [
        _table(study, "table_1_1", f"Table 1.1: RMS error of each state, maneuver {m1!r}, T = {T:g} s "
               f"(comparison methods at T = {Tc:g} s; 'unstable' = the run was aborted)", "table_1_1"),
    ]
    if m2:
        tables += [
            _table(study, "table_1_2", f"Table 1.2: maneuver {m2!r} with the coefficients optimized on {m1!r}", "table_1_2"),
            _table(study, "table_1_3", f"Table 1.3: maneuver {m2!r} with coefficients re-optimized on it", "table_1_3"),
            _table(study, "table_1_4", f"Table 1.4: maneuver {m1!r} with the coefficients optimized on {m2!r}", "table_1_4"),
        ]
    if 2 in study.terms:
        tables.append(_table(study, "table_1_5", f"Table 1.5: ARSO-2's J on {m1!r} as a percentage of each state's "
                             "dynamic range (max - min of the reference)", "table_1_5"))
    tables.append(_table(study, "coefficient_table", "Every ARSO run: start and coefficients found (newest "
                         "derivative first: lambda_N .. lambda_0); 'kept' marks the run each level reports",
                         "arso_coefficients"))
    tables.append(_table(study, "report_comparison", "The report's value beside ours for every entry of its Tables "
                         "1.1 - 1.5 and its coefficients (the report's values as read from the scan; see "
                         "docs/nonlinear.md)", "report_vs_ours"))
    tables.append(_table(study, "conclusions", "The report's conclusions (§1.2.4) against this study",
                         "arso_conclusions"))
    tables.append(_table(study, "stability_table", "Stability: spectral radius at trim and the simulation of "
                         f"maneuver {m1!r}", "arso_stability"))
    if comparisons:
        rows = []
        for c in comparisons:
            rows.append((f"ARSO-{c.terms}", c.arso_evaluations, c.arso_seconds, c.cma_sum_evaluations,
                         c.cma_sum_seconds, c.ratio_sum, c.cma_dominate_evaluations, c.cma_dominate_seconds,
                         c.ratio_dominate))
        tables.append(Table(
            ("level", "ARSO evaluations", "ARSO s", "CMA-ES evals (same sum J/range)", "CMA-ES s (sum)",
             "ratio ARSO/CMA (sum)", "CMA-ES evals (dominating)", "CMA-ES s (dominating)", "ratio ARSO/CMA (dominating)"),
            tuple(rows),
            caption="ARSO (vector criterion, the run from the nested start) against CMA-ES from the same start on the "
                    "same objective: evaluations and seconds to reach that run's final J, as the scalarized sum "
                    "sum(J/range) and as a point at least as good in every element",
            export="arso_vs_cmaes",
        ))
    f1, f2, f3 = plot_study(study, m1)
    figs = (
        FigureItem(f"arso_trajectories_{m1}", f1, f"States against the reference, maneuver {m1!r}, T = {T:g} s"),
        FigureItem(f"arso_errors_{m1}", f2, f"Errors against the reference, maneuver {m1!r}, T = {T:g} s"),
        FigureItem("arso_history", f3, "ARSO: best J (relative to the start) against trials"),
    )
    lev_text = "; ".join(
        f"{lev.label} on {man!r}: " + ", ".join(f"{v:.6g}" for v in lev.lambdas) for (man, k), lev in study.levels.items()
    )
    conv = study.settings.get("convention", "held")
    ref_text = ("the same held input samples" if conv == "held" else
                "the continuous input schedule u(t) (the simulation still sees the held samples)")
    text = (
        f"Model: {study.model_name} (from {model.source}). Frame time T = {T:g} s; input sampled at the frame "
        f"rate and held; reference: adaptive DOP853 at rtol 1e-10 driven by {ref_text} (convention "
        f"{conv!r}). J_i is the RMS error "
        f"of state i at the frame instants. The operator is x(k+1) = x(k) + T sum_j lambda_j x'(k-j), "
        f"multistep start-up: {study.settings['start']}. ARSO with the report's vector criterion (a trial "
        f"succeeds only if every element of J improves), mean rule {study.settings.get('mean_rule', 'scan')!r}, "
        f"{study.settings['restarts']} runs per level, nested (each level starts from the one below padded "
        f"with a zero), seed {study.settings['seed']}.\n\nLevels: {lev_text}.\n\nStudy time: {study.elapsed_s:.1f} s."
    )
    data = {
        "T": T,
        "T_compare": Tc,
        "maneuvers": list(study.maneuvers),
        "states": list(study.states),
        "units": list(study.units),
        "levels": {
            f"ARSO-{k}@{man}": {"lambdas": lev.lambdas.tolist(), "J": lev.J.tolist(), "trials": lev.result.trials,
                                "successes": lev.result.successes, "stop_reason": lev.result.stop_reason,
                                "start": lev.start.tolist(), "label": lev.label, "arso_result": lev.is_arso_result,
                                "kept_start": lev.kept_start}
            for (man, k), lev in study.levels.items()
        },
        "J": {f"{lab}|{man}|T={TT:g}": p.J.tolist() for (lab, man, TT), p in study.perf.items()},
        "dynamic_range": {man: study.references[(man, T)].dynamic_range.tolist() for man in study.maneuvers},
        "stability": [vars(s) for s in study.stability],
        "settings": dict(study.settings),
        "cmaes": [dict(vars(c), ratio_sum=c.ratio_sum, ratio_dominate=c.ratio_dominate) for c in comparisons],
        "report_comparison": [dict(zip(study.report_comparison()[0], r)) for r in study.report_comparison()[1]],
    }
    records = []
    for (lab, man, TT), p in study.perf.items():
        for i, s in enumerate(study.states):
            records.append({"study": "arso", "method": lab, "maneuver": man, "T": TT, "state": s,
                            "J": float(p.J[i]), "percent_of_range": float(p.percent[i])})
    return [Section(title=f"ARSO: {study.model_name}", text=text, tables=tuple(tables), figures=figs, data=data,
                    records=tuple(records), key="nonlinear", answer=arso_answer(study))]


def arso_answer(study) -> Answer:
    """The ARSO study's Summary entry: which operator integrates the model best, state by state."""
    import math
    import re

    m1 = study.maneuvers[0]
    cols, rows = study.table_1_1()
    methods = list(cols[3:])

    def name(col: str) -> str:  # "ARSO-2 (34 successes / ...)" -> "ARSO-2"; keep a column's own frame time
        base = col.split(" (")[0]
        m = re.search(r"\(T = ([^)]+)\)", col)
        return f"{base} at T = {m.group(1)} s" if m else base

    def wins_of(keep) -> tuple[dict[str, int], list[str]]:
        wins: dict[str, int] = {}
        per = []
        for r in rows:
            vals = [(float(v), methods[k]) for k, v in enumerate(r[3:])
                    if keep(methods[k]) and isinstance(v, (int, float)) and math.isfinite(v)]
            if vals:
                b = min(vals)[1]
                wins[b] = wins.get(b, 0) + 1
                per.append(f"{r[1]}: {name(b).split(' at T')[0]}")
        return wins, per

    wins, per = wins_of(lambda c: True)
    order = sorted(wins, key=lambda m: -wins[m])
    head = (f"{name(order[0])} has the lowest RMS error on {wins[order[0]]} of {len(rows)} states"
            if order else "no method completed the maneuver")
    head += "." if not per else f" ({'; '.join(per)})."
    if order and "(T = " in order[0]:  # the winner ran at another frame time: also the answer at T itself
        same, _ = wins_of(lambda c: "(T = " not in c)
        best = sorted(same, key=lambda m: -same[m])
        if best:
            head += (f" At T = {study.T:g} s itself (the comparison methods run at a shorter frame time, with more "
                     f"derivative evaluations per second): {name(best[0])} on {same[best[0]]} of {len(rows)} states.")
    flagged = tuple(f"{s.method} at T = {s.T:g} s: " + ("linearly unstable at trim" if not s.linear_stable else "")
                    + ("; " if not s.linear_stable and not s.completed else "")
                    + ("" if s.completed else f"simulation aborted ({s.reason})")
                    for s in study.stability if not (s.linear_stable and s.completed))
    return Answer(
        question=(f"Which integration operator simulates {study.model_name} on maneuver {m1!r} at T = {study.T:g} s "
                  f"({1 / study.T:.4g} Hz) closest to the reference: the ARSO-optimized coefficients, the classical "
                  "multistep formulas, or the comparison methods?"),
        answer=head,
        table=Table(tuple(cols), tuple(tuple(r) for r in rows),
                    caption=f"RMS error J of each state, maneuver {m1!r} (Table 1.1)"),
        flagged=flagged, kind="ARSO (nonlinear simulation)")
