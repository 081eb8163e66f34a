# ruff: noqa: F821
# (the loop templates call block_rhs, o_* and the barrier functions, globals of the generated module)
"""The block integrators: one frame loop for every scheme, in one thread or in P threads.

The loop templates below are compiled with numba next to a system's generated
``block_rhs`` (:mod:`sdpkit.parallel._system`). They run the blocks of a partition over
the frames ``k = 0 .. N-1``; a frame has one *stage* per derivative evaluation of the
method (1 for a multistep method, s for an s-stage Runge-Kutta method, 4 on the
RK4 start-up frames of a multistep method). In stage ``s`` each block

1. builds its *view* of the whole state: its own states at the stage, and the other blocks'
   states according to the coupling scheme (:data:`SCHEMES`):

   - ``synchronous``: the other blocks' states at the same stage of the same frame (what
     the serial method uses); this needs one exchange per stage;
   - ``pipelined``: the other blocks' states of the previous frame ``x_c(k-1)``, or with
     ``extrapolate`` the linear extrapolation ``x_c(k-1) + (1 + c_s)(x_c(k-1) - x_c(k-2))``
     to the stage time; the exchange of frame k overlaps the computation of frame k+1;
   - ``multirate``: blocks with ``rate`` r > 1 step only every r frames with step r T;
     blocks of the same rate are synchronous among themselves; a block reads another
     rate's states at the latest frame, which the slow block fills between its steps with
     its last value (hold) or, with ``extrapolate``, with the linear interpolation to its
     new value (computed at the start of its long step, so available in time);

2. evaluates its derivatives ``block_rhs`` (only its own states, only the shared
   subexpressions they need) and advances its own states with the method's table.

Every arithmetic operation goes through :mod:`sdpkit.parallel._arith` (``fp``, ``st``):
emulated formats for the accuracy study, native float64 for timing. With one thread the
blocks run one after the other; with P threads each thread runs its blocks and the threads
meet at a barrier after every stage (synchronous, multirate) or, pipelined, each waits only
for the others' previous frame. Operation order of the updates (the serial simulator's):
``x + (c_0 f_k + c_1 f_k-1 + ...)`` with ``c_i = round(T r lambda_i)``; Runge-Kutta stages
``x + (a_s0 k_0 + ...)`` with ``round(T r a_sj)`` and the final ``x + round(T r w) (beta_0 k_0 + ...)``.
"""

from __future__ import annotations

import hashlib
import inspect
import textwrap
from typing import Any

import numpy as np

__all__ = ["KERNEL_TEMPLATES", "SCHEMES", "compiled"]

#: coupling schemes -> code used by the loops
SCHEMES: dict[str, int] = {"synchronous": 0, "pipelined": 1, "multirate": 2}


def _sign(a):  # pragma: no cover - compiled
    if a > 0.0:
        return 1.0
    if a < 0.0:
        return -1.0
    return 0.0 * a


def _t_view(b, k, s, X, S, owner, rate, scheme, extrap, c1, v, fp, st):  # pragma: no cover - compiled
    n = X.shape[1]
    for i in range(n):
        c = owner[i]
        if c == b or scheme == 0 or (scheme == 2 and rate[c] == rate[b]):
            if s == 0:
                v[i] = X[k, i]
            else:
                v[i] = S[s, i]
        elif scheme == 1:
            if k == 0:
                v[i] = X[0, i]
            elif extrap and k >= 2:
                x1 = X[k - 1, i]
                v[i] = o_add(x1, o_mul(c1[s], o_sub(x1, X[k - 2, i], fp, st), fp, st), fp, st)
            else:
                v[i] = X[k - 1, i]
        else:
            v[i] = X[k, i]


def _t_stage(b, k, s, X, S, Ks, Fh, owner, want, need, rate, scheme, extrap, kind, n_start,
             cms, ca_m, anz_m, beta_m, cw_m, node_m, c1_m, ns_m,
             ca_4, anz_4, beta_4, cw_4, node_4, c1_4, frac,
             Un, rcls, P, K, fp, st, v, C):  # pragma: no cover - compiled
    r = rate[b]
    if k % r != 0:
        return
    kb = k // r
    startup = kind == 0 and kb < n_start
    if startup:  # the RK4 start-up's tables, else the method's
        ns, ca, anz, beta, cw, node, c1 = 4, ca_4[b], anz_4, beta_4, cw_4[b], node_4, c1_4
    else:
        ns, ca, anz, beta, cw, node, c1 = ns_m, ca_m[b], anz_m, beta_m, cw_m[b], node_m, c1_m
    if s >= ns:
        return
    n = X.shape[1]
    _t_view(b, k, s, X, S, owner, rate, scheme, extrap, c1, v, fp, st)
    block_rhs(need[b], want[b], v, Un[rcls[b], node[s], k], P, K, fp, st, Ks[s], C)
    if s == 0:
        p = Fh.shape[0]
        for i in range(n):
            if want[b, i]:
                if kb == 0:
                    for j in range(p):
                        Fh[j, i] = Ks[0, i]
                else:
                    for j in range(p - 1, 0, -1):
                        Fh[j, i] = Fh[j - 1, i]
                    Fh[0, i] = Ks[0, i]
    if kind == 0 and not startup:
        p = Fh.shape[0]
        for i in range(n):
            if want[b, i]:
                d = o_mul(cms[b, 0], Fh[0, i], fp, st)
                for j in range(1, p):
                    d = o_add(d, o_mul(cms[b, j], Fh[j, i], fp, st), fp, st)
                _t_write(b, k, i, o_add(X[k, i], d, fp, st), r, extrap, frac, X, fp, st)
        return
    if s < ns - 1:
        for i in range(n):
            if want[b, i]:
                d = 0.0
                first = True
                for j in range(s + 1):
                    if anz[s + 1, j]:
                        t = o_mul(ca[s + 1, j], Ks[j, i], fp, st)
                        if first:
                            d = t
                            first = False
                        else:
                            d = o_add(d, t, fp, st)
                S[s + 1, i] = o_add(X[k, i], d, fp, st)
        return
    for i in range(n):
        if want[b, i]:
            acc = 0.0
            for j in range(ns):
                if beta[j] == 1:
                    t = Ks[j, i]
                elif beta[j] == 2:
                    t = o_add(Ks[j, i], Ks[j, i], fp, st)
                else:
                    t = o_mul(o_store(float(beta[j]), fp, st), Ks[j, i], fp, st)
                if j == 0:
                    acc = t
                else:
                    acc = o_add(acc, t, fp, st)
            _t_write(b, k, i, o_add(X[k, i], o_mul(cw, acc, fp, st), fp, st), r, extrap, frac, X, fp, st)


