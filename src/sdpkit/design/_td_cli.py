"""``sdp design td``: the time-domain optimal design on the command line (parsing and
printing only; the work is :func:`sdpkit.design.td.td`)."""

from __future__ import annotations

from typing import Optional

import typer

__all__ = ["register_td"]


def register_td(design_app: typer.Typer) -> None:
    """Add the ``td`` command to ``sdp design`` (imports the CLI helpers only when called,
    so importing this module never starts :mod:`sdpkit.cli`)."""
    from .._cli_workbench import DEN_HELP, NUM_HELP, input_from_cli, system_from_cli
    from ..cli import (  # first: sdpkit.cli registers the plugins on import
        emit_json,
        user_errors,
    )

    @design_app.command("td")
    @user_errors
    def td_cmd(
        num: str = typer.Option(..., "--num", help=NUM_HELP),
        den: str = typer.Option(..., "--den", help=DEN_HELP),
        T: float = typer.Option(..., "--T", help="sampling period in seconds"),
        ascending: bool = typer.Option(False, "--ascending", help="coefficients in ascending powers of s (the report's order)"),
        zeros: Optional[int] = typer.Option(None, "--zeros", help="NZ: zeros of the eq. 1-2 model (default NP)"),
        poles: Optional[int] = typer.Option(None, "--poles", help="NP: poles of the model (default the system's order)"),
        complex_poles: Optional[int] = typer.Option(None, "--complex-poles", help="NCP: complex poles among NP"),
        exact_poles: bool = typer.Option(False, "--exact-poles", help="map the poles exactly, z = exp(sT) (an exact LP)"),
        pole_radius: Optional[float] = typer.Option(None, "--pole-radius", help="free poles in |z| <= r (0 < r <= 1; default exp(T max Re s))"),
        input_: str = typer.Option("step", "--input", help="design input: step, ramp or sine (comma-separated for several classes)"),
        amplitude: float = typer.Option(1.0, "--amplitude", help="amplitude (the slope for a ramp)"),
        frequency: float = typer.Option(1.0, "--frequency", help="sine frequency in rad/s"),
        phase: float = typer.Option(0.0, "--phase", help="sine phase in rad"),
        criterion: str = typer.Option("minmax", "--criterion", help="minmax, l1 or l2"),
        t_final: float = typer.Option(10.0, "--t-final", help="design horizon in seconds"),
        combined: bool = typer.Option(False, "--combined", help="with several inputs, also one model for all of them"),
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
    ):
        """Time-domain optimal discrete model (report 1.1.2): min-max, L1 or L2 error at the samples."""
        from .td import td

        s = system_from_cli(num, den, ascending)
        kinds = [k for k in input_.replace(" ", ",").split(",") if k]
        if not kinds:
            raise ValueError("--input is empty; give step, ramp or sine")
        inputs = [input_from_cli(k, amplitude, frequency, phase) for k in kinds]
        res = td(s, T, zeros, poles, complex_poles, inputs=inputs, criterion=criterion, pole_radius=pole_radius,
                 exact_poles=exact_poles, t_final=t_final, combined=combined)
        if json_out:
            emit_json(res.summary())
            return
        from rich.console import Console
        from rich.table import Table

        con = Console()
        d = res.design
        t = Table(title=f"td {res.criterion} design for {d.label} at T = {T:g} s ({d.solver})")
        t.add_column("power of z")
        t.add_column("numerator")
        t.add_column("denominator")
        for i, (a, b) in enumerate(zip(d.num, d.den)):
            t.add_row(f"z^-{i}", f"{a:.10g}", f"{b:.10g}")
        con.print(t)
        con.print(f"gain A = {d.gain:.10g}; max error {d.max_error:.6g}, L1 {d.l1_error:.6g}, L2 {d.l2_error:.6g}")
        if len(res.designs) > 1:
            x = Table(title="max error of each design on each input class")
            x.add_column("design")
            for c in res.class_labels:
                x.add_column(c, justify="right")
            X = res.cross("max")
            for k, dd in enumerate(res.designs):
                x.add_row(dd.label, *[f"{v:.4g}" for v in X[k]])
            con.print(x)
