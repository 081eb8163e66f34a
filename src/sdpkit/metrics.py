"""Error indices between a simulated and a reference response at the sampling instants.

With ``e_k = y_sim(t_k) - y_ref(t_k)`` for ``k = 0..N-1`` on the grid ``t_k = k T``
(``t_f = t_{N-1}``), and ``R = max y_ref - min y_ref`` the reference's dynamic range:

========== =========================================== =====================================
name       definition                                  meaning
========== =========================================== =====================================
``mse``    ``(1/N) sum e_k^2``                         mean-square error (the report's MSE)
``rmse``   ``sqrt(mse)``                               root-mean-square error
``mae``    ``(1/N) sum |e_k|``                         mean absolute error (the report's MAE)
``mtae``   ``(1/N) sum t_k |e_k|``                     mean time-weighted absolute error
                                                       (the report's MTAE; units: output x s;
                                                       equals ``itae / t_f`` up to the
                                                       end-point rule)
``max``    ``max |e_k|``                               maximum absolute error
``ise``    ``T sum e_k^2``                             integral of squared error (rectangle rule)
``itae``   ``T sum t_k |e_k|``                         integral of time-weighted absolute error
``rel-rms`` ``rmse / R``                               RMS error relative to the dynamic range
``rel-max`` ``max / R``                                maximum error relative to the dynamic range
========== =========================================== =====================================

A simulation that diverged (non-finite samples) has every index ``inf``: it is marked,
never a silent NaN.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["INDICES", "error_index", "error_indices", "INDEX_DOCS"]


def _mse(e, t, T, R):
    return float(np.mean(e**2))


def _rmse(e, t, T, R):
    return float(np.sqrt(np.mean(e**2)))


def _mae(e, t, T, R):
    return float(np.mean(np.abs(e)))


def _mtae(e, t, T, R):
    return float(np.mean(t * np.abs(e)))


def _max(e, t, T, R):
    return float(np.max(np.abs(e)))


def _ise(e, t, T, R):
    return float(T * np.sum(e**2))


def _itae(e, t, T, R):
    return float(T * np.sum(t * np.abs(e)))


def _relrms(e, t, T, R):
    return float(np.sqrt(np.mean(e**2)) / R) if R > 0 else float("inf")


def _relmax(e, t, T, R):
    return float(np.max(np.abs(e)) / R) if R > 0 else float("inf")


INDICES: dict[str, Callable] = {
    "mse": _mse,
    "rmse": _rmse,
    "mae": _mae,
    "mtae": _mtae,
    "max": _max,
    "ise": _ise,
    "itae": _itae,
    "rel-rms": _relrms,
    "rel-max": _relmax,
}

INDEX_DOCS = {
    "mse": "mean-square error (1/N) sum e^2",
    "rmse": "root-mean-square error",
    "mae": "mean absolute error (1/N) sum |e|",
    "mtae": "mean time-weighted absolute error (1/N) sum t|e|",
    "max": "maximum absolute error",
    "ise": "integral of squared error T sum e^2",
    "itae": "integral of time-weighted absolute error T sum t|e|",
    "rel-rms": "RMS error / dynamic range of the reference",
    "rel-max": "maximum error / dynamic range of the reference",
}


def _check_index(name: str) -> Callable:
    key = str(name).strip().lower()
    if key not in INDICES:
        raise ValueError(f"unknown error index {name!r}; valid indices: {', '.join(INDICES)}")
    return INDICES[key]


def error_indices(y, y_ref, t, names=("mse",)) -> dict[str, float]:
    """Several error indices at once (see the module docstring for definitions)."""
    fns = {n: _check_index(n) for n in names}
    y = np.asarray(y, dtype=float)
    y_ref = np.asarray(y_ref, dtype=float)
    t = np.asarray(t, dtype=float)
    if y.shape != y_ref.shape:
        raise ValueError(f"simulated and reference responses differ in shape: {y.shape} and {y_ref.shape}")
    if y.shape[0] != t.shape[0]:
        raise ValueError(f"the responses have {y.shape[0]} samples but t has {t.shape[0]}")
    if y.size == 0:
        raise ValueError("the responses are empty")
    if not np.all(np.isfinite(y)):
        return {n: float("inf") for n in fns}
    e = y - y_ref
    T = float(t[1] - t[0]) if t.size > 1 else 1.0
    R = float(np.max(y_ref) - np.min(y_ref))
    with np.errstate(over="ignore"):
        return {n: f(e, t, T, R) for n, f in fns.items()}


def error_index(y, y_ref, t, name: str = "mse") -> float:
    """One error index of ``y`` against ``y_ref`` sampled at ``t``."""
    return error_indices(y, y_ref, t, (name,))[name]
