"""One progress mechanism for the command line and the Python API.

Every long-running function of sdpkit takes ``progress=`` and reports its work in
*stages* (a description and, where known, a number of units):

- ``progress=True``: shown. On a terminal a rich bar per stage on stderr; when stderr is
  piped, in CI (``CI`` set) or in a notebook, one plain line per stage when it ends, with
  its elapsed time (``sweep: 120/120 in 2.31 s``), and a line every ``every`` seconds
  while a stage runs longer (``sweep: 45/120, 10.0 s so far``).
- ``progress=None`` (the default of the API): shown on a terminal or in a notebook, silent
  otherwise (a script in CI prints nothing it was not asked to); a call made while another
  display is active (``run_project`` running a sweep) reports into that display.
- ``progress=False``: silent, nested calls included (the CLI's ``--quiet`` and ``--json``).
- a :class:`Progress` (to share one display between calls), a factory
  ``progress(description, total) -> advance`` (the former protocol: ``advance()`` is called
  once per unit of work), or a zero-argument callable called once per unit of work.

While a display is shown, numba's compile events (``numba:compile``) appear as a stage
"compiling kernels (first run only)": the kernels are cached on disk, so a later run loads
them and shows nothing. Library functions use :func:`with_progress` and open stages with
``progress(description, total)`` (or ``progress.stage(...)`` as a context manager).
"""

from __future__ import annotations

import functools
import inspect
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from contextvars import ContextVar
from typing import Any, TextIO, TypeVar

__all__ = ["Progress", "Stage", "resolve_progress", "progress_scope", "with_progress", "COMPILE_STAGE"]

COMPILE_STAGE = "compiling kernels (first run only)"
_MAIN_PID = os.getpid()
_ACTIVE: ContextVar[Progress | None] = ContextVar("sdpkit_progress", default=None)
F = TypeVar("F", bound=Callable[..., Any])


class Stage:
    """One stage of a :class:`Progress`: call it (``advance()``, ``advance(n)``) once per
    unit of work; it ends when all ``total`` units are done, on :meth:`end`, when its
    ``with`` block exits, or when the display closes."""

    def __init__(self, owner: Progress, description: str, total: int | None) -> None:
        self.owner = owner
        self.description = description
        self.total = None if total is None else max(int(total), 0)
        self.done = 0
        self.start = time.perf_counter()
        self.last_line = self.start
        self.ended = False
        self.nested = False
        self.serial = owner._serial = owner._serial + 1
        self.task: Any = None

    def __call__(self, n: int = 1) -> None:
        if self.ended:
            return
        self.done += n
        self.owner._advanced(self, n)
        if self.total is not None and self.done >= self.total:
            self.end()

    def update(self, done: int | None = None, description: str | None = None) -> None:
        """Set the units done so far and/or the description."""
        if self.ended:
            return
        if description is not None:
            self.description = str(description)
        n = 0 if done is None else int(done) - self.done
        self.done += n
        self.owner._updated(self, n)

    def end(self) -> None:
        if not self.ended:
            self.ended = True
            self.owner._ended(self)

    def elapsed(self) -> float:
        return time.perf_counter() - self.start

    def count(self) -> str:
        return f"{self.done}/{self.total}" if self.total is not None else f"{self.done} done"

    def __enter__(self) -> Stage:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.end()

    def __repr__(self) -> str:
        return f"Stage({self.description!r}, {self.count()})"


