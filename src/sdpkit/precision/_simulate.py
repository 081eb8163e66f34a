"""Simulation in emulated (or native short) arithmetic: every operation rounded.

Integrators: every record of :mod:`sdpkit.integration` (the same names and aliases as
``sdpkit.discretize`` and the nonlinear loops: euler, ab2..ab5, trapezoid,
delayed-tustin, am3, am4, milne, hamming, rk2, rk2-midpoint, rk3, rk4), or any
operator ``x(k+1) = x(k) + T * sum_i lambda_i x'(k-i)`` given by its lambdas.

Operation order (it changes the result; all of it is in the chosen format):

- storage: A, B, the input samples, the initial state and the method's coefficients
  are rounded once to the format. The multistep coefficients are stored premultiplied,
  ``c_i = round(T * beta_i)`` (the product formed in float64), the Runge-Kutta ones as
  ``round(T a_ij)`` and ``round(T g)`` with ``b = g w`` (w small integers: RK4's
  ``round(T/2)``, ``round(T)``, ``round(T/6)``);
- derivative, row by row, left to right: ``acc = A[i,0]*x[0]``, then
  ``acc = acc + A[i,j]*x[j]`` for j = 1..n-1, then ``acc = acc + B[i,l]*u[l]``; every
  product and every sum rounded;
- multistep update, per state: ``d = c_1*f(k)``, ``d = d + c_i*f(k+1-i)`` for the
  older derivatives, ``x(k+1) = (sum alpha_i x(k+1-i)) + d`` (Adams: ``x(k) + d``);
  Milne/Hamming predict the same way, evaluate ``fp = f(xp, u(k+1))`` and correct with
  ``d = c_0*fp + ...``; an implicit formula (trapezoid, AM) iterates
  ``x <- const + c_0*f(x, u(k+1))`` (from x(k)) until the change is within 4 units
  of the format's roundoff (a ValueError if 200 iterations do not get there);
- Runge-Kutta: ``k_1 = f(x, u(t))``; stage ``i``: ``x + round(T a_i1)*k_1 + ...``
  (terms in order), ``k_i = f(stage, u(t + c_i T))``; ``s = k_1`` then ``s = s + w_i k_i``
  with ``w k = k + k`` for w = 2; ``x = x + round(T g)*s``. For RK4:
  ``s = k1 + (k2 + k2)``, ``s = s + (k3 + k3)``, ``s = s + k4``, ``x = x + (T/6)*s``;
- start of a method with history (``startup``, the options of
  :mod:`sdpkit.integration`): ``"rk4"`` (default) takes the first steps with RK4 in the
  same arithmetic, so the history is accurate; ``"repeat"`` uses f(0) for the missing
  past derivatives (the first step is then Euler's); ``"zero"`` uses zero; ``"euler"``
  takes the first steps with Euler's method.

Inputs are sampled in float64 at the times the method needs (``k*T``, and ``k*T + c*T``
for the stages), then rounded. The native float32 path runs the same order in float32
arithmetic (each operation rounded to float32); with binary32 and ``nearest`` the
emulation reproduces it bit for bit.

Continuation: every :class:`Simulation` carries ``final_state`` (a
:class:`PrecisionState`: the step index, the state and multistep history, the position of
the stochastic-rounding streams); ``simulate_*(..., state=sim.final_state)`` goes on from
there, and a run split into pieces equals the whole run bit for bit (stochastic rounding
included: its random bits are keyed by the run and each value's index).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from .._repr import notebook_repr
from . import _kernels as K
from ._formats import as_generator, canonical_rounding, get_format, rounding_code
from ._program import (
    Storage,
    get_integrator,
    input_samples,
    integrators,
    matrix,
    operator_integrator,
    positive,
    program,
    sample_index,
    startup_of,
    steps,
)

__all__ = [
    "Integrator",
    "integrators",
    "get_integrator",
    "operator_integrator",
    "PrecisionState",
    "Simulation",
    "simulate_linear",
    "simulate_native",
    "simulate_model",
    "input_samples",
]

from ..integration import Integrator  # noqa: E402  (re-exported: an integration record)

_matrix = matrix  # the name other modules of the package use


@notebook_repr
@dataclass(frozen=True, eq=False)
class PrecisionState:
    """Where a simulation stopped: give it as ``state=`` to go on from there.

    ``k``: the steps done since t = 0 (the state is ``x(k T)``); ``x_history[q]`` is
    ``x(k - q)`` (the virtual past before k = 0), ``f_history[q]`` the derivative at
    ``k - 1 - q``; ``ops_counter``: the position of the stochastic-rounding stream;
    ``keys``: the run's random keys (storage, samples, operations). The run's settings
    (``kind``, ``T``, ``method``, ``format``, ``rounding``, ``startup``) are kept so
    that a continuation is the same simulation.
    """

    kind: str
    k: int
    T: float
    method: str
    format: str
    rounding: str
    startup: str
    x_history: np.ndarray
    f_history: np.ndarray
    ops_counter: int
    keys: tuple[int, int, int]

    def __post_init__(self) -> None:
        for name in ("x_history", "f_history"):
            a = np.array(getattr(self, name), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, name, a)

    @property
    def x(self) -> np.ndarray:
        """The state ``x(k T)``."""
        return self.x_history[0]

    @property
    def t(self) -> float:
        return self.k * self.T


@notebook_repr
@dataclass(frozen=True, eq=False)
class Simulation:
    """A simulated trajectory: ``x[j]`` is the state at ``t[j] = (k0 + j) T``
    (``k0 = 0`` unless continued from a state); ``final_state`` continues it."""

    t: np.ndarray
    x: np.ndarray
    T: float
    method: str
    format: str
    rounding: str
    startup: str
    final_state: PrecisionState | None = None

    @property
    def n_steps(self) -> int:
        return int(self.t.size - 1)


# ---------------------------------------------------------------- shared set-up


class _Run:
    """The settings of one run (fresh, or taken from a state), checked."""

    def __init__(self, kind, T, method, fmt_name, rounding, startup, state, defaults):
        self.T = positive("T", T)
        if state is not None:
            if not isinstance(state, PrecisionState):
                raise ValueError(f"state must be a PrecisionState (a simulation's final_state), got {type(state).__name__}")
            if state.kind != kind:
                raise ValueError(f"state comes from a {state.kind} simulation; continue it with simulate_{state.kind}")
            if self.T != state.T:
                raise ValueError(f"T = {self.T} differs from the state's T = {state.T}; a continuation keeps the step")
        given = {"method": method, "format": fmt_name, "rounding": rounding, "startup": startup}
        vals = {}
        for key, v in given.items():
            if v is None:
                v = getattr(state, key) if state is not None else defaults[key]
            vals[key] = v
        self.m = get_integrator(vals["method"])
        self.su, self.code, self.n_start = startup_of(vals["startup"], self.m)
        self.format = vals["format"]
        self.rounding = canonical_rounding(vals["rounding"])
        if state is not None:
            mine = {"method": self.m.name, "startup": self.su, "rounding": self.rounding}
            for key, v in mine.items():
                if v != getattr(state, key):
                    raise ValueError(f"{key} = {v!r} differs from the state's {getattr(state, key)!r}")
        self.state = state
        self.k0 = state.k if state is not None else 0

    def keys(self, rng: Any, stochastic: bool) -> tuple[int, int, int]:
        if self.state is not None:
            if rng is not None:
                raise ValueError("give rng= or state=, not both (the state carries the run's random streams)")
            return self.state.keys
        if stochastic:
            if rng is None:
                raise ValueError("stochastic rounding needs rng= (a numpy.random.Generator or an integer seed)")
            g = as_generator(rng)
            return tuple(int(v) for v in g.integers(0, 2**63, size=3, dtype=np.int64))  # type: ignore[return-value]
        if rng is not None:
            as_generator(rng)
        return (0, 0, 0)

    def history(self, x0: np.ndarray, prog: tuple, ops: Any) -> tuple[np.ndarray, np.ndarray]:
        """The loop's history arrays (fresh, or the state's), and the ops stream placed."""
        R = prog[5].size
        n = x0.size
        if self.state is None:
            Xh = np.zeros((R, n))
            Xh[0] = x0
            return Xh, np.zeros((R, n))
        Xh = np.array(self.state.x_history, dtype=float)
        F = np.array(self.state.f_history, dtype=float)
        if Xh.shape != (R, n):
            raise ValueError(f"the state holds {Xh.shape[1]} states; this system has {n}")
        if hasattr(ops, "state"):
            ops.state[0] = np.uint64(self.state.ops_counter)
        return Xh, F

    def times(self, N: int) -> np.ndarray:
        return np.arange(self.k0, self.k0 + N + 1, dtype=float) * self.T

    def finish(self, kind, X, Xh, F, counter, keys, fmt_name) -> Simulation:
        N = X.shape[0] - 1
        st = PrecisionState(kind, self.k0 + N, self.T, self.m.name, fmt_name, self.rounding, self.su,
                            Xh, F, int(counter), keys)
        return Simulation(self.times(N), X, self.T, self.m.name, fmt_name, self.rounding, self.su, st)


def _inputs(u, run: _Run, N, cs, m_in, store: Storage):
    tk = run.times(N)
    U = store.samples(input_samples(u, tk, m_in), lambda: sample_index(run.k0, N, m_in), 0)
    if cs:
        Uc = np.stack([store.samples(input_samples(u, tk + c * run.T, m_in),
                                     lambda i=i: sample_index(run.k0, N, m_in, len(cs), i), 1)
                       for i, c in enumerate(cs)])
    else:
        Uc = np.zeros((1, tk.size, m_in))
    return tk, np.ascontiguousarray(U), np.ascontiguousarray(Uc)


def _x0(x0: Any, n: int, state) -> np.ndarray:
    if state is not None:
        if x0 is not None:
            raise ValueError("give x0= or state=, not both (the state holds the initial state)")
        return np.array(state.x, dtype=float)
    if x0 is None:
        return np.zeros(n)
    try:
        v = np.array(x0, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError(f"x0 must be {n} finite numbers (one per state)") from None
    if v.size != n or not np.all(np.isfinite(v)):
        raise ValueError(f"x0 must be {n} finite numbers (one per state)")
    return v


def _converged(bad: int, run: _Run) -> None:
    if bad >= 0:
        raise ValueError(f"{run.m.name}: the implicit step did not converge at step {run.k0 + bad} (T too large for "
                         "the fixed-point iteration: T |beta_0| times the largest |eigenvalue| must be below 1)")


def _linear(kind, A, B, u, T, n_steps, t_final, x0, method, fmt_name, rounding, rng, startup, state, arith):
    """The shared body of simulate_linear / simulate_native; ``arith(run) -> (ops, store, t, name)``."""
    from ._loop import sim_for

    A = matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = matrix("B", B, rows=n)
    run = _Run(kind, T, method, fmt_name, rounding, startup, state,
               {"method": "ab2", "format": fmt_name or "binary32", "rounding": "nearest", "startup": "rk4"})
    N = steps(run.T, n_steps, t_final, n)
    x0v = _x0(x0, n, state)
    ops, store, t_bits, name, keys = arith(run)
    prog, aT, w, sc, cs = program(run.m, run.T, store, 4.0 * 2.0 ** -t_bits)
    As, Bs = store.coef(A), store.coef(B)
    x0s = store.coef(x0v)
    tk, U, Uc = _inputs(u, run, N, cs, B.shape[1], store)
    Xh, F = run.history(x0s if state is None else x0v, prog, ops)
    X = np.empty((N + 1, n))
    tc = np.zeros((1, tk.size))
    bad = sim_for(prog[0])((As, Bs), ops, U, Uc, tk, tc, prog, aT, w, sc, run.n_start, run.code, run.k0, N, Xh, F, X)
    _converged(bad, run)
    counter = int(ops.state[0]) if hasattr(ops, "state") else 0
    return run.finish(kind, X, Xh, F, counter, keys, name)


def _emulated(run: _Run, rng: Any, linear: bool = False):
    from ._ops import NativeOps, mode_ops

    _HARDWARE = {(24, -126, 127, 1, 0): 1, (53, -1022, 1023, 1, 0): 0}  # NativeOps' f32

    fmt = get_format(run.format)
    code = rounding_code(run.rounding)
    if run.state is not None and fmt.name != run.state.format:
        raise ValueError(f"format = {fmt.name!r} differs from the state's {run.state.format!r}")
    keys = run.keys(rng, code == K.STOCHASTIC)
    t, emin, emax, sub, sat = fmt.params
    if linear and code == K.NEAREST and tuple(fmt.params) in _HARDWARE:
        # every operand of the linear loop is a stored format value, and the hardware's
        # correctly rounded float32/float64 operations are this format's: the same bits
        ops_hw = NativeOps(_HARDWARE[tuple(fmt.params)])
        return ops_hw, Storage(fmt.params, code, keys[:2]), int(t), fmt.name, keys
    ops = mode_ops(fmt.params, code, np.array([keys[2]], dtype=np.uint64))
    return ops, Storage(fmt.params, code, keys[:2]), int(t), fmt.name, keys


def _native(run: _Run, dt: np.dtype):
    from ._ops import NativeOps

    name = f"native-{dt.name}"
    if run.state is not None and name != run.state.format:
        raise ValueError(f"dtype {dt.name} differs from the state's {run.state.format!r}")
    run.keys(None, False)
    ops = NativeOps(int(dt == np.dtype(np.float32)))  # one compiled type for both dtypes
    t_bits = 24 if dt == np.dtype(np.float32) else 53
    return ops, Storage(None, 0, (0, 0), dtype=dt), t_bits, name, (0, 0, 0)


# ---------------------------------------------------------------- public functions


def simulate_linear(
    A: Any,
    B: Any,
    u: Any,
    T: float,
    n_steps: int | None = None,
    *,
    t_final: float | None = None,
    method: Any = None,
    format: Any = None,
    rounding: str | None = None,
    rng: Any = None,
    x0: Any = None,
    startup: str | None = None,
    state: PrecisionState | None = None,
) -> Simulation:
    """Simulate ``x' = A x + B u`` with every operation rounded to ``format``.

    ``u``: the input (see :func:`input_samples`; a number is a step of that size at
    t = 0). ``T``: the step in seconds; ``n_steps`` or ``t_final`` (then
    ``round(t_final / T)`` steps). ``method`` (default ``"ab2"``): any name of
    :mod:`sdpkit.integration`, a record or a list of lambdas; ``format`` (default
    ``"binary32"``), ``rounding`` (default ``"nearest"``), ``startup`` (default
    ``"rk4"``). ``rng``: Generator or seed, needed for ``rounding="stochastic"``.
    ``state``: a previous run's ``final_state`` to continue (then no ``x0``/``rng``; the
    settings default to the state's). See the module docstring for the operation order.
    """
    return _linear("linear", A, B, u, T, n_steps, t_final, x0, method, format, rounding, rng, startup, state,
                   lambda run: _emulated(run, rng, linear=True))


def simulate_native(
    A: Any,
    B: Any,
    u: Any,
    T: float,
    n_steps: int | None = None,
    *,
    t_final: float | None = None,
    method: Any = None,
    dtype: Any = np.float32,
    x0: Any = None,
    startup: str | None = None,
    state: PrecisionState | None = None,
) -> Simulation:
    """The same simulation as :func:`simulate_linear` in native ``float32`` (or
    ``float64``) arithmetic: every stored value and every operation rounded to the dtype
    by the hardware. ``state`` continues a previous native run."""
    try:
        dt = np.dtype(dtype)
    except TypeError:
        raise ValueError(f"dtype must be float32 or float64, got {dtype!r}") from None
    if dt not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise ValueError(f"dtype must be float32 or float64, got {dtype!r}")
    return _linear("native", A, B, u, T, n_steps, t_final, x0, method, f"native-{dt.name}", "nearest", None,
                   startup, state, lambda run: _native(run, dt))


_JITTED: dict[Any, Any] = {}


def _jit_model(f: Callable) -> Any:
    from numba import njit
    from numba.core.registry import CPUDispatcher

    if isinstance(f, CPUDispatcher):
        return f
    if not callable(f):
        raise ValueError("f must be a function f(x, u, t, ops) returning the derivatives")
    if f not in _JITTED:
        _JITTED[f] = njit(error_model="numpy")(f)
    return _JITTED[f]


def simulate_model(
    f: Callable,
    x0: Any,
    u: Any,
    T: float,
    n_steps: int | None = None,
    *,
    t_final: float | None = None,
    method: Any = None,
    format: Any = None,
    rounding: str | None = None,
    rng: Any = None,
    n_inputs: int | None = None,
    startup: str | None = None,
    state: PrecisionState | None = None,
) -> Simulation:
    """Simulate a nonlinear model ``x' = f(x, u, t, ops)`` in emulated arithmetic.

    ``f`` is compiled with numba and must do its arithmetic through ``ops`` (see
    :mod:`sdpkit.precision._ops`); the integrator's own operations go through the same
    ops, in the order of the module docstring (one loop with :func:`simulate_linear`).
    ``format`` may also be ``"native-float32"`` or ``"native-float64"`` for hardware
    arithmetic. ``u`` as for :func:`simulate_linear` (``n_inputs`` its length, default
    from ``u``). The state, the inputs and the times ``k*T`` (``k*T + T/2``) passed to
    ``f`` are rounded. ``state``: a previous run's ``final_state`` (then ``x0=None``).
    """
    from ._loop import loops, model_loop

    run = _Run("model", T, method, format, rounding, startup, state,
               {"method": "ab2", "format": "binary32", "rounding": "nearest", "startup": "rk4"})
    if state is None:
        try:
            x0v = np.array(x0, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError("x0 must be a sequence of numbers (the initial state)") from None
        if x0v.size == 0 or not np.all(np.isfinite(x0v)):
            raise ValueError("x0 must be a non-empty sequence of finite numbers")
    else:
        x0v = _x0(x0, state.x.size, state)
    N = steps(run.T, n_steps, t_final, x0v.size)
    if n_inputs is None:
        n_inputs = 1 if callable(u) else int(np.asarray(u, dtype=float).size)
    m_in = max(int(n_inputs), 1)
    fmt_spec = run.format
    if isinstance(fmt_spec, str) and fmt_spec.strip().lower().startswith("native-"):
        dt = np.dtype(fmt_spec.strip().lower()[len("native-"):])
        if dt not in (np.dtype(np.float32), np.dtype(np.float64)):
            raise ValueError(f"format {fmt_spec!r}: the native formats are native-float32 and native-float64")
        ops, store, t_bits, fname, keys = _native(run, dt)
        run.rounding = "nearest"
    else:
        ops, store, t_bits, fname, keys = _emulated(run, rng)
    prog, aT, w, sc, cs = program(run.m, run.T, store, 4.0 * 2.0 ** -t_bits)
    x0s = store.coef(x0v)
    tk, U, Uc = _inputs(u, run, N, cs, m_in, store)
    tks = store.samples(tk, np.arange(run.k0, run.k0 + N + 1), 2)
    if cs:
        tc = np.stack([store.samples(tk + c * run.T, (np.arange(run.k0, run.k0 + N + 1)) * len(cs) + i, 3)
                       for i, c in enumerate(cs)])
    else:
        tc = np.zeros((1, tk.size))
    Xh, F = run.history(x0s if state is None else x0v, prog, ops)
    X = np.empty((N + 1, x0v.size))
    loops()  # the shared helpers
    sim = model_loop(_jit_model(f), prog[0])
    try:
        bad = sim(np.zeros(1), ops, U, Uc, tks, np.ascontiguousarray(tc), prog, aT, w, sc, run.n_start, run.code,
                  run.k0, N, Xh, F, X)
    except Exception as exc:  # numba typing errors of the user's function
        if type(exc).__module__.startswith("numba"):
            raise ValueError(
                "the model function could not be compiled with numba; write it with numpy "
                f"arrays, math functions and ops.* calls only ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0] if str(exc) else ''})"
            ) from None
        raise
    _converged(bad, run)
    counter = int(ops.state[0]) if hasattr(ops, "state") else 0
    return run.finish("model", X, Xh, F, counter, keys, fname)
