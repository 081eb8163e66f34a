"""Independent tasks run serially, in local processes, or on a Dask cluster, with the same results.

:func:`map_tasks` runs ``func(task)`` for every task of a list and returns the results in
task order, whatever runs them. ``executor`` picks what does:

- ``"serial"``: one after the other in this process;
- ``"processes"`` (the default): a pool of local worker processes (``workers`` of them,
  default one per CPU core; ``spawn`` start method, safe with numba and threads);
- ``"fork"``: local processes forked from this one (Linux; elsewhere ``"serial"``),
  ``workers`` of them with this one, default one per CPU core: they start in milliseconds
  with everything loaded here, nothing is pickled but the results, and when there are
  more tasks than workers the first runs here first so that what it loads lazily (compiled
  kernels) is inherited (:func:`sdpkit._forkmap.fork_map`); the tasks' warnings are raised
  here, in task order. What ``sdp run`` uses by default;
- a ``distributed.Client``: its cluster (the tasks are submitted with ``pure=False``);
- a scheduler address (``"tcp://host:8786"`` or ``"host:8786"``): a client is connected
  for the call (within :data:`CONNECT_TIMEOUT` seconds, else a one-line error) and closed
  after;
- any ``concurrent.futures.Executor`` (a thread or process pool of the caller's; it is
  not shut down).

Dask (``dask.distributed``) is an optional extra, ``pip install 'sdpkit[dask]'``: it is
imported only when a client or an address is given, never by ``import sdpkit``.

Randomness: with ``seed`` (an int or a ``numpy.random.SeedSequence``) each task gets its
own child of ``SeedSequence(seed).spawn(len(tasks))`` as a second argument, by its
position in the list, so its random numbers do not depend on which worker runs it or
when. Progress: ``progress()`` is called in this process once per finished task, as the
tasks finish on the workers.

Resuming: with a :class:`Journal`, every finished task's result is appended to a
JSON-lines file as it arrives (one ``write`` of one line per task, flushed to the
operating system; a torn last line is ignored on reading). Run again with the journal
opened with ``resume=True`` and the tasks already there are not run again. A journal is
bound to one run by a fingerprint (e.g. a hash of the project file and options): a
journal of another run is refused, never mixed in. Results must then be JSON values
(numbers, including inf and nan, strings, lists, dicts): floats round-trip exactly.
"""

from __future__ import annotations

import json
import os
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError

__all__ = ["CONNECT_TIMEOUT", "EXECUTORS", "Journal", "map_tasks", "describe_executor", "check_executor",
           "executor_session"]

#: seconds to wait for a Dask scheduler given by address
CONNECT_TIMEOUT = 5.0
#: the executors named by a string (besides a scheduler address)
EXECUTORS = ("serial", "processes", "fork")
_JOURNAL_FORMAT = "sdpkit-journal-1"


def _is_dask_client(obj: Any) -> bool:
    mod = type(obj).__module__ or ""
    return mod.split(".")[0] == "distributed" and hasattr(obj, "submit") and hasattr(obj, "gather")


def _is_address(text: str) -> bool:
    if "://" in text:
        return True
    host, sep, port = text.rpartition(":")
    return bool(sep and host and port.isdigit())


def check_executor(executor: Any) -> Any:
    """``executor`` if it names something :func:`map_tasks` can run tasks on, else an
    :class:`~sdpkit.errors.InputError` listing what can (nothing is connected yet)."""
    if executor is None or _is_dask_client(executor):
        return executor
    if isinstance(executor, str):
        if executor in EXECUTORS or _is_address(executor):
            return executor
        raise InputError(f"unknown executor {executor!r}; give one of {list(EXECUTORS)}, a Dask scheduler "
                         "address (tcp://host:8786) or a distributed.Client")
    if hasattr(executor, "submit"):
        return executor
    raise InputError(f"an executor is 'serial', 'processes', a scheduler address, a distributed.Client or a "
                     f"concurrent.futures executor, got {type(executor).__name__}")


def describe_executor(executor: Any) -> str:
    """A short label of what runs the tasks (for reports and progress lines)."""
    if executor is None:
        return "processes"
    if isinstance(executor, str):
        return executor if executor in EXECUTORS else f"Dask scheduler {executor}"
    if _is_dask_client(executor):
        return "Dask cluster"
    return type(executor).__name__


