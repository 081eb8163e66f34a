"""Partitioned simulation: :func:`simulate` (one thread, any arithmetic, or P real threads).

>>> from sdpkit.parallel import linear_system, simulate
>>> sp = linear_system([[-0.3236575, 0, 1], [0, 0, 1], [-1.169521, 0, -0.4809339]],
...                    [0.01785196, 0, -1.379406], t_final=2.0)
>>> run = simulate(sp, [[0, 2], [1]], "ab2", T=0.01, scheme="pipelined")
>>> run.X.shape
(201, 3)
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import numpy as np

from .._repr import notebook_repr
from ._arith import format_params
from ._engine import SCHEMES, compiled
from ._methods import Method
from ._methods import method as get_method
from ._partition import Partition, as_partition
from ._system import PartitionedSystem

__all__ = ["MAX_FRAMES", "PartitionedRun", "Prepared", "frame_stages", "prepare", "simulate"]

#: largest number of frames one run may have (the state history is kept in memory)
MAX_FRAMES = 5_000_000


@notebook_repr
@dataclass(frozen=True, eq=False)
class PartitionedRun:
    """One partitioned run: ``X[k]`` is the state at ``t[k] = k T``.

    ``threads`` is the number of worker threads it ran on (0: the one-thread emulation of
    the P processors); ``wall_s`` its measured wall time and ``frame_s = wall_s / N``
    (threads only; None otherwise). ``polls`` counts barrier polls (waiting).
    """

    t: np.ndarray
    X: np.ndarray
    method: str
    scheme: str
    format: str
    rounding: str
    T: float
    partition: Partition
    extrapolate: bool
    threads: int = 0
    wall_s: float | None = None
    frame_s: float | None = None
    polls: int = 0

    @property
    def P(self) -> int:
        return self.partition.P


def frame_stages(m: Method, n_frames: int, rates: np.ndarray, n_start: int) -> np.ndarray:
    """Stages (exchange points) of each frame: the method's, and 4 on RK4 start-up frames."""
    nst = np.full(n_frames, m.stages, dtype=np.int64)
    if m.kind == "multistep" and n_start > 0:
        for r in np.unique(rates):
            for kb in range(n_start):
                k = kb * int(r)
                if k < n_frames:
                    nst[k] = 4
    return nst


def _tableau(m: Method, b_scale: Sequence[float], store, smax: int):
    """Stored stage coefficients (P, smax, smax), nonzero pattern, beta, w, nodes."""
    s = m.stages
    P = len(b_scale)
    ca = np.zeros((P, smax, smax))
    anz = np.zeros((smax, smax), dtype=np.bool_)
    for i, row in enumerate(m.a):
        for j, a in enumerate(row):
            if a != 0:
                anz[i, j] = True
    cw = np.zeros(P)
    for b, h in enumerate(b_scale):
        for i, row in enumerate(m.a):
            for j, a in enumerate(row):
                if a != 0:
                    ca[b, i, j] = store(h * a.numerator / a.denominator)
        cw[b] = store(h * m.w.numerator / m.w.denominator)
    beta = np.zeros(smax, dtype=np.int64)
    beta[:s] = m.beta
    c1 = np.zeros(smax)
    for i, c in enumerate(m.c):
        c1[i] = store(float(1 + c))
    return ca, anz, beta, cw, c1


