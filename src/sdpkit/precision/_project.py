"""The ``[wordlength]`` table of a project file -> the word-length study -> report sections.

Keys (all optional except the steps: ``T``, or ``T_min`` and ``T_max``)::

    [wordlength]
    formats   = ["binary32", "sdp47"]     # names (sdpkit.precision.formats()), "t<bits>", or tables
    roundings = ["nearest", "zero"]       # sdpkit.precision.roundings()
    methods   = ["euler", "ab2"]          # names, or lists of lambdas
    t_final   = 10.0                      # seconds
    T_min     = 1e-4                      # log-spaced steps T_min .. T_max (seconds, no default) ...
    T_max     = 0.1
    n_T       = 25
    # T       = [0.001, 0.002, ...]       # ... or the steps themselves
    amplitude = 1.0                       # the step input
    seed      = 0                         # stochastic rounding
    states    = ["alpha", "theta", "q"]   # state names
    startup   = "rk4"                     # how multistep methods start ("rk4" or "repeat")

    [wordlength.claim]                    # the report's comparison (false to skip)
    fast = { method = "ab2", format = "binary32", rounding = "nearest", T = 0.002 }
    slow = { method = "ab2", format = "sdp47",    rounding = "nearest", T = 0.03125 }

The system is the project's ``[system]`` (its state-space realization A, B).
"""

from __future__ import annotations

import warnings
from typing import Any, Mapping

import numpy as np

from ..report import Answer, FigureItem, Section, Table
from ._study import WordLengthStudy, wordlength_study

__all__ = ["project_section", "study_from_table", "study_sections"]

_KEYS = {
    "formats", "roundings", "methods", "t_final", "T", "T_min", "T_max", "n_T", "amplitude", "seed",
    "states", "startup", "claim",
}


#: the former names of the period keys (``h``): accepted with a DeprecationWarning
_RENAMED = {"h": "T", "h_min": "T_min", "h_max": "T_max", "n_h": "n_T"}


