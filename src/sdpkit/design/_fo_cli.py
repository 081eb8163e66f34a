"""``sdp design fo``: the FO design on the command line (parsing and printing only; the
work is :func:`sdpkit.design.fo.fo`)."""

from __future__ import annotations

from typing import Optional

import typer

from ..cli import DESCENDING_Z, emit_json, user_errors

__all__ = ["register_fo"]


def register_fo(design_app: typer.Typer) -> None:
    """Add the ``fo`` command to ``sdp design``."""
    from .._cli_options import PERIOD_HELP, STRUCTURE, SYSTEM, with_options
    from .._cli_workbench import system_from_cli

    @design_app.command("fo")
    @user_errors
    @with_options(system=SYSTEM, structure=STRUCTURE)
    def fo_cmd(
        system,
        T: float = typer.Option(..., "--T", help=PERIOD_HELP),
        structure=None,
        min_phase: bool = typer.Option(False, "--min-phase", help="keep the zeros inside the unit circle"),
        grid: Optional[str] = typer.Option(None, "--grid", help="rad/s: start:stop:count, log:start:stop:count or a list (default 20 points, 0.035..0.7 pi/T)"),
        weights: Optional[str] = typer.Option(None, "--weights", help="'relative' (1/|H|^2) or one weight per frequency"),
        optimizer: str = typer.Option("lbfgsbjit", "--optimizer", help="lbfgsbjit (default; compiled projected L-BFGS), lbfgsb (scipy), dfp (the report's Fletcher-Powell), bfgs, slsqp or trf"),
        starts: int = typer.Option(8, "--starts", help="starts of the multi-start search"),
        seed: int = typer.Option(0, "--seed", help="seed of the random starts"),
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress display (also off with --json)"),
    ):
        """Frequency-domain optimal discrete model (report 1.1.1): least-squares fit of H(jw) by the cascade of eq. 1-2."""
        from ..cli import parse_floats
        from .fo import fo

        st = structure
        if st.pole_radius is not None and st.exact_poles:
            raise ValueError("give either --pole-radius or --exact-poles, not both")
        s = system_from_cli(system.num, system.den, system.ascending)
        w = None
        if weights is not None:
            w = weights.strip() if weights.strip().lower() == "relative" else parse_floats(weights, "--weights")
        res = fo(s, T, st.zeros, st.poles, st.complex_poles, grid=grid, weights=w, pole_radius=st.pole_radius,
                 exact_poles=st.exact_poles, min_phase=min_phase, optimizer=optimizer, starts=starts, seed=seed,
                 progress=not (json_out or quiet))
        if json_out:
            d = res.as_dict()
            emit_json({**{k: d[k] for k in ("num", "den", "gain", "cost", "poles", "zeros", "a", "b", "T", "radius",
                                            "steady_state", "optimizer", "iterations", "converged")},
                       "coefficient_order": {"num": DESCENDING_Z, "den": DESCENDING_Z,
                                         "a": "the report's eq. 1-2 numerator coefficients a_1..a_NZ'",
                                         "b": "the report's eq. 1-2 denominator parameters b_1..b_NP' (per complex "
                                              "pair pi - angle then radius, then -p per real pole)"}})
            return
        from rich.table import Table

        from ..cli import console

        con = console()
        c = res.cascade
        con.print(f"FO design at T = {T:g} s: NZ = {c.n_zeros}, NP = {c.n_poles}, NCP = {c.n_complex_poles}, "
                  f"r = {res.radius:.6g}{' (poles mapped exactly)' if st.exact_poles else ''}")
        con.print(f"E = {res.cost:.6g} on {res.grid.size} frequencies {res.grid.min():g}..{res.grid.max():g} rad/s; "
                  f"{res.optimizer}, {res.iterations} iterations, converged: {res.converged}")
        con.print(f"steady state: {res.steady_state}")

        def fmt(f):
            return " ".join(f"{x:+.6g}" for x in f)

        t = Table(title="Hd(z) = K * prod(numerator factors) / prod(denominator factors), ascending powers of z^-1")
        t.add_column("factor")
        t.add_column("coefficients")
        t.add_row("K", f"{res.gain:.6g}")
        for f in res.numerator_factors:
            t.add_row("numerator", fmt(f))
        for f in res.denominator_factors:
            t.add_row("denominator", fmt(f))
        con.print(t)
        t2 = Table(title="transfer function, descending powers of z")
        t2.add_column("")
        for i in range(len(res.den)):
            t2.add_column(f"z^{len(res.den) - 1 - i}")
        t2.add_row("num", *[f"{x:.6g}" for x in res.num])
        t2.add_row("den", *[f"{x:.6g}" for x in res.den])
        con.print(t2)
