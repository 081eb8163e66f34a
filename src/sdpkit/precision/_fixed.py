"""Fixed-point formats Q(m, n): rounding, saturation or wrap-around, and their counts.

``Q(m, n)`` is a two's-complement word with ``m`` integer bits, ``n`` fraction bits and a
sign bit (``m + n + 1`` bits in all): values ``k * 2**-n`` for integers
``-2**(m+n) <= k <= 2**(m+n) - 1``, i.e. ``[-2**m, 2**m - 2**-n]``. With
``signed=False`` the word has ``m + n`` bits and the values are ``[0, 2**m - 2**-n]``.

:meth:`FixedFormat.quantize` rounds real values to the word in any of the rounding
modes of :func:`sdpkit.precision.roundings` and then handles values outside the range by
``overflow="saturate"`` (clamp to the nearest end) or ``"wrap"`` (two's-complement
wrap-around, i.e. modulo ``2**(m+1)``, or ``2**m`` unsigned). It returns a
:class:`FixedResult` with the values and how often each event happened: no global
counters. Words up to 53 bits (``m + n + signed <= 53``) are exact in float64.
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import notebook_repr
from ._formats import _as_float_array, as_generator, canonical_rounding

__all__ = ["FixedFormat", "FixedResult", "Q"]


@notebook_repr
@dataclass(frozen=True)
class FixedResult:
    """Quantized values and the event counts of one :meth:`FixedFormat.quantize` call.

    ``n_inexact``: values that were rounded (not already on the grid);
    ``n_underflow``: non-zero values that became zero;
    ``n_saturated`` / ``n_wrapped``: out-of-range values clamped / wrapped around
    (only one of the two can be non-zero, by the format's ``overflow``);
    ``n_values``: how many values were quantized.
    """

    values: np.ndarray
    n_inexact: int
    n_underflow: int
    n_saturated: int
    n_wrapped: int
    n_values: int

    @property
    def n_overflow(self) -> int:
        return self.n_saturated + self.n_wrapped


def _nonneg_int(name: str, v: Any) -> int:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral) or int(v) < 0:
        raise ValueError(f"{name} must be a non-negative integer, got {v!r}")
    return int(v)


@notebook_repr
@dataclass(frozen=True)
class FixedFormat:
    """A fixed-point word Q(m, n) (see the module docstring)."""

    m: int
    n: int
    signed: bool = True
    overflow: str = "saturate"
    name: str = ""

    def __post_init__(self) -> None:
        m = _nonneg_int("m (integer bits)", self.m)
        n = _nonneg_int("n (fraction bits)", self.n)
        object.__setattr__(self, "m", m)
        object.__setattr__(self, "n", n)
        object.__setattr__(self, "signed", bool(self.signed))
        bits = m + n + int(self.signed)
        if bits < 1 or bits > 53:
            raise ValueError(
                f"a fixed-point word needs 1 to 53 bits (m + n + sign), got m={m}, n={n}, "
                f"signed={self.signed}: {bits} bits"
            )
        if self.overflow not in ("saturate", "wrap"):
            raise ValueError(f"overflow must be 'saturate' or 'wrap', got {self.overflow!r}")
        if not self.name:
            object.__setattr__(self, "name", f"{'Q' if self.signed else 'UQ'}{m}.{n}")

    @property
    def word_bits(self) -> int:
        return self.m + self.n + int(self.signed)

    @property
    def resolution(self) -> float:
        return float(np.ldexp(1.0, -self.n))

    @property
    def max(self) -> float:
        return float(np.ldexp(1.0, self.m)) - self.resolution

    @property
    def min(self) -> float:
        return -float(np.ldexp(1.0, self.m)) if self.signed else 0.0

    def quantize(self, x: Any, rounding: str = "nearest", rng: Any = None) -> FixedResult:
        """Round ``x`` to the word and handle overflow; returns values and counts.

        NaN has no fixed-point value (``ValueError``); infinities saturate, and cannot
        be wrapped (``ValueError``).
        """
        arr = _as_float_array(x, "x")
        r = canonical_rounding(rounding)
        flat = arr.ravel()
        if np.isnan(flat).any():
            i = int(np.flatnonzero(np.isnan(flat))[0])
            raise ValueError(f"x contains NaN (first at flat index {i}); fixed point has no NaN")
        inf = np.isinf(flat)
        if self.overflow == "wrap" and inf.any():
            i = int(np.flatnonzero(inf)[0])
            raise ValueError(
                f"x contains an infinity (first at flat index {i}) that cannot be wrapped; "
                "use overflow='saturate'"
            )
        modulus = float(np.ldexp(1.0, self.m + 1 if self.signed else self.m))
        work = flat
        big = np.zeros(flat.shape, dtype=bool)
        if self.overflow == "wrap":
            # fmod is exact and keeps the sign: rounding commutes with it (see the docs)
            big = np.abs(flat) >= modulus
            if big.any():
                work = flat.copy()
                work[big] = np.fmod(flat[big], modulus)
        with np.errstate(over="ignore"):
            y = np.ldexp(work, self.n)
        if r == "nearest":
            k = np.rint(y)
        elif r == "zero":
            k = np.trunc(y)
        elif r == "up":
            k = np.ceil(y)
        elif r == "down":
            k = np.floor(y)
        else:
            if rng is None:
                raise ValueError(
                    "stochastic rounding needs rng= (a numpy.random.Generator or an integer seed)"
                )
            g = as_generator(rng)
            fl = np.floor(y)
            with np.errstate(invalid="ignore"):
                frac = y - fl
            k = fl + (g.random(y.shape) < frac)
            k = np.where(np.isinf(y), y, k)
        inexact = (k != y) & ~inf
        kmax = float(np.ldexp(1.0, self.m + self.n)) - 1.0
        kmin = -float(np.ldexp(1.0, self.m + self.n)) if self.signed else 0.0
        over = (k > kmax) | (k < kmin)
        n_over = int((over | big).sum())
        if self.overflow == "saturate":
            k = np.clip(k, kmin, kmax)
            n_sat, n_wrap = n_over, 0
        else:
            span = kmax - kmin + 1.0
            k = np.where(over, np.mod(k - kmin, span) + kmin, k)
            n_sat, n_wrap = 0, n_over
        values = np.ldexp(k, -self.n)
        underflow = (flat != 0) & (values == 0)
        out = values.reshape(arr.shape) if arr.ndim else values.reshape(())
        return FixedResult(
            values=out,
            n_inexact=int(inexact.sum()),
            n_underflow=int(underflow.sum()),
            n_saturated=n_sat,
            n_wrapped=n_wrap,
            n_values=int(flat.size),
        )

    def __str__(self) -> str:
        return f"{self.name} ({self.word_bits}-bit fixed point, {self.overflow} on overflow)"


def Q(m: int, n: int, overflow: str = "saturate", signed: bool = True) -> FixedFormat:
    """The signed fixed-point word Q(m, n): m integer bits, n fraction bits, one sign bit."""
    return FixedFormat(m, n, signed=signed, overflow=overflow)