def _connect(address: str, timeout: float):
    try:
        from distributed import Client
    except ImportError:
        raise InputError(f"a Dask scheduler ({address}) needs dask.distributed: pip install 'sdpkit[dask]'") from None
    try:
        return Client(address, timeout=f"{timeout}s", set_as_default=False)
    except (OSError, TimeoutError, ValueError) as exc:
        reason = " ".join(str(exc).split()) or type(exc).__name__
        if len(reason) > 160:
            reason = reason[:157] + "..."
        raise InputError(f"cannot reach the Dask scheduler at {address!r} within {timeout:g} s ({reason}); "
                         "start one (dask scheduler) or leave out --scheduler") from None


@contextmanager
def executor_session(executor: Any, workers: int | None = None) -> Iterator[Any]:
    """What a whole run hands to its :func:`map_tasks` calls, opened once: a scheduler
    address becomes a connected ``distributed.Client`` (a one-line error if it cannot be
    reached within :data:`CONNECT_TIMEOUT` s), ``"processes"`` one pool of local worker
    processes (``workers``, default one per core) shared by every call; anything else is
    passed through. Closed (the client, the pool) on leaving."""
    executor = check_executor(executor)
    if isinstance(executor, str) and executor not in EXECUTORS:
        client = _connect(executor, CONNECT_TIMEOUT)
        try:
            yield client
        finally:
            client.close()
        return
    if executor == "processes":
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        n = workers or os.cpu_count() or 1
        if n <= 1:
            yield "serial"
            return
        with ProcessPoolExecutor(max_workers=n, mp_context=multiprocessing.get_context("spawn")) as pool:
            yield pool
        return
    yield executor


# --------------------------------------------------------------------------- journal


class Journal:
    """Finished tasks on disk (JSON lines), so an interrupted run resumes.

    ``Journal(path, fingerprint, resume=False)`` starts a new journal (an old file at
    ``path`` is replaced when the first task finishes); ``resume=True`` reads the one there (if any) and refuses it
    when its fingerprint differs. Tasks are recorded per ``stage`` (a name for one
    :func:`map_tasks` call of the run) and index. The file is written with the umask's
    permissions; :meth:`remove` deletes it once the run's output is written.
    """

    def __init__(self, path: str | os.PathLike, fingerprint: str, *, resume: bool = False):
        self.path = Path(path)
        self.fingerprint = str(fingerprint)
        self._done: dict[str, dict[int, Any]] = {}
        self.resumed = 0
        self._started = False
        if resume and self.path.exists():
            self._read()
            self._started = True

    def _start(self) -> None:
        self._started = True
        self.path.parent.mkdir(parents=True, exist_ok=True)
        tmp = self.path.with_name(self.path.name + ".tmp")
        tmp.write_text(json.dumps({"format": _JOURNAL_FORMAT, "fingerprint": self.fingerprint}) + "\n",
                       encoding="utf-8")
        os.replace(tmp, self.path)

    def _read(self) -> None:
        try:
            lines = self.path.read_text(encoding="utf-8").split("\n")
        except (OSError, UnicodeDecodeError) as exc:
            raise InputError(f"{self.path}: the journal cannot be read ({exc}); remove it or run without --resume") from None
        try:
            head = json.loads(lines[0])
        except ValueError:
            head = None
        if not isinstance(head, dict) or head.get("format") != _JOURNAL_FORMAT:
            raise InputError(f"{self.path}: not an sdpkit journal; remove it or run without --resume")
        if head.get("fingerprint") != self.fingerprint:
            raise InputError(f"{self.path}: this journal belongs to another run (a different project file or "
                             "options); remove it or run without --resume")
        # the last element is '' after a complete final line; anything else there is torn
        for line in lines[1:-1]:
            try:
                rec = json.loads(line)
                self._done.setdefault(str(rec["stage"]), {})[int(rec["index"])] = rec["result"]
            except (ValueError, KeyError, TypeError):
                continue

    def done(self, stage: str) -> dict[int, Any]:
        """The results recorded for ``stage``, by task index."""
        return dict(self._done.get(stage, {}))

    def record(self, stage: str, index: int, result: Any) -> None:
        """Append one finished task (one ``write`` of one line, O_APPEND)."""
        if not self._started:  # the file appears with the first finished task
            self._start()
        line = json.dumps({"stage": stage, "index": int(index), "result": result}) + "\n"
        fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o666)
        try:
            data = line.encode("utf-8")
            while data:
                data = data[os.write(fd, data):]
        finally:
            os.close(fd)
        self._done.setdefault(stage, {})[int(index)] = json.loads(line)["result"]

    def remove(self) -> None:
        """Delete the journal (the run's output is complete)."""
        try:
            self.path.unlink()
        except FileNotFoundError:
            pass


