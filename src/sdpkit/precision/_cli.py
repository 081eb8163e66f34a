"""``sdp wordlength PROJECT.toml [--json] [--out DIR]``: the word-length study of a project.

Runs the project's ``[wordlength]`` table (see :mod:`sdpkit.precision._project`) and
prints the optimal step of every configuration and the report's claim (a rich table, or
with ``--json`` ``{"optimum": [...], "curves": [...], "claim": {...}}``). ``--out DIR``
also writes the report of this study (HTML, PNG, CSV, JSON) into DIR.
"""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    from ..cli import user_errors

    @app.command("wordlength")
    @user_errors
    def wordlength_cmd(
        project: Path = typer.Argument(..., help="a TOML project file with a [system] and a [wordlength] table"),
        json_out: bool = typer.Option(False, "--json", help="print JSON: optimum, curves, claim"),
        out: Optional[Path] = typer.Option(None, "--out", help="also write the study's report into this folder"),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress display (also off with --json)"),
    ):
        """Round-off against truncation: total error against step for formats, roundings, methods."""
        from .._cli_workbench import run_table_command
        from ._project import study_from_table, study_sections

        study, files = run_table_command(project, "wordlength", study_from_table, study_sections,
                                         json_out=json_out, out=out, quiet=quiet)
        if study is None:
            return
        from rich.table import Table

        from ..cli import console

        t = Table(title="word length: least total error per configuration")
        for c in ("method", "format", "rounding", "T_opt (s)", "1/T_opt (Hz)", "error", "minimum in range",
                  "model crossing T (s)"):
            t.add_column(c, justify="left" if c in ("method", "format", "rounding") else "right")
        for o in study.optimum:
            t.add_row(o.method, o.format, o.rounding, f"{o.T_opt:.4g}", f"{1 / o.T_opt:.4g}", f"{o.error:.3e}",
                      "yes" if o.interior else "no", f"{o.T_cross:.3g}")
        con = console()
        con.print(t)
        if study.claim is not None:
            cl = study.claim
            con.print(
                f"claim: {cl.fast.method}/{cl.fast.format}/{cl.fast.rounding} at T = {cl.fast.T:g} s: "
                f"{cl.fast_error:.3e}; {cl.slow.method}/{cl.slow.format}/{cl.slow.rounding} at T = "
                f"{cl.slow.T:g} s: {cl.slow_error:.3e}; ratio {cl.ratio:.3g}"
            )
        if files is not None:
            con.print(f"wrote {len(files)} files to {out}/ (open {out / 'report.html'})")
