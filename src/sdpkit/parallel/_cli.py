"""``sdp parallel PROJECT.toml [--json] [--out DIR]``: the parallel-processing study.

Runs the project's ``[parallel]`` table (:mod:`sdpkit.parallel._project`) and prints the
answer table and the best configurations (rich tables), or with ``--json``
``{"configurations": [...], "answer": [...], "best": [...], ...}``; each configuration has
method, P, scheme, format, T, error, predicted_frame_s (per processor) and measured_frame_s.
``--out DIR`` also writes the report of this study into DIR.
"""

from __future__ import annotations

import typer


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    from .._cli_options import project_group, with_options
    from ..cli import user_errors

    @app.command("parallel")
    @user_errors
    @with_options(project=project_group("[parallel]", "print JSON: configurations, answer, best"))
    def parallel_cmd(project):
        """Partitioned simulation on P processors: error, predicted and measured frame time."""
        from .._cli_workbench import run_table_command
        from ._project import study_from_table, study_sections

        out = project.out
        study, files = run_table_command(project.path, "parallel", study_from_table, study_sections,
                                         json_out=project.json_out, out=out, quiet=project.quiet)
        if study is None:
            return
        from rich.table import Table

        from ..cli import console

        con = console()
        t = Table(title=f"the answer: P processors of {study.target} at the shortest frame they reach")
        for c in ("case", "method", "P", "T (s)", "rate (Hz)", "error sync", "error pipelined", "baseline", "gain"):
            t.add_column(c, justify="left" if c in ("case", "method") else "right")
        for a in study.answer:
            t.add_row(a.case, a.method, str(a.P), f"{a.T:.4g}", f"{a.rate_hz:.4g}", f"{a.error_synchronous:.3e}",
                      f"{a.error_pipelined:.3e}", f"{a.baseline_error:.3e}", f"{a.gain:.3g}")
        con.print(t)
        for b in study.best:
            con.print(f"best for {b.case}: {b.method}, P = {b.P}, {b.scheme}, {b.format}, T = {b.T:g} s, "
                      f"error {b.error:.3e}, predicted frame {b.predicted_s[study.target]:.3g} s")
        if not study.best:
            con.print("no configuration meets the frame and error budgets")
        if files is not None:
            con.print(f"wrote {len(files)} files to {out}/ (open {out / 'report.html'})")
