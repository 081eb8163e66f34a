"""The ``sdp`` command: parsing and printing only; all work is done by the library.

Every command takes ``--json`` to print machine-readable output on stdout. Errors in
the user's input are printed as one line ``error: ...`` on stderr with exit code 2.
Sub-commands owned by other parts of the package register themselves through
``register(app, design_app)`` functions listed in :data:`_PLUGINS`. The program
(:func:`main`) imports only the plugin of the command it runs (see :data:`_COMMANDS`),
so ``sdp discretize`` loads no design, nonlinear or precision module; ``sdpkit.cli.app``
(for tests and embedding) is the fully registered application.
"""

from __future__ import annotations

import importlib
import json
import sys
from typing import Any

import typer

_app = typer.Typer(
    name="sdp",
    help="sdpkit: discrete simulation models of continuous systems, studied and designed.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
    rich_markup_mode=None,  # help texts name project tables, [system], [wordlength]: no markup
)


def _version(value: bool) -> None:
    if value:
        from . import __version__

        typer.echo(f"sdp (sdpkit) {__version__}")
        raise typer.Exit()


@_app.callback()
def _root(version: bool = typer.Option(False, "--version", callback=_version, is_eager=True,
                                       help="print the sdpkit version and exit")) -> None:
    """sdpkit: discrete simulation models of continuous systems, studied and designed."""


design_app = typer.Typer(help="Optimal discrete designs (FO, time-domain).", no_args_is_help=True, rich_markup_mode=None)
_app.add_typer(design_app, name="design")

#: modules with a ``register(app, design_app)`` function adding their commands.
_PLUGINS = (
    "sdpkit._cli_workbench",
    "sdpkit.design._cli",
    "sdpkit.nonlinear._cli",
    "sdpkit.precision._cli",
    "sdpkit.codegen._cli",
    "sdpkit.realtime._cli",
    "sdpkit.parallel._cli",
    "sdpkit.envelope._cli",
)

#: the top-level commands a plugin adds, where known: :func:`main` imports only the
#: plugin of the command it runs (a plugin not listed here is always imported).
_COMMANDS: dict[str, tuple[str, ...]] = {
    "sdpkit._cli_workbench": ("methods", "discretize", "sweep", "run"),
    "sdpkit.design._cli": ("design",),
    "sdpkit.nonlinear._cli": ("arso",),
    "sdpkit.precision._cli": ("wordlength",),
    "sdpkit.codegen._cli": ("export",),
    "sdpkit.realtime._cli": ("realtime",),
    "sdpkit.parallel._cli": ("parallel",),
    "sdpkit.envelope._cli": ("envelope",),
}
_REGISTERED: set[str] = set()


def emit_json(obj: Any) -> None:
    """Print ``obj`` as JSON (numpy values and non-finite floats made JSON-safe)."""
    from .report import to_jsonable

    typer.echo(json.dumps(to_jsonable(obj), indent=2))


#: what ``--json`` says of the coefficient arrays it prints ("coefficient_order")
DESCENDING_Z = "descending powers of z (den[0] = 1)"
ASCENDING_Z = "ascending powers of z (the report's listing)"


def fail(message: str) -> None:
    """Stop with a one-line error message and exit code 2."""
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code=2)


def error_message(exc: BaseException) -> str | None:
    """The one line ``sdp`` prints for ``exc``, or None when ``exc`` is not the user's
    (a bug, shown with its traceback). This is the one place errors map to exit code 2:

    - :class:`sdpkit.errors.SdpkitError` (input, config, limit, output, unsafe cache) and
      ``ValueError``/``TypeError`` from argument checks: their message;
    - ``OSError`` (a file that cannot be read or written): the path and the reason;
    - ``OverflowError``/``ZeroDivisionError`` from a value too large or too small for the
      arithmetic, ``RecursionError`` from input nested too deeply, ``MemoryError`` from a
      size beyond this machine: a line saying so (the input is out of range).
    """
    from .errors import SdpkitError

    if isinstance(exc, (SdpkitError, ValueError, TypeError)):
        text = str(exc)
    elif isinstance(exc, OSError):
        name = exc.filename if exc.filename is not None else ""
        text = f"{name!s}: {exc.strerror or exc}" if name else (exc.strerror or str(exc))
    elif isinstance(exc, (OverflowError, ZeroDivisionError, FloatingPointError)):
        text = f"a value is out of the range floating point can handle ({exc}); use a moderate value"
    elif isinstance(exc, RecursionError):
        text = "the input is nested too deeply (or an expression is too long) to be read"
    elif isinstance(exc, MemoryError):
        text = "the problem is too large for this machine's memory; reduce its size"
    else:
        return None
    line = " ".join(text.split()) or exc.__class__.__name__
    return line


#: the width of the printed tables when the output is not a terminal (a file, a pipe):
#: wide enough that no cell is cut short ("binary…", "2.108e…"), as rich does at its 80
COLUMNS_OFF_TERMINAL = 200


