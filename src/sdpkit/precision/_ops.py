"""Arithmetic objects for user models: ``f(x, u, t, ops)`` written with ``ops.add(a, b)``.

A nonlinear model is a Python function ``f(x, u, t, ops)`` returning the derivative
array, with every arithmetic operation written through ``ops`` so that it can be rounded
to the chosen format::

    def pendulum(x, u, t, ops):
        dx = np.empty(2)
        dx[0] = x[1]
        dx[1] = ops.sub(ops.mul(-9.81, ops.sin(x[0])), ops.mul(0.1, x[1]))
        return dx

The function is compiled with numba (it must be numba-compatible: numpy arrays, math,
loops). An ops object is a small named tuple (the format's integers and, for stochastic
rounding, the state of its random bits); its methods are numba overloads, so the whole
simulation runs compiled and the loops over linear systems are cached on disk. The
same methods work from Python. Constants written in the model (9.81, 0.1) are doubles:
pass them through ``ops.store(c)`` (or give them as format values) if their storage
must be rounded too; :func:`sdpkit.precision.simulate_model` rounds the state, the
input and the time it passes to ``f``.

Three kinds of ops:

- :func:`emulated_ops` (:class:`EmulatedOps`): every result correctly rounded to the
  format in the mode (add, sub, mul, div, sqrt exactly so; the elementary functions
  ``sin, cos, tan, exp, log, tanh, atan, atan2, pow`` are the float64 function's result
  rounded once: faithful, correctly rounded except when the float64 result lies within
  one float64 ulp of a rounding boundary);
- :func:`native_ops` with ``float32`` (:class:`NativeOps32`): each operation done in
  float32 hardware arithmetic (numpy float32 semantics, values held in float64 variables);
- :func:`native_ops` with ``float64`` (:class:`NativeOps64`): plain float64 arithmetic.

Stochastic rounding draws its bits from a counter-based SplitMix64 stream: the ``i``-th
rounded operation uses ``mix(key + i * gamma)``, so the stream is a pure function of the
key and the operation's index (:attr:`EmulatedOps.state` holds ``key + i * gamma``).
"""

from __future__ import annotations

import math
from typing import Any, NamedTuple

import numpy as np
from numba import njit, types
from numba.extending import overload_method

from . import _kernels as K

__all__ = ["EmulatedOps", "EmulatedNearest", "EmulatedZero", "EmulatedUp", "EmulatedDown", "NativeOps", "NativeOps32",
           "NativeOps64",
           "emulated_ops", "native_ops", "seed_state"]

_UNARY = ("sin", "cos", "tan", "exp", "log", "tanh", "atan")


class EmulatedOps(NamedTuple):
    """Correctly rounded arithmetic in an emulated format (see the module docstring).

    ``t, emin, emax, subnormals, sat``: the format's integers; ``mode``: the rounding
    code; ``state``: a uint64 array of one, the SplitMix64 counter of stochastic rounding.
    """

    t: int
    emin: int
    emax: int
    subnormals: int
    sat: int
    mode: int
    state: np.ndarray


class EmulatedNearest(EmulatedOps):
    """:class:`EmulatedOps` with the rounding mode (nearest) fixed in the compiled type."""

    __slots__ = ()


class EmulatedZero(EmulatedOps):
    """:class:`EmulatedOps` rounding toward zero, the mode fixed in the compiled type."""

    __slots__ = ()


class EmulatedUp(EmulatedOps):
    """:class:`EmulatedOps` rounding toward +infinity, the mode fixed in the compiled type."""

    __slots__ = ()


class EmulatedDown(EmulatedOps):
    """:class:`EmulatedOps` rounding toward -infinity, the mode fixed in the compiled type."""

    __slots__ = ()


#: the ops class of each deterministic rounding mode (stochastic keeps :class:`EmulatedOps`)
_MODE_CLASS = {K.NEAREST: EmulatedNearest, K.ZERO: EmulatedZero, K.UP: EmulatedUp, K.DOWN: EmulatedDown}


