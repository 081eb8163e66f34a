"""Frequency grids and weights of the FO design (``"start:stop:count"``,
``"log:start:stop:count"`` or a list, in rad/s, at or below ``pi/T``).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from .._validate import check_size, whole_number
from ..methods import check_period

#: points of the default grid (the report's 20 points, 0.035..0.7 of the Nyquist frequency)
DEFAULT_GRID_COUNT = 20
#: the most frequencies a grid may have (checked before the grid is allocated)
MAX_GRID_POINTS = 100_000



# ---------------------------------------------------------------------------------------------
# frequency grids
# ---------------------------------------------------------------------------------------------
def _num(text: str, what: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise ValueError(f"{what}: {text!r} is not a number") from None
    if not math.isfinite(v):
        raise ValueError(f"{what}: {text!r} is not finite")
    return v


def _int_count(text: Any, what: str) -> int:
    return whole_number(text, f"{what}: the point count", 1)


def frequency_grid(spec: Any = None, T: float | None = None) -> np.ndarray:
    """Frequencies (rad/s) of an FO grid.

    ``spec``: ``"start:stop:count"`` (uniform, ``numpy.linspace``), ``"log:start:stop:count"``
    (logarithmic, ``start > 0``), a list of numbers (or a string of numbers separated by
    commas or spaces), or None for the default (20 points from ``0.035 pi/T`` to
    ``0.7 pi/T``; needs ``T``). With ``T`` given, a frequency above the Nyquist
    frequency ``pi/T`` is rejected.
    """
    if spec is None:
        if T is None:
            raise ValueError("grid: the default grid needs the sampling period T")
        T = check_period(T)
        wn = math.pi / T
        w = np.linspace(0.7 * wn / DEFAULT_GRID_COUNT, 0.7 * wn, DEFAULT_GRID_COUNT)
    elif isinstance(spec, str):
        text = spec.strip()
        if not text:
            raise ValueError("grid is empty; give 'start:stop:count', 'log:start:stop:count' or a list of rad/s")
        if ":" in text:
            parts = [p.strip() for p in text.split(":")]
            log = parts[0].lower() == "log"
            if log:
                parts = parts[1:]
            if len(parts) != 3:
                raise ValueError(
                    f"grid {spec!r}: expected 'start:stop:count' or 'log:start:stop:count' (rad/s)")
            a = _num(parts[0], f"grid {spec!r}")
            b = _num(parts[1], f"grid {spec!r}")
            n = _int_count(parts[2], f"grid {spec!r}")
            check_size(n, MAX_GRID_POINTS, f"grid {spec!r}: the number of frequencies")
            if b < a:
                raise ValueError(f"grid {spec!r}: stop {b} is below start {a}")
            if n == 1 and b != a:
                raise ValueError(f"grid {spec!r}: one point needs start == stop")
            if log:
                if a <= 0:
                    raise ValueError(f"grid {spec!r}: a logarithmic grid needs start > 0 rad/s, got {a}")
                w = np.geomspace(a, b, n)
            else:
                w = np.linspace(a, b, n)
        else:
            parts = [p for p in text.replace(",", " ").split() if p]
            check_size(len(parts), MAX_GRID_POINTS, "the number of grid frequencies")
            w = np.array([_num(p, f"grid {spec!r}") for p in parts], float)
    else:
        try:
            w = np.atleast_1d(np.asarray(spec, dtype=float))
        except (TypeError, ValueError):
            raise ValueError(f"grid must be 'start:stop:count', 'log:start:stop:count' or numbers, got {spec!r}") from None
        if w.ndim != 1:
            raise ValueError(f"grid must be one-dimensional, got shape {w.shape}")
        check_size(w.size, MAX_GRID_POINTS, "the number of grid frequencies")
        if not np.all(np.isfinite(w)):
            raise ValueError("grid contains non-finite frequencies")
    if w.size == 0:
        raise ValueError("grid is empty; give at least one frequency (rad/s)")
    if np.any(w < 0):
        raise ValueError(f"grid frequencies must be >= 0 rad/s, got {float(w.min())}")
    if len(np.unique(w)) != len(w):
        raise ValueError("grid has repeated frequencies")
    if T is not None:
        T = check_period(T)
        wn = math.pi / T
        if np.any(w > wn * (1 + 1e-12)):
            bad = float(w.max())
            raise ValueError(
                f"grid frequency {bad:g} rad/s is above the Nyquist frequency pi/T = {wn:.6g} rad/s (T = {T:g} s): "
                "a discrete model cannot be fitted there")
    return w


def _weights(weights: Any, w: np.ndarray, H: np.ndarray) -> np.ndarray:
    if weights is None:
        return np.ones_like(w)
    if isinstance(weights, str):
        key = weights.strip().lower()
        if key == "relative":
            mag = np.abs(H)
            if np.any(mag == 0):
                raise ValueError("weights='relative' needs H(jw) != 0 at every grid frequency")
            return 1.0 / mag**2
        raise ValueError(f"weights must be None, 'relative' or one number >= 0 per grid frequency, got {weights!r}")
    try:
        v = np.atleast_1d(np.asarray(weights, float))
    except (TypeError, ValueError):
        raise ValueError(f"weights must be numbers, got {weights!r}") from None
    if v.shape != w.shape:
        raise ValueError(f"weights has {v.size} entries but the grid has {w.size} frequencies")
    if not np.all(np.isfinite(v)) or np.any(v < 0) or not np.any(v > 0):
        raise ValueError("weights must be finite, >= 0 and not all zero")
    return v
