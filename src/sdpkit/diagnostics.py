"""What sdpkit tells a user about a study: warning categories, checks, and the plant-relative
judgement of a discrete model's stability.

Every warning sdpkit emits is a :class:`SdpkitWarning` (a ``UserWarning``), so a user can
filter them as one family (``warnings.simplefilter("error", sd.SdpkitWarning)``) or one kind:

======================== ====================================================================
category                 when
======================== ====================================================================
``AliasingWarning``      an input has a frequency at or above the Nyquist frequency pi/T
``PeriodWarning``        T is larger than ``PERIOD_FRACTION`` times the fastest time constant
                         (1/|p| over the plant's nonzero poles p)
``HorizonWarning``       ``t_final`` is shorter than ``HORIZON_PERIODS`` periods
``PoleMappingWarning``   a model pole lies farther than ``POLE_DISTANCE`` (in the z-plane)
                         from exp(pT) of the continuous pole it approximates
``StabilityWarning``     the model's stability differs from the plant's (see :func:`judge`)
======================== ====================================================================

Stability is judged against the plant, not against the unit circle alone. With ``sigma`` the
plant's largest growth rate (max Re p) and ``sigma_d = ln(rho) / T`` the model's (rho its
spectral radius), a model is flagged when

- the plant is asymptotically stable and rho > 1 (``"unstable model"``);
- the plant is unstable (sigma > 0) and rho <= 1 (``"stable model of an unstable plant"``);
- the plant is marginal or unstable and the model outgrows it by more than a factor
  ``GROWTH_FACTOR`` over the horizon: ``(sigma_d - max(sigma, 0)) t_final > ln(GROWTH_FACTOR)``
  (``"grows faster than the plant"``).

An accurate model of an unstable plant is unstable itself and is not flagged.
"""

from __future__ import annotations

import functools
import math
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

__all__ = [
    "GROWTH_FACTOR",
    "HORIZON_PERIODS",
    "PERIOD_FRACTION",
    "POLE_DISTANCE",
    "AliasingWarning",
    "Diagnostic",
    "HorizonWarning",
    "PeriodWarning",
    "PoleMappingWarning",
    "SdpkitWarning",
    "StabilityWarning",
    "check_horizon",
    "check_inputs",
    "check_period_for",
    "check_pole_mapping",
    "emit",
    "judge",
    "judge_growth",
    "plant_growth",
    "plant_kind",
    "summarize",
]

#: warn when T > PERIOD_FRACTION / |p| for the fastest nonzero plant pole p
PERIOD_FRACTION = 1.0
#: warn when t_final < HORIZON_PERIODS * T
HORIZON_PERIODS = 5
#: warn when a model pole is farther than this from exp(pT) in the z-plane
POLE_DISTANCE = 0.1
#: a model of a marginal or unstable plant that outgrows it by more than this factor over
#: the horizon is flagged
GROWTH_FACTOR = 2.0


class SdpkitWarning(UserWarning):
    """Base class of every warning sdpkit emits."""


class AliasingWarning(SdpkitWarning):
    """An input frequency at or above the Nyquist frequency pi/T."""


class PeriodWarning(SdpkitWarning):
    """A sampling period large against the plant's fastest time constant."""


class HorizonWarning(SdpkitWarning):
    """A horizon of only a few sampling periods."""


class PoleMappingWarning(SdpkitWarning):
    """A model pole far from exp(pT)."""


class StabilityWarning(SdpkitWarning):
    """A model whose stability differs from the plant's."""


@dataclass(frozen=True)
class Diagnostic:
    """One finding: its category, the message, and the method and period it concerns."""

    category: type
    message: str
    method: str = ""
    T: float | None = None
    subject: str = ""

    @property
    def kind(self) -> str:
        return self.category.__name__


def _eig(system) -> np.ndarray:
    return np.asarray(system.eigenvalues, dtype=complex)