class NativeOps32(NamedTuple):
    """Native float32 arithmetic: operands and results are float32 values (held in float64)."""

    float32: int = 1


class NativeOps64(NamedTuple):
    """Plain float64 arithmetic."""

    float64: int = 1


class NativeOps(NamedTuple):
    """Native float32 (``f32 = 1``) or float64 (``f32 = 0``) arithmetic, the dtype a run-time
    field: the same results as :class:`NativeOps32` / :class:`NativeOps64`, one compiled
    type for both (the linear loop's hardware path: one loop compiled instead of two)."""

    f32: int


# ---------------------------------------------------------------- compiled operations


@njit(inline="always", error_model="numpy")
def _draw(o):
    if o.mode == K.STOCHASTIC:
        return K.splitmix63(o.state)
    return np.int64(0)


@njit(forceinline=True, error_model="numpy")
def _e_store(o, a):
    return K.round_scalar(a, o.t, o.emin, o.emax, o.subnormals, o.sat, o.mode, _draw(o))


@njit(forceinline=True, error_model="numpy")
def _e_add(o, a, b):
    return K.add_scalar(a, b, o.t, o.emin, o.emax, o.subnormals, o.sat, o.mode, _draw(o))


@njit(forceinline=True, error_model="numpy")
def _e_sub(o, a, b):
    return K.add_scalar(a, -b, o.t, o.emin, o.emax, o.subnormals, o.sat, o.mode, _draw(o))


@njit(forceinline=True, error_model="numpy")
def _e_mul(o, a, b):
    return K.mul_scalar(a, b, o.t, o.emin, o.emax, o.subnormals, o.sat, o.mode, _draw(o))


@njit(forceinline=True, error_model="numpy")
def _e_div(o, a, b):
    return K.div_scalar(a, b, o.t, o.emin, o.emax, o.subnormals, o.sat, o.mode, _draw(o))


@njit(forceinline=True, error_model="numpy")
def _e_sqrt(o, a):
    return K.sqrt_scalar(a, o.t, o.emin, o.emax, o.subnormals, o.sat, o.mode, _draw(o))


_R0 = np.int64(0)


def _mode_kernels(mode: int) -> dict[str, Any]:
    """The operations with ``mode`` a compile-time constant and only scalars passed (no
    ops tuple, no random state): the rounding kernels' branches on the mode fold away.
    The mode and the (unused) random bits enter as plain int64 values, not literals, so
    the slow paths the fast ones call are the kernels' shared, disk-cached compilations
    (one per process, not one per mode); LLVM still folds the constant into the fast path.
    ``forceinline``: LLVM inlines each operation's fast path into the compiled loop (as a
    call, an operation cost a third of an emulated run: euler/sdp23 299 -> 198 ns a step);
    numba's own ``inline="always"`` inlines typed IR at every call site: minutes to compile."""
    m = np.int64(mode)

    @njit(forceinline=True, error_model="numpy")
    def store(a, t, emin, emax, sub, sat):
        return K.round_scalar(a, t, emin, emax, sub, sat, m, _R0)

    @njit(forceinline=True, error_model="numpy")
    def add(a, b, t, emin, emax, sub, sat):
        return K.add_scalar(a, b, t, emin, emax, sub, sat, m, _R0)

    @njit(forceinline=True, error_model="numpy")
    def mul(a, b, t, emin, emax, sub, sat):
        return K.mul_scalar(a, b, t, emin, emax, sub, sat, m, _R0)

    @njit(forceinline=True, error_model="numpy")
    def div(a, b, t, emin, emax, sub, sat):
        return K.div_scalar(a, b, t, emin, emax, sub, sat, m, _R0)

    @njit(forceinline=True, error_model="numpy")
    def sqrt(a, t, emin, emax, sub, sat):
        return K.sqrt_scalar(a, t, emin, emax, sub, sat, m, _R0)

    return {"store": store, "add": add, "mul": mul, "div": div, "sqrt": sqrt}


