"""The word-length study's simulations: one configuration over all its steps in one compiled call.

A configuration (method, format, rounding) of :func:`sdpkit.precision.wordlength_study`
is simulated at every step ``T`` of the grid. For a deterministic rounding mode those
runs differ only in the stored program, so :func:`configuration_errors` stores the
program of every step at once (:func:`~sdpkit.precision._program.program_rows`: the
same element-wise roundings as :func:`~sdpkit.precision._program.program`), takes the
arithmetic, the storage and the input samples exactly as
:func:`~sdpkit.precision.simulate_linear` does for a step input, runs the compiled loop
of ``simulate_linear`` itself (one call a step, a few microseconds of dispatch) and forms
the error measure of :func:`~sdpkit.precision._study.error_measure` in compiled code
(``run_errors``: the same sums in the same order, one compilation for every arithmetic).
So the numbers are those of ``simulate_linear`` + ``error_measure`` run by run, bit for
bit (tests/precision/test_precision_studyrun.py),
without ~1 ms of Python a run. Stochastic rounding keeps the run-by-run path (its random
streams are keyed by each run).

:func:`run_tasks` runs a list of such jobs in threads (the compiled calls release the GIL),
longest first.
"""

from __future__ import annotations

import os
from typing import Any, Callable, Sequence

import numpy as np

from . import _kernels as K
from ._formats import rounding_code
from ._program import input_samples, program_rows
from ._simulate import _converged, _emulated, _Run

__all__ = ["configuration_errors", "run_tasks", "stacked_references"]


def stacked_references(refs: Sequence[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The references of several runs as one array (rows ``OFF[j]`` .. of run j) and ``OFF``."""
    off = np.zeros(len(refs), dtype=np.int64)
    if len(refs) > 1:
        off[1:] = np.cumsum([r.shape[0] for r in refs[:-1]])
    return np.ascontiguousarray(np.concatenate(refs, axis=0)), off


def configuration_errors(A: np.ndarray, B: np.ndarray, amp: float, method: Any, fmt: Any, rounding: str,
                         startup: str, Ts: Sequence[float], Ns: Sequence[int], REF: np.ndarray, OFF: np.ndarray,
                         ranges: np.ndarray, arrays: Sequence[Any] | None = None) -> np.ndarray:
    """``E[j, i]``: the error measure of state i of the step response (amplitude ``amp``)
    simulated with ``method`` in ``fmt``/``rounding`` at step ``Ts[j]`` for ``Ns[j]``
    steps, against the reference rows ``REF[OFF[j]:OFF[j] + Ns[j] + 1]`` and the state
    ``ranges`` (see :func:`~sdpkit.precision._study.error_measure`). Deterministic
    rounding modes only. A ValueError as ``simulate_linear``'s where it would raise one.
    ``arrays``: the method's ``method_arrays`` at each step (shared by the configurations
    of one method; computed here when not given)."""
    from ._loop import loops, sim_for

    if rounding_code(rounding) == K.STOCHASTIC:
        raise ValueError("configuration_errors is for deterministic rounding (stochastic runs one by one)")
    n, m_in = B.shape

    def settings(T: float) -> _Run:  # what simulate_linear checks and derives from its arguments
        return _Run("linear", float(T), method, fmt, rounding, startup, None,
                    {"method": "ab2", "format": "binary32", "rounding": "nearest", "startup": "rk4"})

    run = settings(Ts[0])
    ops, store, t_bits, _name, _keys = _emulated(run, None, linear=True)
    rows = program_rows(run.m, Ts, store, 4.0 * 2.0 ** -t_bits, arrays)
    P = (store.coef(A), store.coef(B))
    NS = np.array([int(N) for N in Ns], dtype=np.int64)
    size = int(NS.max()) + 1
    # the step input stored as simulate_linear stores it (the same check of u against B)
    U = np.ascontiguousarray(store.samples(input_samples(amp, np.zeros(size), m_in), None, 0))
    if rows.cs:
        Uc = np.stack([U] * len(rows.cs))  # writable, as simulate_linear's (one specialisation of sim)
    else:
        Uc = np.zeros((1, size, m_in))
    tk = np.zeros(size)  # the linear derivative takes no time argument
    tc = np.zeros((1, size))
    R = np.ascontiguousarray(np.where(ranges > 0, ranges, 1.0), dtype=float)
    E = np.empty((NS.size, n))
    sim = sim_for(rows.kind)
    run_errors = loops().run_errors
    H = rows.VT.shape[1]
    k0 = 0
    for j in range(NS.size):  # one compiled call a run (~20 us of dispatch): sim is simulate_linear's own
        N = int(NS[j])
        prog = (rows.kind, rows.PA[j], rows.PC[j], rows.CA[j], rows.CC[j], rows.VT[j], rows.GT[j], rows.TT[j], rows.tol)
        Xh = np.zeros((H, n))
        F = np.zeros((H, n))
        X = np.empty((N + 1, n))
        bad = sim(P, ops, U, Uc, tk, tc, prog, rows.AT[j], rows.w, rows.sc, run.n_start, run.code, k0, N, Xh, F, X)
        if bad >= 0:
            _converged(int(bad), settings(Ts[j]))
        run_errors(X, REF, OFF[j], R, E[j])
    return E


def run_tasks(tasks: Sequence[tuple[float, Callable[[], Any]]], workers: int | None,
              done: Callable[[int, Any], None]) -> None:
    """Run ``tasks`` (``(cost, job)``) in ``workers`` threads (default up to 2, the CPU
    count), the costliest first; ``done(index, result)`` as each finishes (in the calling
    thread). The first exception is raised after the running jobs end."""
    nw = min(2, os.cpu_count() or 1) if workers is None else int(workers)
    if nw < 1:
        raise ValueError(f"workers must be a positive integer, got {workers!r}")
    order = sorted(range(len(tasks)), key=lambda i: -tasks[i][0])
    if nw == 1:
        for i in order:
            done(i, tasks[i][1]())
        return
    from concurrent.futures import ThreadPoolExecutor, as_completed

    with ThreadPoolExecutor(max_workers=nw) as ex:
        futs = {ex.submit(tasks[i][1]): i for i in order}
        for fu in as_completed(futs):
            done(futs[fu], fu.result())
