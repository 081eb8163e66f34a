"""Continuation state and the frame-by-frame stepper of the nonlinear simulator.

A :class:`NonlinearState` is everything the loops of :mod:`sdpkit.nonlinear._loops`
need to go on: the state, the past states a multistep formula reads, the derivative
history and the absolute frame index (which also says how far the start-up got). Every
:func:`~sdpkit.nonlinear.simulate` run that completes returns one as ``final_state``;
``simulate(..., state=r.final_state)`` continues the run with the same operations in the
same order, so a chunked run equals one run bit for bit.

:class:`NonlinearStepper` (``model.stepper(method, T)``) advances one frame per
:meth:`~NonlinearStepper.step` call through the same compiled loop (a small buffer, no
per-frame allocation of the trajectory), for frame-by-frame and real-time use.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .. import integration as integ
from .._repr import notebook_repr
from . import _loops

__all__ = ["NonlinearState", "NonlinearStepper", "check_T"]


def check_T(T: Any) -> float:
    """``T`` as a positive finite float (``ValueError`` naming the valid range)."""
    if T is None:
        raise ValueError("give the frame time T (seconds)")
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise ValueError(f"T must be a positive number of seconds, got {T!r}") from None
    if not (T > 0 and math.isfinite(T)):
        raise ValueError(f"T must be a positive number of seconds, got {T!r}")
    return T


def _frozen(a: Any, shape: tuple[int, ...] | None = None) -> np.ndarray:
    v = np.array(a, dtype=float)
    if shape is not None:
        v = v.reshape(shape)
    v.setflags(write=False)
    return v


@notebook_repr
@dataclass(frozen=True, eq=False)
class NonlinearState:
    """Where a nonlinear run stands after frame ``k`` (time ``k T``).

    ``x`` is the state, ``past`` the states of the frames before it that the method's
    formula reads (oldest first; ``min(k, rows)`` of them), ``history`` the derivative
    history (row ``j`` = ``x'(k - 1 - j)`` once frame ``k`` has been evaluated; zero rows
    before the start-up filled them), ``method``/``startup``/``T`` the run it belongs to.
    """

    x: np.ndarray
    past: np.ndarray
    history: np.ndarray
    k: int
    method: str
    startup: str
    T: float

    def __post_init__(self) -> None:
        x = _frozen(self.x).ravel()
        x.setflags(write=False)
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "past", _frozen(self.past, (-1, x.size)))
        object.__setattr__(self, "history", _frozen(self.history, (-1, x.size)))
        if int(self.k) != self.k or self.k < 0:
            raise ValueError(f"k must be a frame index >= 0, got {self.k!r}")
        object.__setattr__(self, "k", int(self.k))
        object.__setattr__(self, "T", float(self.T))

    @property
    def t(self) -> float:
        """The time of the state, ``k T`` (s)."""
        return self.k * self.T

    @classmethod
    def initial(cls, model: Any, method: Any, T: float, *, startup: Any = None, x0: Any = None) -> "NonlinearState":
        """The state at frame 0: ``x0`` (default the model's initial state), no history."""
        m = integ.get(method)
        su = integ.resolve_startup(startup)
        T = check_T(T)
        nx = model.n_states
        x = np.array(model.initial if x0 is None else x0, dtype=float).ravel()
        if x.size != nx:
            raise ValueError(f"x0 must have {nx} values (states {list(model.states)}), got {x.size}")
        pl = _loops.plan(m)
        return cls(x, np.zeros((0, nx)), np.zeros((pl.f_rows, nx)), 0, m.name, su, T)

    def check(self, model: Any, method: Any, T: float, startup: str) -> None:
        """Refuse to continue with another method, start-up, frame time or model size."""
        name = integ.get(method).name
        if name != self.method:
            raise ValueError(f"state= is from a run of {self.method!r}, not {name!r}")
        if startup != self.startup:
            raise ValueError(f"state= is from a run with startup {self.startup!r}, not {startup!r}")
        if abs(T - self.T) > 1e-12 * self.T:
            raise ValueError(f"state= is from a run at T = {self.T:g} s, not T = {T:g} s")
        if self.x.size != model.n_states:
            raise ValueError(f"state= has {self.x.size} states, the model {model.n_states}")


def _buffers(st: NonlinearState, L: int, nu: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    p = st.past.shape[0]
    nx = st.x.size
    X = np.full((p + L + 1, nx), np.nan)
    X[:p] = st.past
    X[p] = st.x
    U = np.zeros((p + L + 1, nu))
    F = np.array(st.history, dtype=float)
    return X, U, F, p


def advance(model: Any, m: Any, st: NonlinearState, U: np.ndarray) -> tuple[np.ndarray, int, int, NonlinearState | None]:
    """Run ``U`` (``L + 1`` rows aligned with the frames ``st.k .. st.k + L``; the last row
    is not used by a step) from ``st``: ``(X, last_good, evaluations, final_state)``,
    ``X`` the ``L + 1`` states from ``st.x`` on, ``final_state`` None for an aborted run."""
    L = U.shape[0] - 1
    pl = _loops.plan(m)
    Xb, Ub, F, p = _buffers(st, L, U.shape[1])
    Ub[p:] = U
    cnt = np.zeros(1, dtype=np.int64)
    good = _loops.run(model.kernels, pl, Xb, F, p, st.k, Ub, np.ascontiguousarray(model.parameter_vector, dtype=float),
                      st.T, integ.startup_code(st.startup), model.lower, model.upper, cnt)
    X = Xb[p:]
    last = good - p
    final = None
    if last == L:
        k = st.k + L
        q = min(k, pl.past_rows)
        final = NonlinearState(Xb[-1], Xb[Xb.shape[0] - 1 - q:Xb.shape[0] - 1], F, k, st.method, st.startup, st.T)
    return X, last, int(cnt[0]), final


class NonlinearStepper:
    """Frame-by-frame simulation of a nonlinear model (``model.stepper(method, T)``).

    ``step(u)`` holds the input ``u`` over one frame and returns the state at the end of
    it; ``reset(x0=None)`` goes back to frame 0; ``state`` is the
    :class:`NonlinearState` (assignable, e.g. a ``simulate(...).final_state``). A step that
    leaves the model's limits (or an implicit step that does not converge) raises
    ``ValueError``; the stepper then needs ``reset``. The steps are those of
    :func:`~sdpkit.nonlinear.simulate`, bit for bit.

    A frame is one compiled call (the loop's driver, ``_loops._k_drive_*``, on the two
    packed buffers of :func:`._loops.pack`): a contiguous, writeable float64 ``u`` of the
    input's length passes through as it is; anything else is copied first (so that the
    call always has the one compiled type).
    """

    def __init__(self, model: Any, method: Any, T: float, *, startup: Any = None, x0: Any = None):
        self.model = model
        self._m = integ.get(method)
        self._plan = _loops.plan(self._m)
        self._startup = integ.resolve_startup(startup)
        self._T = check_T(T)
        self._lo = np.ascontiguousarray(model.lower, dtype=float)
        self._hi = np.ascontiguousarray(model.upper, dtype=float)
        self._nu = len(model.inputs)
        self._u_nominal = np.array(model.nominal_inputs, dtype=float)  # writeable: one compiled type
        self._kernel = getattr(model.kernels, _loops.DRIVERS[self._plan.kind])
        self._P = np.ascontiguousarray(model.parameter_vector, dtype=float)
        self._out = np.empty(model.n_states)
        self._S = np.zeros(7, dtype=np.int64)  # S[6]: the evaluations, kept over state changes
        self.reset(x0)

    def reset(self, x0: Any = None) -> None:
        """Back to frame 0 at ``x0`` (default the model's initial state)."""
        self.state = NonlinearState.initial(self.model, self._m, self._T, startup=self._startup, x0=x0)

    @property
    def state(self) -> NonlinearState:
        p = int(self._S[4])
        return NonlinearState(self._X[p], self._X[:p], self._F, int(self._S[5]), self._m.name, self._startup, self._T)

    @state.setter
    def state(self, st: NonlinearState) -> None:
        if not isinstance(st, NonlinearState):
            raise TypeError(f"state must be a NonlinearState, got {type(st).__name__}")
        st.check(self.model, self._m, self._T, self._startup)
        nx, nu = self.model.n_states, self._nu
        X = np.full((self._plan.past_rows + 2, nx), np.nan)
        p = st.past.shape[0]
        X[:p] = st.past
        X[p] = st.x
        self._W, self._S, (self._X, self._F, _) = _loops.pack(
            self._plan, X, np.array(st.history, dtype=float), np.zeros((X.shape[0], nu)), self._P, self._T,
            integ.startup_code(self._startup), self._lo, self._hi, p, st.k, self.evaluations, step=True)
        self._failed = False

    @property
    def k(self) -> int:
        """Frames advanced since frame 0."""
        return int(self._S[5])

    @property
    def t(self) -> float:
        return self.k * self._T

    @property
    def x(self) -> np.ndarray:
        """The current state (a copy)."""
        return self._X[self._S[4]].copy()

    def step(self, u: Any = None) -> np.ndarray:
        """Advance one frame with the input ``u`` held (default the model's nominal inputs)."""
        if self._failed:
            raise ValueError("the run was aborted (a state left its limits); call reset() first")
        if u is None:
            u = self._u_nominal
        elif not (type(u) is np.ndarray and u.dtype == np.float64 and u.ndim == 1 and u.size == self._nu
                  and u.flags.c_contiguous and u.flags.writeable):
            u = np.array(u, dtype=float).ravel()
            if u.size != self._nu:
                raise ValueError(f"u must have {self._nu} values (inputs {list(self.model.inputs)}), got {u.size}")
        if not self._kernel(self._W, self._S, u, self._out):
            self._failed = True
            x = self._X[self._S[4] + 1]
            which = [s for s, v, lo, hi in zip(self.model.states, x, self._lo, self._hi)
                     if not (np.isfinite(v) and lo <= v <= hi)]
            what = ", ".join(which) or "the implicit step (Newton did not converge)"
            raise ValueError(f"step at t = {self.t:g} s aborted: {what} non-finite or outside its limits")
        return self._out.copy()

    @property
    def evaluations(self) -> int:
        """Right-hand-side evaluations since construction."""
        return int(self._S[6])
