"""``sdp export c`` and ``sdp export fmu``: parsing and printing only.

The model is given as for ``sdp discretize`` (``--num/--den/--ascending --T --method``
with ``--prewarp``/``--coefficients``), or as a file: a project file (its ``[system]``,
with ``--T`` and ``--method``) or a nonlinear model file (``--T``, ``--method`` an
operator name or ``--lambdas``, ``--startup``).
"""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import typer

from ..cli import emit_json, parse_floats, user_errors

export_app = typer.Typer(help="Export a discrete model: C99 source (c) or an FMI 2.0 FMU (fmu).", no_args_is_help=True)


def model_from_cli(file: Path | None, num: str | None, den: str | None, ascending: bool,
                   T: float | None, method: str | None, prewarp: float | None,
                   coefficients: str | None, lambdas: str | None, startup: str | None) -> tuple[Any, dict]:
    """(model, options for export_c) from the command line (see the module docstring)."""
    if file is not None:
        if num is not None or den is not None:
            raise ValueError("give either a file or --num/--den, not both")
        if not file.exists():
            raise FileNotFoundError(f"no such file: {file}")
        try:
            doc = tomllib.loads(file.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ValueError(f"{file}: not valid TOML ({exc})") from None
        if "model" in doc:
            from ..nonlinear import load_model

            nl = load_model(file)
            if T is None:
                raise ValueError("a nonlinear model needs --T (the frame time, s)")
            if lambdas is not None:
                meth: Any = parse_floats(lambdas, "--lambdas")
            else:
                meth = method or "ab2"
            opts = {"T": T, "method": meth}
            if startup is not None:
                opts["startup"] = startup
            return nl, opts
        if "system" not in doc:
            raise ValueError(f"{file}: neither a model file ([model]) nor a project file with a [system] table")
        from ..project import system_from_table

        system = system_from_table(doc["system"], where=f"{file}: [system]")
        if "export" in doc:  # the project's chosen method and frame time, unless given here
            from ._project import export_settings

            es = export_settings(doc["export"], where=f"{file}: [export]")
            T = es["T"] if T is None else T
            method = es["method"] if method is None else method
            if prewarp is None and coefficients is None and method == es["method"]:
                from ..methods import discretize

                return discretize(system, T, method, **es["options"]), {}
    else:
        if num is None or den is None:
            raise ValueError("give the system as --num and --den (or a model/project file)")
        from .._cli_workbench import system_from_cli

        system = system_from_cli(num, den, ascending)
    if T is None:
        raise ValueError("give the sampling period --T (seconds)")
    if lambdas is not None:
        raise ValueError("--lambdas is for nonlinear model files; for an LTI system use --method operator --coefficients")
    from ..methods import discretize

    opts: dict = {}
    if prewarp is not None:
        opts["prewarp"] = prewarp
    if coefficients is not None:
        opts["coefficients"] = parse_floats(coefficients, "--coefficients")
    return discretize(system, T, method or "zoh", **opts), {}


def _common():
    return {
        "file": typer.Argument(None, help="project file ([system]) or nonlinear model file (TOML)"),
        "num": typer.Option(None, "--num", help="numerator coefficients (descending powers of s unless --ascending)"),
        "den": typer.Option(None, "--den", help="denominator coefficients"),
        "ascending": typer.Option(False, "--ascending", help="coefficients in ascending powers of s"),
        "T": typer.Option(None, "--T", help="sampling period (frame time) in seconds"),
        "method": typer.Option(None, "--method", help="method (see `sdp methods`; default zoh, ab2 for model files)"),
        "prewarp": typer.Option(None, "--prewarp", help="Tustin prewarp frequency (rad/s)"),
        "coefficients": typer.Option(None, "--coefficients", help="operator coefficients (method operator)"),
        "lambdas": typer.Option(None, "--lambdas", help="nonlinear model files: integration operator lambdas, newest first"),
        "startup": typer.Option(None, "--startup", help="multistep start-up, as simulate's startup= (rk4 = default, repeat = steady, euler, zero)"),
        "arith": typer.Option("double", "--arith", help="double, float or a fixed-point word Qm.n (e.g. Q15.16)"),
        "name": typer.Option("model", "--name", help="C prefix of the generated names (a C identifier)"),
        "form": typer.Option("auto", "--form", help="linear models: sos, ss or auto"),
        "out": typer.Option(..., "--out", help="output folder (created)"),
        "json_out": typer.Option(False, "--json", help="print JSON"),
    }


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    app.add_typer(export_app, name="export")
    d = _common()

    @export_app.command("c")
    @user_errors
    def export_c_cmd(
        file: Path | None = d["file"], num: str | None = d["num"], den: str | None = d["den"],
        ascending: bool = d["ascending"], T: float | None = d["T"], method: str | None = d["method"],
        prewarp: float | None = d["prewarp"], coefficients: str | None = d["coefficients"],
        lambdas: str | None = d["lambdas"], startup: str | None = d["startup"],
        arith: str = d["arith"], name: str = d["name"], form: str = d["form"], out: Path = d["out"],
        json_out: bool = d["json_out"],
    ):
        """Write NAME.h and NAME.c (C99: NAME_init, NAME_reset, NAME_step) into --out."""
        from . import export_c

        model, opts = model_from_cli(file, num, den, ascending, T, method, prewarp, coefficients, lambdas, startup)
        if opts:
            code = export_c(model, arith, name=name, **opts)
        else:
            code = export_c(model, arith, name=name, form=form, startup=startup)
        paths = code.write(out)
        info = {"files": [str(p) for p in paths], **dict(code.info)}
        if json_out:
            emit_json(info)
            return
        for p in paths:
            typer.echo(str(p))

    @export_app.command("fmu")
    @user_errors
    def export_fmu_cmd(
        file: Path | None = d["file"], num: str | None = d["num"], den: str | None = d["den"],
        ascending: bool = d["ascending"], T: float | None = d["T"], method: str | None = d["method"],
        prewarp: float | None = d["prewarp"], coefficients: str | None = d["coefficients"],
        lambdas: str | None = d["lambdas"], startup: str | None = d["startup"],
        arith: str = d["arith"], name: str = d["name"], form: str = d["form"], out: Path = d["out"],
        json_out: bool = d["json_out"],
    ):
        """Write NAME.fmu (FMI 2.0 co-simulation, sources and a binary for this platform) into --out."""
        from . import export_c
        from ._fmu import build_fmu

        model, opts = model_from_cli(file, num, den, ascending, T, method, prewarp, coefficients, lambdas, startup)
        code = (export_c(model, arith, name=name, **opts) if opts else
                export_c(model, arith, name=name, form=form, startup=startup))
        path = build_fmu(code, Path(out) / f"{name}.fmu")
        if json_out:
            emit_json({"fmu": str(path), **dict(code.info)})
            return
        typer.echo(str(path))