_MODE_KERNELS = {mode: _mode_kernels(mode) for mode in _MODE_CLASS}


def _f32(x):
    return np.float64(np.float32(x))


# NativeOps: the dtype a run-time flag (one branch an operation, in small functions that
# LLVM inlines into the loop; numba types each once, not once a call site)
@njit(forceinline=True, error_model="numpy")
def _n_store(f32, a):
    return np.float64(np.float32(a)) if f32 else a


@njit(forceinline=True, error_model="numpy")
def _n_add(f32, a, b):
    return np.float64(np.float32(a) + np.float32(b)) if f32 else a + b


@njit(forceinline=True, error_model="numpy")
def _n_sub(f32, a, b):
    return np.float64(np.float32(a) - np.float32(b)) if f32 else a - b


@njit(forceinline=True, error_model="numpy")
def _n_mul(f32, a, b):
    return np.float64(np.float32(a) * np.float32(b)) if f32 else a * b


@njit(forceinline=True, error_model="numpy")
def _n_div(f32, a, b):
    return np.float64(np.float32(a) / np.float32(b)) if f32 else a / b


@njit(forceinline=True, error_model="numpy")
def _n_sqrt(f32, a):
    return np.float64(np.sqrt(np.float32(a))) if f32 else math.sqrt(a)


_NATIVE = {"add": _n_add, "sub": _n_sub, "mul": _n_mul, "div": _n_div}


_BINARY = {
    "add": (lambda a, b: a + b),
    "sub": (lambda a, b: a - b),
    "mul": (lambda a, b: a * b),
    "div": (lambda a, b: a / b),
}


def _kind(o) -> str | None:
    if not isinstance(o, types.BaseNamedTuple):
        return None
    cls = o.instance_class
    if cls in _MODE_BY_CLASS:
        return "m"
    return {EmulatedOps: "e", NativeOps32: "32", NativeOps64: "64", NativeOps: "n"}.get(cls)


_MODE_BY_CLASS = {cls: mode for mode, cls in _MODE_CLASS.items()}


def _mode_fn(o, name: str):
    return _MODE_KERNELS[_MODE_BY_CLASS[o.instance_class]][name]


def _impl_binary(name: str):
    def ol(o, a, b):
        kind = _kind(o)
        if kind == "m":
            fm = _mode_fn(o, "add" if name == "sub" else name)
            if name == "sub":
                return lambda o, a, b: fm(np.float64(a), -np.float64(b), o.t, o.emin, o.emax, o.subnormals, o.sat)
            return lambda o, a, b: fm(np.float64(a), np.float64(b), o.t, o.emin, o.emax, o.subnormals, o.sat)
        if kind == "e":
            fn = {"add": _e_add, "sub": _e_sub, "mul": _e_mul, "div": _e_div}[name]

            def impl(o, a, b):
                return fn(o, np.float64(a), np.float64(b))

            return impl
        if kind == "n":  # float32 or float64 by the run-time field (a call LLVM inlines)
            fn_n = _NATIVE[name]
            return lambda o, a, b: fn_n(o.f32, np.float64(a), np.float64(b))
        if kind == "32":
            if name == "add":
                return lambda o, a, b: np.float64(np.float32(a) + np.float32(b))
            if name == "sub":
                return lambda o, a, b: np.float64(np.float32(a) - np.float32(b))
            if name == "mul":
                return lambda o, a, b: np.float64(np.float32(a) * np.float32(b))
            return lambda o, a, b: np.float64(np.float32(a) / np.float32(b))
        if kind == "64":
            if name == "add":
                return lambda o, a, b: np.float64(a) + np.float64(b)
            if name == "sub":
                return lambda o, a, b: np.float64(a) - np.float64(b)
            if name == "mul":
                return lambda o, a, b: np.float64(a) * np.float64(b)
            return lambda o, a, b: np.float64(a) / np.float64(b)
        return None

    return ol


