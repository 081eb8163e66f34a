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
            from .._schema import file_error
            from ._project import export_settings

            es = export_settings(doc["export"], file_error(file))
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


def exported_code(m: Any) -> tuple[Any, dict, Any]:
    """``(model, options, code)`` for the model options ``m`` of :data:`sdpkit._cli_options.MODEL`:
    the model (see :func:`model_from_cli`), the nonlinear export options and its C code."""
    from . import export_c

    model, opts = model_from_cli(m.file, m.num, m.den, m.ascending, m.T, m.method, m.prewarp, m.coefficients,
                                 m.lambdas, m.startup)
    code = (export_c(model, m.arith, name=m.name, **opts) if opts else
            export_c(model, m.arith, name=m.name, form=m.form, startup=m.startup))
    return model, opts, code


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    app.add_typer(export_app, name="export")
    from .._cli_options import MODEL, with_options

    out_option = typer.Option(..., "--out", help="output folder (created)")
    json_option = typer.Option(False, "--json", help="print JSON")

    @export_app.command("c")
    @user_errors
    @with_options(model=MODEL)
    def export_c_cmd(model, out: Path = out_option, json_out: bool = json_option):
        """Write NAME.h and NAME.c (C99: NAME_init, NAME_reset, NAME_step) into --out."""
        _, _, code = exported_code(model)
        paths = code.write(out)
        info = {"files": [str(p) for p in paths], **dict(code.info)}
        if json_out:
            emit_json(info)
            return
        for p in paths:
            typer.echo(str(p))

    @export_app.command("fmu")
    @user_errors
    @with_options(model=MODEL)
    def export_fmu_cmd(model, out: Path = out_option, json_out: bool = json_option):
        """Write NAME.fmu (FMI 2.0 co-simulation, sources and a binary for this platform) into --out."""
        from ._fmu import build_fmu

        _, _, code = exported_code(model)
        path = build_fmu(code, Path(out) / f"{model.name}.fmu")
        if json_out:
            emit_json({"fmu": str(path), **dict(code.info)})
            return
        typer.echo(str(path))
