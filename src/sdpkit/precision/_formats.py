"""Floating-point formats of any precision and range, and the rounding modes.

A :class:`Format` is a binary floating-point number system: ``t`` significand bits
(the leading bit included), exponents ``emin..emax`` for the normal numbers, subnormals
on or off, and what happens on overflow. Every format with ``t <= 53``,
``-1022 <= emin`` and ``emax <= 1023`` is a subset of binary64, so its values are held in
ordinary float64 arrays. :meth:`Format.round` rounds float64 values onto the format's
grid (one correct rounding of the given double, for every t <= 53); :meth:`Format.add`,
``sub``, ``mul``, ``div`` and ``sqrt`` are correctly rounded operations on such values
(error-free transformations, no double rounding; see :mod:`sdpkit.precision._kernels`).

Rounding modes (:func:`roundings`): ``nearest`` (ties to even), ``zero`` (chopping,
truncation toward zero), ``up`` (toward +inf), ``down`` (toward -inf) and ``stochastic``
(up or down with probabilities proportional to the distances; needs ``rng``).
"""

from __future__ import annotations

import numbers
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import notebook_repr
from . import _kernels as K

__all__ = [
    "Format",
    "formats",
    "get_format",
    "custom_format",
    "roundings",
]

#: rounding mode name -> kernel code
_ROUNDINGS: dict[str, int] = {
    "nearest": K.NEAREST,
    "zero": K.ZERO,
    "up": K.UP,
    "down": K.DOWN,
    "stochastic": K.STOCHASTIC,
}
_ROUNDING_ALIASES = {
    "nearest-even": "nearest",
    "rn": "nearest",
    "chop": "zero",
    "chopping": "zero",
    "truncate": "zero",
    "truncation": "zero",
    "toward-zero": "zero",
    "rz": "zero",
    "toward-plus-infinity": "up",
    "ru": "up",
    "toward-minus-infinity": "down",
    "rd": "down",
    "sr": "stochastic",
}
_ROUNDING_TEXT = {
    "nearest": "round to nearest, ties to even",
    "zero": "toward zero (chopping, truncation)",
    "up": "toward +infinity",
    "down": "toward -infinity",
    "stochastic": "stochastic: up with probability (x - down(x)) / (up(x) - down(x))",
}


def roundings() -> dict[str, str]:
    """The rounding modes: name -> description (aliases such as ``chop`` are accepted too)."""
    return dict(_ROUNDING_TEXT)


def canonical_rounding(name: str) -> str:
    """The canonical name of a rounding mode; ``ValueError`` listing the valid names."""
    if not isinstance(name, str):
        raise ValueError(f"rounding must be a name, one of {sorted(_ROUNDINGS)}; got {name!r}")
    key = name.strip().lower().replace("_", "-")
    key = _ROUNDING_ALIASES.get(key, key)
    if key not in _ROUNDINGS:
        valid = sorted(_ROUNDINGS) + sorted(_ROUNDING_ALIASES)
        raise ValueError(f"unknown rounding {name!r}; valid roundings: {valid}")
    return key


def rounding_code(name: str) -> int:
    return _ROUNDINGS[canonical_rounding(name)]


def as_generator(rng: Any, what: str = "rng") -> np.random.Generator:
    """A ``numpy.random.Generator`` from a Generator or an integer seed."""
    if isinstance(rng, np.random.Generator):
        return rng
    if isinstance(rng, numbers.Integral) and not isinstance(rng, bool) and int(rng) >= 0:
        return np.random.default_rng(int(rng))
    raise ValueError(
        f"{what} must be a numpy.random.Generator or a non-negative integer seed, got {rng!r}"
    )


def _random63(rng: Any, n: int, code: int) -> np.ndarray:
    if code != K.STOCHASTIC:
        if rng is not None:
            as_generator(rng)  # still reject a malformed argument
        return np.zeros(1, dtype=np.int64)
    if rng is None:
        raise ValueError(
            "stochastic rounding needs rng= (a numpy.random.Generator or an integer seed)"
        )
    g = as_generator(rng)
    return g.integers(0, 2**63, size=max(n, 1), dtype=np.int64)


def _as_float_array(x: Any, what: str) -> np.ndarray:
    try:
        arr = np.asarray(x)
    except Exception:  # pragma: no cover - exotic objects
        raise ValueError(f"{what} must be real numbers") from None
    if arr.dtype.kind == "c":
        raise ValueError(f"{what} must be real, got complex values")
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"{what} must be real numbers, got dtype {arr.dtype}")
    arr = np.asarray(arr, dtype=np.float64)
    if arr.ndim and not arr.flags.c_contiguous:
        arr = np.ascontiguousarray(arr)
    return arr


def _check_int(name: str, v: Any, lo: int, hi: int) -> int:
    if isinstance(v, bool) or not isinstance(v, numbers.Integral):
        raise ValueError(f"{name} must be an integer in [{lo}, {hi}], got {v!r}")
    v = int(v)
    if not lo <= v <= hi:
        raise ValueError(f"{name} must be in [{lo}, {hi}], got {v}")
    return v


