"""Input classes of the time-domain designs, their exact responses and the error indices
every design is evaluated with (an independent simulation against :func:`sdpkit.reference`).
"""

from __future__ import annotations

import math
from typing import Any, Mapping, Sequence

import numpy as np

from ..model import DiscreteModel
from ..reference import reference
from ..scoring import Scores, aggregate, score_error, score_model
from ..signals import Signal, signal_from_spec
from ..systems import LTISystem, as_system
from ._td_solve import CRITERIA

#: the error measures every design is evaluated with, per input class
#: the indices of every TD design on every class (:mod:`sdpkit.scoring` names; the former
#: keys ``max_error``, ``l1_error``, ``l2_error`` are read as aliases)
ERROR_KEYS = ("max", "l1", "l2", "mse", "mae")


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
        from ._sage_method import default_horizon

        return default_horizon(sys, T)
    try:
        tf = float(t_final)
    except (TypeError, ValueError):
        raise TypeError(f"t_final must be a number of seconds, got {t_final!r}") from None
    if not math.isfinite(tf) or tf < T:
        raise ValueError(f"t_final must be a horizon in seconds of at least one period T = {T:g}, got {t_final}")
    return tf


def _targets(sys: LTISystem, T: float, classes: Sequence[Signal], tf: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per class: the input samples and the exact response at ``0, T, ..., t_final``."""
    out = []
    for s in classes:
        ref = reference(sys, s, T=T, t_final=tf)
        out.append((np.asarray(ref.u, float).ravel(), np.asarray(ref.y, float).ravel()))
    return out


def _errors(e: np.ndarray) -> Scores:
    """The TD indices of an error sequence (:func:`sdpkit.scoring.score_error`)."""
    return score_error(e, ERROR_KEYS)


def evaluate_model(model: DiscreteModel, system: Any, inputs: Any, t_final: float) -> dict[str, dict[str, float]]:
    """Errors of ``model`` on each input class, independently of how it was designed:
    ``model.simulate`` against :func:`sdpkit.reference` at ``0, T, ..., t_final``.

    Returns ``{class label: {"max", "l1", "l2", "mse", "mae"}}`` with ``l1 = sum |e_k|``,
    ``l2 = sqrt(sum e_k^2)`` (inf for a diverged run; the former names ``max_error``,
    ``l1_error``, ``l2_error`` read the same values).
    """
    sys = as_system(system)
    out = {}
    for s in _classes(inputs):
        _r, _ref, sc = score_model(model, sys, s, t_final, ERROR_KEYS)
        out[s.label] = sc
    return out


def _aggregate(errors: Mapping[str, Mapping[str, float]], labels: Sequence[str]) -> Scores:
    """One set of indices over several classes: max of max, sum of L1, root-sum-square of L2."""
    return aggregate(errors, labels)


def _criterion(v: Any) -> str:
    key = str(v).strip().lower().replace("-", "").replace("_", "")
    key = {"chebyshev": "minmax", "max": "minmax", "linf": "minmax"}.get(key, key)
    if key not in CRITERIA:
        raise ValueError(f"criterion must be one of {', '.join(CRITERIA)}, got {v!r}")
    return key
