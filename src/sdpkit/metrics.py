"""Error indices between a simulated and a reference response at the sampling instants.

The error indices (``mse``, ``rmse``, ``mae``, ``mtae``, ``max``, ``ise``, ``itae``,
``rel-rms``, ``rel-max``, ``l1``, ``l2``; definitions in :mod:`sdpkit.scoring`) are scored
between a simulated and a reference response at the sampling instants. The indices themselves (and their one set of names) live in :mod:`sdpkit.scoring` and are
re-exported here. A simulation that diverged (non-finite samples) has every index ``inf``: it is marked,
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

from dataclasses import dataclass

import numpy as np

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

from .scoring import (  # noqa: F401  (the indices live in sdpkit.scoring; re-exported)
    INDEX_DOCS,
    INDICES,
    ROUNDOFF,
    _check_index,
    _tw,
    error_index,
    error_indices,
    roundoff_floor,
)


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