for _name in _BINARY:
    for _cls in (types.NamedTuple, types.NamedUniTuple):
        overload_method(_cls, _name, inline="always")(_impl_binary(_name))


def _ol_store(o, a):
    kind = _kind(o)
    if kind == "n":
        return lambda o, a: _n_store(o.f32, np.float64(a))
    if kind == "m":
        fs = _mode_fn(o, "store")
        return lambda o, a: fs(np.float64(a), o.t, o.emin, o.emax, o.subnormals, o.sat)
    if kind == "e":
        return lambda o, a: _e_store(o, np.float64(a))
    if kind == "32":
        return lambda o, a: np.float64(np.float32(a))
    if kind == "64":
        return lambda o, a: np.float64(a)
    return None


def _ol_sqrt(o, a):
    kind = _kind(o)
    if kind == "n":
        return lambda o, a: _n_sqrt(o.f32, np.float64(a))
    if kind == "m":
        fq = _mode_fn(o, "sqrt")
        return lambda o, a: fq(np.float64(a), o.t, o.emin, o.emax, o.subnormals, o.sat)
    if kind == "e":
        return lambda o, a: _e_sqrt(o, np.float64(a))
    if kind == "32":
        return lambda o, a: np.float64(np.sqrt(np.float32(a)))
    if kind == "64":
        return lambda o, a: math.sqrt(a)
    return None


def _ol_neg(o, a):
    if _kind(o) is not None:
        return lambda o, a: -np.float64(a)
    return None


def _ol_abs(o, a):
    if _kind(o) is not None:
        return lambda o, a: abs(np.float64(a))
    return None


def _ol_func(fname: str):
    fn = getattr(math, fname)

    def ol(o, a):
        kind = _kind(o)
        if kind == "n":
            return lambda o, a: _n_store(o.f32, fn(a))
        if kind == "64":
            return lambda o, a: fn(a)
        if kind is not None:
            return lambda o, a: o.store(fn(a))
        return None

    return ol


def _ol_func2(fname: str):
    fn = getattr(math, fname)

    def ol(o, a, b):
        kind = _kind(o)
        if kind == "n":
            return lambda o, a, b: _n_store(o.f32, fn(a, b))
        if kind == "64":
            return lambda o, a, b: fn(a, b)
        if kind is not None:
            return lambda o, a, b: o.store(fn(a, b))
        return None

    return ol


for _cls in (types.NamedTuple, types.NamedUniTuple):
    overload_method(_cls, "store", inline="always")(_ol_store)
    overload_method(_cls, "sqrt", inline="always")(_ol_sqrt)
    overload_method(_cls, "neg", inline="always")(_ol_neg)
    overload_method(_cls, "abs", inline="always")(_ol_abs)
    overload_method(_cls, "atan2")(_ol_func2("atan2"))
    overload_method(_cls, "pow")(_ol_func2("pow"))
    for _f in _UNARY:
        overload_method(_cls, _f)(_ol_func(_f))


# ---------------------------------------------------------------- the same methods from Python


