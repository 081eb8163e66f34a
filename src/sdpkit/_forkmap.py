"""Work shared over processes forked from this one: ``[fn(0), ..., fn(n - 1)]``.

A forked worker starts in a few milliseconds with everything this process has loaded
(modules, compiled kernels, the data ``fn`` reads), so nothing but the results is pickled;
a spawned pool re-imports the package in every worker (seconds). Every process, this one
too, takes the next index from a shared counter until none is left, so a slow item does
not hold up a fixed share. With ``warm=True`` and more items than processes, item 0 runs
here before the fork, so what its first run loads lazily (numba's compiled kernels from
the disk cache, fonts) is loaded once and inherited instead of once per process.
``meanwhile()`` runs here once the workers are forked, before this process takes items:
work the caller needs next that does not depend on the items (the report imports
matplotlib while a sweep's periods run), so the workers take the items meanwhile.

What the caller sees does not depend on where an item ran: the results come back in
index order, the warnings an item raised are raised again here after the work, in index
order (with their original file and line, through the filters in force here), and if
items fail, the exception of the lowest failing index is raised (the same type when it
pickles, else a ``RuntimeError`` with its text). ``done(k, result)`` is called here as
items finish (this process's at once, a worker's when it hands its results back).

Linux only (``can_fork``); elsewhere, and for one process, the items run here in order.
"""

from __future__ import annotations

import os
import pickle
import sys
import warnings
from typing import Any, Callable

__all__ = ["can_fork", "fork_map"]

_Out = tuple[bool, Any, list]  # (ok, value or exception, recorded warnings)


def can_fork() -> bool:
    """Whether :func:`fork_map` forks here (Linux: fork is safe with numba and BLAS there;
    macOS's system libraries are not fork-safe)."""
    return hasattr(os, "fork") and sys.platform.startswith("linux")


def _run(fn: Callable[[int], Any], k: int) -> _Out:
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            value, ok = fn(k), True
        except Exception as exc:  # noqa: BLE001 - raised again in the caller
            value, ok = exc, False
    return ok, value, [(w.message, w.category, w.filename, w.lineno) for w in caught]


def _counter(start: int, n: int) -> Callable[[], int]:
    """A ``take()`` shared by forked processes: start, ..., n - 1 once each, then -1."""
    from multiprocessing import Value

    v = Value("l", start)

    def take() -> int:
        with v.get_lock():
            k = int(v.value)
            if k >= n:
                return -1
            v.value = k + 1
            return k

    return take


def _sendable(out: dict[int, _Out]) -> bytes:
    """The worker's results as bytes; an exception or warning that does not pickle is
    sent as its text."""
    try:
        data = pickle.dumps(("ok", out), protocol=pickle.HIGHEST_PROTOCOL)
        pickle.loads(data)  # an exception can pickle and still not unpickle (required arguments)
        return data
    except Exception:  # noqa: BLE001
        pass
    safe: dict[int, _Out] = {}
    for k, (ok, value, said) in out.items():
        try:
            pickle.loads(pickle.dumps(value, protocol=pickle.HIGHEST_PROTOCOL))
        except Exception as exc:  # noqa: BLE001
            if ok:
                return pickle.dumps(("error", f"a result could not be sent back from a worker process: {exc}"))
            value = RuntimeError(f"{type(value).__name__}: {value}")
        said = [(str(m), c if isinstance(c, type) else UserWarning, f, ln) for m, c, f, ln in said]
        safe[k] = (ok, value, said)
    return pickle.dumps(("ok", safe), protocol=pickle.HIGHEST_PROTOCOL)


def _worker(fn: Callable[[int], Any], take: Callable[[], int], fd: int,
            init: Callable[[], None] | None) -> None:  # pragma: no cover - in the child
    out: dict[int, _Out] = {}
    try:
        if init is not None:
            init()
        while (k := take()) >= 0:
            out[k] = _run(fn, k)
            if not out[k][0]:
                break
        data = _sendable(out)
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        data = pickle.dumps(("error", f"a worker process failed: {type(exc).__name__}: {exc}"))
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def fork_map(fn: Callable[[int], Any], n: int, jobs: int, *, warm: bool = False,
             done: Callable[[int, Any], None] | None = None, init: Callable[[], None] | None = None,
             meanwhile: Callable[[], Any] | None = None) -> list[Any]:
    """``[fn(k) for k in range(n)]`` over ``jobs`` processes (this one and ``jobs - 1``
    forked workers); see the module text. ``init()`` runs first in each forked worker;
    ``meanwhile()`` here after the fork (without one: before the items)."""
    if n <= 0:
        if meanwhile is not None:
            meanwhile()
        return []
    jobs = min(int(jobs), n)
    if jobs <= 1 or not can_fork():
        if meanwhile is not None:
            meanwhile()
        results = []
        for k in range(n):
            results.append(fn(k))
            if done is not None:
                done(k, results[-1])
        return results
    outs: dict[int, _Out] = {}
    start = 0
    if warm and n > jobs:
        outs[0] = _run(fn, 0)
        if done is not None and outs[0][0]:
            done(0, outs[0][1])
        start = 1 if outs[0][0] else n
    take = _counter(start, n)
    procs: list[tuple[int, int]] = []
    problem: str | None = None
    try:
        if start < n:
            for _ in range(jobs - 1):
                rfd, wfd = os.pipe()
                pid = os.fork()
                if pid == 0:  # pragma: no cover - child
                    code = 0
                    try:
                        os.close(rfd)
                        _worker(fn, take, wfd, init)
                    except BaseException:  # noqa: BLE001
                        code = 1
                    finally:
                        os._exit(code)
                os.close(wfd)
                procs.append((pid, rfd))
        if meanwhile is not None:
            meanwhile()
        if start < n:
            while (k := take()) >= 0:
                outs[k] = _run(fn, k)
                if not outs[k][0]:
                    break
                if done is not None:
                    done(k, outs[k][1])
        while procs:
            pid, rfd = procs[0]
            with os.fdopen(rfd, "rb") as f:
                data = f.read()
            os.waitpid(pid, 0)
            procs.pop(0)
            if not data:
                problem = problem or "a worker process died without an answer"
                continue
            status, payload = pickle.loads(data)
            if status != "ok":
                problem = problem or payload
                continue
            for k in sorted(payload):
                outs[k] = payload[k]
                if done is not None and outs[k][0]:
                    done(k, outs[k][1])
    finally:
        for pid, rfd in procs:  # interrupted here: stop the workers not yet reaped
            try:
                os.close(rfd)
                os.kill(pid, 15)
                os.waitpid(pid, 0)
            except OSError:
                pass
    failed = min((k for k, (ok, _, _) in outs.items() if not ok), default=None)
    last = n if failed is None else failed
    registry: dict = {}
    for k in range(last + (failed is not None)):
        if k in outs:
            for message, category, filename, lineno in outs[k][2]:
                warnings.warn_explicit(message, category, filename, lineno, registry=registry)
    if failed is not None:
        raise outs[failed][1]
    if problem is not None or len(outs) != n:
        raise RuntimeError(problem or "a worker process did not hand back every result")
    return [outs[k][1] for k in range(n)]