def console() -> Any:
    """The rich console the commands print their tables to: ``$COLUMNS`` columns when it is
    a positive integer, else the terminal's width on a terminal and, redirected or piped,
    :data:`COLUMNS_OFF_TERMINAL` (rich would print nothing at ``COLUMNS=0``, 80 at ``abc``)."""
    import os
    import shutil

    from rich.console import Console

    cols = os.environ.get("COLUMNS", "").strip()
    if cols.isdigit() and int(cols) > 0:
        return Console(width=int(cols))
    con = Console(width=COLUMNS_OFF_TERMINAL)
    if con.is_terminal:
        con = Console(width=shutil.get_terminal_size().columns)
    return con


def user_errors(func):
    """Decorator for commands: an error of the user's (see :func:`error_message`) becomes
    ``error: ...`` on one line and exit code 2."""
    import functools

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except typer.Exit:
            raise
        except Exception as exc:
            msg = error_message(exc)
            if msg is None:
                raise
            fail(msg)

    return wrapper


def parse_floats(text: str, what: str) -> list[float]:
    """Parse a space- or comma-separated list of numbers given on the command line."""
    parts = [p for p in text.replace(",", " ").split() if p]
    if not parts:
        raise ValueError(f"{what} is empty; give numbers separated by spaces or commas")
    try:
        return [float(p) for p in parts]
    except ValueError:
        raise ValueError(f"{what} must be numbers separated by spaces or commas, got {text!r}") from None


def _register_plugins(command: str | None = None) -> typer.Typer:
    """Import and register the plugins (only those needed for ``command`` when it is one a
    plugin declares in :data:`_COMMANDS`); returns the application. An import error in a
    plugin is a real error and is raised."""
    wanted = [m for m in _PLUGINS if command is not None and command in _COMMANDS.get(m, ())]
    if wanted:
        wanted = [m for m in _PLUGINS if m in wanted or m not in _COMMANDS]
    for mod in wanted or _PLUGINS:
        if mod not in _REGISTERED:
            importlib.import_module(mod).register(_app, design_app)
            _REGISTERED.add(mod)
    return _app


def __getattr__(name: str) -> Any:
    # ``app``: the application with every plugin registered
    if name == "app":
        return _register_plugins()
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def _format_warning(message, category, filename, lineno, line=None) -> str:
    return f"warning: {' '.join(str(message).split())}\n"


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``sdp`` program (``argv`` None: the command line, and the process
    ends after; see :func:`_program_start` and :func:`_program_end`)."""
    if argv is None:
        _program_start()
    try:
        return _main(argv)
    finally:
        if argv is None:
            _program_end()


#: the collector's thresholds of the sdp program (Python's are 700, 10, 10)
GC_THRESHOLDS = (10_000, 50, 20)


def _program_start() -> None:
    """The program's process (and its forked workers): young collections every 10,000
    allocations instead of 700, full ones rarer. A report run allocates millions of short-lived
    objects and keeps ~170,000; with Python's thresholds the collector ran ~490 times,
    0.25-0.3 s of the main process's CPU, now ~35 times, 0.07-0.09 s. Cycles are still freed."""
    import gc

    gc.set_threshold(*GC_THRESHOLDS)


def _program_end() -> None:
    """The program is about to exit: move every object into the collector's permanent
    generation (``gc.freeze``), so the exit does not first walk the ~170,000 objects a
    report run leaves (0.3-0.5 s) to free cycles the exit frees anyway. atexit handlers,
    thread joins and module teardown run as usual."""
    import gc

    gc.freeze()


def _main(argv: list[str] | None) -> int:
    args = list(sys.argv[1:] if argv is None else argv)
    command = args[0] if args and not args[0].startswith("-") else None
    app = _register_plugins(command)
    import warnings

    # a warning reaches the user as one line "warning: ...", without source paths; so does a
    # third-party library's logged warning (no raw "WARNING:name:..." records)
    warnings.formatwarning = _format_warning
    import logging

    if not logging.getLogger().handlers:
        logging.basicConfig(level=logging.WARNING, format="warning: %(message)s")
    try:
        code = app(args=args, prog_name="sdp", standalone_mode=False)
    except SystemExit as exc:  # typer/click exit
        return int(exc.code or 0)
    except Exception as exc:
        names = {c.__name__ for c in type(exc).__mro__}
        if "UsageError" in names:  # a bad option (click's): one line, like every user error
            ctx = getattr(exc, "ctx", None)
            where = getattr(ctx, "command_path", "") or "sdp"
            typer.echo(f"error: {' '.join(exc.format_message().split())} (see {where} --help)", err=True)
            return 2
        if "Abort" in names:
            typer.echo("error: aborted", err=True)
            return 1
        raise
    return int(code) if isinstance(code, int) else 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
