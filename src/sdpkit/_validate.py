"""Small argument checks shared across the package (one message for one mistake)."""

from __future__ import annotations

import json
import math
from typing import Any

import numpy as np

from .errors import InputError, LimitError

__all__ = ["check_period", "as_bool", "as_list", "finite_array", "check_size", "real_number", "positive_number",
           "number_in", "whole_number"]


def check_period(T: Any) -> float:
    """``T`` as a float, or a clear error: the sampling period must be finite and > 0 s.

    A bool is refused (``T=True`` is not read as 1 s; python-control uses ``dt=True`` for
    "discrete, period unspecified", which has no meaning here).
    """
    if isinstance(T, (bool, np.bool_)):
        raise ValueError(f"the sampling period T must be a number of seconds > 0, got the bool {T!r}")  # noqa: TRY004
    try:
        T = float(T)
    except (TypeError, ValueError):
        raise TypeError(f"the sampling period T must be a number of seconds, got {T!r}") from None
    if not math.isfinite(T) or T <= 0:
        raise ValueError(f"the sampling period T must be a finite number of seconds > 0, got {T}")
    if T < T_MIN:
        raise ValueError(f"the sampling period T = {T:g} s is below the smallest supported, {T_MIN:g} s "
                         "(1/T and T^n would leave floating point)")
    return T


#: the smallest sampling period accepted (1 ps): below it 1/T, T^n overflow or underflow
T_MIN = 1e-12


def as_bool(value: Any, what: str) -> bool:
    """A boolean option (a TOML ``true``/``false``); a string such as ``"no"`` or a number
    is refused instead of being read as Python truthiness."""
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    raise InputError(f"{what} must be true or false (a TOML boolean), got {value!r}")


def as_list(value: Any, what: str) -> list[Any]:
    """A list option; a string (which would be read character by character) or a table is
    refused with the fix in the message."""
    if isinstance(value, str):
        raise InputError(f"{what} must be a list, got the string {value!r} (write {what} = [{json.dumps(value)}])")
    if isinstance(value, (list, tuple)):
        return list(value)
    raise InputError(f"{what} must be a list, got {type(value).__name__} {value!r}")


def finite_array(value: Any, what: str) -> np.ndarray:
    """``value`` as a float array, refusing NaN and infinity (they would run silently)."""
    try:
        a = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be numbers, got {value!r}") from None
    if not np.all(np.isfinite(a)):
        raise InputError(f"{what} must be finite numbers (no nan or inf), got {value!r}")
    return a


def check_size(n: float, limit: int, what: str) -> int:
    """A user-controlled count ``n`` checked against ``limit`` before anything is
    allocated; the limit is in the message."""
    if not math.isfinite(n) or n > limit:
        raise LimitError(f"{what} would be {n:.4g}, above the limit of {limit:,}; reduce it")
    return int(n)


def real_number(value: Any, what: str) -> float:
    """``value`` as a finite float; a bool, a non-number or NaN/inf is an :class:`InputError`
    worded ``what must be ..., got ...`` (the one check behind the helpers below)."""
    if isinstance(value, (bool, np.bool_)):
        raise InputError(f"{what} must be a number, got the bool {value!r}")
    try:
        f = float(value)
    except (TypeError, ValueError):
        raise InputError(f"{what} must be a number, got {value!r}") from None
    if not math.isfinite(f):
        raise InputError(f"{what} must be finite, got {value!r}")
    return f


def positive_number(value: Any, what: str) -> float:
    """A finite number > 0 (a period, a duration, a tolerance, a bound)."""
    f = _real_or(value, what, "a positive number")
    if not f > 0:
        raise InputError(f"{what} must be a positive number, got {value!r}")
    return f


def number_in(value: Any, what: str, low: float, high: float, *, low_open: bool = True, high_open: bool = False) -> float:
    """A finite number in the interval given (open or closed at each end; the interval is in
    the message, e.g. ``pole_radius must be a number in (0, 1], got 1.5``)."""
    span = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
    f = _real_or(value, what, f"a number in {span}")
    if (f <= low if low_open else f < low) or (f >= high if high_open else f > high):
        raise InputError(f"{what} must be a number in {span}, got {value!r}")
    return f


def whole_number(value: Any, what: str, low: int = 0) -> int:
    """A whole number >= ``low`` (``3.0`` is accepted as 3; ``2.5``, a bool, None are not)."""
    f = _real_or(value, what, f"a whole number >= {low}")
    if f != int(f) or f < low:
        raise InputError(f"{what} must be a whole number >= {low}, got {value!r}")
    return int(f)


def _real_or(value: Any, what: str, kind: str) -> float:
    try:
        return real_number(value, what)
    except InputError:
        raise InputError(f"{what} must be {kind}, got {value!r}") from None