class Progress:
    """A progress display: ``"rich"`` (bars on a terminal), ``"plain"`` (a line per stage
    on ``stream``, default stderr) or ``"off"``. Use it as a context manager (it starts
    and stops the display and the compile listener) and pass it as ``progress=`` to share
    it between calls; ``progress(description, total)`` opens a stage."""

    def __init__(self, mode: str = "auto", *, stream: TextIO | None = None, every: float = 10.0) -> None:
        if mode == "auto":
            mode = auto_mode()
        if mode not in ("rich", "plain", "off"):
            raise ValueError(f"progress mode must be auto, rich, plain or off, got {mode!r}")
        if not every > 0:
            raise ValueError(f"every must be a number of seconds > 0, got {every}")
        self.mode = mode
        self.stream = stream
        self.every = float(every)
        self.stages: list[Stage] = []
        self._serial = 0
        self._lock = threading.RLock()
        self._rich: Any = None
        self._depth = 0
        self._compile: Stage | None = None
        self._compile_depth = 0
        self._stop: threading.Event | None = None
        self._ticker: threading.Thread | None = None
        self._token: Any = None
        self._listener: Any = None

    def __bool__(self) -> bool:
        return self.mode != "off"

    def __repr__(self) -> str:
        return f"Progress({self.mode!r}, stages={len(self.stages)})"

    # -- stages ------------------------------------------------------------------------
    def __call__(self, description: str, total: int | None = None) -> Stage:
        return self.stage(description, total)

    def stage(self, description: str, total: int | None = None) -> Stage:
        """Open a stage of ``total`` units (None: not known in advance)."""
        st = Stage(self, str(description), total)
        with self._lock:
            # a stage opened inside another (fo() inside a project's FO table) is drawn on a
            # terminal but gets no plain line of its own: one line per stage of the run
            st.nested = any(not s.ended and s.description != COMPILE_STAGE for s in self.stages)
            self.stages = [s for s in self.stages if not s.ended]
            self.stages.append(st)
            if self._rich is not None:
                st.task = self._rich.add_task(st.description, total=st.total)
        if st.total == 0:
            st.end()
        return st

    def _advanced(self, st: Stage, n: int) -> None:
        if self._rich is not None and st.task is not None:
            with self._lock:
                self._rich.advance(st.task, n)

    def _updated(self, st: Stage, n: int) -> None:
        if self._rich is not None and st.task is not None:
            with self._lock:
                self._rich.update(st.task, advance=n, description=st.description)

    def _ended(self, st: Stage) -> None:
        with self._lock:
            if self._rich is not None and st.task is not None:
                self._rich.remove_task(st.task)
            elif self.mode == "plain" and not (st.nested and st.description != COMPILE_STAGE):
                self._line(f"{st.description}: {st.count()} in {st.elapsed():.2f} s" if st.total is not None
                           or st.done else f"{st.description}: done in {st.elapsed():.2f} s")

    def _line(self, text: str) -> None:
        stream = self.stream if self.stream is not None else sys.stderr
        try:
            stream.write(text + "\n")
            stream.flush()
        except (OSError, ValueError):  # a closed stream: progress is never worth an error
            pass

    def _tick(self) -> None:
        assert self._stop is not None
        while not self._stop.wait(min(self.every, 1.0)):
            now = time.perf_counter()
            with self._lock:
                for st in self.stages:
                    if not st.ended and not st.nested and now - st.last_line >= self.every:
                        st.last_line = now
                        done = f"{st.count()}, " if st.total is not None or st.done else ""
                        self._line(f"{st.description}: {done}{now - st.start:.1f} s so far")

    # -- numba compile events ------------------------------------------------------------
    def _compile_start(self) -> None:
        with self._lock:
            self._compile_depth += 1
            if self._compile_depth == 1:
                self._compile = self.stage(COMPILE_STAGE)

    def _compile_end(self) -> None:
        with self._lock:
            self._compile_depth = max(self._compile_depth - 1, 0)
            if self._compile_depth == 0 and self._compile is not None:
                st, self._compile = self._compile, None
                st.end()

    # -- the display -----------------------------------------------------------------
    def __enter__(self) -> Progress:
        with self._lock:
            self._depth += 1
            if self._depth > 1 or self.mode == "off":
                return self
        if self.mode == "rich":
            from rich.console import Console
            from rich.progress import BarColumn, MofNCompleteColumn, TextColumn, TimeElapsedColumn
            from rich.progress import Progress as RichProgress

            self._rich = RichProgress(TextColumn("{task.description}"), BarColumn(), MofNCompleteColumn(),
                                      TimeElapsedColumn(), console=Console(file=self.stream or sys.stderr),
                                      transient=True)
            self._rich.start()
        else:
            self._stop = threading.Event()
            self._ticker = threading.Thread(target=self._tick, name="sdpkit-progress", daemon=True)
            self._ticker.start()
        self._listener = _install_compile_listener(self)
        return self

    def __exit__(self, *exc: Any) -> None:
        with self._lock:
            self._depth -= 1
            if self._depth > 0 or self.mode == "off":
                return
        _remove_compile_listener(self._listener)
        self._listener = None
        for st in list(self.stages):
            st.end()
        if self._stop is not None and self._ticker is not None:
            self._stop.set()
            self._ticker.join()
            self._stop = self._ticker = None
        if self._rich is not None:
            self._rich.stop()
            self._rich = None


