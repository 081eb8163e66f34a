"""``sdp arso``: tune the operator's coefficients for a nonlinear model file (parsing and printing only)."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Optional

import typer


def _project_defaults(path: Path) -> dict:
    """Study settings of a project file's [nonlinear] table (empty for a plain model file)."""
    import tomllib

    from ._project import settings_from_table

    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError):
        return {}
    nl = doc.get("nonlinear")
    if "model" in doc or not isinstance(nl, dict):
        return {}

    def err(key, problem):
        return ValueError(f"{path}: [{key}] {problem}")

    return settings_from_table({k: v for k, v in nl.items() if k != "model"}, err)


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    # imported here: sdpkit.cli imports this module while it registers its plugins
    from ..cli import emit_json, fail, parse_floats, user_errors

    @app.command("arso")
    @user_errors
    def arso_cmd(
        model_file: Path = typer.Argument(..., help="model file (TOML), or a project file whose nonlinear table names one"),
        terms: int = typer.Option(2, "--terms", help="number of coefficients lambda_N .. lambda_0 (1 to 10)"),
        T: Optional[float] = typer.Option(None, "--T", help="frame time in seconds (default: the project's, or 0.5)"),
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
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
    ):
        """Search the operator x(k+1) = x(k) + T sum lambda_j x'(k-j) with ARSO on a maneuver.

        Without --start the search is nested: ARSO-1 from forward difference, then each
        ARSO-(j+1) from the ARSO-j result padded with a zero, so the k-term result is never
        worse in every element than the (k-1)-term one.
        """
        import numpy as np

        from ._arso import ARSO, arso_multistart
        from ._modelfile import load_model
        from ._performance import OperatorObjective
        from ._reference import CONVENTIONS, reference_solution
        from ._study import DEFAULT_ARSO_OPTIONS, nested_levels

        if not model_file.is_file():
            fail(f"model file {str(model_file)!r} does not exist")
        if not 1 <= terms <= 10:
            fail(f"--terms must be from 1 to 10, got {terms}")
        if restarts < 1:
            fail(f"--restarts must be >= 1, got {restarts}")
        proj = _project_defaults(model_file)
        model = load_model(model_file)
        T = float(T if T is not None else proj.get("T", 0.5))
        if not T > 0:
            fail(f"--T must be > 0, got {T}")
        seed = int(seed if seed is not None else proj.get("seed", 0))
        man = maneuver if maneuver is not None else (proj.get("maneuvers") or (None,))[0]
        man_obj = model.maneuver(man)
        options = dict(DEFAULT_ARSO_OPTIONS)
        for k in ("sigma0", "n_reset", "n_stop", "max_trials", "bounds", "criterion", "mean_rule"):
            if k in proj:
                options[k] = proj[k]
        if max_trials is not None:
            if max_trials < 0:
                fail(f"--max-trials must be >= 0, got {max_trials}")
            options["max_trials"] = max_trials
        if criterion is not None:
            options["criterion"] = criterion
        if mean_rule is not None:
            options["mean_rule"] = mean_rule
        convention = convention or proj.get("convention", "held")
        if convention not in CONVENTIONS:
            fail(f"--convention must be one of {list(CONVENTIONS)}, got {convention!r}")
        startup = startup or proj.get("start", "rk4")
        if start is not None:
            x0 = np.array(parse_floats(start, "--start"))
            if x0.size != terms:
                fail(f"--start has {x0.size} coefficients but --terms is {terms}")
        else:
            x0 = np.zeros(terms)
            x0[0] = 1.0
        ARSO(x0, **options)  # validate the options before the (slower) reference
        import contextlib

        from .._cli_workbench import executor_from_cli
        from ..executor import executor_session

        spec = executor_from_cli(scheduler, serial, None)
        if spec is not None and workers is not None:
            fail("give --workers or one of --scheduler and --serial, not both")
        stack = contextlib.ExitStack()
        ex = stack.enter_context(executor_session(spec)) if spec is not None else None
        ref = reference_solution(model, man_obj, T, convention=convention)
        obj = OperatorObjective(model, man_obj, T, startup, ref)
        obj(x0)  # compile before the progress bar starts

        show = not json_out and sys.stderr.isatty()
        nested = start is None and not flat
        levels = []
        if nested:
            n_runs = terms * restarts
            if show:
                from rich.console import Console
                from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

                with Progress(TextColumn(f"ARSO-1 .. ARSO-{terms} runs"), BarColumn(), MofNCompleteColumn(),
                              TimeElapsedColumn(), console=Console(stderr=True), transient=True) as prog:
                    task = prog.add_task("runs", total=n_runs)
                    levels = nested_levels(obj, range(1, terms + 1), ss=np.random.SeedSequence(seed), restarts=restarts,
                                           workers=workers or 1, progress=lambda: prog.advance(task), options=options,
                                           classical=restarts > 1, executor=ex)
            else:
                levels = nested_levels(obj, range(1, terms + 1), ss=np.random.SeedSequence(seed), restarts=restarts,
                                       workers=workers or 1, options=options, classical=restarts > 1, executor=ex)
            res, runs = levels[-1].result, levels[-1].search.runs
        elif restarts == 1:
            res, runs = _single(obj, x0, seed, options, show)
        else:
            starts = [x0] * restarts
            if show:
                from rich.console import Console
                from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

                with Progress(TextColumn("ARSO runs"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                              console=Console(stderr=True), transient=True) as prog:
                    task = prog.add_task("runs", total=restarts)
                    ms = arso_multistart(obj, starts, seed=seed, workers=workers, progress=lambda: prog.advance(task),
                                         executor=ex, **options)
            else:
                ms = arso_multistart(obj, starts, seed=seed, workers=workers, executor=ex, **options)
            res, runs = ms.best, ms.runs
        stack.close()
        pct = 100.0 * res.J / np.where(obj.dynamic_range > 0, obj.dynamic_range, np.nan)
        out = {
            "lambdas": res.x.tolist(),
            "J": res.J.tolist(),
            "trials": int(sum(r.trials for r in runs)),
            "successes": int(sum(r.successes for r in runs)),
            "states": list(model.states),
            "units": [model.unit(s) for s in model.states],
            "J_percent_of_range": pct.tolist(),
            "sum": float(np.sum(res.x)),
            "maneuver": man_obj.name,
            "T": T,
            "seed": seed,
            "criterion": options["criterion"] if "criterion" in options else "vector",
            "stop_reason": res.stop_reason,
            "restarts": restarts,
            "convention": convention,
            "mean_rule": ARSO(x0, **options).mean_rule,
            "nested": nested,
            "start": res.x0.tolist(),
            "label": levels[-1].label if nested else
            (f"ARSO-{terms} (ARSO result: {res.successes} successes)" if res.successes
             else f"ARSO-{terms} = its start (0 successes)"),
            "levels": [
                {"terms": lev.terms, "label": lev.label, "lambdas": lev.lambdas.tolist(), "J": lev.J.tolist(),
                 "start": lev.kept_start, "trials": lev.search.trials, "successes": lev.search.successes,
                 "arso_result": lev.is_arso_result}
                for lev in levels
            ],
        }
        if json_out:
            emit_json(out)
            return
        from rich.console import Console
        from rich.table import Table

        con = Console()
        t = Table(title=f"ARSO-{terms} on {model.name}, maneuver {man_obj.name!r}, T = {T:g} s")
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


def _single(obj, x0, seed, options, show):
    from ._arso import arso

    if not show:
        r = arso(obj, x0, seed=seed, **options)
        return r, (r,)
    from rich.console import Console
    from rich.progress import (
        BarColumn,
        MofNCompleteColumn,
        Progress,
        TextColumn,
        TimeElapsedColumn,
    )

    total = int(options.get("max_trials", 0)) or 1
    with Progress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(), TimeElapsedColumn(),
                  console=Console(stderr=True), transient=True) as prog:
        task = prog.add_task("ARSO", total=total)

        def cb(opt):
            if opt.trials % 200 == 0 or opt.stop() is not None:
                J = opt.J_best
                prog.update(task, completed=opt.trials,
                            description=f"ARSO: {opt.successes} successes, best J " + " ".join(f"{v:.3g}" for v in J))

        r = arso(obj, x0, seed=seed, callback=cb, **options)
    return r, (r,)