def _renamed(table: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(table)
    for old, new in _RENAMED.items():
        if old in out:
            if new in out:
                raise ValueError(f"wordlength: give {new} only ({old} is its former name)")
            warnings.warn(f"[wordlength] {old} is now {new} (the sampling period is T everywhere)",
                          DeprecationWarning, stacklevel=3)
            out[new] = out.pop(old)
    claim = out.get("claim")
    if isinstance(claim, Mapping):
        out["claim"] = {k: ({("T" if kk == "h" else kk): vv for kk, vv in v.items()} if isinstance(v, Mapping) else v)
                        for k, v in claim.items()}
    return out


def _system_matrices(ctx) -> tuple[np.ndarray, np.ndarray]:
    sys = ctx.system()
    return np.asarray(sys.A, dtype=float), np.asarray(sys.B, dtype=float)


def study_from_table(table: Mapping[str, Any], ctx) -> WordLengthStudy:
    """Run the study a ``[wordlength]`` table describes (errors name the table's key)."""
    if not isinstance(table, Mapping):
        raise ctx.error("wordlength", "must be a table")
    try:
        table = _renamed(table)
    except ValueError as exc:
        raise ctx.error("wordlength", str(exc)) from None
    bad = set(table) - _KEYS
    if bad:
        raise ctx.error("wordlength", f"unknown keys {sorted(bad)}; valid keys: {sorted(_KEYS)}")
    A, B = _system_matrices(ctx)
    kw: dict[str, Any] = {}
    for k in ("formats", "roundings", "methods"):
        if k in table:
            v = table[k]
            if not isinstance(v, list) or not v:
                raise ctx.error(f"wordlength.{k}", "must be a non-empty list")
            kw[k] = v
    for k in ("t_final", "T_min", "T_max", "amplitude"):
        if k in table:
            v = table[k]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise ctx.error(f"wordlength.{k}", f"must be a number, got {v!r}")
            kw[k] = float(v)
    for k in ("n_T", "seed"):
        if k in table:
            v = table[k]
            if isinstance(v, bool) or not isinstance(v, int):
                raise ctx.error(f"wordlength.{k}", f"must be an integer, got {v!r}")
            kw["rng" if k == "seed" else k] = v
    if "T" in table:
        if not isinstance(table["T"], list):
            raise ctx.error("wordlength.T", "must be a list of steps in seconds")
        kw["T"] = table["T"]
    elif "T_min" not in table or "T_max" not in table:
        raise ctx.error("wordlength.T", "missing: the steps T = [...] or T_min and T_max (seconds); there is no default")
    if "states" in table:
        kw["state_names"] = table["states"]
    if "startup" in table:
        kw["startup"] = table["startup"]
    if "claim" in table:
        kw["claim"] = table["claim"] if table["claim"] is not False else None
    try:
        return wordlength_study(A, B, progress=ctx.progress, **kw)
    except ValueError as exc:
        raise ctx.error("wordlength", str(exc)) from None


def _f(v: float) -> str:
    return f"{v:.4g}"


def study_sections(study: WordLengthStudy) -> list[Section]:
    """Report sections for a study: tables of optima and the claim, and the figures."""
    from ._errormodel import crossing
    from ._plots import plot_error_model, plot_model_vs_simulation, plot_state_errors, plot_total_errors

    w = study.w_c
    names = study.state_names
    opt_rows = []
    for o in study.optimum:
        opt_rows.append(
            (o.method, o.format, o.rounding, o.T_opt, 1.0 / o.T_opt, o.error,
             "yes" if o.interior else "no (at the range end)", o.T_cross, o.T_model,
             *[f"{_f(e)} at {_f(T)} s" for T, e in zip(o.state_T_opt, o.state_error)])
        )
    opt_table = Table(
        columns=("method", "format", "rounding", "T_opt (s)", "1/T_opt (Hz)", "total error", "minimum in range",
                 "T at model crossing (s)", "T model optimum (s)", *[f"{n}: least error" for n in names]),
        rows=tuple(opt_rows),
        caption="least total error per configuration over the step grid",
        export="wordlength_optimum",
    )
    text = [
        f"Step response of the {study.A.shape[0]}-state system simulated with every arithmetic operation "
        f"rounded to the format (state update, derivative evaluation, coefficient storage), "
        f"from T = {study.T.min():.3g} s to {study.T.max():.3g} s, over {study.t_final:g} s, against the exact "
        "response (augmented matrix exponential, float64).",
        "Error measure per state: the mean over the sampling instants of |x(k) - x(kT)| divided by the state's "
        "dynamic range (max - min of the exact response over the run); the total error is its mean over the states. "
        "It stays meaningful where a state passes through zero.",
        f"Characteristic frequency (eigenvalue of largest modulus): w_c = {w.real:.4f} {'+' if w.imag >= 0 else '-'} "
        f"j{abs(w.imag):.4f}, |w_c| = {abs(w):.4f} rad/s.",
        f"Analytic crossing of the AB-2 truncation line and the 23-bit round-off line: |T w_c| = "
        f"{crossing(2, nb=23):.4g} (T = {crossing(2, nb=23) / abs(w):.4g} s); with 47 bits: {crossing(2, nb=47):.3g}.",
    ]
    tables = [opt_table]
    data: dict[str, Any] = study.to_dict()
    if study.claim is not None:
        cl = study.claim
        tables.append(
            Table(
                columns=("case", "method", "format", "rounding", "T (s)", "total error", *[f"{n} error" for n in names]),
                rows=(
                    ("fast (short word)", cl.fast.method, cl.fast.format, cl.fast.rounding, cl.fast.T, cl.fast_error,
                     *cl.fast_state_error),
                    ("slow (long word)", cl.slow.method, cl.slow.format, cl.slow.rounding, cl.slow.T, cl.slow_error,
                     *cl.slow_state_error),
                ),
                caption=f"the report's claim: the error ratio slow / fast is {cl.ratio:.3g} (the report: almost 100)",
                export="wordlength_claim",
            )
        )
        text.append(
            f"The report's claim checked: {cl.fast.method} in {cl.fast.format} ({cl.fast.rounding}) at T = "
            f"{cl.fast.T:g} s against {cl.slow.method} in {cl.slow.format} ({cl.slow.rounding}) at T = "
            f"{cl.slow.T:g} s: error ratio {cl.ratio:.3g} (per state: "
            + ", ".join(f"{n} {r:.3g}" for n, r in zip(names, cl.state_ratio)) + ")."
        )
    figs = [FigureItem(f"wordlength_state_{i + 1}", plot_state_errors(study, i),
                       f"state {n}: error against sampling frequency (Figs. 2-2 .. 2-4)") for i, n in enumerate(names)]
    figs.append(FigureItem("wordlength_total", plot_total_errors(study), "total error against sampling frequency"))
    figs.append(FigureItem("wordlength_fig2_1", plot_error_model(np.logspace(-7, -0.5, 200)),
                           "Fig. 2-1: the analytic truncation and round-off lines"))
    for m in dict.fromkeys(c.method for c in study.curves):
        figs.append(FigureItem(f"wordlength_model_{m}", plot_model_vs_simulation(study, m),
                               f"{m}: analytic lines against the simulated total error"))
    records = tuple(
        {"study": "wordlength", "method": c.method, "format": c.format, "rounding": c.rounding, "T": float(T),
         "state": n, "error": float(c.state_error[j, i])}
        for c in study.curves for j, T in enumerate(c.T) for i, n in enumerate(names)
    )
    return [
        Section(
            title="Word length: round-off against truncation",
            text="\n\n".join(text),
            tables=tuple(tables),
            figures=tuple(figs),
            data=data,
            records=records,
            key="wordlength",
            answer=_answer(study),
        )
    ]


def _answer(study: WordLengthStudy) -> Answer:
    """The word-length study's Summary entry: the best sampling period per format, and the claim."""
    rows = tuple((o.method, o.format, o.rounding, o.T_opt, 1.0 / o.T_opt, o.error,
                  "yes" if o.interior else "no (at the range end)") for o in study.optimum)
    best = min(study.optimum, key=lambda o: o.error) if study.optimum else None
    text = ("No configuration was simulated." if best is None else
            f"Least total error: {best.method} in {best.format} ({best.rounding}) at T = {best.T_opt:.4g} s "
            f"({1.0 / best.T_opt:.4g} Hz), error {best.error:.3g}. Shorter periods add round-off, longer ones "
            "truncation: each format's optimum is in the table.")
    if study.claim is not None:
        cl = study.claim
        text += (f"\n\nThe report's claim: {cl.fast.method} in {cl.fast.format} at T = {cl.fast.T:g} s against "
                 f"{cl.slow.method} in {cl.slow.format} at T = {cl.slow.T:g} s gives an error ratio slow / fast of "
                 f"{cl.ratio:.3g} (the report: almost 100).")
    flagged = tuple(f"{o.method} in {o.format} ({o.rounding}): the least error is at the end of the T range "
                    f"(T = {o.T_opt:.4g} s), the optimum may lie outside it" for o in study.optimum if not o.interior)
    return Answer(question=("Which sampling period gives the least error for each arithmetic (word length and "
                            "rounding), where round-off and truncation balance?"),
                  answer=text,
                  table=Table(("method", "format", "rounding", "T_opt (s)", "1/T_opt (Hz)", "total error",
                               "minimum in range"), rows, caption="least total error per configuration"),
                  flagged=flagged, kind="Word length (finite precision)")


def project_section(table: Mapping[str, Any], ctx) -> list[Section]:
    """Handler of the ``[wordlength]`` table (see :mod:`sdpkit.project`)."""
    return study_sections(study_from_table(table, ctx))