def prepare(
    system: PartitionedSystem,
    partition: Any = None,
    method: Any = "ab2",
    T: float | None = None,
    *,
    t_final: float | None = None,
    scheme: str = "synchronous",
    format: Any = "binary64",
    rounding: str = "nearest",
    rng: Any = None,
    extrapolate: bool = False,
    rates: Sequence[int] | None = None,
    startup: str = "rk4",
    threads: int = 0,
) -> Prepared:
    """Check the arguments and build every array of a run (see :func:`simulate`)."""
    m = get_method(method)
    if scheme not in SCHEMES:
        raise ValueError(f"unknown scheme {scheme!r}; valid schemes: {list(SCHEMES)}")
    if startup not in ("rk4", "repeat"):
        raise ValueError(f"startup must be 'rk4' or 'repeat', got {startup!r}")
    part = as_partition(system, partition)
    P = part.P
    if T is None:
        raise ValueError("give the frame time T (seconds); there is no default")
    T = float(T)
    if not (T > 0 and math.isfinite(T)):
        raise ValueError(f"T must be a positive number of seconds, got {T!r}")
    tf = system.t_final if t_final is None else float(t_final)
    if not (tf > 0 and math.isfinite(tf)):
        raise ValueError(f"t_final must be a positive number of seconds, got {t_final!r}")
    N = math.floor(tf / T + 1e-9)
    if N < 1:
        raise ValueError(f"t_final = {tf:g} s is shorter than one frame of T = {T:g} s")
    if N > MAX_FRAMES:
        raise ValueError(f"{N} frames requested; at most {MAX_FRAMES} (raise T or lower t_final)")
    if rates is None:
        rv = np.ones(P, dtype=np.int64)
    else:
        if scheme != "multirate":
            raise ValueError("rates are only used with scheme='multirate'")
        rv = np.array([int(r) for r in rates], dtype=np.int64)
        if rv.size != P or np.any(rv < 1) or np.any(rv > 1000) or any(int(r) != r for r in rates):
            raise ValueError(f"rates must be {P} integers from 1 to 1000 (one per block), got {list(rates)}")
    if scheme == "multirate" and rates is None:
        raise ValueError("scheme='multirate' needs rates (one integer per block: its step in frames)")
    if np.any(N % rv != 0):
        raise ValueError(f"the number of frames {N} must be a multiple of every rate {rv.tolist()}")
    threads = int(threads)
    if threads < 0 or threads > 64:
        raise ValueError(f"threads must be from 0 to 64, got {threads}")
    fp, st0, fname, rname = format_params(format, rounding, rng)
    mod = compiled(system.source, native=bool(fp[6] == 1))

    def store(a):
        a = np.ascontiguousarray(np.asarray(a, dtype=float))
        out = np.empty(a.size)
        mod._t_store(fp, st0, a.ravel(), out)
        return out.reshape(a.shape)

    def st1(v):
        return float(store(np.array([v]))[0])

    # coefficients per block (its step r T)
    h = [T * int(r) for r in rv]
    n_start = (m.history - 1) if (m.kind == "multistep" and startup == "rk4") else 0
    p = max(m.history, 1)
    cms = np.zeros((P, p))
    if m.kind == "multistep":
        for b in range(P):
            cms[b] = store(np.array([h[b] * lam for lam in m.lambdas]))
    rk4 = get_method("rk4")
    smax = max(m.stages, 4)
    if m.kind == "rk":
        ca_m, anz_m, beta_m, cw_m, c1_m = _tableau(m, h, st1, smax)
        ns_m = m.stages
        nodes_m = list(m.c)
    else:
        ca_m, anz_m, beta_m, cw_m, c1_m = _tableau(rk4, h, st1, smax)
        c1_m = np.full(smax, st1(1.0))
        ns_m = 1
        nodes_m = [Fraction(0)]
    ca_4, anz_4, beta_4, cw_4, c1_4 = _tableau(rk4, h, st1, smax)
    nodes = sorted(set(nodes_m) | set(rk4.c))
    node_m = np.zeros(smax, dtype=np.int64)
    node_m[: len(nodes_m)] = [nodes.index(c) for c in nodes_m]
    node_4 = np.array([nodes.index(c) for c in rk4.c], dtype=np.int64)
    # inputs at k T + c r T for each rate class, rounded once
    classes = sorted({int(r) for r in rv})
    rcls = np.array([classes.index(int(r)) for r in rv], dtype=np.int64)
    tk = np.arange(N + 1) * T
    Un = np.empty((len(classes), len(nodes), N + 1, max(system.m, 1)))
    for ci, r in enumerate(classes):
        for ni, c in enumerate(nodes):
            cr = c * r
            if cr == 0:
                times = tk
            elif cr.denominator == 1:
                times = np.arange(int(cr), N + 1 + int(cr)) * T
            else:
                times = tk + (cr.numerator / cr.denominator) * T
            U = system.inputs_at(times) if system.m else np.zeros((N + 1, 1))
            Un[ci, ni] = store(U)
    rmax = int(rv.max())
    frac = np.zeros((rmax + 1, rmax + 1))
    for r in classes:
        for j in range(1, r):
            frac[r, j] = st1(j / r)
    owner = np.array(part.owner, dtype=np.int64)
    need, want = system.masks(part.blocks)
    Pv = store(system.params) if system.params.size else np.zeros(1)
    Kv = store(system.consts)
    nst = frame_stages(m, N, rv, n_start)
    X = np.full((N + 1, system.n), np.nan)
    X[0] = store(system.x0)
    S = np.zeros((smax, system.n))
    Ks = np.zeros((smax, system.n))
    Fh = np.zeros((p, system.n))
    code = SCHEMES[scheme]
    tail = (owner, want, need, rv, code, bool(extrapolate), 0 if m.kind == "multistep" else 1, n_start,
            cms, ca_m, anz_m, beta_m, cw_m, node_m, c1_m, ns_m,
            ca_4, anz_4, beta_4, cw_4, node_4, c1_4, frac, Un, rcls, Pv, Kv)
    return Prepared(mod, m, part, fname, rname, fp, st0, tk, X, S, Ks, Fh, nst, tail, threads, system.n_cse,
                    scheme, bool(extrapolate))


