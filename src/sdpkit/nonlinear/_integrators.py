"""Fixed-step integrators for nonlinear models ``x' = f(x, u)``: the loops over the shared tables.

The methods are the records of :mod:`sdpkit.integration` (one spelling each, with
aliases: ``ab2`` = ``ab-2`` = ``AB2``; ``euler`` = ``forward-difference``; ``milne`` =
``milne-reynolds``; ``rk4`` = ``rk-4`` ...): explicit multistep formulas (Euler, AB-2..5,
delayed Tustin, the report's operator family ``x(k+1) = x(k) + T sum_j lam[j] x'(k-j)``,
eq. 1-23, newest derivative first), implicit ones (trapezoid, AM-3, AM-4; solved by
Newton's method with a finite-difference Jacobian to full precision every frame),
predictor-correctors in PECE mode (Milne, Hamming) and explicit Runge-Kutta tableaus
(rk2, rk2-midpoint, rk3, rk4). Every method advances the state over one frame ``T``
with the input held at its sample ``u(k)`` (the report's frame-rate sampled input, a
zero-order hold), implicit terms and RK stages included.

Start-up of methods with history (``startup``, the same choices as everywhere, see
:mod:`sdpkit.integration`): ``"rk4"`` (default; the first frames are classical RK4
steps), ``"repeat"`` (alias ``"steady"``: the history is ``f(x(0), u(0))``, exact from
trim), ``"euler"`` (forward-Euler first frames), ``"zero"`` (zero derivative history,
past states equal to x(0)).

The loops below are *templates*: plain functions that call a global ``rhs(x, u, p, out)``.
:mod:`sdpkit.nonlinear._codegen` compiles them with numba next to each model's ``rhs``
(in a generated module, so numba's on-disk cache works), or runs them as plain Python.
Each loop checks every new state: a non-finite value or one outside ``[lo, hi]`` stops
the run (the report's overflow guard) and the loop returns the index of the last good
frame; ``n`` means the run completed.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from .. import integration as integ
from ..integration import Multistep, RungeKutta
from ._stepper import NonlinearState, advance, check_T

__all__ = [
    "Integrator",
    "Trajectory",
    "simulate",
    "NonlinearState",
    "INTEGRATORS",
    "START_MODES",
    "integrator",
    "operator",
    "amplification",
    "spectral_radius",
    "operator_order",
]

#: start-up modes -> code used by the loops (the shared :data:`sdpkit.integration.STARTUPS`)
START_MODES: dict[str, int] = dict(integ.STARTUPS)

#: an integration record of :mod:`sdpkit.integration`
Integrator = integ.Integrator

#: the methods this simulator runs: the whole shared registry
INTEGRATORS: dict[str, Any] = dict(integ.REGISTRY)


def integrator(method: "str | Any | Sequence[float]") -> Any:
    """The record of a method name (any accepted spelling), a record, or operator coefficients.

    An unknown name raises ``ValueError`` listing the valid ones.
    """
    return integ.get(method)


def operator(lambdas: Sequence[float], name: str | None = None) -> Multistep:
    """The operator ``x(k+1) = x(k) + T sum_j lambdas[j] x'(k-j)`` (newest first)."""
    return integ.operator(lambdas, name)


def operator_order(lambdas: Sequence[float], tol: float = 1e-9) -> int:
    """Order of accuracy of the operator (0 when it is not consistent, sum lambda != 1)."""
    return integ.operator(lambdas).order


def spectral_radius(method: Any, T: float, eigenvalues: Sequence[complex]) -> float:
    """Largest :func:`amplification` over the modes ``s`` in ``eigenvalues`` at step ``T``."""
    ev = np.atleast_1d(np.asarray(eigenvalues, dtype=complex))
    return max((amplification(method, T * s) for s in ev), default=0.0)


def amplification(method: Any, hs: complex) -> float:
    """Spectral radius of one frame of ``method`` on the test equation ``y' = s y``.

    ``hs = T * s``. The method is (linearly) unstable for that mode when the radius
    exceeds 1 while ``Re(s) <= 0``. Includes the parasitic roots of multistep methods
    (the frame map of the formula's history, :func:`sdpkit.integration.multistep_state_space`).
    """
    m = integrator(method)
    hs = complex(hs)
    if isinstance(m, RungeKutta):
        r = integ.stability_polynomial(m.a, m.b)
        return abs(sum(float(c) * hs**q for q, c in enumerate(r)))
    from ..integration._linear import multistep_state_space

    one = np.ones((1, 1))
    Ad = multistep_state_space(np.array([[hs]]), one, one, one, 1.0, m)[0]
    return float(np.max(np.abs(np.linalg.eigvals(Ad)))) if Ad.size else 0.0


