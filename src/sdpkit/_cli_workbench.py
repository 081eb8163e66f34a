"""Workbench commands of ``sdp``: ``methods``, ``discretize``, ``sweep``, ``recommend``, ``run``.

Also the option helpers shared by every command that takes a system or an input
(``--num/--den/--ascending``, ``--input/--amplitude/--frequency/--phase``).
"""

from __future__ import annotations

from contextlib import contextmanager
from pathlib import Path
from typing import Any

import typer

from ._cli_options import DEN_HELP, NUM_HELP, PERIOD_HELP, SIGNAL, SYSTEM, with_options  # noqa: F401 (re-exported)
from .cli import ASCENDING_Z, DESCENDING_Z, emit_json, parse_floats, user_errors


def system_from_cli(num: str, den: str, ascending: bool):
    """The continuous system given on the command line."""
    from .systems import tf

    return tf(parse_floats(num, "--num"), parse_floats(den, "--den"), ascending=ascending)


def input_from_cli(kind: str, amplitude: float, frequency: float, phase: float = 0.0):
    """``--input step|ramp|sine`` with its amplitude (slope for a ramp), frequency (rad/s), phase."""
    from .signals import signal_from_spec

    kind = kind.lower()
    if kind == "step":
        return signal_from_spec({"kind": "step", "amplitude": amplitude})
    if kind == "ramp":
        return signal_from_spec({"kind": "ramp", "slope": amplitude})
    if kind == "sine":
        return signal_from_spec({"kind": "sine", "amplitude": amplitude, "frequency": frequency, "phase": phase})
    raise ValueError(f"--input must be step, ramp or sine, got {kind!r}")


def coefficient_table(title: str, num: Any, den: Any):
    """A rich table of a discrete model's ``num``/``den`` by power of ``z^-1`` (10 digits)."""
    from rich.table import Table

    t = Table(title=title)
    for c in ("power of z", "numerator", "denominator"):
        t.add_column(c)
    for i, (a, b) in enumerate(zip(num, den)):
        t.add_row(f"z^-{i}", f"{a:.10g}", f"{b:.10g}")
    return t


@contextmanager
def sdpkit_notes():
    """Collect sdpkit's warnings (messages, in order, once each) instead of printing them raw."""
    import warnings

    from .diagnostics import SdpkitWarning

    notes: list[str] = []
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always", SdpkitWarning)
        yield notes
    for w in rec:
        if issubclass(w.category, SdpkitWarning):
            if str(w.message) not in notes:
                notes.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)


def quiet_option():
    """The ``--quiet/-q`` option of every command that shows progress."""
    return typer.Option(False, "--quiet", "-q", help="no progress display (also off with --json)")


def show_progress(json_out: bool, quiet: bool) -> bool:
    """``progress=`` for a command: shown (rich on a terminal, a line per stage when piped
    or in CI) unless ``--json`` or ``--quiet``."""
    return not (json_out or quiet)


SCHEDULER_HELP = ("run the grid on a Dask cluster: the scheduler's address (tcp://host:8786); "
                  "needs pip install 'sdpkit[dask]'")
SERIAL_HELP = "run every task one after the other in this process (no worker processes)"
WORKERS_HELP = "local worker processes (default: one per CPU core where the study runs a grid in processes)"
RESUME_HELP = ("take the tasks an interrupted run of the same project already finished from its journal "
               "(kept beside --out until the report is written)")


def executor_from_cli(scheduler: str | None, serial: bool, workers: int | None, default: Any = None) -> Any:
    """The executor the options ``--scheduler`` / ``--serial`` / ``--workers`` ask for
    (``default`` when none is given); conflicting options are refused."""
    from .executor import check_executor

    if sum(x is not None and x is not False for x in (scheduler, serial or None, workers)) > 1:
        raise ValueError("give at most one of --scheduler, --serial and --workers")
    if workers is not None and workers < 1:
        raise ValueError(f"--workers must be a positive integer, got {workers}")
    if scheduler is not None:
        if not scheduler.strip():
            raise ValueError("--scheduler needs the scheduler's address, e.g. tcp://127.0.0.1:8786")
        if scheduler.strip() in ("serial", "processes"):
            raise ValueError(f"--scheduler takes a Dask scheduler address, got {scheduler!r} (use --serial or --workers)")
        from .executor import _is_address

        if not _is_address(scheduler.strip()):
            raise ValueError(f"--scheduler {scheduler!r} is not a scheduler address such as tcp://127.0.0.1:8786")
        return check_executor(scheduler.strip())
    if serial:
        return "serial"
    if workers is not None:
        return "processes"
    return default