def _py_methods() -> None:
    """Python-level methods of the three ops classes (the compiled loops use the overloads)."""

    def e_unary(fname):
        fn = getattr(math, fname)
        return lambda self, a: _e_store(self, fn(float(a)))

    EmulatedOps.store = lambda self, a: _e_store(self, float(a))  # type: ignore[method-assign]
    for nm, fn in (("add", _e_add), ("sub", _e_sub), ("mul", _e_mul), ("div", _e_div)):
        setattr(EmulatedOps, nm, (lambda f: lambda self, a, b: f(self, float(a), float(b)))(fn))
    EmulatedOps.sqrt = lambda self, a: _e_sqrt(self, float(a))  # type: ignore[method-assign]
    for f in _UNARY:
        setattr(EmulatedOps, f, e_unary(f))
    EmulatedOps.atan2 = lambda self, a, b: _e_store(self, math.atan2(float(a), float(b)))  # type: ignore[attr-defined]
    EmulatedOps.pow = lambda self, a, b: _e_store(self, math.pow(float(a), float(b)))  # type: ignore[attr-defined]

    for cls, rnd in ((NativeOps32, _f32), (NativeOps64, float)):
        cls.store = (lambda r: lambda self, a: r(a))(rnd)  # type: ignore[attr-defined]
        for nm, op in _BINARY.items():
            if cls is NativeOps32:
                setattr(cls, nm, (lambda o: lambda self, a, b: _f32(o(np.float32(a), np.float32(b))))(op))
            else:
                setattr(cls, nm, (lambda o: lambda self, a, b: o(float(a), float(b)))(op))
        cls.sqrt = (  # type: ignore[attr-defined]
            (lambda self, a: float(np.sqrt(np.float32(a)))) if cls is NativeOps32
            else (lambda self, a: float(np.sqrt(np.float64(a)))))
        for f in _UNARY:
            setattr(cls, f, (lambda fn, r: lambda self, a: r(fn(float(a))))(getattr(math, f), rnd))
        cls.atan2 = (lambda r: lambda self, a, b: r(math.atan2(float(a), float(b))))(rnd)  # type: ignore[attr-defined]
        cls.pow = (lambda r: lambda self, a, b: r(math.pow(float(a), float(b))))(rnd)  # type: ignore[attr-defined]
    for cls in (EmulatedOps, NativeOps32, NativeOps64):
        cls.neg = lambda self, a: -float(a)  # type: ignore[attr-defined]
        cls.abs = lambda self, a: abs(float(a))  # type: ignore[attr-defined]

    def native(nm):  # NativeOps: NativeOps32's or NativeOps64's method by the field
        return lambda self, *args: getattr(NativeOps32() if self.f32 else NativeOps64(), nm)(*args)

    for nm in ("store", *_BINARY, "sqrt", *_UNARY, "atan2", "pow", "neg", "abs"):
        setattr(NativeOps, nm, native(nm))


_py_methods()


def seed_state(rng: Any) -> np.ndarray:
    """A SplitMix64 state (uint64 array of one) drawn from a Generator or seed."""
    from ._formats import as_generator

    g = as_generator(rng)
    return np.array([g.integers(0, 2**63, dtype=np.int64)], dtype=np.uint64)


def emulated_ops(fmt, rounding: str = "nearest", rng: Any = None) -> EmulatedOps:
    """Ops rounding every result to ``fmt`` in ``rounding`` (``rng`` for stochastic)."""
    from ._formats import get_format, rounding_code

    fmt = get_format(fmt)
    code = rounding_code(rounding)
    if code == K.STOCHASTIC:
        if rng is None:
            raise ValueError("stochastic rounding needs rng= (a numpy.random.Generator or an integer seed)")
        state = seed_state(rng)
    else:
        state = np.zeros(1, dtype=np.uint64)
    return mode_ops(fmt.params, code, state)


def mode_ops(params: Any, code: int, state: np.ndarray) -> EmulatedOps:
    """The ops of a format's ``params`` and rounding ``code``: for a deterministic mode the
    :class:`EmulatedOps` subclass that fixes the mode in the compiled type (same results,
    about half the cost an operation), for stochastic rounding :class:`EmulatedOps`."""
    t, emin, emax, sub, sat = params
    cls = _MODE_CLASS.get(int(code), EmulatedOps)
    return cls(int(t), int(emin), int(emax), int(sub), int(sat), int(code), state)


def native_ops(dtype: Any = np.float32) -> NativeOps32 | NativeOps64:
    """Ops doing each operation in native ``float32`` or ``float64`` arithmetic."""
    try:
        dt = np.dtype(dtype)
    except TypeError:
        raise ValueError(f"dtype must be float32 or float64, got {dtype!r}") from None
    if dt == np.float32:
        return NativeOps32()
    if dt == np.float64:
        return NativeOps64()
    raise ValueError(f"dtype must be float32 or float64, got {dtype!r}")
