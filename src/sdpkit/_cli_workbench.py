"""Workbench commands of ``sdp``: ``methods``, ``discretize``, ``sweep``, ``run``.

Also the option helpers shared by every command that takes a system or an input
(``--num/--den/--ascending``, ``--input/--amplitude/--frequency/--phase``).
"""

from __future__ import annotations

import sys
from contextlib import contextmanager
from pathlib import Path
from typing import Optional

import typer

from .cli import emit_json, parse_floats, user_errors

NUM_HELP = "numerator coefficients, space- or comma-separated (descending powers of s unless --ascending)"
DEN_HELP = "denominator coefficients, space- or comma-separated"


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


@contextmanager
def rich_progress(enabled: bool = True):
    """A ``progress(description, total) -> advance`` factory drawing a rich bar on stderr."""
    if not enabled or not sys.stderr.isatty():
        yield None
        return
    from rich.console import Console
    from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=Console(stderr=True), transient=True) as prog:
        def factory(description: str, total: int):
            task = prog.add_task(description, total=total)
            return lambda: prog.advance(task)

        yield factory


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
        from rich.console import Console
        from rich.table import Table

        t = Table(title="sdpkit methods")
        for c in ("name", "family", "order", "options", "summary"):
            t.add_column(c)
        for m in ms:
            t.add_row(m.name, m.family, "" if m.order is None else str(m.order), ", ".join(o.name for o in m.options), m.summary)
        Console().print(t)

    @app.command("discretize")
    @user_errors
    def discretize_cmd(
        num: str = typer.Option(..., "--num", help=NUM_HELP),
        den: str = typer.Option(..., "--den", help=DEN_HELP),
        T: float = typer.Option(..., "--T", help="sampling period in seconds"),
        method: str = typer.Option("zoh", "--method", help="method name (see `sdp methods`)"),
        ascending: bool = typer.Option(False, "--ascending", help="coefficients in ascending powers of s (the report's order)"),
        prewarp: Optional[float] = typer.Option(None, "--prewarp", help="Tustin prewarp frequency (rad/s)"),
        coefficients: Optional[str] = typer.Option(None, "--coefficients", help="operator coefficients lambda_N..lambda_0"),
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
    ):
        """Discretize a transfer function; prints num/den in descending powers of z (den[0] = 1)."""
        from .methods import discretize

        s = system_from_cli(num, den, ascending)
        opts = {}
        if prewarp is not None:
            opts["prewarp"] = prewarp
        if coefficients is not None:
            opts["coefficients"] = parse_floats(coefficients, "--coefficients")
        m = discretize(s, T, method, **opts)
        out = {"method": m.method, "T": m.T, "num": m.num, "den": m.den, "stable": m.stable,
               "poles": m.poles, "zeros": m.zeros, "gain": m.gain, "listing": m.listing()}
        if json_out:
            emit_json({k: out[k] for k in ("method", "T", "num", "den", "stable", "listing")})
            return
        from rich.console import Console
        from rich.table import Table

        t = Table(title=f"{m.method} at T = {T:g} s  ({'stable' if m.stable else 'UNSTABLE'})")
        t.add_column("power of z")
        t.add_column("numerator")
        t.add_column("denominator")
        for i, (a, b) in enumerate(zip(m.num, m.den)):
            t.add_row(f"z^-{i}", f"{a:.10g}", f"{b:.10g}")
        Console().print(t)

    @app.command("sweep")
    @user_errors
    def sweep_cmd(
        num: str = typer.Option(..., "--num", help=NUM_HELP),
        den: str = typer.Option(..., "--den", help=DEN_HELP),
        methods_: str = typer.Option("zoh,tustin,matched", "--methods", help="comma-separated method names"),
        periods: str = typer.Option(..., "--periods", help="sampling periods in seconds, comma-separated"),
        ascending: bool = typer.Option(False, "--ascending", help="coefficients in ascending powers of s"),
        input_: str = typer.Option("step", "--input", help="step, ramp or sine"),
        amplitude: float = typer.Option(1.0, "--amplitude", help="amplitude (the slope for a ramp)"),
        frequency: float = typer.Option(1.0, "--frequency", help="sine frequency in rad/s"),
        phase: float = typer.Option(0.0, "--phase", help="sine phase in rad"),
        t_final: float = typer.Option(10.0, "--t-final", help="horizon in seconds"),
        index: str = typer.Option("mse", "--index", help="error index (comma-separated for several)"),
        reference_method: str = typer.Option("exact", "--reference", help="exact or rk4 (the report's ideal)"),
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
    ):
        """Error index of several methods across sampling periods against the exact reference."""
        from .study import sweep

        s = system_from_cli(num, den, ascending)
        inp = input_from_cli(input_, amplitude, frequency, phase)
        names = [m for m in methods_.replace(" ", ",").split(",") if m]
        Ts = parse_floats(periods, "--periods")
        idx = [i for i in index.replace(" ", ",").split(",") if i]
        with rich_progress(not json_out) as prog:
            res = sweep(s, names, Ts, [inp], indices=idx, t_final=t_final, reference_method=reference_method, progress=prog)
        if json_out:
            emit_json({"records": res.to_records(),
                       "orders": [{"method": o.method, "input": o.input, "index": o.index, "order": o.order} for o in res.orders]})
            return
        from rich.console import Console
        from rich.table import Table

        for i in res.indices:
            t = Table(title=f"{i.upper()}, input {inp.label}")
            t.add_column("method")
            for T in res.periods:
                t.add_column(f"T={T:.4g}", justify="right")
            t.add_column("order", justify="right")
            tab = res.table(inp.label, i)
            ok = res.stable_table(inp.label)
            for k, m in enumerate(res.methods):
                t.add_row(m.label, *[(f"{v:.4g}" if good else "[red]unstable[/red]") for v, good in zip(tab[k], ok[k])],
                          f"{res.order(m.label, inp.label, i):.2f}")
            Console().print(t)

    @app.command("run")
    @user_errors
    def run_cmd(
        project: Path = typer.Argument(..., help="a TOML project file"),
        out: Path = typer.Option(Path("report"), "--out", help="output folder for report.html, results.csv/json, PNGs"),
        json_out: bool = typer.Option(False, "--json", help="print the list of files written as JSON"),
    ):
        """Run a whole study from a TOML project file and write its report."""
        import matplotlib

        matplotlib.use("Agg")
        from .project import run_project

        with rich_progress(not json_out) as prog:
            files = run_project(project, out, progress=prog)
        if json_out:
            emit_json({"out": str(out), "files": sorted(files)})
        else:
            typer.echo(f"wrote {len(files)} files to {out}/ (open {out / 'report.html'})")