def _t_write(b, k, i, xn, r, extrap, frac, X, fp, st):  # pragma: no cover - compiled
    X[k + r, i] = xn
    x = X[k, i]
    for j in range(1, r):
        if extrap:
            X[k + j, i] = o_add(x, o_mul(frac[r, j], o_sub(xn, x, fp, st), fp, st), fp, st)
        else:
            X[k + j, i] = x


def _t_run(mine, tid, flags, nst, X, S, Ks, Fh, owner, want, need, rate, scheme, extrap, kind, n_start,
           cms, ca_m, anz_m, beta_m, cw_m, node_m, c1_m, ns_m,
           ca_4, anz_4, beta_4, cw_4, node_4, c1_4, frac,
           Un, rcls, P, K, fp, st, ncse):  # pragma: no cover - compiled
    """Run the blocks ``mine`` over all frames; with ``flags.size > 1`` meet the other
    threads (slot ``tid`` is ours). Returns the number of barrier polls (a load gauge)."""
    n = X.shape[1]
    N = X.shape[0] - 1
    v = np.empty(n)
    C = np.empty(max(ncse, 1))
    threads = flags.shape[0]
    epoch = 0
    polls = 0
    for k in range(N):
        if threads > 1 and scheme == 1:
            polls += wait_at_least(flags, k - 1, tid)
        for s in range(nst[k]):
            for bi in range(mine.shape[0]):
                _t_stage(mine[bi], k, s, X, S, Ks, Fh, owner, want, need, rate, scheme, extrap, kind, n_start,
                         cms, ca_m, anz_m, beta_m, cw_m, node_m, c1_m, ns_m,
                         ca_4, anz_4, beta_4, cw_4, node_4, c1_4, frac,
                         Un, rcls, P, K, fp, st, v, C)
            if threads > 1 and scheme != 1:
                epoch += 1
                store_release(flags, tid, epoch)
                polls += wait_at_least(flags, epoch, tid)
        if threads > 1 and scheme == 1:
            store_release(flags, tid, k + 1)
    return polls


def _t_store(fp, st, a, out):  # pragma: no cover - compiled
    for i in range(a.size):
        out[i] = o_store(a[i], fp, st)


#: templates compiled next to each system's block_rhs, in this order
KERNEL_TEMPLATES = (_sign, _t_view, _t_write, _t_stage, _t_run, _t_store)

_MEMO: dict[str, Any] = {}


def _module_source(source: str, cache: bool, native: bool = False) -> str:
    deco = f"@njit(cache={cache}, nogil=True, error_model='numpy')"
    if native:
        arith = ("from sdpkit.parallel._arith import n_store as o_store, n_add as o_add, n_sub as o_sub, "
                 "n_mul as o_mul, n_div as o_div, n_sqrt as o_sqrt")
    else:
        arith = "from sdpkit.parallel._arith import o_store, o_add, o_sub, o_mul, o_div, o_sqrt"
    lines = [
        "# generated by sdpkit.parallel: a system's block_rhs and the block loops",
        "import math",
        "import numpy as np",
        "from numba import njit",
        arith,
        "from sdpkit.parallel._sync import wait_at_least, store_release",
        "",
        deco,
        source.strip(),
        "",
    ]
    for t in KERNEL_TEMPLATES:
        lines += ["", deco, textwrap.dedent(inspect.getsource(t)).strip(), ""]
    return "\n".join(lines) + "\n"


def compiled(source: str, native: bool = False) -> Any:
    """The compiled module (``block_rhs`` and the ``_t_*`` loops) of a system's source.

    The generated module is written to the model cache folder (:mod:`sdpkit._jitcache`:
    ``$SDPKIT_CACHE_DIR``; ``SDPKIT_NO_CACHE=1`` compiles in memory) so that numba's disk
    cache serves the next process; memoized per process. ``native``: the build with plain
    float64 operators (no per-operation format test), used for native-float64 runs.
    """
    import numba

    from .._jitcache import generated_module
    from . import _arith, _sync

    full = _module_source(source, cache=True, native=native)
    deps = inspect.getsource(_arith) + inspect.getsource(_sync)  # numba's cache does not track these
    key = hashlib.sha256((full + deps + numba.__version__ + np.__version__).encode()).hexdigest()[:20]
    mod = _MEMO.get(key)
    if mod is not None:
        return mod
    # the one loader of generated modules: mode 0700 folder, refused if another user owns
    # or can write it (the files are imported code), in memory when caching is off
    mod = generated_module("par", key, full, memory_source=_module_source(source, cache=False, native=native))
    if len(_MEMO) > 32:
        _MEMO.clear()
    _MEMO[key] = mod
    return mod
