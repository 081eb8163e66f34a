"""Time-domain optimal discrete models (the report's Part I §1.1.2).

A discrete model in the cascade form of eq. 1-2 (``NZ`` zeros, ``NP`` poles, gain ``A``)
is chosen to minimize an error between its simulated response and the exact continuous
response at the sampling instants ``t_k = k T``, ``k = 0..N`` (``t_N <= t_final``):

- ``"minmax"`` (Chebyshev, eqs. 1-15..1-17): ``max_k |e_k|``, the half-width of the
  narrowest zone around the exact response that holds the simulated one at every
  instant (the report's Fig. 1-7);
- ``"l1"`` (eq. 1-19): ``sum_k |e_k|``;
- ``"l2"``: ``sum_k e_k^2`` (reported as its square root, ``l2_error``).

The error depends on the input, so inputs are divided into *classes* (step, ramp, sine
at each frequency, user signals) and a *prototype* model is designed per class;
optionally one more model for a weighted set of classes. Each design is then evaluated
on every class (an independent simulation of the returned model against
:func:`sdpkit.reference`), which is what the designer chooses from.

Structure and constraints are shared with the FO designer (:mod:`sdpkit.design.cascade`):
with the poles mapped exactly (``z = exp(s T)``) the simulated response is linear in the
numerator coefficients, and the design is solved exactly: a linear program (min-max,
L1; HiGHS) or a least-squares problem (L2), with the gain rule (``Hd(1) = H(0)``) as one
linear equality. With the poles only held inside a circle of radius ``r`` the response
is nonlinear in the denominator; the design is then the constrained nonlinear program
in epigraph form (SLSQP, analytic gradients of the response by filtering), started from
the linear (poles mapped) solution, and its numerator is re-solved exactly for the
final poles.

Sage's optimum discrete approximation (``sdpkit.discretize(sys, T, "sage")``) is the
special case "poles mapped, L2 over step and ramp" and runs through :func:`td_model`.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np
import scipy.signal as sig

from .. import kernels
from ..model import DiscreteModel
from ..reference import reference, time_grid
from ..signals import Ramp, Signal, Sine, Step, signal_from_spec
from ..systems import LTISystem, as_system, pair_conjugates, zpk_to_ss
from ._td_solve import CRITERIA, criterion_value, solve_linear

__all__ = [
    "td",
    "td_model",
    "TDResult",
    "TDDesign",
    "CRITERIA",
    "ERROR_KEYS",
    "evaluate_model",
    "input_class",
]

#: the error measures every design is evaluated with, per input class
ERROR_KEYS = ("max_error", "l1_error", "l2_error", "mse", "mae")


# ---- input classes and their exact responses -------------------------------------------
def input_class(x: Any, base_dir: Any = None) -> Signal:
    """An input class: a signal, ``"step"``, ``"ramp"``, ``"sine"`` (unit amplitude,
    1 rad/s) or a signal spec such as ``{"kind": "sine", "frequency": 2.0}``."""
    if isinstance(x, Signal):
        return x
    if isinstance(x, str):
        kind = x.strip().lower()
        if kind not in ("step", "ramp", "sine"):
            raise ValueError(f"input class {x!r} is unknown; valid names: step, ramp, sine (or give a signal)")
        return signal_from_spec({"kind": kind})
    if isinstance(x, Mapping):
        return signal_from_spec(x, base_dir)
    raise TypeError(f"an input class is a signal, a name (step, ramp, sine) or a signal spec, got {x!r}")


def _classes(inputs: Any) -> tuple[Signal, ...]:
    if isinstance(inputs, (Signal, str, Mapping)):
        inputs = [inputs]
    sigs = tuple(input_class(i) for i in inputs)
    if not sigs:
        raise ValueError("inputs is empty; give at least one input class (step, ramp, sine or a signal)")
    labels = [s.label for s in sigs]
    if len(set(labels)) != len(labels):
        raise ValueError(f"inputs must be different classes, got {labels}")
    return sigs


def _horizon(sys: LTISystem, T: float, t_final: Any) -> float:
    if t_final is None:
        from ..methods.sage import default_horizon

        return default_horizon(sys, T)
    try:
        tf = float(t_final)
    except (TypeError, ValueError):
        raise TypeError(f"t_final must be a number of seconds, got {t_final!r}") from None
    if not math.isfinite(tf) or tf < 2 * T:
        raise ValueError(f"t_final must be a horizon in seconds of at least two periods (>= {2 * T:g}), got {t_final}")
    return tf


def _targets(sys: LTISystem, T: float, classes: Sequence[Signal], tf: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per class: the input samples and the exact response at ``0, T, ..., t_final``."""
    out = []
    for s in classes:
        ref = reference(sys, s, T=T, t_final=tf)
        out.append((np.asarray(ref.u, float).ravel(), np.asarray(ref.y, float).ravel()))
    return out


