"""One way to score a model against a reference: the error indices and their names.

Every part that scores a simulation (the workbench sweep, the budget bisection, FO's
comparisons, TD's designs, ranking and error zones) computes its numbers here, under one
set of names (:data:`INDICES`; :func:`canonical_index` maps the aliases, e.g. the TD
results' former ``max_error``, ``l1_error``, ``l2_error``).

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
``l1``     ``sum |e_k|``                               L1 norm of the error (TD eq. 1-19)
``l2``     ``sqrt(sum e_k^2)``                         Euclidean norm of the error (TD)
========== =========================================== =====================================

A simulation that diverged (non-finite samples) has every index ``inf``: it is marked,
never a silent NaN.

Responses may have several channels (shape (N, c)): the indices are then those of the stacked
error, every channel's samples together (``mse`` is the mean over all channels and samples,
``max`` the largest over all; ``R`` the range over all channels).

**Round-off.** :func:`roundoff_floor` is the value an index takes when the error is a relative
``ROUNDOFF`` of the response's size (the accuracy of the exact reference).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np

__all__ = [
    "INDEX_ALIASES",
    "INDEX_DOCS",
    "INDICES",
    "ROUNDOFF",
    "Scores",
    "aggregate",
    "canonical_index",
    "error_index",
    "error_indices",
    "roundoff_floor",
    "score",
    "score_error",
    "score_model",
]

#: relative accuracy of the exact reference: errors below this fraction of the response's size
#: are round-off
ROUNDOFF = 1e-12


def _mse(e, t, T, R):
    return float(np.mean(e**2))


def _rmse(e, t, T, R):
    return float(np.sqrt(np.mean(e**2)))


def _mae(e, t, T, R):
    return float(np.mean(np.abs(e)))


def _tw(t, e):
    return t.reshape(-1, *([1] * (e.ndim - 1)))


def _mtae(e, t, T, R):
    return float(np.mean(_tw(t, e) * np.abs(e)))


def _max(e, t, T, R):
    return float(np.max(np.abs(e)))


def _ise(e, t, T, R):
    return float(T * np.sum(e**2) / (e.size // max(len(t), 1)))


def _itae(e, t, T, R):
    return float(T * np.sum(_tw(t, e) * np.abs(e)) / (e.size // max(len(t), 1)))


def _relrms(e, t, T, R):
    return float(np.sqrt(np.mean(e**2)) / R) if R > 0 else float("inf")


def _relmax(e, t, T, R):
    return float(np.max(np.abs(e)) / R) if R > 0 else float("inf")


def _l1(e, t, T, R):
    return float(np.sum(np.abs(e)))


def _l2(e, t, T, R):
    return float(np.sqrt(np.sum(e * e)))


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
    "l1": _l1,
    "l2": _l2,
}

#: other spellings of the index names (the TD results' former keys among them)
INDEX_ALIASES: dict[str, str] = {
    "max_error": "max", "max-error": "max", "maxerror": "max", "linf": "max",
    "l1_error": "l1", "l1-error": "l1", "l2_error": "l2", "l2-error": "l2",
    "rel_rms": "rel-rms", "relrms": "rel-rms", "rel_max": "rel-max", "relmax": "rel-max",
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
    "l1": "L1 norm of the error sum |e|",
    "l2": "Euclidean norm of the error sqrt(sum e^2)",
}


def canonical_index(name: str) -> str:
    """The one name of an index (aliases accepted); ``ValueError`` listing the valid names."""
    key = str(name).strip().lower()
    key = INDEX_ALIASES.get(key, key)
    if key not in INDICES:
        raise ValueError(f"unknown error index {name!r}; valid indices: {', '.join(INDICES)}")
    return key


def _check_index(name: str) -> Callable:
    return INDICES[canonical_index(name)]


def error_indices(y, y_ref, t, names=("mse",)) -> dict[str, float]:
    """Several error indices at once (see the module docstring for definitions)."""
    fns = {n: INDICES[canonical_index(n)] for n in names}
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


def roundoff_floor(index: str, scale: float, t_final: float, dynamic_range: float | None = None,
                   samples: int | None = None) -> float:
    """The value of ``index`` for an error of relative size :data:`ROUNDOFF` of ``scale``
    (the largest |y_ref|) over a horizon ``t_final`` (``samples``: the number of samples,
    needed by the sums ``l1`` and ``l2``)."""
    e = ROUNDOFF * float(scale)
    key = canonical_index(index)
    tf = max(float(t_final), 1e-300)
    if key == "mse":
        return e * e
    if key == "ise":
        return e * e * tf
    if key in ("rmse", "mae", "max"):
        return e
    if key == "mtae":
        return e * tf
    if key == "itae":
        return e * tf * tf
    if key == "l1":
        return e * max(int(samples or 1), 1)
    if key == "l2":
        return e * math.sqrt(max(int(samples or 1), 1))
    if key in ("rel-rms", "rel-max"):
        R = float(dynamic_range) if dynamic_range else float(scale)
        return e / R if R > 0 else ROUNDOFF
    _check_index(key)
    return e  # pragma: no cover




class Scores(dict):
    """Index name -> value, read by any spelling of the name (``s["max_error"]`` is ``s["max"]``)."""

    def __getitem__(self, key: Any) -> Any:
        if not dict.__contains__(self, key) and isinstance(key, str):
            key = INDEX_ALIASES.get(key.strip().lower(), key)
        return dict.__getitem__(self, key)

    def get(self, key: Any, default: Any = None) -> Any:
        try:
            return self[key]
        except KeyError:
            return default

    def __contains__(self, key: object) -> bool:
        if isinstance(key, str) and not dict.__contains__(self, key):
            key = INDEX_ALIASES.get(key.strip().lower(), key)
        return dict.__contains__(self, key)


def score(y: Any, y_ref: Any, t: Any, indices: Sequence[str] = ("mse",)) -> Scores:
    """The indices of ``y`` against ``y_ref`` at the instants ``t`` (names as given)."""
    return Scores(error_indices(y, y_ref, t, tuple(indices)))


def score_error(e: Any, indices: Sequence[str] = ("max", "l1", "l2", "mse", "mae"), t: Any = None,
                dynamic_range: float = 0.0) -> Scores:
    """The indices of an error sequence ``e`` (canonical names; ``inf`` for a non-finite
    error). ``t`` (default ``0, 1, ...``) is needed by the time-weighted indices only."""
    e = np.asarray(e, dtype=float)
    names = [canonical_index(n) for n in indices]
    if not np.all(np.isfinite(e)):
        return Scores({n: float("inf") for n in names})
    tt = np.arange(e.shape[0], dtype=float) if t is None else np.asarray(t, dtype=float)
    T = float(tt[1] - tt[0]) if tt.size > 1 else 1.0
    with np.errstate(over="ignore"):
        return Scores({n: INDICES[n](e, tt, T, float(dynamic_range)) for n in names})


def aggregate(per_input: Mapping[str, Mapping[str, float]], labels: Sequence[str]) -> Scores:
    """One set of indices over several inputs: max of ``max``, sum of ``l1``,
    root-sum-square of ``l2``, mean of the others."""
    e = [per_input[lab] for lab in labels]
    n = len(e)
    out = Scores()
    for k in e[0]:
        if k == "max":
            out[k] = max(x[k] for x in e)
        elif k == "l1":
            out[k] = sum(x[k] for x in e)
        elif k == "l2":
            out[k] = math.sqrt(sum(x[k] ** 2 for x in e))
        else:
            out[k] = sum(x[k] for x in e) / n
    return out


def score_model(model: Any, system: Any, signal: Any, t_final: float, indices: Sequence[str] = ("mse",),
                ref: Any = None) -> tuple[Any, Any, Scores]:
    """Simulate a discrete ``model`` on ``signal`` over ``0..t_final`` and score it against
    the exact response of ``system`` at the model's instants (``ref``: that reference,
    when already computed). Returns ``(response, reference, scores)``."""
    from .reference import reference

    if ref is None:
        ref = reference(system, signal, T=model.T, t_final=t_final)
    r = model.simulate(signal, t_final)
    return r, ref, score(r.y, ref.y, ref.t, indices)
