"""The ``[parallel]`` project table -> :func:`parallel_study` -> report sections.

::

    [parallel]
    methods = ["euler", "ab2", "ab3", "rk2", "rk4"]
    formats = ["binary32", "sdp47"]
    P = [1, 2, 3, 4]                 # per case, values above its state count are skipped
    schemes = ["synchronous", "pipelined", "multirate"]
    T = [0.03125, 0.01, 0.002]
    processors = ["am9511-1977", "modern-core"]   # predictions reported
    target = "am9511-1977"           # real-time test, the answer, the best configuration
    extrapolate = false              # pipelined: extrapolate stale values; multirate: interpolate
    slow_rate = 2                    # multirate: the slow blocks' step, in frames
    measure_threads = 2              # measure frame times on real threads for P up to this
    baseline_T = 0.03125             # the long-word single processor's frame time (required)
    frame_budget = 0.03125           # best configuration: T at most this ...
    error_budget = 1e-3              # ... and error at most this
    answer_P = [1, 2, 3]             # P values of the answer table (default: P)

    [[parallel.case]]                # a linear case: the project's [system] (or A and B here)
    name = "short-period"
    system = true
    t_final = 5.0
    u = 1.0

    [[parallel.case]]                # a model-file case
    name = "6-DOF"
    model = "aircraft6dof_model.toml"
    maneuver = "step"
    t_final = 5.0
    feedback = { input = "de", gains = { theta = 2.0, q = 0.5 }, command = { theta = 0.02 } }
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from .._schema import TableReader
from ..report import Answer, FigureItem, Section, Table
from ._study import ParallelStudy, StudyCase, parallel_study
from ._system import linear_system, model_system, with_feedback

__all__ = ["project_section", "study_from_table", "study_sections"]

_KEYS = {"methods", "formats", "P", "schemes", "T", "processors", "target", "extrapolate", "slow_rate",
         "measure_threads", "frame_budget", "error_budget", "answer_P", "case", "baseline_format", "baseline_T"}
_CASE_KEYS = {"name", "system", "A", "B", "u", "x0", "states", "model", "maneuver", "t_final", "feedback"}


def _case(spec: Mapping[str, Any], i: int, ctx) -> StudyCase:
    where = f"parallel.case[{i}]"
    if not isinstance(spec, Mapping):
        raise ctx.error(where, "each [[parallel.case]] must be a table")
    unknown = set(spec) - _CASE_KEYS
    if unknown:
        raise ctx.error(where, f"unknown keys {sorted(unknown)}; valid keys: {sorted(_CASE_KEYS)}")
    name = str(spec.get("name", f"case {i + 1}"))
    tf = spec.get("t_final")
    try:
        if "model" in spec:
            from ..nonlinear import load_model

            model = load_model(ctx.resolve(str(spec["model"])))
            sysm = model_system(model, spec.get("maneuver"), t_final=tf)
        elif spec.get("system") or "A" in spec:
            if "A" in spec:
                A, B = spec["A"], spec.get("B")
                if B is None:
                    raise ValueError("a case with A needs B")
            else:
                s = ctx.system()
                A, B = s.A, s.B
            sysm = linear_system(A, B, u=spec.get("u", 1.0), x0=spec.get("x0"), t_final=tf if tf is not None else 10.0,
                                 states=spec.get("states"), name=name)
        else:
            raise ValueError("a case needs model = \"FILE\", system = true (the project's [system]) or A and B")
        fb = spec.get("feedback")
        if fb is not None:
            if not isinstance(fb, Mapping) or "input" not in fb or "gains" not in fb:
                raise ValueError("feedback must be a table with input, gains and optionally command")
            extra = set(fb) - {"input", "gains", "command"}
            if extra:
                raise ValueError(f"unknown feedback keys {sorted(extra)}; valid: input, gains, command")
            sysm = with_feedback(sysm, str(fb["input"]), dict(fb["gains"]), dict(fb.get("command", {})))
    except ValueError as exc:
        raise ctx.error(where, str(exc)) from None
    return StudyCase(name, sysm)


def study_from_table(table: Mapping[str, Any], ctx) -> ParallelStudy:
    """Run the study a ``[parallel]`` table describes (errors name the table's key)."""
    r = TableReader(table, "parallel", ctx.error)
    r.only(_KEYS)
    cases_spec = table.get("case")
    if not isinstance(cases_spec, list) or not cases_spec:
        raise ctx.error("parallel.case", "add at least one [[parallel.case]] table")
    cases = [_case(c, i, ctx) for i, c in enumerate(cases_spec)]
    kw: dict[str, Any] = {
        "methods": r.strings("methods", default=["euler", "ab2", "ab3", "rk2", "rk4"], what="method names"),
        "formats": r.strings("formats", default=["binary32"], what="format names"),
        "P": r.numbers("P", integer=True, lo=1, hi=64, default=[1, 2], what="integers from 1 to 64"),
        "schemes": r.strings("schemes", default=["synchronous", "pipelined", "multirate"], what="schemes"),
        "T": r.numbers("T", positive=True, required="the frame times in seconds, e.g. [0.03125, 0.01]; there is no "
                       "default", what="frame times in seconds"),
        "processors": r.strings("processors", default=["am9511-1977", "modern-core"], what="processors"),
    }
    for key in ("target", "baseline_format"):
        if key in r:
            kw[key] = r.string(key)
    kw["baseline_T"] = r.number("baseline_T", positive=True, required="the long-word single processor's frame "
                                "time in seconds (for example 0.03125); there is no default")
    for key in ("frame_budget", "error_budget"):
        if key in r:
            kw[key] = r.number(key, positive=True)
    for key in ("slow_rate", "measure_threads"):
        if key in r:
            kw[key] = r.integer(key, lo=0, hi=64)
    if "extrapolate" in r:
        kw["extrapolate"] = r.boolean("extrapolate")
    if "answer_P" in r:
        kw["answer_P"] = r.numbers("answer_P", integer=True, lo=1, hi=64, what="integers from 1 to 64")
    for s in kw["schemes"]:
        if s not in ("synchronous", "pipelined", "multirate"):
            raise ctx.error("parallel.schemes", f"unknown scheme {s!r}; valid: synchronous, pipelined, multirate")
    try:
        return parallel_study(cases, progress=ctx.progress, **kw)
    except ValueError as exc:
        raise ctx.error("parallel", str(exc)) from None


def _g(v) -> str:
    return "-" if v is None else (f"{v:.3g}" if isinstance(v, float) else str(v))


def study_sections(study: ParallelStudy) -> list[Section]:
    from ._plots import plot_answer, plot_error_vs_rate

    procs = list(study.processors)
    cfg_rows = tuple(
        (c.case, c.method, c.P, c.scheme, c.format, c.T, c.error, *[c.predicted_s[p] for p in procs],
         _g(c.measured_s), "yes" if c.real_time else "no", " | ".join(",".join(b) for b in c.blocks),
         ",".join(map(str, c.rates)))
        for c in study.configs
    )
    cfg = Table(("case", "method", "P", "scheme", "format", "T (s)", "error", *[f"predicted {p} (s)" for p in procs],
                 "measured, this machine (s)", f"real time on {study.target}", "blocks", "rates"),
                cfg_rows, "every configuration: error and frame times", export="parallel_configurations")
    ans = Table(("case", "method", "P", "T (s)", "rate (Hz)", "error synchronous", "error pipelined",
                 "baseline error (1 processor, long word, T = baseline_T)", "gain"),
                tuple((a.case, a.method, a.P, a.T, a.rate_hz, a.error_synchronous, a.error_pipelined, a.baseline_error,
                       a.gain) for a in study.answer),
                f"the answer: P processors of {study.target} at the shortest frame they reach", export="parallel_answer")
    best = Table(("case", "method", "P", "scheme", "format", "T (s)", "error", f"predicted {study.target} (s)"),
                 tuple((c.case, c.method, c.P, c.scheme, c.format, c.T, c.error, c.predicted_s[study.target])
                       for c in study.best),
                 f"best configuration per case: real time on {study.target}, T <= {study.frame_budget:g} s, "
                 f"error <= {study.error_budget:g}; fewest processors, then least error", export="parallel_best")
    text = [
        ("The 1977 report's Part II asks whether several microprocessors in parallel can run a flight simulation "
        "faster and more accurately than one mainframe, and whether AB-2 suits parallel processing. The report "
        "gives no partitioning scheme: the automatic partition (Jacobian coupling, balanced operation counts) and "
        "the synchronous, pipelined and multirate couplings used here are ours (docs/parallel.md)."),
        ("Synchronous coupling exchanges the states at every stage and reproduces the serial simulation bit for "
        "bit. Pipelined coupling lets each processor use the other blocks' states of the previous frame: the "
        "exchange overlaps the computation, but every block boundary adds one frame of delay to the coupling, "
        "an error of first order in T whatever the method's order (second order with extrapolation). Multirate "
        "coupling steps slow blocks at a multiple of the frame."),
        ("Measured frame times are from real worker threads of this machine (native float64, a barrier per "
        "exchange); the machine is shared with other jobs, so they include waiting for a core."),
    ]
    figs = [FigureItem(f"parallel_answer_{i}", plot_answer(study, c), f"{c}: the answer")
            for i, c in enumerate(dict.fromkeys(a.case for a in study.answer))]
    fmts = list(dict.fromkeys(c.format for c in study.configs))
    for i, c in enumerate(dict.fromkeys(c.case for c in study.configs)):
        figs.append(FigureItem(f"parallel_error_{i}", plot_error_vs_rate(study, c, fmts[0]),
                               f"{c}: error against T, {fmts[0]}"))
    records = tuple({"study": "parallel", **{k: v for k, v in c.to_dict().items()
                                             if k not in ("state_error", "blocks", "predicted_frame_s", "rates")},
                     **{f"predicted_{p}": c.predicted_s[p] for p in procs}} for c in study.configs)
    rt_none = [c for c in dict.fromkeys(x.case for x in study.configs) if c not in {b.case for b in study.best}]
    answer = Answer(
        question=(f"How many {study.target} processors in parallel run each case in real time (T <= "
                  f"{study.frame_budget:g} s) within the error budget {study.error_budget:g}, and with which method "
                  "and coupling?"),
        answer=(f"{len(study.best)} of {len(study.best) + len(rt_none)} cases meet both budgets, on "
                + (f"{min(b.P for b in study.best)}" if len({b.P for b in study.best}) == 1 else
                   f"{min(b.P for b in study.best)} to {max(b.P for b in study.best)}")
                + " processors; the table gives each case's method, coupling, word and frame time."
                if study.best else "No configuration meets both budgets."),
        table=best, flagged=tuple(f"{c}: no configuration meets both budgets" for c in rt_none),
        kind="Parallel processors")
    return [Section(title="Parallel processors: partitioned simulation", text="\n\n".join(text),
                    tables=(ans, best, cfg), figures=tuple(figs), data=study.to_dict(), records=records,
                    key="parallel", answer=answer)]


def project_section(table: Mapping[str, Any], ctx) -> list[Section]:
    """Handler of the ``[parallel]`` table (see :mod:`sdpkit.project`)."""
    return study_sections(study_from_table(table, ctx))
