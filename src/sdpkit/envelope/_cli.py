"""``sdp envelope PROJECT.toml``: the ``[envelope]`` study of a project file (parsing only)."""

from __future__ import annotations

from pathlib import Path

import typer

from .._cli_workbench import (
    RESUME_HELP,
    SCHEDULER_HELP,
    SERIAL_HELP,
    WORKERS_HELP,
    executor_from_cli,
    sdpkit_notes,
    show_progress,
)
from ..cli import emit_json, user_errors


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    @app.command("envelope")
    @user_errors
    def envelope_cmd(
        project: Path = typer.Argument(..., help="a TOML project file with an [envelope] table"),
        out: Path | None = typer.Option(None, "--out", help="write the report (report.html, CSV, JSON) into this folder"),
        scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
        serial: bool = typer.Option(False, "--serial", help=SERIAL_HELP),
        workers: int | None = typer.Option(None, "--workers", help=WORKERS_HELP),
        resume: bool = typer.Option(False, "--resume", help=RESUME_HELP + "; needs --out"),
        json_out: bool = typer.Option(False, "--json", help="print the study as JSON"),
    ):
        """Trim, linearize and sweep a model over an envelope of points ([envelope] table):
        the worst case per method and the largest T meeting the budget everywhere.

        Points run on local processes by default, on a Dask cluster with --scheduler,
        here with --serial."""
        import matplotlib

        matplotlib.use("Agg")
        from ..executor import Journal, executor_session
        from ..project import ProjectContext, ProjectError, journal_path, load_project, run_fingerprint
        from ..report import write_report
        from ._project import study_from_table, study_sections

        if resume and out is None:
            raise ValueError("--resume needs --out (the journal is kept beside the report folder)")
        spec = executor_from_cli(scheduler, serial, workers, default="processes")
        doc = load_project(project)
        if "envelope" not in doc:
            raise ProjectError(f"{project}: no [envelope] table to run")
        if out is not None:
            from .._io import check_out_path

            check_out_path(out, folder=True)
        jr = Journal(journal_path(out), run_fingerprint(project, {"command": "envelope"}), resume=resume) if out else None
        from .._progress import progress_scope

        with sdpkit_notes() as notes, progress_scope(show_progress(json_out, False)) as prog, \
                executor_session(spec, workers) as ex:
            ctx = ProjectContext(path=Path(project), project=doc, executor=ex, journal=jr, progress=prog)
            study = study_from_table(doc["envelope"], ctx)
        files = None
        if out is not None:
            files = write_report(out, str(doc.get("title", Path(project).stem)), study_sections(study),
                                 extra={"project": str(project)})
            if jr is not None:
                jr.remove()
        if json_out:
            d = study.to_dict()
            d["cli_notes"] = notes
            if files is not None:
                d["files"] = sorted(files)
            emit_json(d)
            return
        for w in notes:
            typer.echo(f"warning: {w}", err=True)
        from rich.table import Table

        from ..cli import console

        t = Table(title=f"worst case over {len(study.points)} points ({study.indices[0]})")
        t.add_column("method")
        for T in study.periods:
            t.add_column(f"T={T:.4g}", justify="right")
        for m in study.methods:
            cells = []
            for T in study.periods:
                w = study.worst_case(m, T)
                cells.append(w.flag if w.flag else f"{w.value:.3g} @{w.point}")
            t.add_row(m, *cells)
        console().print(t)
        for b in study.budgets:
            where = "" if b.limiting is None else f", limited by point {b.limiting} ({study.points[b.limiting].label()})"
            T_text = "-" if b.T is None else f"{b.T:.6g} s"
            typer.echo(f"{b.method}: largest T meeting the budget everywhere {T_text} ({b.status}{where})")
        if files is not None and out is not None:
            typer.echo(f"wrote {len(files)} files to {out}/ (open {out / 'report.html'})")