def _tol(ev: np.ndarray) -> float:
    return 1e-9 * max(1.0, float(np.max(np.abs(ev), initial=0.0)))


def plant_growth(system) -> float:
    """The plant's largest growth rate max Re p (1/s); 0 for a plant with no poles."""
    ev = _eig(system)
    return float(np.max(ev.real, initial=-math.inf)) if ev.size else -math.inf


def plant_kind(system) -> str:
    """``"stable"`` (every Re p < 0), ``"marginal"`` (poles on the imaginary axis, e.g. at
    s = 0, none to the right) or ``"unstable"`` (some Re p > 0)."""
    ev = _eig(system)
    if ev.size == 0:
        return "stable"
    s, tol = float(np.max(ev.real)), _tol(ev)
    if s > tol:
        return "unstable"
    if s >= -tol:
        return "marginal"
    return "stable"


def judge(system, model, t_final: float) -> str:
    """The flag of ``model`` against the plant ``system`` over ``t_final`` ('' when it behaves
    like the plant); see the module docstring."""
    return judge_growth(plant_kind(system), plant_growth(system), model, t_final)


def judge_growth(kind: str, sigma: float, model, t_final: float) -> str:
    """:func:`judge` for an exact system described by its kind and growth rate ``sigma``."""
    from .model import STABILITY_TOL

    rho = model.spectral_radius
    if kind == "stable":
        return "unstable model" if rho > 1.0 + STABILITY_TOL else ""
    if kind == "unstable" and rho <= 1.0 + STABILITY_TOL:
        return "stable model of an unstable plant"
    sigma_d = math.log(rho) / model.T if rho > 0 else -math.inf
    if (sigma_d - max(sigma, 0.0)) * float(t_final) > math.log(GROWTH_FACTOR):
        return "grows faster than the plant"
    return ""


def _fastest(system) -> float:
    ev = _eig(system)
    ev = ev[np.abs(ev) > _tol(ev)]
    return float(np.max(np.abs(ev), initial=0.0))


def check_period_for(system, T: float) -> list[Diagnostic]:
    """T larger than PERIOD_FRACTION of the fastest time constant."""
    w = _fastest(system)
    if w > 0 and T * w > PERIOD_FRACTION:
        return [Diagnostic(PeriodWarning,
                           f"T = {T:g} s is larger than {PERIOD_FRACTION:g} x the fastest time constant "
                           f"{1.0 / w:.4g} s (|p| = {w:.4g} rad/s): the model cannot follow that mode", T=T)]
    return []


def _frequencies(signal) -> list[float]:
    gen = signal.generator() if hasattr(signal, "generator") else None
    if gen is None:
        return []
    ev = np.linalg.eigvals(np.atleast_2d(gen[0])) if np.size(gen[0]) else np.zeros(0)
    return sorted({round(abs(float(v.imag)), 12) for v in ev if abs(v.imag) > 0})


def check_inputs(signals: Iterable[Any], T: float) -> list[Diagnostic]:
    """Input frequencies at or above the Nyquist frequency pi/T (they alias)."""
    out = []
    wn = math.pi / T
    for s in signals:
        for w in _frequencies(s):
            if w >= wn * (1 - 1e-12):
                out.append(Diagnostic(AliasingWarning,
                                      f"input {s.label} has frequency {w:g} rad/s, at or above the Nyquist "
                                      f"frequency pi/T = {wn:.4g} rad/s at T = {T:g} s: its samples alias", T=T,
                                      subject=s.label))
    return out


def check_horizon(T: float, t_final: float) -> list[Diagnostic]:
    """A horizon shorter than HORIZON_PERIODS periods."""
    if t_final < HORIZON_PERIODS * T:
        return [Diagnostic(HorizonWarning,
                           f"t_final = {t_final:g} s is shorter than {HORIZON_PERIODS} periods of T = {T:g} s: "
                           "the indices rest on a handful of samples", T=T)]
    return []