def _install_compile_listener(prog: Progress) -> Any:
    """Register a listener of numba's compile events (None when numba is not importable)."""
    try:
        from numba.core import event
    except ImportError:  # pragma: no cover - numba is a dependency
        return None

    class _Listener(event.Listener):
        def on_start(self, ev: Any) -> None:
            prog._compile_start()

        def on_end(self, ev: Any) -> None:
            prog._compile_end()

    listener = _Listener()
    event.register("numba:compile", listener)
    return listener


def _remove_compile_listener(listener: Any) -> None:
    if listener is not None:
        from numba.core import event

        event.unregister("numba:compile", listener)


def in_notebook() -> bool:
    """Whether this is a Jupyter kernel (its stderr is ipykernel's stream)."""
    return type(sys.stderr).__module__.startswith("ipykernel")


def _is_worker() -> bool:
    return (os.getpid() != _MAIN_PID or multiprocessing.parent_process() is not None
            or threading.current_thread() is not threading.main_thread())


def auto_mode() -> str:
    """``"rich"`` on a terminal, ``"plain"`` when piped, in CI or in a notebook."""
    stream = sys.stderr
    tty = bool(getattr(stream, "isatty", lambda: False)())
    if tty and not os.environ.get("CI") and os.environ.get("TERM") != "dumb":
        return "rich"
    return "plain"


def interactive() -> bool:
    """Whether someone is watching: stderr is a terminal, or this is a notebook."""
    if _is_worker():
        return False
    return in_notebook() or bool(getattr(sys.stderr, "isatty", lambda: False)())


class _Forward(Progress):
    """A user's callable seen as a :class:`Progress`: a factory ``f(description, total)
    -> advance`` or a zero-argument ``tick()`` (every stage's units call it)."""

    def __init__(self, func: Callable[..., Any], tick: bool) -> None:
        super().__init__("off")
        self.func = func
        self.tick = tick

    def __bool__(self) -> bool:
        return True

    def stage(self, description: str, total: int | None = None) -> Stage:
        st = Stage(self, str(description), total)
        st.task = self.func if self.tick else self.func(description, total if total is not None else 0)
        return st

    def _advanced(self, st: Stage, n: int) -> None:
        if callable(st.task):
            for _ in range(n):
                st.task()

    def _updated(self, st: Stage, n: int) -> None:
        self._advanced(st, max(n, 0))

    def _ended(self, st: Stage) -> None:
        pass


def _takes_no_arguments(func: Callable[..., Any]) -> bool:
    try:
        sig = inspect.signature(func)
    except (TypeError, ValueError):
        return False
    required = [p for p in sig.parameters.values()
                if p.default is p.empty and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)]
    var = any(p.kind is p.VAR_POSITIONAL for p in sig.parameters.values())
    return not required and not var


def resolve_progress(progress: Any = None) -> Progress:
    """The :class:`Progress` that ``progress=`` asks for (see the module's description)."""
    if isinstance(progress, Progress):
        return progress
    if isinstance(progress, Stage):
        return _Forward(progress, tick=True)
    if progress is None:
        active = _ACTIVE.get()
        if active is not None:
            return active
        return Progress("auto") if interactive() else Progress("off")
    if progress is True:
        if _is_worker():
            return _ACTIVE.get() or Progress("off")
        return Progress("auto")
    if progress is False:
        return Progress("off")
    if callable(progress):
        return _Forward(progress, tick=_takes_no_arguments(progress))
    raise TypeError("progress must be True, False, None, a sdpkit Progress or a callable, "
                    f"got {type(progress).__name__}")


@contextmanager
def progress_scope(progress: Any = None) -> Iterator[Progress]:
    """Resolve ``progress=``, show it for the block (calls inside report into it)."""
    prog = resolve_progress(progress)
    token = _ACTIVE.set(prog)
    try:
        with prog:
            yield prog
    finally:
        _ACTIVE.reset(token)


def with_progress(func: F) -> F:
    """Decorator: the function's ``progress=`` argument, resolved by
    :func:`resolve_progress`, arrives as a :class:`Progress` shown for the call."""
    sig = inspect.signature(func)
    if "progress" not in sig.parameters:
        raise TypeError(f"{func.__qualname__} has no progress parameter")

    @functools.wraps(func)
    def wrapper(*args: Any, **kwargs: Any) -> Any:
        bound = sig.bind_partial(*args, **kwargs)
        with progress_scope(bound.arguments.get("progress")) as prog:
            bound.arguments["progress"] = prog
            first = prog._serial
            try:
                return func(*bound.args, **bound.kwargs)
            finally:  # the stages this call opened end with it
                for st in list(prog.stages):
                    if st.serial > first:
                        st.end()

    return wrapper  # type: ignore[return-value]
