"""One home for the command-line options that several ``sdp`` commands share.

A command names a group in its signature (a parameter with no annotation, e.g.
``system``); :func:`with_options` replaces it by the group's typer options and calls the
command with one :class:`types.SimpleNamespace` holding their values::

    @app.command("discretize")
    @user_errors
    @with_options(system=SYSTEM)
    def discretize_cmd(system, T: float = typer.Option(..., "--T", help=PERIOD_HELP)):
        sys = system_from_cli(system.num, system.den, system.ascending)

So ``--num/--den/--ascending``, ``--input/--amplitude/--frequency/--phase``, the export
commands' model options and a project command's ``PROJECT --json --out --quiet`` are
defined once, with one help text each.
"""

from __future__ import annotations

import functools
import inspect
import typing
from pathlib import Path
from types import SimpleNamespace
from typing import Any, Callable, Optional

import typer

__all__ = ["with_options", "SYSTEM", "SIGNAL", "STRUCTURE", "MODEL", "signal_group", "project_group", "NUM_HELP", "DEN_HELP", "PERIOD_HELP"]

NUM_HELP = "numerator coefficients, space- or comma-separated (descending powers of s unless --ascending)"
DEN_HELP = "denominator coefficients, space- or comma-separated"
PERIOD_HELP = "sampling period in seconds"

#: a group: parameter name -> (annotation, a function making a fresh typer option)
Group = dict[str, tuple[Any, Callable[[], Any]]]

SYSTEM: Group = {
    "num": (str, lambda: typer.Option(..., "--num", help=NUM_HELP)),
    "den": (str, lambda: typer.Option(..., "--den", help=DEN_HELP)),
    "ascending": (bool, lambda: typer.Option(False, "--ascending",
                                             help="coefficients in ascending powers of s (the report's order)")),
}



def signal_group(input_help: str = "step, ramp or sine") -> Group:
    """``--input --amplitude --frequency --phase`` (see ``input_from_cli``)."""
    return {
        "input": (str, lambda: typer.Option("step", "--input", help=input_help)),
        "amplitude": (float, lambda: typer.Option(1.0, "--amplitude", help="amplitude (the slope for a ramp)")),
        "frequency": (float, lambda: typer.Option(1.0, "--frequency", help="sine frequency in rad/s")),
        "phase": (float, lambda: typer.Option(0.0, "--phase", help="sine phase in rad")),
    }


SIGNAL: Group = signal_group()

#: the eq. 1-2 structure of ``sdp design fo`` and ``sdp design td`` (NZ, NP, NCP, r, exact poles)
STRUCTURE: Group = {
    "zeros": (Optional[int], lambda: typer.Option(None, "--zeros", help="NZ: zeros of the eq. 1-2 model, z^-1 "
                                                                        "factors of the numerator (default NP)")),
    "poles": (Optional[int], lambda: typer.Option(None, "--poles", help="NP: poles of the model (default the "
                                                                        "system's order)")),
    "complex_poles": (Optional[int], lambda: typer.Option(None, "--complex-poles", help="NCP: complex poles among NP "
                                                                                        "(even)")),
    "pole_radius": (Optional[float], lambda: typer.Option(None, "--pole-radius", help="free poles in |z| <= r "
                                                          "(0 < r <= 1; default exp(T max Re s))")),
    "exact_poles": (bool, lambda: typer.Option(False, "--exact-poles", help="map the system's poles exactly, "
                                                                            "z = exp(sT)")),
}

#: the model of ``sdp export c|fmu`` and ``sdp realtime`` (see sdpkit.codegen._cli.model_from_cli)
MODEL: Group = {
    "file": (Optional[Path], lambda: typer.Argument(None, help="project file ([system]) or nonlinear model file (TOML)")),
    "num": (Optional[str], lambda: typer.Option(None, "--num", help=NUM_HELP)),
    "den": (Optional[str], lambda: typer.Option(None, "--den", help=DEN_HELP)),
    "ascending": (bool, lambda: typer.Option(False, "--ascending", help="coefficients in ascending powers of s")),
    "T": (Optional[float], lambda: typer.Option(None, "--T", help="sampling period (frame time) in seconds")),
    "method": (Optional[str], lambda: typer.Option(None, "--method", help="method (see `sdp methods`; default zoh, "
                                                                           "ab2 for model files)")),
    "prewarp": (Optional[float], lambda: typer.Option(None, "--prewarp", help="Tustin prewarp frequency (rad/s)")),
    "coefficients": (Optional[str], lambda: typer.Option(None, "--coefficients",
                                                         help="operator coefficients (method operator)")),
    "lambdas": (Optional[str], lambda: typer.Option(None, "--lambdas", help="nonlinear model files: integration "
                                                                            "operator lambdas, newest first")),
    "startup": (Optional[str], lambda: typer.Option(None, "--startup", help="multistep start-up, as simulate's "
                                                    "startup= (rk4 = default, repeat = steady, euler, zero)")),
    "arith": (str, lambda: typer.Option("double", "--arith", help="double, float or a fixed-point word Qm.n "
                                                                  "(e.g. Q15.16)")),
    "name": (str, lambda: typer.Option("model", "--name", help="C prefix of the generated names (a C identifier)")),
    "form": (str, lambda: typer.Option("auto", "--form", help="linear models: sos, ss or auto")),
}


def project_group(table: str, json_help: str) -> Group:
    """``PROJECT --json --out --quiet`` of a command that runs one table of a project file."""
    return {
        "path": (Path, lambda: typer.Argument(..., help=f"a TOML project file with a {table} table")),
        "json_out": (bool, lambda: typer.Option(False, "--json", help=json_help)),
        "out": (Optional[Path], lambda: typer.Option(None, "--out", help="also write the study's report into this folder")),
        "quiet": (bool, lambda: typer.Option(False, "--quiet", "-q", help="no progress display (also off with --json)")),
    }


def with_options(**groups: Group) -> Callable[[Callable[..., Any]], Callable[..., Any]]:
    """Decorator: each keyword names a parameter of the command that stands for a group of
    options (see the module docstring); the command receives the group's values as one
    namespace under that name."""

    def decorate(func: Callable[..., Any]) -> Callable[..., Any]:
        sig = inspect.signature(func)
        hints = typing.get_type_hints(func)
        params: list[inspect.Parameter] = []
        annotations: dict[str, Any] = {}
        members = {name: tuple(group) for name, group in groups.items()}
        for p in sig.parameters.values():
            if p.name in groups:
                for name, (ann, make) in groups[p.name].items():
                    params.append(inspect.Parameter(name, inspect.Parameter.KEYWORD_ONLY, default=make(),
                                                    annotation=ann))
                    annotations[name] = ann
            else:
                params.append(p.replace(kind=inspect.Parameter.KEYWORD_ONLY, annotation=hints.get(p.name, p.annotation)))
                annotations[p.name] = hints.get(p.name, p.annotation)
        names = [p.name for p in params]
        if len(set(names)) != len(names):
            raise TypeError(f"{func.__name__}: an option of a group has the name of another parameter ({names})")

        @functools.wraps(func)
        def command(**kwargs: Any) -> Any:
            for gname, keys in members.items():
                kwargs[gname] = SimpleNamespace(**{k: kwargs.pop(k) for k in keys})
            return func(**kwargs)

        del command.__wrapped__  # typer must see the new signature, not the command's own
        command.__signature__ = sig.replace(parameters=params)  # type: ignore[attr-defined]
        command.__annotations__ = annotations
        return command

    return decorate