@functools.lru_cache(maxsize=32)
def _perms(n: int, m: int) -> np.ndarray:
    import itertools

    return np.array(list(itertools.permutations(range(m), n)), dtype=np.intp).reshape(-1, n)


def _assignment(cost: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-cost pairing of rows with distinct columns (``scipy.optimize.
    linear_sum_assignment``); small problems by vectorized enumeration (at most 5040
    pairings), larger ones (a multistep method's parasitic poles) by the Hungarian method
    of :mod:`sdpkit._assignment`, so that no sweep imports scipy.optimize (0.15-0.6 s)."""
    n, m = cost.shape
    if 0 < n <= m:
        # each row's nearest column, where they are distinct and every row's nearest is nearer
        # than its second by more than the sums' rounding: the unique optimum (what the
        # enumeration or the Hungarian method below finds), at once
        j = np.argmin(cost, axis=1)
        if len(set(j.tolist())) == n:  # (not np.unique: its first call imports numpy.ma)
            srt = np.sort(cost, axis=1)
            gap = float(np.min(srt[:, 1] - srt[:, 0])) if m > 1 else math.inf
            if gap > 1e-12 * float(np.sum(srt[:, -1]) + np.sum(srt[:, 0])):
                return np.arange(n), j
    if n <= m and math.perm(m, n) <= 5040:
        P = _perms(n, m)
        best = P[int(np.argmin(cost[np.arange(n), P].sum(axis=1)))]
        return np.arange(n), best
    from ._assignment import min_cost_assignment

    return min_cost_assignment(cost)


def check_pole_mapping(system, model, method: str = "") -> list[Diagnostic]:
    """Model poles farther than POLE_DISTANCE from exp(pT) of the plant's poles.

    Each continuous pole is paired with one model pole (minimum total distance); extra model
    poles (the parasitic roots of multistep methods) are not paired.
    """
    p = _eig(system)
    # the poles without the zpk check (a model's derived forms are built on first use)
    zd = np.asarray(model.state_poles if hasattr(model, "state_poles") else model.poles, dtype=complex)
    if p.size == 0 or zd.size == 0:
        return []
    with np.errstate(over="ignore", invalid="ignore"):
        target = np.exp(p * model.T)
        cost = np.abs(target[:, None] - zd[None, :])
    if not np.all(np.isfinite(cost)):
        cost = np.where(np.isfinite(cost), cost, 1e300)
    rows, cols = _assignment(cost)
    d = cost[rows, cols]
    if d.size and float(np.max(d)) > POLE_DISTANCE:
        i = int(np.argmax(d))
        return [Diagnostic(PoleMappingWarning,
                           f"{method or model.method} at T = {model.T:g} s: a pole moved {d[i]:.3g} from "
                           f"exp(pT) = {target[rows[i]]:.4g} (p = {p[rows[i]]:.4g}) to {zd[cols[i]]:.4g}",
                           method=method or model.method, T=model.T)]
    return []


def emit(diags: Iterable[Diagnostic], stacklevel: int = 3) -> None:
    """Issue each diagnostic as a Python warning of its category."""
    for d in diags:
        warnings.warn(d.message, d.category, stacklevel=stacklevel)


def summarize(diags: Sequence[Diagnostic]) -> list[Diagnostic]:
    """One diagnostic per (category, method): the first message, with the periods it
    applies to when there are several."""
    groups: dict[tuple, list[Diagnostic]] = {}
    for d in diags:
        groups.setdefault((d.category, d.method, d.subject, d.message if d.T is None else ""), []).append(d)
    out = []
    for (cat, method, subject, _), ds in groups.items():
        Ts = sorted({d.T for d in ds if d.T is not None})
        msg = ds[0].message
        if len(Ts) > 1:
            msg += f" (also at {len(Ts) - 1} other period{'s' if len(Ts) > 2 else ''} up to T = {max(Ts):g} s)"
        out.append(Diagnostic(cat, msg, method, ds[0].T, subject))
    return out