# ---------------------------------------------------------------------------------------
# Simulation API
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated (or reference) run at the frame instants.

    ``X[k]`` is the state at ``t[k] = k T`` and ``U[k]`` the input held over frame k.
    ``completed`` is False when the run was aborted (a state became non-finite or left
    the model's limits, or an implicit step did not converge); then only
    ``X[:last_good + 1]`` is meaningful and ``reason`` says which state failed at which
    time. ``evaluations`` counts the right-hand-side evaluations of the run.
    ``final_state`` (None for an aborted run) is where the run ended:
    ``simulate(..., state=r.final_state)`` continues it (see :class:`NonlinearState`).
    A continued run's ``t`` starts at the state's time and ``X[0]`` is its state.
    """

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    states: tuple[str, ...]
    method: str
    T: float
    completed: bool = True
    last_good: int = -1
    reason: str = ""
    evaluations: int = 0
    startup: str = integ.DEFAULT_STARTUP
    final_state: NonlinearState | None = None

    def __post_init__(self):
        for k in ("t", "X", "U"):
            a = np.array(getattr(self, k), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, k, a)
        if self.last_good < 0:
            object.__setattr__(self, "last_good", self.t.size - 1)

    def state(self, name: str) -> np.ndarray:
        if name not in self.states:
            raise ValueError(f"unknown state {name!r}; states: {list(self.states)}")
        return self.X[:, self.states.index(name)]

    @property
    def dynamic_range(self) -> np.ndarray:
        """max - min of each state over the good frames."""
        Xg = self.X[: self.last_good + 1]
        return Xg.max(axis=0) - Xg.min(axis=0)



def _input_rows(model, u: Any) -> np.ndarray:
    """Input samples ``u`` as ``(L, nu)`` rows (a 1-D array for a single-input model)."""
    nu = len(model.inputs)
    a = np.asarray(u, dtype=float)
    if a.ndim == 1 and nu == 1:
        a = a[:, None]
    if a.ndim != 2 or a.shape[1] != nu:
        raise ValueError(f"u must have shape (samples, {nu}) for inputs {list(model.inputs)}, got {np.shape(u)}")
    if not np.all(np.isfinite(a)):
        raise ValueError("u has non-finite samples")
    return a


def simulate(
    model,
    method: Any = "euler",
    T: float | None = None,
    maneuver=None,
    *,
    startup: Any = None,
    start: Any = None,
    state: NonlinearState | None = None,
    x0: Any = None,
    u: Any = None,
    t_final: float | None = None,
) -> Trajectory:
    """Simulate ``model`` with a fixed-step method at frame time ``T``.

    ``method`` is any name of :mod:`sdpkit.integration` (aliases accepted), a record, or
    a coefficient vector of the operator family (newest derivative first).
    The input is a maneuver (a name, a :class:`~sdpkit.nonlinear.Maneuver`, or None: the
    model's first one), sampled at the frame instants up to ``t_final`` (default the
    maneuver's), or explicit samples ``u`` (shape ``(L, n_inputs)``; ``(L,)`` for one
    input): ``L`` frames, ``u[j]`` held over the ``j``-th.
    ``startup`` is the multistep start-up (``"rk4"`` default, ``"repeat"`` = ``"steady"``,
    ``"euler"``, ``"zero"``); ``start`` is its former name. ``x0`` replaces the model's
    initial state. ``state`` (a previous run's ``final_state``) continues that run: the
    maneuver is sampled from the state's time on, and the result equals one longer run
    bit for bit.
    """
    from ._inputs import Maneuver, frame_count

    if start is not None:
        if startup is not None and integ.resolve_startup(start) != integ.resolve_startup(startup):
            raise ValueError("give startup= only (start= is its former name)")
        startup = start
    su = integ.resolve_startup(startup)
    m = integrator(method)
    T = check_T(T)
    if state is not None:
        if x0 is not None:
            raise ValueError("give x0= or state=, not both (the state holds x)")
        if not isinstance(state, NonlinearState):
            raise TypeError(f"state must be a NonlinearState (a run's final_state), got {type(state).__name__}")
        state.check(model, m, T, su)
        st = state
    else:
        st = NonlinearState.initial(model, m, T, startup=su, x0=x0)
    if u is not None:
        if maneuver is not None or t_final is not None:
            raise ValueError("give u= (input samples) or a maneuver / t_final, not both")
        rows = _input_rows(model, u)
        U = np.vstack([rows, rows[-1:]]) if rows.shape[0] else np.asarray(model.nominal_inputs, dtype=float)[None, :]
        t = np.arange(st.k, st.k + rows.shape[0] + 1) * T
    else:
        man = maneuver if isinstance(maneuver, Maneuver) else model.maneuver(maneuver)
        n_end = frame_count(man.t_final if t_final is None else float(t_final), T)
        if n_end < st.k:
            raise ValueError(f"t_final = {n_end * T:g} s is before the state's time {st.t:g} s")
        t = np.arange(st.k, n_end + 1) * T
        U = man.sample_at(t, T, model.inputs, model.nominal_inputs)
    X, good, evals, final = advance(model, m, st, np.ascontiguousarray(U, dtype=float))
    n = t.size - 1
    reason = ""
    if good < n:
        bad = X[good + 1]
        which = [
            s for s, v, lo, hi in zip(model.states, bad, model.lower, model.upper)
            if not (np.isfinite(v) and lo <= v <= hi)
        ]
        what = ", ".join(which) or "a state"
        if not which and getattr(m, "implicit", False):
            what = "the implicit step (Newton did not converge)"
        reason = f"aborted at t = {t[good + 1]:g} s: {what} non-finite or outside its limits"
    return Trajectory(t, X, U, model.states, m.name, T, good == n, good, reason, evals, su, final)