@notebook_repr
@dataclass(frozen=True)
class Format:
    """A binary floating-point format emulated in float64.

    ``t``: significand bits, leading bit included (binary32: 24), 1..53.
    ``emax``: largest exponent of a normal number, 1..1023; ``emin``: smallest, default
    ``1 - emax`` (IEEE), in [-1022, emax]. ``subnormals``: gradual underflow (True) or a
    format whose smallest non-zero magnitude is ``2**emin`` (False: values below are
    rounded, in the chosen mode, to 0 or ``2**emin``). ``overflow``: ``"inf"`` (IEEE:
    by mode, to infinity or to the largest finite value) or ``"saturate"`` (always to
    the largest finite value; infinite inputs stay infinite).
    """

    name: str
    t: int
    emax: int
    emin: int | None = None
    subnormals: bool = True
    overflow: str = "inf"
    description: str = ""

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ValueError(f"name must be a non-empty string, got {self.name!r}")
        t = _check_int("t (significand bits)", self.t, 1, 53)
        emax = _check_int("emax", self.emax, 1, 1023)
        emin = 1 - emax if self.emin is None else _check_int("emin", self.emin, -1022, emax)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "emax", emax)
        object.__setattr__(self, "emin", emin)
        if not isinstance(self.subnormals, (bool, np.bool_)):
            raise ValueError(f"subnormals must be True or False, got {self.subnormals!r}")
        object.__setattr__(self, "subnormals", bool(self.subnormals))
        if self.overflow not in ("inf", "saturate"):
            raise ValueError(f"overflow must be 'inf' or 'saturate', got {self.overflow!r}")

    # ------------------------------------------------------------ properties
    @property
    def params(self) -> tuple[int, int, int, int, int]:
        """``(t, emin, emax, subnormals, saturate)`` as the kernels take them."""
        return (self.t, self.emin, self.emax, int(self.subnormals), int(self.overflow == "saturate"))

    @property
    def eps(self) -> float:
        """Machine epsilon: the gap from 1 to the next larger value, ``2**(1-t)``."""
        return 2.0 ** (1 - self.t)

    @property
    def max(self) -> float:
        """Largest finite value ``(2 - 2**(1-t)) * 2**emax``."""
        return float(np.ldexp(2.0 - 2.0 ** (1 - self.t), self.emax))

    @property
    def min_normal(self) -> float:
        return float(np.ldexp(1.0, self.emin))

    @property
    def min_positive(self) -> float:
        """Smallest positive value: the least subnormal, or ``2**emin`` without subnormals."""
        return float(np.ldexp(1.0, self.emin - self.t + 1 if self.subnormals else self.emin))

    def unit_roundoff(self, rounding: str = "nearest") -> float:
        """Bound on the relative error of one rounding in the normal range:
        ``2**-t`` for nearest, ``2**(1-t)`` for the directed and stochastic modes."""
        r = canonical_rounding(rounding)
        return 2.0 ** (-self.t) if r == "nearest" else 2.0 ** (1 - self.t)

    # ------------------------------------------------------------ rounding
    def round(self, x: Any, rounding: str = "nearest", rng: Any = None):
        """Round float64 values to this format (one correct rounding of each double).

        ``x``: a number or array-like of reals; the result has its shape (a float for a
        scalar). NaN stays NaN, infinities and signed zeros pass unchanged.
        ``rng``: a Generator or seed, required for ``rounding="stochastic"``.
        """
        arr = _as_float_array(x, "x")
        code = rounding_code(rounding)
        flat = arr.ravel()
        out = np.empty_like(flat)
        rnd = _random63(rng, flat.size, code)
        K.round_array(flat.view(np.int64), out.view(np.int64), *self.params, code, rnd)
        if arr.ndim == 0:
            return float(out[0])
        return out.reshape(arr.shape)

    def contains(self, x: Any) -> np.ndarray:
        """Element-wise: is each value exactly representable (NaN and infinities: True)?"""
        arr = _as_float_array(x, "x")
        return (np.asarray(self.round(arr, "zero")) == arr) | np.isnan(arr)

    # ------------------------------------------------------------ arithmetic
    def _binop(self, op: int, a: Any, b: Any, rounding: str, rng: Any):
        A = _as_float_array(a, "a")
        B = _as_float_array(b, "b")
        try:
            A2, B2 = np.broadcast_arrays(A, B)
        except ValueError:
            raise ValueError(f"a and b cannot be broadcast together: shapes {A.shape} and {B.shape}") from None
        shape = A2.shape
        fa = np.ascontiguousarray(A2).ravel()
        fb = np.ascontiguousarray(B2).ravel()
        code = rounding_code(rounding)
        out = np.empty(fa.size, dtype=np.float64)
        rnd = _random63(rng, fa.size, code)
        K.binop_array(op, fa, fb, out, *self.params, code, rnd)
        if len(shape) == 0:
            return float(out[0])
        return out.reshape(shape)

    def add(self, a: Any, b: Any, rounding: str = "nearest", rng: Any = None):
        """Correctly rounded ``a + b`` (exact sum of the given doubles, rounded once)."""
        return self._binop(0, a, b, rounding, rng)

    def sub(self, a: Any, b: Any, rounding: str = "nearest", rng: Any = None):
        """Correctly rounded ``a - b``."""
        return self._binop(1, a, b, rounding, rng)

    def mul(self, a: Any, b: Any, rounding: str = "nearest", rng: Any = None):
        """Correctly rounded ``a * b``."""
        return self._binop(2, a, b, rounding, rng)

    def div(self, a: Any, b: Any, rounding: str = "nearest", rng: Any = None):
        """Correctly rounded ``a / b``."""
        return self._binop(3, a, b, rounding, rng)

    def sqrt(self, a: Any, rounding: str = "nearest", rng: Any = None):
        """Correctly rounded square root (NaN for negative input, sqrt(-0) = -0)."""
        A = _as_float_array(a, "a")
        flat = A.ravel()
        code = rounding_code(rounding)
        out = np.empty_like(flat)
        rnd = _random63(rng, flat.size, code)
        K.sqrt_array(flat, out, *self.params, code, rnd)
        if A.ndim == 0:
            return float(out[0])
        return out.reshape(A.shape)

    def ops(self, rounding: str = "nearest", rng: Any = None):
        """An arithmetic object for model functions ``f(x, u, t, ops)`` compiled by numba:
        ``ops.add(a, b)``, ``sub``, ``mul``, ``div``, ``sqrt``, ``neg``, ``store`` (round),
        and ``sin``, ``cos``, ``exp``, ``tanh``... (see :mod:`sdpkit.precision._ops`)."""
        from ._ops import emulated_ops

        return emulated_ops(self, rounding, rng)

    def __str__(self) -> str:
        sub = "" if self.subnormals else ", no subnormals"
        sat = ", saturating" if self.overflow == "saturate" else ""
        return f"{self.name} (t={self.t}, emin={self.emin}, emax={self.emax}{sub}{sat})"


