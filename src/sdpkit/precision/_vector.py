"""The rounding kernels of :mod:`sdpkit.precision._kernels` over arrays (compiled loops).

:func:`round_array` rounds float64 values to a format on their bit patterns (the normal
binades in place, the rest through :func:`~sdpkit.precision._kernels.round_core`);
:func:`binop_array` and :func:`sqrt_array` apply the correctly rounded scalar operations
element by element. ``rnd``: one 63-bit random integer per element for stochastic rounding,
else a length-1 dummy (see the kernels' module text).
"""

from __future__ import annotations

import numpy as np
from numba import int64, njit

from ._kernels import (
    _ABS,
    _Z,
    DOWN,
    NEAREST,
    STOCHASTIC,
    UP,
    ZERO,
    _bits,
    _from_bits,
    _overflow,
    add_scalar,
    div_scalar,
    mul_scalar,
    round_core,
    sqrt_scalar,
    sub_scalar,
)

__all__ = ["round_array", "binop_array", "sqrt_array"]


@njit(cache=True, error_model="numpy")
def round_array(xb, ob, t, emin, emax, sub, sat, mode, rnd):
    """``ob[i] = bits(round(x[i]))`` on the int64 views of float64 arrays.

    ``rnd`` holds one 63-bit random integer per element (stochastic mode) or is a
    length-1 dummy. Inputs whose binade is normal in the format are rounded in place on
    their bit pattern (the carry into the exponent field is the binade change); all
    others go through :func:`round_core`.
    """
    sh = 53 - t
    mask = (int64(1) << sh) - 1
    keep = ~mask
    half_m1 = mask >> 1
    lo = emin + 1023
    hi = emax + 1023
    sign = np.int64(-9223372036854775807 - 1)
    for i in range(xb.size):
        u = xb[i]
        a = u & _ABS
        ef = a >> 52
        if ef >= lo and ef <= hi:
            if sh == 0:
                ob[i] = u
                continue
            neg = u < 0
            if mode == NEAREST:
                a2 = (a + half_m1 + (((a >> sh) & 1) | int64(t == 1))) & keep
            elif mode == ZERO:
                a2 = a & keep
            elif mode == UP:
                a2 = a & keep if neg else (a + mask) & keep
            elif mode == DOWN:
                a2 = (a + mask) & keep if neg else a & keep
            else:
                a2 = (a + (rnd[i] >> (63 - sh))) & keep
            if (a2 >> 52) > hi:
                ob[i] = _bits(_overflow(neg, t, emax, sat, mode))
            else:
                ob[i] = (u & sign) | a2
        elif ef == 2047 or a == 0:
            ob[i] = u
        else:
            r = rnd[i] if mode == STOCHASTIC else int64(0)
            ob[i] = _bits(round_core(_from_bits(u), _Z, _Z, t, emin, emax, sub, sat, mode, r))


@njit(cache=True, error_model="numpy")
def binop_array(op, a, b, out, t, emin, emax, sub, sat, mode, rnd):
    """Element-wise correctly rounded op: 0 add, 1 sub, 2 mul, 3 div."""
    stoch = mode == STOCHASTIC
    for i in range(a.size):
        r = rnd[i] if stoch else int64(0)
        if op == 0:
            out[i] = add_scalar(a[i], b[i], t, emin, emax, sub, sat, mode, r)
        elif op == 1:
            out[i] = sub_scalar(a[i], b[i], t, emin, emax, sub, sat, mode, r)
        elif op == 2:
            out[i] = mul_scalar(a[i], b[i], t, emin, emax, sub, sat, mode, r)
        else:
            out[i] = div_scalar(a[i], b[i], t, emin, emax, sub, sat, mode, r)


@njit(cache=True, error_model="numpy")
def sqrt_array(a, out, t, emin, emax, sub, sat, mode, rnd):
    stoch = mode == STOCHASTIC
    for i in range(a.size):
        r = rnd[i] if stoch else int64(0)
        out[i] = sqrt_scalar(a[i], t, emin, emax, sub, sat, mode, r)
