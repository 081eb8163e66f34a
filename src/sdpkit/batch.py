"""Batched simulation: many input signals through one model, or many models of one
structure, in one compiled call.

Layout (batch axis last, as the lane axis of the compiled loop):

- one model with ``m`` inputs: ``u`` of shape ``(N, b)`` when ``m == 1`` (``(N, 1)`` is
  one run, as before), ``(N, m, b)`` in general;
- :func:`simulate_batch` over ``b`` models: ``u`` of shape ``(N,)`` / ``(N, m)`` (the same
  input for every model) or ``(N, b)`` / ``(N, m, b)`` (one per model).

Outputs: ``y`` is ``(N, b)`` when the model has one output, else ``(N, p, b)``.

Every lane takes the path its one-by-one :meth:`DiscreteModel.simulate` would take — the
same start-up, the second-order sections for a long SISO run from rest where that lane's
own check shows them equal to the state space, else the state space — and the state-space
loop does each lane's arithmetic in the same order as the one-lane loop, so a batch equals
the runs one by one to the last bit (tests/core/test_batch.py).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import integration as integ
from ._repr import notebook_repr
from ._stepping import SimState, _history_state, _startup_steps, initial_state
from .model import SOS_MIN_SAMPLES

__all__ = ["BatchResponse", "simulate_batch", "simulate_lanes"]

#: lanes x samples x (order + inputs + outputs) above which a batch is refused before
#: allocating (about 2 GB of float64 working arrays)
MAX_BATCH_VALUES = 250_000_000


@notebook_repr
@dataclass(frozen=True, eq=False)
class BatchResponse:
    """Responses of ``b`` lanes: ``t`` (N,), ``y`` (N, b) or (N, p, b), ``u`` as given.

    ``diverged_at[l]`` is lane l's first sample outside the finite range, or -1;
    ``final_states[l]`` continues lane l (``simulate(u2, state=r.final_states)`` continues
    the whole batch). ``x`` (N, n, b) when ``states=True``. ``lane(l)`` is one lane as a
    :class:`~sdpkit.DiscreteResponse`.
    """

    t: np.ndarray
    y: np.ndarray
    x: np.ndarray | None
    u: np.ndarray
    method: str
    T: Any
    diverged_at: np.ndarray
    final_states: tuple

    @property
    def lanes(self) -> int:
        return int(self.diverged_at.size)

    @property
    def diverged(self) -> np.ndarray:
        return self.diverged_at >= 0

    def lane(self, i: int):
        from .model import DiscreteResponse

        if not -self.lanes <= i < self.lanes:
            raise IndexError(f"lane {i} is out of range for a batch of {self.lanes}")
        y = self.y[..., i]
        u = self.u[..., i] if self.u.ndim > 1 and self.u.shape[-1] == self.lanes else self.u
        T = float(np.asarray(self.T).reshape(-1)[i if np.ndim(self.T) else 0])
        bad = int(self.diverged_at[i])
        x = None if self.x is None else self.x[..., i]
        return DiscreteResponse(t=self.t if self.t.ndim == 1 else self.t[:, i], y=y, x=x, u=u,
                                method=self.method, T=T, diverged_at=None if bad < 0 else bad,
                                final_state=self.final_states[i])

    def __len__(self) -> int:
        return self.lanes

    def __repr__(self) -> str:
        nd = int(np.count_nonzero(self.diverged))
        return (f"<BatchResponse {self.method} lanes={self.lanes} samples={len(self.t)}"
                f"{f' diverged={nd}' if nd else ''}>")


def _lanes_input(U: Any, model, b: int | None, what: str) -> np.ndarray:
    """``U`` as (N, m, b) (b from U unless given: then U may be shared); the size is
    checked before anything is allocated."""
    m = model.B.shape[1]
    shape = np.shape(U)
    lanes = b if b is not None else (shape[-1] if len(shape) >= 2 else 1)
    if lanes < 1:
        raise ValueError(f"{what}: a batch needs at least one lane (the last axis), got shape {shape}")
    _check_size(shape[0] if shape else 0, int(lanes), model)
    U = np.asarray(U, dtype=float)
    if U.ndim == 1:
        if m != 1:
            raise ValueError(f"{what}: a model with {m} inputs needs samples of shape (N, {m}) or (N, {m}, b)")
        U = U.reshape(-1, 1, 1)
    elif U.ndim == 2:
        if m == 1:
            U = U.reshape(U.shape[0], 1, U.shape[1])
        elif U.shape[1] == m and b is not None:
            U = U.reshape(U.shape[0], m, 1)
        else:
            raise ValueError(f"{what}: a model with {m} inputs takes batched samples of shape (N, {m}, b), "
                             f"got {U.shape}")
    elif U.ndim != 3 or U.shape[1] != m:
        raise ValueError(f"{what}: batched samples must have shape (N, b) for one input or (N, {m}, b), got {U.shape}")
    if b is not None and U.shape[2] not in (1, b):
        raise ValueError(f"{what}: {U.shape[2]} input lanes for {b} models (give one shared input or one per model)")
    if b is not None and U.shape[2] == 1 and b > 1:
        U = np.broadcast_to(U, (U.shape[0], m, b))
    # a finite sum means every sample is finite (an inf or a NaN makes the sum non-finite);
    # only a sum that overflowed needs the sample-by-sample look
    with np.errstate(over="ignore", invalid="ignore"):
        total = np.sum(U)
    if not np.isfinite(total) and not np.all(np.isfinite(U)):
        raise ValueError("input samples contain non-finite values")
    return np.ascontiguousarray(U)


def _check_size(N: int, b: int, model) -> None:
    n, m, p = model.order, model.B.shape[1], model.C.shape[0]
    need = N * b * (n + m + p + 1)
    if need > MAX_BATCH_VALUES:
        raise ValueError(f"a batch of {b} lanes x {N} samples needs {need:,} values; at most "
                         f"{MAX_BATCH_VALUES:,} (split the batch)")


def _start(models, U: np.ndarray, x0s, startup, states):
    """Initial states per lane, the start-up frames of multistep models run per lane.

    Returns ``(sts, starts, done)``: each lane's state after ``done`` samples (the same for
    all lanes: the start-up length) and, for lanes that ran start-up frames, their outputs
    and plant states (``starts[lane] = (Y, X)``). Lanes of one model from one initial state
    share one state object (no per-lane work).
    """
    from ._startup_kernels import maps_of

    b, N = U.shape[2], U.shape[0]
    sts: list = []
    starts: dict = {}
    done = 0
    shared = None
    for lane in range(b):
        model = models[lane]
        if states is not None:
            st = states[lane]
        elif shared is not None and model is models[0] and x0s[lane] is x0s[0]:
            st = shared
        else:
            st = initial_state(model, x0s[lane], startup, None)
            if lane == 0 and st.kind == "state":
                shared = st
        if st.kind == "startup":
            used = 0
            Ul = U[:, :, lane]
            mp = maps_of(model, st.startup)
            if st.startup in ("rk4", "euler"):
                t = (st.k + np.arange(N)) * model.T
                Yl, st, used = _startup_steps(model, st, Ul, t, None, mp)
                Xl = np.full((used, model.order), np.nan)
                Xl[:, :model.history.n] = np.asarray(st.xs)[st.k - used:st.k]
                starts[lane] = (Yl, Xl)
            if not st.diverged and used < N:
                st = _history_state(model, st, Ul[used], mp)
            done = used
        sts.append(st)
    return sts, starts, done


def _startup_lanes(models, U: np.ndarray, x0s, su: str, Y: np.ndarray, X, bad: np.ndarray, special: dict):
    """Every lane from a plant state x(0) through its model's start-up, compiled over the
    lanes of each model (:mod:`sdpkit._startup_kernels`; one-by-one runs the same kernel on
    one lane). Fills the start-up frames of ``Y``/``X``, marks lanes that diverged in
    ``bad``/``special`` (as one by one: at the end of the start-up); returns ``(X0 (order,
    b), done)``, X0 None when the start-up outlasts the samples (every lane then special)."""
    from ._startup_kernels import build_state, maps_of, run_frames

    model = models[0]
    lay = model.history
    N, m, b = U.shape
    H = lay.startup_steps if su in ("rk4", "euler") else 0
    F = min(H, N)
    sts0 = {}
    for lane, x in enumerate(x0s):  # checked and read once per distinct x0
        if id(x) not in sts0:
            sts0[id(x)] = initial_state(models[lane], x, su, None)
    XP = np.stack([np.asarray(sts0[id(x)].xs, dtype=float)[0] for x in x0s], axis=1)
    X0 = np.empty((model.order, b)) if F < N else None
    groups: dict = {}
    for lane, md in enumerate(models):
        groups.setdefault(id(md), (md, []))[1].append(lane)
    for md, lanes in groups.values():
        idx: Any = slice(None) if len(lanes) == b else np.asarray(lanes)
        maps = maps_of(md, su)
        XPg = XP[:, idx]
        XS = np.empty((0, lay.n, XPg.shape[1]))
        FS = XS
        gone = np.zeros(XPg.shape[1], dtype=bool)
        if F:
            Yf, XS, FS, gone = run_frames(maps, XPg, U[:F][:, :, idx])
            Y[:F, :, idx] = Yf
            if X is not None:
                Xf = np.full((F, model.order, XPg.shape[1]), np.nan)
                Xf[:, :lay.n] = np.concatenate([XPg[None], XS[:F - 1]])
                X[:F, :, idx] = Xf
        XSall = np.concatenate([XPg[None], XS])
        if X0 is not None:
            X0[:, idx] = build_state(maps, su, XSall, FS, F, U[F][:, idx])
        for j in (range(len(lanes)) if X0 is None else np.nonzero(gone)[0]):
            lane = lanes[j]
            special[lane] = SimState("startup", np.zeros(model.order), F, md.T, md.method, su,
                                     xs=XSall[:, :, j], fs=FS[:, :, j], diverged=bool(gone[j]))
            if gone[j]:
                bad[lane] = F
    return X0, F


class _Finals(Sequence):
    """The lanes' final states (a sequence of :class:`SimState`), made on first access.

    ``batch_finals``: ``(X (n, b), k)`` when every lane ended on the state space at sample
    ``k`` (a continuation then starts from ``X`` without making a state per lane), else None.
    """

    def __init__(self, make, b: int, whole=None, meta=None):
        self._make, self._b = make, b
        self._cache: dict[int, SimState] = {}
        self.batch_finals = whole
        self.meta = meta  # (periods (b,), method, startup) of the lanes

    def __len__(self) -> int:
        return self._b

    def __getitem__(self, i):
        if isinstance(i, slice):
            return tuple(self[j] for j in range(*i.indices(self._b)))
        if not -self._b <= i < self._b:
            raise IndexError(f"lane {i} is out of range for a batch of {self._b}")
        i %= self._b
        if i not in self._cache:
            self._cache[i] = self._make(i)
        return self._cache[i]

    def __iter__(self):
        return (self[i] for i in range(self._b))

    def __eq__(self, other) -> bool:
        return isinstance(other, Sequence) and len(other) == self._b and all(a == b for a, b in zip(self, other))

    __hash__ = None  # type: ignore[assignment]

    def __repr__(self) -> str:
        return f"<{self._b} final states>"


def _uniform(models, x0s, startup, states):
    """``(X0 (n, b), k0)`` when every lane starts on the state space at one sample with
    nothing to do per lane (from rest or x0 without a start-up, or continuing a batch that
    ended on the state space), else None."""
    model = models[0]
    b = len(models)
    if states is not None:
        fin = getattr(states, "batch_finals", None)
        if fin is None:
            return None
        X, k0 = fin
        return X, k0
    st = initial_state(model, x0s[0], startup, None)
    if st.kind != "state":
        return None
    if all(x is x0s[0] for x in x0s):
        X0 = np.repeat(np.asarray(st.x, dtype=float).reshape(-1, 1), b, axis=1)
    else:
        X0 = np.stack([np.asarray(initial_state(model, x, startup, None).x, dtype=float) for x in x0s], axis=1)
    return X0, 0


def _run(models, U: np.ndarray, x0s, startup, keep: bool, states, shared: bool):
    from . import _batch_kernels as bk
    from . import kernels

    model = models[0]
    N, m, b = U.shape
    n, p = model.order, model.C.shape[0]
    su = _startup_of_lanes(model, startup, states)
    for st in (states if states is not None and getattr(states, "batch_finals", None) is None else ()):
        if st.diverged:
            raise ValueError("the simulation diverged; its state cannot be continued")
    Y = np.empty((N, p, b))
    X = np.empty((N, n, b)) if keep else None
    bad = np.full(b, -1, dtype=np.int64)
    special: dict = {}  # lane -> its final state, for lanes not on the batched loop
    sts: Any = None
    X0: Any = None
    uni = _uniform(models, x0s, startup, states)
    if uni is not None:
        X0, k0 = uni
        done = 0
        ss_lanes = list(range(b))
    elif states is None:  # every lane through the start-up of a multistep model
        X0, done = _startup_lanes(models, U, x0s, su, Y, X, bad, special)
        k0 = 0
        ss_lanes = [lane for lane in range(b) if lane not in special]
        if X0 is not None and len(ss_lanes) < b:
            X0 = X0[:, ss_lanes]
    else:
        sts, starts, done = _start(models, U, x0s, startup, states)
        k0 = sts[0].k - done if sts else 0
        for lane, (Yl, Xl) in starts.items():
            Y[:done, :, lane] = Yl
            if X is not None:
                X[:done, :, lane] = Xl
        ss_lanes = []
        for lane in range(b):
            st = sts[lane]
            if st.diverged:
                bad[lane] = st.k
                special[lane] = st
            elif N - done == 0 or st.kind != "state":
                special[lane] = st
            else:
                ss_lanes.append(lane)
    rest = N - done
    # a long SISO run from rest goes on the sections where that lane's check allows
    # (exactly as the one-by-one run would); a lane continuing on sections stays there
    if rest >= SOS_MIN_SAMPLES and model.is_siso and not keep:
        ok_of = {id(md): md._fast_path_ok() for md in models}
        sos_ok = [ok_of[id(md)] for md in models]
        keep_ss = []
        for j, lane in enumerate(ss_lanes):
            mdl = models[lane]
            x = X0[:, j] if X0 is not None else np.asarray(sts[lane].x)
            if (sos_ok[lane] and k0 + done == 0 and not np.any(x)
                    and (fast := mdl._fast_run(U[done:, :, lane])) is not None):
                y, bb, zz = fast
                Y[done:, 0, lane] = y
                special[lane] = SimState("sos", zz, done + rest, mdl.T, mdl.method, su, diverged=bb >= 0)
                if bb >= 0:
                    bad[lane] = done + int(bb)
            else:
                keep_ss.append(lane)
        if X0 is not None and len(keep_ss) < len(ss_lanes):
            X0 = X0[:, keep_ss]
        ss_lanes = keep_ss
    for lane, st in list(special.items()) if sts is not None else ():
        if st.kind == "sos" and not st.diverged and st.k == k0 + done and rest:  # continuing on the sections
            mdl = models[lane]
            zz = np.array(st.x)
            y, bb = kernels.sos_filter_state(np.ascontiguousarray(mdl.sos), np.ascontiguousarray(U[done:, 0, lane]), zz)
            Y[done:, 0, lane] = y
            special[lane] = SimState("sos", zz, st.k + rest, mdl.T, mdl.method, st.startup, diverged=bb >= 0)
            if bb >= 0:
                bad[lane] = done + int(bb)
    pos: dict = {}
    xout = np.empty((n, 0))
    if ss_lanes:
        every = len(ss_lanes) == b
        if X0 is None:
            X0 = np.stack([np.asarray(sts[i].x, dtype=float) for i in ss_lanes], axis=1)
        X0 = np.ascontiguousarray(X0, dtype=float)
        if every:
            Ul, Yl, Xl = U[done:], Y[done:], (X[done:] if X is not None else np.empty((0, n, b)))
        else:
            idx = np.asarray(ss_lanes)
            Ul = np.ascontiguousarray(U[done:][:, :, idx])
            Yl = np.empty((rest, p, len(idx)))
            Xl = np.empty((rest, n, len(idx))) if X is not None else np.empty((0, n, len(idx)))
        ptr, col, val, grp = bk.plan([model] if shared else [models[i] for i in ss_lanes], n, m)
        bb, xout = bk.ss_lanes(ptr, col, val, grp, Ul, X0, Yl, Xl, X is not None, bk.chunk_for(n, m, p, len(ss_lanes)))
        if not every:
            Y[done:, :, idx] = Yl
            if X is not None:
                X[done:, :, idx] = Xl
            hit = bb >= 0
            bad[idx[hit]] = done + bb[hit]
        else:
            hit = bb >= 0
            bad[hit] = done + bb[hit]
        pos = {lane: j for j, lane in enumerate(ss_lanes)}
    for lane in np.nonzero(bad >= 0)[0]:  # NaN from the first bad sample on (start-up, sections)
        Y[bad[lane]:, :, lane] = np.nan
        if X is not None:
            X[bad[lane]:, :, lane] = np.nan
    k_end = k0 + N

    def make(lane: int) -> SimState:
        if lane in special:
            return special[lane]
        mdl = models[lane]
        return SimState("state", xout[:, pos[lane]].copy(), k_end, mdl.T, mdl.method, su,
                        diverged=bool(bad[lane] >= 0))

    whole = len(pos) == b and not np.any(bad >= 0)
    meta = (np.array([md.T for md in models]), model.method, su)
    return Y, X, bad, _Finals(make, b, (xout, k_end) if whole else None, meta), k0


def _startup_of_lanes(model, startup, states) -> str:
    if states is not None:
        fin = getattr(states, "batch_finals", None)
        return states[0].startup if fin is None else states.meta[2]
    from ._stepping import _startup_of

    return _startup_of(model, startup)


def _x0_lanes(model, x0: Any, b: int) -> list:
    if x0 is None:
        return [None] * b
    a = np.asarray(x0, dtype=float)
    if a.ndim == 2 and a.shape[1] == b and b > 1:
        return [a[:, i] for i in range(b)]
    return [a] * b


def simulate_lanes(model, u: Any, *, x0: Any = None, states: bool = False, startup: Any = None,
                   state: Any = None) -> BatchResponse:
    """``model.simulate`` for batched input samples (see the module docstring).

    ``x0``: None, one state for every lane, or (order, b) one per lane. ``state``: a
    :class:`BatchResponse`'s ``final_states`` (continues every lane).
    """
    U = _lanes_input(u, model, None, "simulate")
    b = U.shape[2]
    sts = _states_arg(state, b, [model] * b, x0, startup)
    Y, X, bad, finals, k0 = _run([model] * b, U, _x0_lanes(model, x0, b), startup, states, sts, shared=True)
    t = k0 + np.arange(U.shape[0], dtype=float)
    return _response(model.method, model.T, t * model.T, Y, X, np.asarray(u, dtype=float), bad, finals)


def simulate_batch(models, u: Any, *, x0: Any = None, states: bool = False, startup: Any = None,
                   state: Any = None) -> BatchResponse:
    """Simulate ``b`` models of one structure (same order, inputs, outputs and method) in
    one compiled call, each at its own ``T`` (a sweep's models over periods).

    ``u``: the same samples for every model, ``(N,)`` / ``(N, m)``, or one per model,
    ``(N, b)`` / ``(N, m, b)``; held over each model's own frame. Lane l equals
    ``models[l].simulate(u_l)`` to the last bit.
    """
    models = list(models)
    if not models:
        raise ValueError("simulate_batch needs at least one model")
    m0 = models[0]
    for i, md in enumerate(models):
        if (md.order, md.B.shape[1], md.C.shape[0]) != (m0.order, m0.B.shape[1], m0.C.shape[0]):
            raise ValueError(f"model {i} has order {md.order} with {md.B.shape[1]} inputs and {md.C.shape[0]} outputs; "
                             f"a batch needs one structure (model 0: order {m0.order}, {m0.B.shape[1]} inputs, "
                             f"{m0.C.shape[0]} outputs)")
        if md.method != m0.method:
            raise ValueError(f"model {i} is {md.method!r}, model 0 {m0.method!r}: a batch needs one method")
        if len(md.stages) != len(m0.stages):
            raise ValueError(f"model {i} has {len(md.stages)} input stages, model 0 {len(m0.stages)}")
    b = len(models)
    U = _lanes_input(u, m0, b, "simulate_batch")
    sts = _states_arg(state, b, models, x0, startup)
    Y, X, bad, finals, k0 = _run(models, U, _x0_lanes(m0, x0, b), startup, states, sts, shared=False)
    Ts = np.array([md.T for md in models])
    k = k0 + np.arange(U.shape[0], dtype=float)
    # one time axis when every model has the same period, else (N, b)
    t = k * Ts[0] if np.all(Ts == Ts[0]) else k[:, None] * Ts[None, :]
    return _response(m0.method, Ts, t, Y, X, np.asarray(u, dtype=float), bad, finals)


def _states_arg(state, b: int, models, x0, startup):
    if state is None:
        return None
    if x0 is not None:
        raise ValueError("give either state= (to continue a run) or x0=, not both")
    if isinstance(state, BatchResponse):
        state = state.final_states
    if isinstance(state, _Finals) and state.batch_finals is not None and len(state) == b:
        Ts, method, su = state.meta
        for md, T in zip(models, Ts):
            if T != md.T or method != md.method:
                raise ValueError(f"a state belongs to a {method!r} model at T = {T:g}, "
                                 f"not this {md.method!r} model at T = {md.T:g}")
        if startup is not None and integ.resolve_startup(startup) != su:
            raise ValueError(f"the state was started with startup={su!r}; a continuation keeps it")
        return state
    sts = tuple(state)
    if len(sts) != b or not all(isinstance(s, SimState) for s in sts):
        raise ValueError(f"state must be the {b} final_states of a batch of {b} lanes")
    if len({s.k for s in sts}) != 1:
        raise ValueError("the lanes' states stand at different samples")
    for md, s in zip(models, sts):
        if s.T != md.T or s.method != md.method:
            raise ValueError(f"a state belongs to a {s.method!r} model at T = {s.T:g}, "
                             f"not this {md.method!r} model at T = {md.T:g}")
        if startup is not None and integ.resolve_startup(startup) != s.startup:
            raise ValueError(f"the state was started with startup={s.startup!r}; a continuation keeps it")
    return sts


def _response(method, T, t, Y, X, u, bad, finals) -> BatchResponse:
    y = Y[:, 0, :] if Y.shape[1] == 1 else Y
    return BatchResponse(t=t, y=y, x=X, u=u, method=method, T=T, diverged_at=bad, final_states=finals)
