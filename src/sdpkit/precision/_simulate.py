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
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass
from typing import Any, Callable, Sequence

import numpy as np
from numba import njit

from .. import integration as integ
from .._repr import notebook_repr
from ..integration import PredictorCorrector, RungeKutta
from . import _kernels as K
from ._formats import Format, as_generator, canonical_rounding, get_format, rounding_code
from ._kernels import sim_linear

__all__ = [
    "Integrator",
    "integrators",
    "get_integrator",
    "operator_integrator",
    "Simulation",
    "simulate_linear",
    "simulate_native",
    "simulate_model",
]


# ---------------------------------------------------------------- integrators

#: an integration record of :mod:`sdpkit.integration`
Integrator = integ.Integrator


def operator_integrator(lambdas: Sequence[float], name: str | None = None) -> Any:
    """The method ``x(k+1) = x(k) + T * sum_i lambda_i x'(k-i)`` for the given lambdas."""
    m = integ.operator(lambdas, name, max_terms=8)
    if m.order == 0:
        raise ValueError(
            f"the lambdas {[float(v) for v in m.beta[1:]]} are not consistent: they must sum to 1 "
            "(x(k+1) = x(k) + T*sum(lambda_i x'(k-i)))"
        )
    return m


def integrators() -> dict[str, Any]:
    """The named integration methods: name -> record (the registry of :mod:`sdpkit.integration`)."""
    return dict(integ.REGISTRY)


def get_integrator(spec: Any) -> Any:
    """A record from itself, a name (any accepted spelling), or a sequence of lambdas."""
    if isinstance(spec, (list, tuple, np.ndarray)):
        return operator_integrator(spec)
    return integ.get(spec)


# ---------------------------------------------------------------- results


@notebook_repr
@dataclass(frozen=True)
class Simulation:
    """A simulated trajectory: ``x[k]`` is the state at ``t[k] = k*T`` (k = 0..n_steps)."""

    t: np.ndarray
    x: np.ndarray
    T: float
    method: str
    format: str
    rounding: str
    startup: str

    @property
    def n_steps(self) -> int:
        return int(self.t.size - 1)


# ---------------------------------------------------------------- argument handling


def _matrix(name: str, M: Any, rows: int | None = None) -> np.ndarray:
    try:
        arr = np.array(M, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a matrix of real numbers") from None
    if arr.ndim == 1 and name == "B":
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 2-D matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or infinity)")
    if rows is not None and arr.shape[0] != rows:
        raise ValueError(f"{name} must have {rows} rows (one per state), got {arr.shape[0]}")
    return arr


def _positive(name: str, v: Any) -> float:
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a positive number, got {v!r}") from None
    if not (math.isfinite(f) and f > 0):
        raise ValueError(f"{name} must be a positive finite number, got {v!r}")
    return f


def _steps(T: float, n_steps: Any, t_final: Any) -> int:
    if n_steps is None and t_final is None:
        raise ValueError("give n_steps or t_final")
    if n_steps is not None:
        if isinstance(n_steps, bool) or not isinstance(n_steps, numbers.Integral) or int(n_steps) < 1:
            raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
        return int(n_steps)
    tf = _positive("t_final", t_final)
    n = int(round(tf / T))
    if n < 1:
        raise ValueError(f"t_final = {tf} is shorter than one step T = {T}")
    return n


