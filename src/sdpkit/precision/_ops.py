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
loops) and the ops object is a numba jitclass, so the whole simulation runs compiled.
Constants written in the model (9.81, 0.1) are doubles: pass them through
``ops.store(c)`` (or give them as format values) if their storage must be rounded too;
:func:`sdpkit.precision.simulate_model` rounds the state, the input and the time it
passes to ``f``.

Three kinds of ops:

- :func:`emulated_ops` (:class:`EmulatedOps`): every result correctly rounded to the
  format in the mode (add, sub, mul, div, sqrt exactly so; the elementary functions
  ``sin, cos, tan, exp, log, tanh, atan, atan2, pow`` are the float64 function's result
  rounded once: faithful, correctly rounded except when the float64 result lies within
  one float64 ulp of a rounding boundary);
- :func:`native_ops` with ``float32``: each operation done in float32 hardware
  arithmetic (numpy float32 semantics, values held in float64 variables);
- :func:`native_ops` with ``float64``: plain float64 arithmetic.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numba import float64, int64, uint64
from numba.experimental import jitclass

from . import _kernels as K

__all__ = ["EmulatedOps", "NativeOps32", "NativeOps64", "emulated_ops", "native_ops"]


@jitclass(
    [
        ("t", int64),
        ("emin", int64),
        ("emax", int64),
        ("sub_", int64),
        ("sat", int64),
        ("mode", int64),
        ("state", uint64[:]),
        ("count", int64),
    ]
)
class EmulatedOps:
    """Correctly rounded arithmetic in an emulated format (see the module docstring).

    ``count`` is the number of rounded operations done so far.
    """

    def __init__(self, t, emin, emax, sub_, sat, mode, state):
        self.t = t
        self.emin = emin
        self.emax = emax
        self.sub_ = sub_
        self.sat = sat
        self.mode = mode
        self.state = state
        self.count = 0

    def _r(self):
        self.count += 1
        if self.mode == K.STOCHASTIC:
            return K.splitmix63(self.state)
        return int64(0)

    def store(self, a):
        r = self._r()
        return K.round_scalar(float64(a), self.t, self.emin, self.emax, self.sub_, self.sat, self.mode, r)

    def add(self, a, b):
        r = self._r()
        return K.add_scalar(float64(a), float64(b), self.t, self.emin, self.emax, self.sub_, self.sat, self.mode, r)

    def sub(self, a, b):
        r = self._r()
        return K.sub_scalar(float64(a), float64(b), self.t, self.emin, self.emax, self.sub_, self.sat, self.mode, r)

    def mul(self, a, b):
        r = self._r()
        return K.mul_scalar(float64(a), float64(b), self.t, self.emin, self.emax, self.sub_, self.sat, self.mode, r)

    def div(self, a, b):
        r = self._r()
        return K.div_scalar(float64(a), float64(b), self.t, self.emin, self.emax, self.sub_, self.sat, self.mode, r)

    def sqrt(self, a):
        r = self._r()
        return K.sqrt_scalar(float64(a), self.t, self.emin, self.emax, self.sub_, self.sat, self.mode, r)

    def neg(self, a):
        return -float64(a)

    def abs(self, a):
        return abs(float64(a))

    def sin(self, a):
        return self.store(math.sin(a))

    def cos(self, a):
        return self.store(math.cos(a))

    def tan(self, a):
        return self.store(math.tan(a))

    def exp(self, a):
        return self.store(math.exp(a))

    def log(self, a):
        return self.store(math.log(a))

    def tanh(self, a):
        return self.store(math.tanh(a))

    def atan(self, a):
        return self.store(math.atan(a))

    def atan2(self, a, b):
        return self.store(math.atan2(a, b))

    def pow(self, a, b):
        return self.store(math.pow(a, b))


@jitclass([("count", int64)])
class NativeOps32:
    """Native float32 arithmetic: operands and results are float32 values (held in float64)."""

    def __init__(self):
        self.count = 0

    def store(self, a):
        self.count += 1
        return float64(np.float32(a))

    def add(self, a, b):
        self.count += 1
        return float64(np.float32(a) + np.float32(b))

    def sub(self, a, b):
        self.count += 1
        return float64(np.float32(a) - np.float32(b))

    def mul(self, a, b):
        self.count += 1
        return float64(np.float32(a) * np.float32(b))

    def div(self, a, b):
        self.count += 1
        return float64(np.float32(a) / np.float32(b))

    def sqrt(self, a):
        self.count += 1
        return float64(np.sqrt(np.float32(a)))

    def neg(self, a):
        return -float64(a)

    def abs(self, a):
        return abs(float64(a))

    def sin(self, a):
        return self.store(math.sin(a))

    def cos(self, a):
        return self.store(math.cos(a))

    def tan(self, a):
        return self.store(math.tan(a))

    def exp(self, a):
        return self.store(math.exp(a))

    def log(self, a):
        return self.store(math.log(a))

    def tanh(self, a):
        return self.store(math.tanh(a))

    def atan(self, a):
        return self.store(math.atan(a))

    def atan2(self, a, b):
        return self.store(math.atan2(a, b))

    def pow(self, a, b):
        return self.store(math.pow(a, b))


@jitclass([("count", int64)])
class NativeOps64:
    """Plain float64 arithmetic."""

    def __init__(self):
        self.count = 0

    def store(self, a):
        return float64(a)

    def add(self, a, b):
        return float64(a) + float64(b)

    def sub(self, a, b):
        return float64(a) - float64(b)

    def mul(self, a, b):
        return float64(a) * float64(b)

    def div(self, a, b):
        return float64(a) / float64(b)

    def sqrt(self, a):
        return math.sqrt(a)

    def neg(self, a):
        return -float64(a)

    def abs(self, a):
        return abs(float64(a))

    def sin(self, a):
        return math.sin(a)

    def cos(self, a):
        return math.cos(a)

    def tan(self, a):
        return math.tan(a)

    def exp(self, a):
        return math.exp(a)

    def log(self, a):
        return math.log(a)

    def tanh(self, a):
        return math.tanh(a)

    def atan(self, a):
        return math.atan(a)

    def atan2(self, a, b):
        return math.atan2(a, b)

    def pow(self, a, b):
        return math.pow(a, b)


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
    t, emin, emax, sub, sat = fmt.params
    return EmulatedOps(t, emin, emax, sub, sat, code, state)


def native_ops(dtype: Any = np.float32):
    """Ops doing each operation in native ``float32`` or ``float64`` arithmetic."""
    dt = np.dtype(dtype)
    if dt == np.float32:
        return NativeOps32()
    if dt == np.float64:
        return NativeOps64()
    raise ValueError(f"dtype must be float32 or float64, got {dtype!r}")