def run_table_command(project: Path, table: str, build, sections, *, json_out: bool, out: Path | None,
                      quiet: bool = False):
    """The body of a ``sdp CMD PROJECT.toml [--json] [--out DIR]`` command for one project table.

    Loads ``project``, refuses it without a ``[table]``, builds the study with
    ``build(doc[table], ctx)`` under the progress display (off with ``--json``/``quiet``), writes the
    report of ``sections(study)`` into ``out`` when given, and with ``json_out`` prints
    ``study.to_dict()`` (plus ``files``). Returns ``(study, files)``; ``study`` is None when
    the JSON was printed (the command has nothing left to do).
    """
    import os
    import sys

    if "matplotlib" in sys.modules:  # figures are written to files: no display backend
        sys.modules["matplotlib"].use("Agg")
    else:  # without importing matplotlib (0.2-0.3 s) for a command that draws nothing
        os.environ["MPLBACKEND"] = "Agg"
    from ._progress import progress_scope
    from .project import ProjectContext, ProjectError, load_project
    from .report import write_report

    doc = load_project(project)
    if table not in doc:
        raise ProjectError(f"{project}: no [{table}] table to run")
    files = None
    with progress_scope(show_progress(json_out, quiet)) as prog:
        study = build(doc[table], ProjectContext(path=Path(project), project=doc, progress=prog))
        if out is not None:
            with prog.stage("writing report"):
                files = write_report(out, str(doc.get("title", Path(project).stem)), sections(study),
                                     extra={"project": str(project)})
    if json_out:
        d = study.to_dict()
        if files is not None:
            d["files"] = sorted(files)
        emit_json(d)
        return None, files
    return study, files


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    @app.command("methods")
    @user_errors
    def methods_cmd(json_out: bool = typer.Option(False, "--json", help="print JSON")):
        """List the registered methods, their families, orders and options."""
        from .methods import methods

        ms = methods()
        if json_out:
            emit_json([{"name": m.name, "family": m.family, "summary": m.summary, "order": m.order,
                        "aliases": list(m.aliases), "options": {o.name: o.doc for o in m.options},
                        "z_form": m.z_form} for m in ms])
            return
        from rich.table import Table

        from .cli import console

        t = Table(title="sdpkit methods")
        for c in ("name", "family", "order", "options", "summary"):
            t.add_column(c)
        for m in ms:
            t.add_row(m.name, m.family, "" if m.order is None else str(m.order), ", ".join(o.name for o in m.options), m.summary)
        console().print(t)

    @app.command("discretize")
    @user_errors
    @with_options(system=SYSTEM)
    def discretize_cmd(
        system,
        T: float = typer.Option(..., "--T", help=PERIOD_HELP),
        method: str = typer.Option("zoh", "--method", help="method name (see `sdp methods`)"),
        prewarp: float | None = typer.Option(None, "--prewarp", help="Tustin prewarp frequency (rad/s)"),
        coefficients: str | None = typer.Option(None, "--coefficients", help="operator coefficients lambda_N..lambda_0"),
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
    ):
        """Discretize a transfer function; prints num/den in descending powers of z (den[0] = 1)."""
        from .methods import discretize

        with sdpkit_notes() as notes:
            s = system_from_cli(system.num, system.den, system.ascending)
            opts = {}
            if prewarp is not None:
                opts["prewarp"] = prewarp
            if coefficients is not None:
                opts["coefficients"] = parse_floats(coefficients, "--coefficients")
            m = discretize(s, T, method, **opts)
        out = {"method": m.method, "T": m.T, "num": m.num, "den": m.den, "stable": m.stable,
               "poles": m.poles, "zeros": m.zeros, "gain": m.gain, "listing": m.listing()}
        if json_out:
            emit_json({**{k: out[k] for k in ("method", "T", "num", "den", "stable", "listing")},
                       "coefficient_order": {"num": DESCENDING_Z, "den": DESCENDING_Z,
                                             "listing": ASCENDING_Z}, "notes": notes})
            return
        for w in notes:
            typer.echo(f"warning: {w}", err=True)
        from .cli import console

        console().print(coefficient_table(f"{m.method} at T = {T:g} s  ({'stable' if m.stable else 'UNSTABLE'})",
                                          m.num, m.den))

    def _sweep_args(system, methods_, periods, signal):
        s = system_from_cli(system.num, system.den, system.ascending)
        inp = input_from_cli(signal.input, signal.amplitude, signal.frequency, signal.phase)
        names = [m for m in methods_.replace(" ", ",").split(",") if m]
        return s, inp, names, parse_floats(periods, "--periods")

    def _print_recommendation(rec):
        from rich.table import Table

        from .cli import console

        t = Table(title="largest T meeting the budget (" + ", ".join(f"{k} <= {v:g}" for k, v in rec.budget.items()) + ")")
        for c in ("method", "input", "T (s)", "status", *[f"{k} at T" for k in rec.budget]):
            t.add_column(c)
        for e in rec.entries:
            inp = e.input + (f" [{e.channel}]" if e.channel else "")
            t.add_row(e.method, inp, "-" if e.T is None else f"{e.T:.6g}", e.status,
                      *[("-" if e.values.get(k) is None else f"{e.values[k]:.4g}") for k in rec.budget])
        console().print(t)
        typer.echo(rec.summary())

    @app.command("sweep")
    @user_errors
    @with_options(system=SYSTEM, signal=SIGNAL)
    def sweep_cmd(
        system,
        methods_: str = typer.Option("zoh,tustin,matched", "--methods", help="comma-separated method names"),
        periods: str = typer.Option(..., "--periods", help="sampling periods in seconds, comma-separated"),
        signal=None,
        t_final: float = typer.Option(10.0, "--t-final", help="horizon in seconds"),
        index: str = typer.Option("mse", "--index", help="error index (comma-separated for several)"),
        reference_method: str = typer.Option("exact", "--reference", help="exact or rk4 (the report's ideal)"),
        budget: str | None = typer.Option(None, "--budget", help="error budget, e.g. mse=1e-4 or max=1e-3,mse=1e-5: "
                                             "adds the largest T meeting it per method"),
        scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
        serial: bool = typer.Option(False, "--serial", help=SERIAL_HELP),
        workers: int | None = typer.Option(None, "--workers", help="local worker processes, one task per period "
                                           "(default: the periods run in this process)"),
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
        quiet: bool = quiet_option(),
    ):
        """Error index of several methods across sampling periods against the exact reference."""
        from .executor import executor_session
        from .study import sweep

        idx = [i for i in index.replace(" ", ",").split(",") if i]
        from ._forkmap import can_fork

        spec = executor_from_cli(scheduler, serial, workers, default="fork" if can_fork() else None)
        with sdpkit_notes() as notes, executor_session(spec, workers) as ex:
            s, inp, names, Ts = _sweep_args(system, methods_, periods, signal)
            res = sweep(s, names, Ts, [inp], indices=idx, t_final=t_final, reference_method=reference_method, progress=show_progress(json_out, quiet),
                        executor=ex)
            rec = res.recommend(budget) if budget is not None else None
        if json_out:
            out = {"records": res.to_records(),
                   "orders": [{"method": o.method, "input": o.input, "index": o.index, "order": o.order,
                               "label": o.label} for o in res.orders],
                   "relative": res.relative, "notes": notes}
            if rec is not None:
                out["recommendation"] = rec.as_dict()
            emit_json(out)
            return
        from rich.table import Table

        from .cli import console

        for w in notes:
            typer.echo(f"warning: {w}", err=True)
        rel = " (relative to the exact response's envelope)" if res.relative else ""
        for i in res.indices:
            t = Table(title=f"{i.upper()}{rel}, input {inp.label}")
            t.add_column("method")
            for T in res.periods:
                t.add_column(f"T={T:.4g}", justify="right")
            t.add_column("order", justify="right")
            tab = res.table(inp.label, i)
            fl = res.flag_table(inp.label)
            lv = res.level_table(inp.label, i)
            for k, m in enumerate(res.methods):
                cells = [(f"[red]{f}[/red]" if f else (lev if lev else f"{v:.4g}")) for v, f, lev in zip(tab[k], fl[k], lv[k])]
                t.add_row(m.label, *cells, res.order_fit(m.label, inp.label, i).describe())
            console().print(t)
        if rec is not None:
            _print_recommendation(rec)

    @app.command("recommend")
    @user_errors
    @with_options(system=SYSTEM, signal=SIGNAL)
    def recommend_cmd(
        system,
        budget: str = typer.Option(..., "--budget", help="error budget, e.g. mse=1e-4 or max=1e-3,mse=1e-5"),
        methods_: str = typer.Option("zoh,tustin,matched,rk4", "--methods", help="comma-separated method names"),
        periods: str = typer.Option(..., "--periods", help="starting grid of sampling periods (s), comma-separated"),
        signal=None,
        t_final: float = typer.Option(10.0, "--t-final", help="horizon in seconds"),
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
        quiet: bool = quiet_option(),
    ):
        """Which method, which frame time: the largest T meeting an error budget, per method."""
        from .budget import parse_budget
        from .study import sweep

        bud = parse_budget(budget)
        with sdpkit_notes() as notes:
            s, inp, names, Ts = _sweep_args(system, methods_, periods, signal)
            res = sweep(s, names, Ts, [inp], indices=list(bud), t_final=t_final, progress=show_progress(json_out, quiet))
            rec = res.recommend(bud)
        if json_out:
            emit_json({**rec.as_dict(), "notes": notes})
            return
        for w in notes:
            typer.echo(f"warning: {w}", err=True)
        _print_recommendation(rec)

    @app.command("run")
    @user_errors
    def run_cmd(
        project: Path = typer.Argument(..., help="a TOML project file"),
        out: Path = typer.Option(Path("report"), "--out", help="output folder for report.html, results.csv/json, PNGs"),
        budget: str | None = typer.Option(None, "--budget", help="error budget for the [study], e.g. mse=1e-4 "
                                             "(replaces the file's budget)"),
        scheduler: str | None = typer.Option(None, "--scheduler", help=SCHEDULER_HELP),
        serial: bool = typer.Option(False, "--serial", help=SERIAL_HELP),
        workers: int | None = typer.Option(None, "--workers", help=WORKERS_HELP),
        resume: bool = typer.Option(False, "--resume", help=RESUME_HELP),
        json_out: bool = typer.Option(False, "--json", help="print the list of files written (and the notes) as JSON"),
        quiet: bool = quiet_option(),
        pdf: bool = typer.Option(False, "--pdf", help="also write report.pdf (needs a headless Chromium or Chrome)"),
    ):
        """Run a whole study from a TOML project file and write its report.

        Grids (the [study] periods, [envelope] points, ARSO restarts) run by default on
        local processes forked from this one, one per CPU core (Linux; elsewhere the
        periods run here and the other grids on spawned processes), on a spawned pool
        with --workers, on a Dask cluster with --scheduler, here with --serial; finished
        tasks are journaled so --resume continues an interrupted run."""
        import json
        import os
        import sys

        if "matplotlib" in sys.modules:  # figures are written to files: no display backend
            sys.modules["matplotlib"].use("Agg")
        else:  # imported later, while the sweep's forked workers run (sweep's meanwhile)
            os.environ["MPLBACKEND"] = "Agg"
        from .project import run_project

        overrides = None
        if budget is not None:
            from .budget import parse_budget

            overrides = {"study": {"budget": parse_budget(budget)}}
        from ._forkmap import can_fork
        from .executor import executor_session

        spec = executor_from_cli(scheduler, serial, workers, default="fork" if can_fork() else None)
        with sdpkit_notes() as notes, executor_session(spec, workers) as ex:
            # the PNGs render over one process per CPU unless SDPKIT_RENDER_JOBS says otherwise
            jobs = None if os.environ.get("SDPKIT_RENDER_JOBS", "").strip() else 0
            files = run_project(project, out, progress=show_progress(json_out, quiet), overrides=overrides, pdf=pdf, jobs=jobs, executor=ex,
                                resume=resume, journal=True)
        try:
            secs = json.loads(Path(files["results.json"]).read_text())["sections"]
        except (KeyError, OSError, ValueError):
            secs = {}
        notes = list(dict.fromkeys(list((secs.get("notes") or {}).get("notes", [])) + notes))
        if json_out:
            out_json = {"out": str(out), "files": sorted(files), "notes": notes}
            if "recommendation" in secs:
                out_json["recommendation"] = secs["recommendation"]
            emit_json(out_json)
        else:
            for w in notes:
                typer.echo(f"warning: {w}", err=True)
            typer.echo(f"wrote {len(files)} files to {out}/ (open {out / 'report.html'})")