def input_samples(u: Any, times: np.ndarray, m: int) -> np.ndarray:
    """Input values at ``times`` as an array (len(times), m), in float64.

    ``u``: a number (a constant, i.e. a step applied at t = 0), a sequence of m numbers,
    or a callable ``u(t)`` returning a number or m numbers (called with the array of
    times first, then point by point if that fails).
    """
    N = times.size
    if callable(u):
        out = None
        try:
            v = np.asarray(u(times), dtype=float)
            if v.shape == (N,) and m == 1:
                out = v.reshape(N, 1)
            elif v.shape == (N, m):
                out = v
        except Exception:
            out = None
        if out is None:
            try:
                vals = [np.asarray(u(float(t)), dtype=float).reshape(-1) for t in times]
            except Exception as exc:
                raise ValueError(f"the input function u(t) failed: {exc}") from None
            if any(v.size != m for v in vals):
                raise ValueError(f"the input function u(t) must return {m} value(s) (B has {m} columns)")
            out = np.array(vals).reshape(N, m)
    else:
        try:
            v = np.asarray(u, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError("u must be a number, a sequence of numbers or a callable u(t)") from None
        if v.size != m:
            raise ValueError(f"u must have {m} value(s) (B has {m} columns), got {v.size}")
        out = np.broadcast_to(v, (N, m)).copy()
    if not np.all(np.isfinite(out)):
        raise ValueError("the input u has non-finite values")
    return np.ascontiguousarray(out)


def _program(m: Any, T: float, rnd: Callable[[np.ndarray], np.ndarray], tol: float):
    """The method as the arrays of the compiled loops, coefficients rounded by ``rnd``.

    Returns ``(prog, aT, w, sc, cs)``: see :func:`sdpkit.precision._kernels.sim_linear`;
    ``cs`` are the stage offsets (other than 0 and 1) at which the input is sampled.
    """
    def arr(v):
        return np.array([float(x) for x in v], dtype=float)

    z1, z2 = np.zeros(1), np.zeros(2)
    if isinstance(m, RungeKutta):
        kind, pa, pc, ca, cc = 3, z1, z1, z1, z2
        tab = m
    else:
        tab = integ.REGISTRY["rk4"]  # the start-up's
        if isinstance(m, PredictorCorrector):
            p, c = m.predictor, m.corrector
            kind, pa, pc, ca, cc = 1, arr(p.alpha), T * arr(p.beta[1:]), arr(c.alpha), T * arr(c.beta)
        elif m.implicit:
            kind, pa, pc, ca, cc = 2, z1, z1, arr(m.alpha), T * arr(m.beta)
        else:
            kind, pa, pc, ca, cc = 0, arr(m.alpha), T * arr(m.beta[1:]), z1, z2
    R = max(pa.size, pc.size, ca.size, cc.size) + 1
    vT = -T * np.arange(1, R + 1, dtype=float)
    s = tab.stages
    aT = np.zeros((s, s))
    for i, row in enumerate(tab.a):
        for j, v in enumerate(row):
            aT[i, j] = T * float(v)
    g, w = tab.weights
    gT = T * g.numerator / g.denominator
    cs = sorted({float(c) for c in tab.c if c not in (0, 1)})
    sc = np.array([-1 if c == 0 else (-2 if c == 1 else cs.index(float(c))) for c in tab.c], dtype=np.int64)

    def r(a):
        return np.ascontiguousarray(rnd(np.asarray(a, dtype=float)))

    prog = (int(kind), r(pa), r(pc), r(ca), r(cc), r(vT), float(r(np.array([gT]))[0]),
            float(r(np.array([T]))[0]), float(tol))
    return prog, r(aT), np.array(w, dtype=float), sc, cs


def _start(startup: Any, m: Any) -> tuple[str, int, int]:
    """``(name, code, n_start)`` of the start-up for method ``m``."""
    su = integ.resolve_startup(startup)
    code = integ.STARTUPS[su]
    n_start = m.startup_steps if su in ("rk4", "euler") else 0
    return su, code, n_start


def _prepare(A, B, u, T, n_steps, t_final, x0, method, startup):
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = _matrix("B", B, rows=n)
    T = _positive("T", T)
    N = _steps(T, n_steps, t_final)
    m = get_integrator(method)
    su, code, n_start = _start(startup, m)
    if x0 is None:
        x0 = np.zeros(n)
    else:
        x0 = np.array(x0, dtype=float).reshape(-1)
        if x0.size != n or not np.all(np.isfinite(x0)):
            raise ValueError(f"x0 must be {n} finite numbers (one per state)")
    tk = np.arange(N + 1) * T
    U = input_samples(u, tk, B.shape[1])
    return A, B, U, x0, m, su, code, n_start, N, tk, T


def _stage_inputs(u: Any, tk: np.ndarray, T: float, cs: list, m_in: int) -> np.ndarray:
    if not cs:
        return np.zeros((1, tk.size, m_in))
    return np.ascontiguousarray(np.stack([input_samples(u, tk + c * T, m_in) for c in cs]))


def _run_linear(A, B, U, Uc, x0, program, fp, state, n_start, code, N, X, m):
    prog, aT, w, sc, _cs = program
    bad = sim_linear(A, B, U, Uc, x0, prog, aT, w, sc, fp, state, n_start, code, N, X)
    if bad >= 0:
        raise ValueError(f"{m.name}: the implicit step did not converge at step {bad} (T too large for the "
                         "fixed-point iteration: T |beta_0| times the largest |eigenvalue| must be below 1)")


# ---------------------------------------------------------------- public functions


def simulate_linear(
    A: Any,
    B: Any,
    u: Any,
    T: float,
    n_steps: int | None = None,
    *,
    t_final: float | None = None,
    method: Any = "ab2",
    format: Any = "binary32",
    rounding: str = "nearest",
    rng: Any = None,
    x0: Any = None,
    startup: str = "rk4",
) -> Simulation:
    """Simulate ``x' = A x + B u`` with every operation rounded to ``format``.

    ``u``: the input (see :func:`input_samples`; a number is a step of that size at
    t = 0). ``T``: the step in seconds; ``n_steps`` or ``t_final`` (then
    ``round(t_final / T)`` steps). ``method``: any name of :mod:`sdpkit.integration`, a
    record or a list of lambdas. ``rng``: Generator or seed, needed for
    ``rounding="stochastic"``. See the module docstring for the operation order.
    """
    fmt: Format = get_format(format)
    code_r = rounding_code(rounding)
    A, B, U, x0, m, su, code, n_start, N, tk, T = _prepare(A, B, u, T, n_steps, t_final, x0, method, startup)
    g = None
    if code_r == K.STOCHASTIC:
        if rng is None:
            raise ValueError("stochastic rounding needs rng= (a numpy.random.Generator or an integer seed)")
        g = as_generator(rng)
        state = np.array([g.integers(0, 2**63, dtype=np.int64)], dtype=np.uint64)
    else:
        if rng is not None:
            as_generator(rng)
        state = np.zeros(1, dtype=np.uint64)

    def r(a):
        return np.ascontiguousarray(fmt.round(np.asarray(a, dtype=float), rounding, rng=g))

    program = _program(m, T, r, 4.0 * 2.0 ** -fmt.params[0])
    Uc = _stage_inputs(u, tk, T, program[4], B.shape[1])
    fp = (*fmt.params, code_r)
    X = np.empty((N + 1, A.shape[0]))
    _run_linear(r(A), r(B), r(U), r(Uc), r(x0), program, fp, state, n_start, code, N, X, m)
    return Simulation(tk, X, float(T), m.name, fmt.name, canonical_rounding(rounding), su)


def simulate_native(
    A: Any,
    B: Any,
    u: Any,
    T: float,
    n_steps: int | None = None,
    *,
    t_final: float | None = None,
    method: Any = "ab2",
    dtype: Any = np.float32,
    x0: Any = None,
    startup: str = "rk4",
) -> Simulation:
    """The same simulation as :func:`simulate_linear` in native ``float32`` (or
    ``float64``) arithmetic: every stored value and every operation rounded to the dtype
    by the hardware."""
    dt = np.dtype(dtype)
    if dt not in (np.dtype(np.float32), np.dtype(np.float64)):
        raise ValueError(f"dtype must be float32 or float64, got {dtype!r}")
    A, B, U, x0, m, su, code, n_start, N, tk, T = _prepare(A, B, u, T, n_steps, t_final, x0, method, startup)

    def r(a):
        return np.ascontiguousarray(np.asarray(a, dtype=float).astype(dt).astype(np.float64))

    t_bits = 24 if dt == np.dtype(np.float32) else 53
    program = _program(m, T, r, 4.0 * 2.0 ** -t_bits)
    Uc = _stage_inputs(u, tk, T, program[4], B.shape[1])
    fp = (0, 0, 0, 0, 0, K.NATIVE32 if t_bits == 24 else K.NATIVE64)
    X = np.empty((N + 1, A.shape[0]))
    _run_linear(r(A), r(B), r(U), r(Uc), r(x0), program, fp, np.zeros(1, dtype=np.uint64), n_start, code, N, X, m)
    return Simulation(tk, X, float(T), m.name, f"native-{dt.name}", "nearest", su)


_JITTED: dict[Any, Any] = {}


def _jit_model(f: Callable) -> Any:
    from numba.core.registry import CPUDispatcher

    if isinstance(f, CPUDispatcher):
        return f
    if not callable(f):
        raise ValueError("f must be a function f(x, u, t, ops) returning the derivatives")
    if f not in _JITTED:
        _JITTED[f] = njit(f)
    return _JITTED[f]


def simulate_model(
    f: Callable,
    x0: Any,
    u: Any,
    T: float,
    n_steps: int | None = None,
    *,
    t_final: float | None = None,
    method: Any = "ab2",
    format: Any = "binary32",
    rounding: str = "nearest",
    rng: Any = None,
    n_inputs: int | None = None,
    startup: str = "rk4",
) -> Simulation:
    """Simulate a nonlinear model ``x' = f(x, u, t, ops)`` in emulated arithmetic.

    ``f`` is compiled with numba and must do its arithmetic through ``ops`` (see
    :mod:`sdpkit.precision._ops`); the integrator's own operations go through the same
    ops, in the order of the module docstring. ``format`` may also be
    ``"native-float32"`` or ``"native-float64"`` for hardware arithmetic. ``u`` as for
    :func:`simulate_linear` (``n_inputs`` its length, default from ``u``). The state,
    the inputs and the times ``k*T`` (``k*T + T/2``) passed to ``f`` are rounded.
    """
    from ._model_loop import sim_model
    from ._ops import emulated_ops, native_ops

    T = _positive("T", T)
    N = _steps(T, n_steps, t_final)
    meth = get_integrator(method)
    su, code, n_start = _start(startup, meth)
    try:
        x0 = np.array(x0, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValueError("x0 must be a sequence of numbers (the initial state)") from None
    if x0.size == 0 or not np.all(np.isfinite(x0)):
        raise ValueError("x0 must be a non-empty sequence of finite numbers")
    if n_inputs is None:
        n_inputs = 1 if callable(u) else int(np.asarray(u, dtype=float).size)
    m = max(int(n_inputs), 1)
    tk = np.arange(N + 1) * T
    U = input_samples(u, tk, m)
    if isinstance(format, str) and format.startswith("native-"):
        ops = native_ops(format[len("native-"):])
        fname, rname = format, "nearest"
        t_bits = 24 if format == "native-float32" else 53
    else:
        fmt = get_format(format)
        g = as_generator(rng) if rng is not None else None
        ops = emulated_ops(fmt, rounding, g)
        fname, rname = fmt.name, canonical_rounding(rounding)
        t_bits = fmt.params[0]

    def r(a):
        return np.ascontiguousarray(_store(ops, np.asarray(a, dtype=float)))

    program = _program(meth, T, r, 4.0 * 2.0 ** -t_bits)
    prog, aT, w, sc, cs = program
    Uc = _stage_inputs(u, tk, T, cs, m)
    tc = np.stack([tk + c * T for c in cs]) if cs else np.zeros((1, tk.size))
    X = np.empty((N + 1, x0.size))
    fj = _jit_model(f)
    try:
        bad = sim_model(fj, ops, r(U), r(Uc), r(tk), r(tc), r(x0), prog, aT, w, sc, n_start, code, N, X)
    except Exception as exc:  # numba typing errors of the user's function
        if type(exc).__module__.startswith("numba"):
            raise ValueError(
                "the model function could not be compiled with numba; write it with numpy "
                f"arrays, math functions and ops.* calls only ({type(exc).__name__}: "
                f"{str(exc).splitlines()[0] if str(exc) else ''})"
            ) from None
        raise
    if bad >= 0:
        raise ValueError(f"{meth.name}: the implicit step did not converge at step {bad} (T too large for the "
                         "fixed-point iteration)")
    return Simulation(tk, X, float(T), meth.name, fname, rname, su)


@njit(error_model="numpy")
def _store_all(ops, a, out):
    for i in range(a.size):
        out[i] = ops.store(a[i])


def _store(ops, a: np.ndarray) -> np.ndarray:
    flat = np.ascontiguousarray(a, dtype=np.float64).ravel()
    out = np.empty_like(flat)
    _store_all(ops, flat, out)
    return out.reshape(a.shape)