# --------------------------------------------------------------------------- running


def _seeds(seed: Any, n: int) -> list[np.random.SeedSequence] | None:
    if seed is None:
        return None
    if isinstance(seed, np.random.Generator):
        raise InputError("seed must be an int or a SeedSequence (a Generator cannot be split reproducibly)")
    ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
    return ss.spawn(n)


def _cpus() -> int:
    return len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)


def _call(func: Callable, task: Any, seed: Any) -> Any:
    return func(task) if seed is None else func(task, seed)


def map_tasks(
    func: Callable[..., Any],
    tasks: Sequence[Any],
    *,
    executor: Any = "processes",
    workers: int | None = None,
    seed: Any = None,
    journal: Journal | None = None,
    stage: str = "tasks",
    progress: Callable[[], None] | None = None,
) -> list[Any]:
    """``[func(task) for task in tasks]`` (``func(task, seed_i)`` with ``seed``), run by
    ``executor`` (see the module docs), in task order; tasks found in ``journal`` under
    ``stage`` are not run again, the others are recorded there as they finish.

    ``func`` must be importable by the workers (a module-level function) for anything
    but ``"serial"``. A task's exception is raised here (the tasks not yet finished are
    cancelled; those finished stay in the journal).
    """
    tasks = list(tasks)
    n = len(tasks)
    executor = check_executor(executor)
    if executor is None:
        executor = "processes"
    if workers is not None and (not isinstance(workers, int) or isinstance(workers, bool) or workers < 1):
        raise InputError(f"workers must be a positive integer, got {workers!r}")
    seeds = _seeds(seed, n)
    results: list[Any] = [None] * n
    done = journal.done(stage) if journal is not None else {}
    todo = [i for i in range(n) if i not in done]
    for i, r in done.items():
        if i < n:
            results[i] = r
    if journal is not None:
        journal.resumed += n - len(todo)

    def finish(i: int, value: Any) -> None:
        results[i] = value
        if journal is not None:
            journal.record(stage, i, value)
        if progress is not None:
            progress()

    for _ in range(n - len(todo)):
        if progress is not None:
            progress()
    if not todo:
        return results
    seed_of = (lambda i: None) if seeds is None else (lambda i: seeds[i])
    if executor == "processes":
        n_workers = min(len(todo), workers or os.cpu_count() or 1)
        if n_workers <= 1:
            executor = "serial"
    if executor == "serial":
        for i in todo:
            finish(i, _call(func, tasks[i], seed_of(i)))
        return results
    if executor == "fork":
        from ._forkmap import fork_map

        n_fork = min(len(todo), workers or _cpus())
        fork_map(lambda j: _call(func, tasks[todo[j]], seed_of(todo[j])), len(todo), n_fork, warm=True,
                 done=lambda j, value: finish(todo[j], value))
        return results
    if isinstance(executor, str) and executor != "processes":
        client = _connect(executor, CONNECT_TIMEOUT)
        try:
            _run_dask(client, func, tasks, todo, seed_of, finish)
        finally:
            client.close()
        return results
    if _is_dask_client(executor):
        _run_dask(executor, func, tasks, todo, seed_of, finish)
        return results
    if executor == "processes":
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=n_workers, mp_context=multiprocessing.get_context("spawn")) as pool:
            _run_futures(pool, func, tasks, todo, seed_of, finish)
        return results
    _run_futures(executor, func, tasks, todo, seed_of, finish)
    return results


def _run_futures(pool: Any, func, tasks, todo, seed_of, finish) -> None:
    from concurrent.futures import FIRST_COMPLETED, wait

    pending = {pool.submit(_call, func, tasks[i], seed_of(i)): i for i in todo}
    try:
        while pending:
            finished, _ = wait(list(pending), return_when=FIRST_COMPLETED)
            for f in sorted(finished, key=lambda f: pending[f]):
                i = pending.pop(f)
                finish(i, f.result())
    finally:
        for f in pending:
            f.cancel()


def _run_dask(client: Any, func, tasks, todo, seed_of, finish) -> None:
    from distributed import as_completed

    futs = [client.submit(_call, func, tasks[i], seed_of(i), pure=False) for i in todo]
    index = {f.key: i for f, i in zip(futs, todo)}
    try:
        for f in as_completed(futs, loop=client.loop):
            finish(index[f.key], f.result())
    finally:
        client.cancel([f for f in futs if not f.done()])