_BUILTIN: dict[str, Format] = {
    f.name: f
    for f in (
        Format("binary16", 11, 15, description="IEEE 754 half precision"),
        Format("bfloat16", 8, 127, description="bfloat16 (binary32's range, 8-bit significand)"),
        Format("binary32", 24, 127, description="IEEE 754 single precision"),
        Format("binary64", 53, 1023, description="IEEE 754 double precision"),
        Format(
            "sdp23",
            23,
            127,
            subnormals=False,
            description=(
                "the report's 32-bit microprocessor float: 8-bit exponent and a 24-bit "
                "mantissa with its sign, Nb = 23 magnitude bits, leading bit stored "
                "(no hidden bit); |R| <= 2**-23 |x| when rounding to nearest"
            ),
        ),
        Format(
            "sdp47",
            47,
            1023,
            subnormals=False,
            description=(
                "the report's 60-bit mainframe word (CDC 6600 class): a 48-bit mantissa "
                "with its sign, Nb = 47 magnitude bits, leading bit stored; "
                "|R| <= 2**-47 |x| when rounding to nearest"
            ),
        ),
    )
}


def formats() -> dict[str, Format]:
    """The named formats: name -> :class:`Format`."""
    return dict(_BUILTIN)


def custom_format(
    t: int,
    emax: int = 1023,
    emin: int | None = None,
    *,
    subnormals: bool = True,
    overflow: str = "inf",
    name: str | None = None,
) -> Format:
    """A format of your own (``name`` defaults to ``"custom-t<t>"``)."""
    return Format(
        name or f"custom-t{t}", t, emax, emin, subnormals=subnormals, overflow=overflow,
        description="custom format",
    )


def get_format(spec: Any) -> Format:
    """A :class:`Format` from itself, a built-in name, or a mapping of Format fields.

    Names of the form ``t<N>`` (e.g. ``t30``) give a custom format with N significand
    bits and binary64's exponent range.
    """
    if isinstance(spec, Format):
        return spec
    if isinstance(spec, str):
        key = spec.strip().lower()
        if key in _BUILTIN:
            return _BUILTIN[key]
        if key.startswith("t") and key[1:].isdigit():
            return custom_format(int(key[1:]), name=key)
        raise ValueError(
            f"unknown format {spec!r}; valid formats: {sorted(_BUILTIN)} or 't<bits>' (e.g. 't30')"
        )
    if isinstance(spec, dict):
        d = dict(spec)
        allowed = {"name", "t", "emax", "emin", "subnormals", "overflow", "description"}
        bad = set(d) - allowed
        if bad:
            raise ValueError(f"unknown format keys {sorted(bad)}; valid keys: {sorted(allowed)}")
        if "t" not in d:
            raise ValueError("a custom format needs 't' (significand bits, leading bit included)")
        d.setdefault("name", f"custom-t{d['t']}")
        d.setdefault("emax", 1023)
        return Format(**d)
    raise ValueError(f"a format must be a Format, a name {sorted(_BUILTIN)} or a table; got {spec!r}")
