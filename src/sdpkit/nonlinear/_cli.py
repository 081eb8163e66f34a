"""``sdp arso``: tune the operator's coefficients for a nonlinear model file (parsing and printing only)."""

from __future__ import annotations

from pathlib import Path
from typing import Optional

import typer


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    # imported here: sdpkit.cli imports this module while it registers its plugins
    from ..cli import emit_json, fail, parse_floats, user_errors

    @app.command("arso")
    @user_errors
    def arso_cmd(
        model_file: Path = typer.Argument(..., help="model file (TOML), or a project file whose nonlinear table names one"),
        terms: int = typer.Option(2, "--terms", help="number of coefficients lambda_N .. lambda_0 (1 to 10)"),
        T: Optional[float] = typer.Option(None, "--T", help="frame time in seconds (default: the project's T; required "
                                          "for a plain model file)"),
        seed: Optional[int] = typer.Option(None, "--seed", help="random seed (default: the project's, or 0)"),
        maneuver: Optional[str] = typer.Option(None, "--maneuver", help="maneuver name (default: the first)"),
        max_trials: Optional[int] = typer.Option(None, "--max-trials", help="trials per run (default 60000)"),
        restarts: int = typer.Option(1, "--restarts", help="independent runs (in parallel processes); the best is kept"),
        workers: Optional[int] = typer.Option(None, "--workers", help="worker processes (default: min(restarts, CPUs))"),
        criterion: Optional[str] = typer.Option(None, "--criterion", help="vector (the report's) or scalar"),
        start: Optional[str] = typer.Option(None, "--start", help="starting coefficients, e.g. '1 0' (default: nested "
                                            "from forward difference)"),
        flat: bool = typer.Option(False, "--flat", help="one search from forward difference padded with zeros "
                                  "instead of the nested ARSO-1 .. ARSO-k"),
        startup: Optional[str] = typer.Option(None, "--startup", help="multistep start-up: rk4, repeat (steady), euler or zero"),
        convention: Optional[str] = typer.Option(None, "--convention", help="reference input: held (as the "
                                                 "simulation sees it, default) or continuous"),
        mean_rule: Optional[str] = typer.Option(None, "--mean-rule", help="scan (mu = lambda* - m, default) or reversed"),
        scheduler: Optional[str] = typer.Option(None, "--scheduler", help="run the restarts on a Dask cluster: the "
                                                "scheduler's address (tcp://host:8786); needs pip install 'sdpkit[dask]'"),
        serial: bool = typer.Option(False, "--serial", help="run the restarts one after the other in this process"),
        json_out: bool = typer.Option(False, "--json", help="print JSON (no progress)"),
        quiet: bool = typer.Option(False, "--quiet", "-q", help="no progress display"),
    ):
        """Search the operator x(k+1) = x(k) + T sum lambda_j x'(k-j) with ARSO on a maneuver.

        Without --start the search is nested: ARSO-1 from forward difference, then each
        ARSO-(j+1) from the ARSO-j result padded with a zero, so the k-term result is never
        worse in every element than the (k-1)-term one.
        """
        import numpy as np

        from ._modelfile import load_model
        from ._project import tuning_settings
        from ._tune import tune_operator

        if not model_file.is_file():
            fail(f"model file {str(model_file)!r} does not exist")
        if not 1 <= terms <= 10:
            fail(f"--terms must be from 1 to 10, got {terms}")
        if restarts < 1:
            fail(f"--restarts must be >= 1, got {restarts}")
        if max_trials is not None and max_trials < 0:
            fail(f"--max-trials must be >= 0, got {max_trials}")
        from ._reference import CONVENTIONS

        if convention is not None and convention not in CONVENTIONS:
            fail(f"--convention must be one of {list(CONVENTIONS)}, got {convention!r}")
        proj = tuning_settings(model_file)
        model = load_model(model_file)
        if T is None and "T" not in proj:
            fail("give the frame time --T SECONDS (or T in the project's [nonlinear] table); there is no default")
        arso_kw = {k: proj[k] for k in ("sigma0", "n_reset", "n_stop", "max_trials", "bounds", "criterion",
                                        "mean_rule") if k in proj}
        for k, v in (("max_trials", max_trials), ("criterion", criterion), ("mean_rule", mean_rule)):
            if v is not None:
                arso_kw[k] = v
        x0 = None
        if start is not None:
            x0 = np.array(parse_floats(start, "--start"))
            if x0.size != terms:
                fail(f"--start has {x0.size} coefficients but --terms is {terms}")
        import contextlib

        from .._cli_workbench import executor_from_cli, show_progress
        from .._progress import progress_scope
        from ..executor import executor_session

        spec = executor_from_cli(scheduler, serial, None)
        if spec is not None and workers is not None:
            fail("give --workers or one of --scheduler and --serial, not both")
        with contextlib.ExitStack() as stack, progress_scope(show_progress(json_out, quiet)) as prog:
            ex = stack.enter_context(executor_session(spec)) if spec is not None else None
            tuning = tune_operator(
                model, T if T is not None else proj["T"], terms=terms,
                maneuver=maneuver if maneuver is not None else (proj.get("maneuvers") or (None,))[0],
                rng=seed if seed is not None else proj.get("seed", 0), restarts=restarts, workers=workers, x0=x0,
                nested=not flat, startup=startup or proj.get("start", "rk4"),
                convention=convention or proj.get("convention", "held"), progress=prog, executor=ex, **arso_kw)
        out = tuning.to_dict()
        res, model, pct = tuning.result, tuning.model, tuning.J_percent_of_range
        man_name = tuning.maneuver
        if json_out:
            emit_json(out)
            return
        from rich.table import Table

        from ..cli import console

        con = console()
        t = Table(title=f"ARSO-{terms} on {model.name}, maneuver {man_name!r}, T = {tuning.T:g} s")
        for c in ("J", "state", "unit", "RMS error", "% of range"):
            t.add_column(c, justify="right" if c in ("RMS error", "% of range") else "left")
        for i, s in enumerate(model.states):
            t.add_row(f"J{i + 1}", s, model.unit(s), f"{res.J[i]:.4g}", f"{pct[i]:.3g}")
        con.print(t)
        con.print("lambdas (newest derivative first): " + ", ".join(f"{v:.6g}" for v in res.x)
                  + f"   (sum {np.sum(res.x):.6g})")
        con.print(f"trials {out['trials']}, successes {out['successes']}, stop: {res.stop_reason}")
        con.print(out["label"])
        for lev in out["levels"][:-1]:
            con.print(f"  below: {lev['label']}: " + ", ".join(f"{v:.6g}" for v in lev["lambdas"]))