@dataclass
class Prepared:
    """The compiled module and the arrays of one run (used by :func:`simulate` and the MPI runner)."""

    mod: Any
    m: Method
    part: Partition
    fname: str
    rname: str
    fp: np.ndarray
    st0: np.ndarray
    tk: np.ndarray
    X: np.ndarray
    S: np.ndarray
    Ks: np.ndarray
    Fh: np.ndarray
    nst: np.ndarray
    tail: tuple
    threads: int
    n_cse: int
    scheme: str = "synchronous"
    extrapolate: bool = False


def simulate(system: PartitionedSystem, partition: Any = None, method: Any = "ab2", T: float | None = None,
             **options: Any) -> PartitionedRun:
    """Simulate ``system`` partitioned into blocks, each advanced by ``method``; the keyword
    ``options`` are those of :func:`prepare` (``t_final``, ``scheme``, ``format``,
    ``rounding``, ``rng``, ``extrapolate``, ``rates``, ``startup``, ``threads``).

    ``partition``: a :class:`Partition`, a list of state-index lists (or state names), an
    integer P (automatic partition), or None (P = 1). ``scheme``: ``synchronous``,
    ``pipelined`` or ``multirate`` (with ``rates``: one integer per block, the block's step
    in frames; ``t_final / T`` must be a multiple of every rate). ``format``/``rounding``:
    the arithmetic (:func:`sdpkit.precision.get_format`, or ``"native-float64"``).
    ``startup``: ``"rk4"`` (the first steps of a multistep method are RK4 steps) or
    ``"repeat"`` (the missing past derivatives are f(0)), as in the word-length simulator.
    ``threads``: 0 runs the P processors one after the other in this thread; ``threads >= 1``
    runs them on that many compiled worker threads (blocks dealt round-robin), with a
    barrier per exchange, and measures the frame time.
    """
    pr = prepare(system, partition, method, T, **options)
    threads = pr.threads
    mod, m, part, P = pr.mod, pr.m, pr.part, pr.part.P
    fp, st0, tk, X, S, Ks, Fh, nst, tail = pr.fp, pr.st0, pr.tk, pr.X, pr.S, pr.Ks, pr.Fh, pr.nst, pr.tail
    fname, rname, N, T = pr.fname, pr.rname, pr.X.shape[0] - 1, float(T)
    run = mod._t_run
    wall = frame = None
    polls = 0
    if threads == 0:
        flags = np.zeros(1, dtype=np.int64)
        polls = run(np.arange(P, dtype=np.int64), 0, flags, nst, X, S, Ks, Fh, *tail, fp, st0, system.n_cse)
    else:
        nthr = min(threads, P)
        mine = [np.array([b for b in range(P) if b % nthr == t], dtype=np.int64) for t in range(nthr)]
        flags = np.zeros(nthr, dtype=np.int64)
        sts = [st0.copy() for _ in range(nthr)]
        # compile (and warm) outside the timed region: a zero-frame run per thread's ops type
        run(mine[0], 0, np.zeros(1, dtype=np.int64), nst[:0], X[:1].copy(), S.copy(), Ks.copy(), Fh.copy(),
            *tail, fp, sts[0].copy(), system.n_cse)
        res = [0] * nthr

        def work(t):
            res[t] = run(mine[t], t, flags, nst, X, S, Ks, Fh, *tail, fp, sts[t], system.n_cse)

        ths = [threading.Thread(target=work, args=(t,)) for t in range(1, nthr)]
        t0 = time.perf_counter()
        for th in ths:
            th.start()
        work(0)
        for th in ths:
            th.join()
        wall = time.perf_counter() - t0
        frame = wall / N
        polls = int(sum(res))
    X.setflags(write=False)
    tk.setflags(write=False)
    return PartitionedRun(tk, X, m.name, pr.scheme, fname, rname, T, part, pr.extrapolate,
                          int(min(threads, P)) if threads else 0, wall, frame, int(polls))
