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

Responses may have several channels (shape (N, c)): the indices are then those of the stacked
error, every channel's samples together (``mse`` is the mean over all channels and samples,
``max`` the largest over all; ``R`` the range over all channels).

**Unstable plants.** The response of an unstable plant grows like exp(sigma t), and so does any
model's error; indices of the raw error then measure the last instants only. For such plants the
study uses :func:`relative_to_envelope`: ``e_k / E_k`` and ``y_k / E_k`` with the envelope
``E_k = max(max_{j<=k} |y_ref(t_j)|, Y exp(-sigma (t_f - t_k)))`` (Y = max |y_ref| over the
horizon, sigma the plant's largest growth rate), so every index is relative to the size the exact
response has reached by then, and a method of order p still shows error ~ T^p.

**Round-off.** :func:`roundoff_floor` is the value an index takes when the error is a relative
``ROUNDOFF`` of the response's size (the accuracy of the exact reference); values at or under it
are labelled "at round-off" (or "exact" when zero) and are not used to fit orders.

Also here: :func:`step_info` (rise time, overshoot, settling time) and
:func:`frequency_errors` (|H(jw) - Hd(e^{jwT})|, phase error and phase delay).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ._repr import notebook_repr

__all__ = [
    "INDEX_DOCS",
    "INDICES",
    "ROUNDOFF",
    "StepInfo",
    "error_index",
    "error_indices",
    "frequency_errors",
    "level",
    "relative_to_envelope",
    "roundoff_floor",
    "step_info",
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


def roundoff_floor(index: str, scale: float, t_final: float, dynamic_range: float | None = None) -> float:
    """The value of ``index`` for an error of relative size :data:`ROUNDOFF` of ``scale``
    (the largest |y_ref|) over a horizon ``t_final``."""
    e = ROUNDOFF * float(scale)
    key = str(index).strip().lower()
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
    if key in ("rel-rms", "rel-max"):
        R = float(dynamic_range) if dynamic_range else float(scale)
        return e / R if R > 0 else ROUNDOFF
    _check_index(key)
    return e  # pragma: no cover


def level(value: float, floor: float) -> str:
    """``"exact"`` for 0, ``"at round-off"`` at or under ``floor``, else ``""``."""
    if value == 0.0:
        return "exact"
    if np.isfinite(value) and value <= floor:
        return "at round-off"
    return ""


def relative_to_envelope(y, y_ref, t, sigma: float):
    """``(y / E, y_ref / E)`` with the envelope E of the exact response (module docstring).

    Works per channel for (N, c) arrays. ``sigma`` is the plant's largest growth rate (1/s).
    """
    y = np.asarray(y, dtype=float)
    y_ref = np.asarray(y_ref, dtype=float)
    t = np.asarray(t, dtype=float)
    a = np.abs(y_ref)
    run = np.maximum.accumulate(a, axis=0)
    Y = np.max(a, axis=0)
    tail = np.exp(-max(float(sigma), 0.0) * (t[-1] - t))
    E = np.maximum(run, _tw(tail, a) * Y)
    E = np.where(E > 0, E, 1.0)
    return y / E, y_ref / E


@notebook_repr
@dataclass(frozen=True)
class StepInfo:
    """Rise time (10 % to 90 % of the final value), overshoot (% of the final value), peak time
    and settling time (last entry into the +-``settle`` band around the final value), in s."""

    rise_time: float
    overshoot: float
    peak_time: float
    settling_time: float
    final_value: float


def _crossing(t, y, level_, start=0):
    idx = np.nonzero(y[start:] >= level_)[0]
    if idx.size == 0:
        return float("nan")
    k = start + int(idx[0])
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (t[k] - t[k - 1]) * (level_ - y0) / (y1 - y0)) if y1 != y0 else float(t[k])


def step_info(t, y, final: float | None = None, settle: float = 0.02) -> StepInfo:
    """Step-response characteristics of samples ``y`` at times ``t`` (crossings interpolated
    linearly between samples). ``final`` defaults to the last sample."""
    t = np.asarray(t, dtype=float).ravel()
    y = np.asarray(y, dtype=float).ravel()
    if t.size != y.size or t.size < 2:
        raise ValueError("step_info needs at least two samples and as many times as samples")
    if not np.all(np.isfinite(y)):
        nan = float("nan")
        return StepInfo(nan, nan, nan, nan, nan)
    yf = float(y[-1] if final is None else final)
    if yf == 0:
        nan = float("nan")
        return StepInfo(nan, nan, nan, nan, yf)
    s = np.sign(yf)
    z = s * y
    f = abs(yf)
    t10 = _crossing(t, z, 0.1 * f)
    t90 = _crossing(t, z, 0.9 * f)
    k = int(np.argmax(z))
    over = max(0.0, (float(z[k]) - f) / f * 100.0)
    out = np.nonzero(np.abs(z - f) > settle * f)[0]
    if out.size == 0:
        ts = float(t[0])
    elif out[-1] == t.size - 1:
        ts = float("nan")
    else:
        j = int(out[-1])
        d0, d1 = abs(z[j] - f), abs(z[j + 1] - f)
        ts = float(t[j] + (t[j + 1] - t[j]) * (d0 - settle * f) / (d0 - d1)) if d0 != d1 else float(t[j + 1])
    return StepInfo(t90 - t10, over, float(t[k]), ts, yf)


def frequency_errors(system, model, w) -> dict[str, np.ndarray]:
    """Frequency-domain comparison of a discrete model with its continuous system at ``w``
    (rad/s): ``abs`` = |H(jw) - Hd(e^{jwT})|, ``rel`` = abs / |H(jw)|, ``phase`` = arg Hd -
    arg H in degrees (wrapped to (-180, 180]), ``delay`` = -phase / w in s (positive when the
    model lags)."""
    w = np.atleast_1d(np.asarray(w, dtype=float))
    if np.any(~np.isfinite(w)) or np.any(w <= 0):
        raise ValueError("frequencies must be finite and > 0 rad/s")
    h = np.asarray(system.freqresp(w))
    hd = np.asarray(model.freqresp(w))
    with np.errstate(divide="ignore", invalid="ignore"):
        ab = np.abs(hd - h)
        rel = ab / np.abs(h)
        ph = np.angle(hd / h, deg=True)
    ph = np.where(ph <= -180.0, ph + 360.0, ph)
    return {"w": w, "abs": ab, "rel": rel, "phase": ph, "delay": -np.deg2rad(ph) / w}
