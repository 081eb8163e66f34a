"""Simulation of a :class:`~sdpkit.DiscreteModel` as a state machine.

One engine serves :meth:`DiscreteModel.simulate` and :class:`Stepper`:

- **start-up** of models with a multistep history (``model.history``, a
  :class:`~sdpkit.integration.HistoryLayout`): ``startup="rk4"`` / ``"euler"`` take the
  first ``H`` frames with classical RK4 / forward Euler on the continuous plant and then
  build the model state from the history so computed; ``"zero"`` and ``"repeat"`` build
  the state at k = 0 (see docs/integration.md);
- **running**: the compiled state-space loop (:func:`sdpkit.kernels.ss_filter_final`),
  or for long SISO runs from rest the second-order sections
  (:func:`sdpkit.kernels.sos_filter_state`);
- **continuation**: every run ends in a :class:`SimState` (``response.final_state``);
  ``simulate(u, state=s)`` and ``Stepper`` continue from it with the same arithmetic,
  so a run split into pieces equals the whole run.

Inputs: an sdpkit signal is sampled at ``k T`` (and, for Runge-Kutta methods and the RK4
start-up, at the stage times ``(k + c) T``); an array of samples is an input held over
each frame (zero-order hold), which is also what a frame-by-frame :class:`Stepper` sees.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, cast

import numpy as np

from . import integration as integ
from ._frozen import freeze
from ._repr import notebook_repr
from .signals import Signal

__all__ = ["SimState", "Stepper", "simulate_model"]




@notebook_repr
@dataclass(frozen=True, eq=False)
class SimState:
    """Where a simulation stands before sample ``k`` (time ``k T``): enough to continue it.

    ``kind`` is ``"state"`` (``x``: the model's state vector), ``"sos"`` (``x``: the
    delay lines of the second-order sections, sections x 2) or ``"startup"`` (a
    self-start under way: ``xs`` the plant states x(0..j), ``fs`` the derivatives
    f(0..j-1), j < H). ``diverged`` marks the state of a run that left the finite
    range (it cannot be continued).
    """

    kind: str
    x: np.ndarray
    k: int
    T: float
    method: str
    startup: str
    xs: np.ndarray | None = None
    fs: np.ndarray | None = None
    diverged: bool = False

    def __post_init__(self) -> None:
        freeze(self, ("x", "xs", "fs"), float)

    @property
    def t(self) -> float:
        """Time of the next sample, ``k T`` (s)."""
        return self.k * self.T

    @classmethod
    def of(cls, model, x: Any = None) -> "SimState":
        """The model state ``x`` (default zero) at t = 0, with no start-up.

        ``model.simulate(u, state=SimState.of(model))`` is the response of the model's
        transfer function from rest (the z-transform convention, for multistep models
        too: every sequence zero before t = 0).
        """
        xv = np.zeros(model.order) if x is None else np.asarray(x, dtype=float).reshape(-1)
        if xv.size != model.order or not np.all(np.isfinite(xv)):
            raise ValueError(f"the model state must be {model.order} finite values")
        return cls("state", xv, 0, model.T, model.method, _startup_of(model, None))


# ------------------------------------------------------------------ input handling


def _is_signals(u: Any) -> bool:
    return isinstance(u, Signal) or (isinstance(u, (list, tuple)) and len(u) > 0 and isinstance(u[0], Signal))


def _inputs(model, u: Any, t_final: Any, k0: int):
    """``(t, U, sigs)`` for samples k0, k0 + 1, ... (U is (N, m); t is None for held samples)."""
    m = model.B.shape[1]
    T = model.T
    if _is_signals(u):
        if t_final is None:
            raise ValueError("simulating a signal needs t_final (seconds)")
        from .reference import time_grid

        sigs = [u] if isinstance(u, Signal) else list(u)
        if len(sigs) != m:
            raise ValueError(f"the model has {m} inputs but {len(sigs)} signals were given")
        n_total = time_grid(T, t_final).size
        if n_total <= k0:
            raise ValueError(f"t_final = {t_final} s is not after the state's time {k0 * T:g} s")
        t = np.arange(k0, n_total, dtype=float)
        t *= T
        U = np.column_stack([s(t) for s in sigs]).astype(float)
        if not np.all(np.isfinite(U)):
            raise ValueError("the input signal has non-finite values")
        return t, U, sigs
    U = np.ascontiguousarray(u, dtype=float)
    if U.ndim == 1:
        U = U.reshape(-1, 1)
    if U.ndim != 2 or U.shape[1] != m:
        raise ValueError(f"input samples must have shape (N,) or (N, {m}), got {np.shape(u)}")
    if not np.all(np.isfinite(U)):
        raise ValueError("input samples contain non-finite values")
    return None, U, None  # held samples: the times are needed only by the response (TimeGrid)


def _at(sigs, t: np.ndarray) -> np.ndarray:
    return np.column_stack([s(t) for s in sigs]).astype(float)


# ------------------------------------------------------------------ start-up


def _plant(model):
    sys = model.system
    if sys is None:  # pragma: no cover - multistep models always carry their plant
        raise ValueError("this model has no continuous plant to start its history from")
    return sys.A, sys.B, sys.C, sys.D


def _startup_of(model, startup: Any) -> str:
    if startup is None:
        startup = model.options.get("startup")
    return integ.resolve_startup(startup)


def _needs_startup(model) -> bool:
    lay = model.history
    return lay is not None and (lay.startup_steps > 0 or lay.method.implicit)


def initial_state(model, x0: Any, startup: Any, u0: np.ndarray | None) -> SimState:
    """The state before sample 0: from rest (``x0=None``), a plant state or a model state.

    ``x0`` of the model's order is the model state itself (history included); of the
    plant's order (multistep models) it is the continuous state x(0), and ``startup``
    supplies the history. ``u0`` (the first input sample) is needed by ``"repeat"`` and
    by implicit formulas; None means the state is built lazily at the first sample.
    """
    su = _startup_of(model, startup)
    n = model.order
    lay = model.history
    if x0 is not None:
        x0 = np.asarray(x0, dtype=float).reshape(-1)
        if not np.all(np.isfinite(x0)):
            raise ValueError("x0 must be finite")
    if not _needs_startup(model):
        if x0 is None:
            x0 = np.zeros(n)
        if x0.size != n:
            raise ValueError(f"x0 must have {n} values (the model's state), got {x0.size}")
        return SimState("state", x0, 0, model.T, model.method, su)
    if x0 is not None and x0.size == n and n != lay.n:
        return SimState("state", x0, 0, model.T, model.method, su)
    if x0 is None:
        x0 = np.zeros(lay.n)
    if x0.size != lay.n:
        raise ValueError(f"x0 must have {lay.n} values (the plant's state) or {n} (the model's), got {x0.size}")
    return SimState("startup", np.zeros(n), 0, model.T, model.method, su, xs=x0.reshape(1, -1),
                    fs=np.zeros((0, lay.n)))


def _history_state(model, st: SimState, u_k: np.ndarray, maps=None) -> SimState:
    """The model state at sample ``st.k`` from a finished (or a zero/repeat) history
    (compiled: :func:`sdpkit._startup_kernels.build_state`, the exported C's arithmetic)."""
    from ._startup_kernels import build_state, maps_of

    maps = maps or maps_of(model, st.startup)
    xs, fs = np.asarray(st.xs), np.asarray(st.fs)
    xd = build_state(maps, st.startup, xs[:, :, None], fs[:, :, None], st.k, np.asarray(u_k, float).reshape(-1, 1))
    return SimState("state", xd[:, 0], st.k, model.T, model.method, st.startup)


def _startup_steps(model, st: SimState, U: np.ndarray, t: np.ndarray | None, sigs, maps=None):
    """Run self-start frames from ``st`` over the samples available; returns (Y, st, used)
    (compiled: :func:`sdpkit._startup_kernels.run_frames`, the exported C's arithmetic)."""
    from ._startup_kernels import maps_of, run_frames

    lay = model.history
    maps = maps or maps_of(model, st.startup)
    used = int(max(0, min(lay.startup_steps - st.k, U.shape[0])))
    xs, fs = np.asarray(st.xs), np.asarray(st.fs).reshape(-1, lay.n)
    Uf = U[:used, :, None]
    Ust = None
    if sigs is not None and t is not None and maps.rk and any(c != 0 for c in maps.cs):
        Ust = np.empty((used, len(maps.cs), U.shape[1], 1))
        for g, c in enumerate(maps.cs):
            Ust[:, g, :, 0] = U[:used] if c == 0 else _at(sigs, t[:used] + c * model.T)
    Y, XS, FS, bad = run_frames(maps, xs[-1].reshape(-1, 1), Uf, Ust)
    new = SimState("startup", st.x, st.k + used, model.T, model.method, st.startup,
                   xs=np.concatenate([xs, XS[:, :, 0]]), fs=np.concatenate([fs, FS[:, :, 0]]), diverged=bool(bad[0]))
    return Y[:, :, 0], new, used


# ------------------------------------------------------------------ the engine


def _stage_inputs(model, U: np.ndarray, t: np.ndarray | None, sigs):
    """``(Bs, Us)`` for the compiled loop: held inputs, or a signal at the stage times."""
    m = U.shape[1]
    if model.stages:
        cs = [c for c, _ in model.stages]
        Bs = np.stack([Bc for _, Bc in model.stages])
        Us = np.empty((U.shape[0], len(cs) + 1, m))
        Us[:, 0] = U
        for j, c in enumerate(cs):
            Us[:, 1 + j] = U if (sigs is None or c == 0) else _at(sigs, t + c * model.T)
        return np.ascontiguousarray(Bs), Us
    Us = np.empty((U.shape[0], 2, m))
    Us[:, 0] = U
    Us[:, 1] = U
    return np.ascontiguousarray(model.B.reshape(1, *model.B.shape)), Us


def advance(model, st: SimState, U: np.ndarray, t: np.ndarray | None, sigs, keep_states: bool, allow_sos: bool = False):
    """Simulate the samples ``U`` from ``st``: ``(Y, X or None, bad index or None, new state)``."""
    from . import kernels  # numba: compiled on first use
    if st.diverged:
        raise ValueError("the simulation diverged; its state cannot be continued")
    if st.T != model.T or st.method != model.method:
        raise ValueError(f"the state belongs to a {st.method!r} model at T = {st.T:g}, "
                         f"not this {model.method!r} model at T = {model.T:g}")
    N = U.shape[0]
    p = model.C.shape[0]
    Ys, Xs = [], []
    bad = None
    done = 0
    if st.kind == "startup":
        from ._startup_kernels import maps_of

        lay = model.history
        maps = maps_of(model, st.startup)  # once for the frames and the state built after them
        if st.startup in ("rk4", "euler"):
            Y0, st, used = _startup_steps(model, st, U, t, sigs, maps)
            if used:
                Ys.append(Y0)
                if keep_states:
                    xs = np.asarray(st.xs)
                    Xs.append(np.full((used, model.order), np.nan))
                    Xs[-1][:, :lay.n] = xs[st.k - used:st.k]
            done = used
            if st.diverged:
                bad = st.k
        if bad is None and done < N:
            st = _history_state(model, st, U[done], maps)
    if bad is None and done < N:
        rest = U[done:]
        if st.kind == "sos":
            z = np.array(st.x)
            y, b = kernels.sos_filter_state(np.ascontiguousarray(model.sos), np.ascontiguousarray(rest[:, 0]), z)
            Ys.append(y.reshape(-1, 1))
            st = SimState("sos", z, st.k + rest.shape[0], model.T, model.method, st.startup, diverged=b >= 0)
            if b >= 0:
                bad = done + int(b)
        elif (allow_sos and st.kind == "state" and st.k == 0 and not np.any(st.x) and model.is_siso
              and not keep_states and (fast := model._fast_run(rest)) is not None):
            y, b, z = fast  # the sections, where shown equal to the state space (model._fast_run)
            Ys.append(y.reshape(-1, 1))
            st = SimState("sos", z, st.k + rest.shape[0], model.T, model.method, st.startup, diverged=b >= 0)
            if b >= 0:
                bad = done + int(b)
        else:
            Bs, Us = _stage_inputs(model, rest, None if t is None else t[done:], sigs)
            if Bs.flags.writeable:  # read-only like the model's matrices: one compiled specialization
                Bs = Bs.view()
                Bs.flags.writeable = False
            x0 = np.array(st.x, dtype=float)
            xout = np.empty_like(x0)
            Y, X, b = kernels.ss_filter_final(model.A, Bs, model.C, model.D, Us, x0, xout)[:3]
            Ys.append(Y)
            if keep_states:
                Xs.append(X)
            st = SimState("state", xout, st.k + rest.shape[0], model.T, model.method, st.startup, diverged=b >= 0)
            if b >= 0:
                bad = done + int(b)
    Y = (Ys[0] if len(Ys) == 1 else np.concatenate(Ys)) if Ys else np.empty((0, p))  # one piece: no copy
    if Y.shape[0] < N:  # diverged during the start-up
        Y = np.vstack([Y, np.full((N - Y.shape[0], p), np.nan)])
    X = None
    if keep_states:
        X = np.concatenate(Xs) if Xs else np.empty((0, model.order))
        if X.shape[0] < N:
            X = np.vstack([X, np.full((N - X.shape[0], model.order), np.nan)])
    return Y, X, bad, st


def _is_batch(model, u: Any, state: Any) -> bool:
    """Batched samples: (N, b) for a one-input model (b > 1), (N, m, b), or a batch's states."""
    if state is not None and not isinstance(state, SimState):
        # a batch's final_states (any sequence of states), or the BatchResponse itself
        return hasattr(state, "__len__") or type(state).__name__ == "BatchResponse"
    if _is_signals(u) or state is not None:
        return False
    shape = np.shape(u)
    return len(shape) == 3 or (len(shape) == 2 and model.B.shape[1] == 1 and shape[1] != 1)


def simulate_model(model, u: Any, t_final: Any = None, *, x0: Any = None, states: bool = False,
                   startup: Any = None, state: SimState | None = None):
    """:meth:`DiscreteModel.simulate` (see there)."""
    from .model import DiscreteResponse

    if _is_batch(model, u, state):
        from .batch import simulate_lanes

        if t_final is not None:
            raise ValueError("t_final is for signals; batched input samples set the length themselves")
        return simulate_lanes(model, u, x0=x0, states=states, startup=startup, state=state)
    if state is not None:
        if x0 is not None:
            raise ValueError("give either state= (to continue a run) or x0=, not both")
        if not isinstance(state, SimState):
            raise TypeError(f"state must be a response's final_state (a SimState), got {type(state).__name__}")
        if startup is not None and integ.resolve_startup(startup) != state.startup:
            raise ValueError(f"the state was started with startup={state.startup!r}; a continuation keeps it")
        st = state
    else:
        st = initial_state(model, x0, startup, None)
    t, U, sigs = _inputs(model, u, t_final, st.k)
    Y, X, bad, final = advance(model, st, U, t, sigs, states, allow_sos=True)
    m = U.shape[1]
    y = Y[:, 0] if Y.shape[1] == 1 else Y
    uu = U[:, 0] if m == 1 else U
    from .model import TimeGrid

    # held samples: the times are made only when the response's t is read
    times = cast(np.ndarray, TimeGrid(st.k, U.shape[0], model.T)) if t is None else t
    return DiscreteResponse(t=times, y=y, x=X if states else None, u=uu, method=model.method, T=model.T,
                            diverged_at=bad, final_state=final)


class Stepper:
    """Frame-by-frame simulation of a :class:`~sdpkit.DiscreteModel`.

    ``step(u)`` takes the input sample u(k) (a number, or one value per input), returns
    y(k) (a float for one output, else an array) and advances to k + 1; ``reset(x0=None)``
    goes back to t = 0 (from rest, or from ``x0`` as in :meth:`DiscreteModel.simulate`);
    ``state`` is the :class:`SimState` (also accepted by ``simulate(..., state=)``).
    The input is held over each frame, so ``step`` agrees sample by sample with
    ``simulate`` given the same array of samples (it runs the same arithmetic).
    """

    def __init__(self, model, *, startup: Any = None, x0: Any = None):
        self.model = model
        self._startup = _startup_of(model, startup)
        self.reset(x0)

    def reset(self, x0: Any = None) -> None:
        self._state = initial_state(self.model, x0, self._startup, None)

    @property
    def state(self) -> SimState:
        return self._state

    @state.setter
    def state(self, st: SimState) -> None:
        if not isinstance(st, SimState):
            raise TypeError("state must be a SimState (a response's final_state)")
        if st.kind == "sos":
            raise ValueError("a state of second-order sections cannot be stepped; simulate it instead")
        self._state = st

    @property
    def k(self) -> int:
        return self._state.k

    def step(self, u: Any):
        m = self.model.B.shape[1]
        uk = np.asarray(u, dtype=float).reshape(-1)
        if uk.size != m:
            raise ValueError(f"step needs {m} input value(s), got {uk.size}")
        if not np.all(np.isfinite(uk)):
            raise ValueError("the input sample is not finite")
        U = uk.reshape(1, m)
        t = np.array([self._state.k * self.model.T])
        Y, _X, _bad, self._state = advance(self.model, self._state, U, t, None, False)
        y = Y[0]
        return float(y[0]) if y.size == 1 else y
