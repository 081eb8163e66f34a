"""Scalar arithmetic of the partitioned loops: every operation rounded to a format, or native.

``fp`` is an int64 array ``(t, emin, emax, subnormals, saturate, rounding mode, native)``
(:func:`format_params`) and ``st`` the uint64 state of stochastic rounding. With
``native = 1`` each operation is plain float64 arithmetic (what a real processor core does,
used for timing); otherwise each result is correctly rounded to the format by the kernels
of :mod:`sdpkit.precision`, exactly as :class:`sdpkit.precision.EmulatedOps` does (the
elementary functions: the float64 function's result rounded once). These are plain
functions rather than an ops object so that the compiled loops can be cached on disk.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numba import int64, njit

from ..precision import _kernels as K

__all__ = ["format_params", "o_add", "o_div", "o_mul", "o_sqrt", "o_store", "o_sub"]


def format_params(fmt: Any, rounding: str = "nearest", rng: Any = None) -> tuple[np.ndarray, np.ndarray, str, str]:
    """``(fp, st, format name, rounding name)`` for a format spec or ``"native-float64"``."""
    from ..precision import get_format
    from ..precision._formats import canonical_rounding
    from ..precision._ops import emulated_ops

    if isinstance(fmt, str) and fmt.strip().lower() in ("native-float64", "native"):
        return np.array([53, -1022, 1023, 1, 0, 0, 1], dtype=np.int64), np.zeros(1, np.uint64), "native-float64", "nearest"
    r = canonical_rounding(rounding)
    o = emulated_ops(fmt, r, rng)  # the format's integers, the mode, the stochastic stream's state
    return (np.array([o.t, o.emin, o.emax, o.subnormals, o.sat, o.mode, 0], dtype=np.int64), o.state,
            get_format(fmt).name, r)


@njit(cache=True, error_model="numpy")
def _r(fp, st):
    if fp[5] == K.STOCHASTIC:
        return K.splitmix63(st)
    return int64(0)


@njit(cache=True, error_model="numpy")
def o_store(a, fp, st):
    if fp[6] == 1:
        return a
    return K.round_scalar(a, fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], _r(fp, st))


@njit(cache=True, error_model="numpy")
def o_add(a, b, fp, st):
    if fp[6] == 1:
        return a + b
    return K.add_scalar(a, b, fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], _r(fp, st))


@njit(cache=True, error_model="numpy")
def o_sub(a, b, fp, st):
    if fp[6] == 1:
        return a - b
    return K.sub_scalar(a, b, fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], _r(fp, st))


@njit(cache=True, error_model="numpy")
def o_mul(a, b, fp, st):
    if fp[6] == 1:
        return a * b
    return K.mul_scalar(a, b, fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], _r(fp, st))


@njit(cache=True, error_model="numpy")
def o_div(a, b, fp, st):
    if fp[6] == 1:
        return a / b
    return K.div_scalar(a, b, fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], _r(fp, st))


@njit(cache=True, error_model="numpy")
def o_sqrt(a, fp, st):
    if fp[6] == 1:
        return np.sqrt(a)
    return K.sqrt_scalar(a, fp[0], fp[1], fp[2], fp[3], fp[4], fp[5], _r(fp, st))


# plain float64 versions with the same signatures, for the native (timing) build of the loops
@njit(cache=True, inline="always", error_model="numpy")
def n_store(a, fp, st):
    return a


@njit(cache=True, inline="always", error_model="numpy")
def n_add(a, b, fp, st):
    return a + b


@njit(cache=True, inline="always", error_model="numpy")
def n_sub(a, b, fp, st):
    return a - b


@njit(cache=True, inline="always", error_model="numpy")
def n_mul(a, b, fp, st):
    return a * b


@njit(cache=True, inline="always", error_model="numpy")
def n_div(a, b, fp, st):
    return a / b


@njit(cache=True, inline="always", error_model="numpy")
def n_sqrt(a, fp, st):
    return np.sqrt(a)
