"""``sdp design td``: the time-domain optimal design on the command line (parsing and
printing only; the work is :func:`sdpkit.design.td.td`)."""

from __future__ import annotations

import typer

__all__ = ["register_td"]


def register_td(design_app: typer.Typer) -> None:
    """Add the ``td`` command to ``sdp design`` (imports the CLI helpers only when called,
    so importing this module never starts :mod:`sdpkit.cli`)."""
    from .._cli_options import PERIOD_HELP, STRUCTURE, SYSTEM, signal_group, with_options
    from .._cli_workbench import coefficient_table, input_from_cli, system_from_cli
    from ..cli import (  # first: sdpkit.cli registers the plugins on import
        DESCENDING_Z,
        emit_json,
        user_errors,
    )

    @design_app.command("td")
    @user_errors
    @with_options(system=SYSTEM, structure=STRUCTURE,
                  signal=signal_group("design input: step, ramp or sine (comma-separated for several classes)"))
    def td_cmd(
        system,
        T: float = typer.Option(..., "--T", help=PERIOD_HELP),
        structure=None,
        signal=None,
        criterion: str = typer.Option("minmax", "--criterion", help="minmax, l1 or l2"),
        t_final: float = typer.Option(10.0, "--t-final", help="design horizon in seconds"),
        combined: bool = typer.Option(False, "--combined", help="with several inputs, also one model for all of them"),
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress display (also off with --json)"),
    ):
        """Time-domain optimal discrete model (report 1.1.2): min-max, L1 or L2 error at the samples."""
        from .td import td

        s = system_from_cli(system.num, system.den, system.ascending)
        st, sg = structure, signal
        kinds = [k for k in sg.input.replace(" ", ",").split(",") if k]
        if not kinds:
            raise ValueError("--input is empty; give step, ramp or sine")
        inputs = [input_from_cli(k, sg.amplitude, sg.frequency, sg.phase) for k in kinds]
        res = td(s, T, st.zeros, st.poles, st.complex_poles, inputs=inputs, criterion=criterion,
                 pole_radius=st.pole_radius, exact_poles=st.exact_poles, t_final=t_final, combined=combined,
                 progress=not (json_out or quiet))
        if json_out:
            emit_json({**res.summary(), "coefficient_order": {"num": DESCENDING_Z, "den": DESCENDING_Z}})
            return
        from rich.table import Table

        from ..cli import console

        con = console()
        d = res.design
        con.print(coefficient_table(f"td {res.criterion} design for {d.label} at T = {T:g} s ({d.solver})",
                                    d.num, d.den))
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