def _errors(e: np.ndarray) -> dict[str, float]:
    e = np.asarray(e, float)
    if not np.all(np.isfinite(e)):
        return {k: float("inf") for k in ERROR_KEYS}
    a = np.abs(e)
    return {"max_error": float(np.max(a)), "l1_error": float(np.sum(a)), "l2_error": float(np.sqrt(np.sum(e * e))),
            "mse": float(np.mean(e * e)), "mae": float(np.mean(a))}


def evaluate_model(model: DiscreteModel, system: Any, inputs: Any, t_final: float) -> dict[str, dict[str, float]]:
    """Errors of ``model`` on each input class, independently of how it was designed:
    ``model.simulate`` against :func:`sdpkit.reference` at ``0, T, ..., t_final``.

    Returns ``{class label: {"max_error", "l1_error", "l2_error", "mse", "mae"}}`` with
    ``l1_error = sum |e_k|``, ``l2_error = sqrt(sum e_k^2)`` (inf for a diverged run).
    """
    sys = as_system(system)
    out = {}
    for s in _classes(inputs):
        ref = reference(sys, s, T=model.T, t_final=t_final)
        r = model.simulate(s, t_final)
        out[s.label] = _errors(np.asarray(r.y, float) - np.asarray(ref.y, float))
    return out


def _aggregate(errors: Mapping[str, Mapping[str, float]], labels: Sequence[str]) -> dict[str, float]:
    """One set of indices over several classes: max of max, sum of L1, root-sum-square of L2."""
    e = [errors[lab] for lab in labels]
    n = len(e)
    return {"max_error": max(x["max_error"] for x in e), "l1_error": sum(x["l1_error"] for x in e),
            "l2_error": math.sqrt(sum(x["l2_error"] ** 2 for x in e)),
            "mse": sum(x["mse"] for x in e) / n, "mae": sum(x["mae"] for x in e) / n}


# ---- the regressors for a fixed denominator ----------------------------------------------
def _inverse_den_filter(poles_z: np.ndarray, u: np.ndarray) -> np.ndarray:
    """``w = u / D(q^-1)`` with ``D(q^-1) = prod (1 - p q^-1)``, by second-order sections."""
    if len(poles_z) == 0:
        return np.array(u, float)
    sos = sig.zpk2sos([], np.asarray(poles_z, complex), 1.0)
    w, bad = kernels.sos_filter(np.ascontiguousarray(sos), np.ascontiguousarray(u, dtype=float))
    if bad >= 0:
        raise ValueError("the fixed denominator makes the design regressors overflow over this horizon "
                         "(poles far outside the unit circle); shorten t_final")
    return w


def _shifts(w: np.ndarray, nz: int) -> np.ndarray:
    """Columns ``q^-i w`` for ``i = 0..nz`` (zero before the signal starts)."""
    N = len(w)
    Phi = np.zeros((N, nz + 1))
    for i in range(nz + 1):
        Phi[i:, i] = w[:N - i] if i < N else 0.0
    return Phi


def _regressors(poles_z: np.ndarray, nz: int, u: np.ndarray) -> np.ndarray:
    """``Phi`` with ``Phi @ beta`` the response of ``sum beta_i z^-i / D(z^-1)`` to ``u``."""
    return _shifts(_inverse_den_filter(poles_z, u), nz)


def _model(beta: np.ndarray, poles_z: np.ndarray, T: float, sys: LTISystem, method: str,
           options: Mapping[str, Any], info: Mapping[str, Any]) -> DiscreteModel:
    """The discrete model ``sum beta_i z^-i / prod (1 - p z^-1)`` as a DiscreteModel."""
    beta = np.asarray(beta, float)
    nz, np_ = len(beta) - 1, len(poles_z)
    big = float(np.max(np.abs(beta))) if beta.size else 0.0
    if big == 0.0:
        raise ValueError("the design gave a zero numerator (the targets are zero); nothing to model")
    b = beta.copy()
    lead = 0
    while abs(b[lead]) <= 1e-14 * big:  # a vanishing leading coefficient is a zero at infinity
        lead += 1
    b = b[lead:]
    L = max(nz, np_)
    zeros = np.roots(b) if len(b) > 1 else np.zeros(0, complex)
    # z^L form: finite zeros of B, zeros at the origin for the remaining degree
    zeros = np.concatenate([zeros, np.zeros(L - nz, complex)])
    poles = np.concatenate([np.asarray(poles_z, complex), np.zeros(L - np_, complex)])
    zeros = pair_conjugates(zeros, "zeros", tol=1e-7)
    poles = pair_conjugates(poles, "poles", tol=1e-7)
    gain = float(b[0])
    A, B, C, D = zpk_to_ss(zeros, poles, gain)
    return DiscreteModel(A, B, C, D, T, method, options, zeros=zeros, poles=poles, gain=gain, system=sys, info=info)
