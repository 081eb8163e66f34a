"""The registry's retry of a model whose zeros-poles-gain failed their check (issue #9).

A model's derived zpk is checked against its state space when it is built
(:mod:`sdpkit._derived`). Where the check fails for a SISO model of a method that
commutes with a change of state coordinates (every mapping, multistep, Runge-Kutta and
z-form method), the continuous system is put in real modal form
(:func:`sdpkit._modal.modal_system`), discretized by the same method with the same
options, and that model's zpk (or its deflated staircase) is adopted if it agrees with the
*original* model's state space at the check points and on the dense grid. Otherwise the
original warning is issued and the state space stays the source of truth.
"""

from __future__ import annotations

import warnings
from typing import Any

import numpy as np

from .._derived import zpk_from_equivalent
from .._modal import modal_system
from ..model import DEFERRED_WARNINGS, DiscreteModel

__all__ = ["RETRY_FAMILIES", "build_checked"]

#: families whose discretization commutes with a change of state coordinates (cheap to rebuild)
RETRY_FAMILIES = ("mapping", "multistep", "runge-kutta", "z-form")


def build_checked(method, sys, T: float, opts: dict[str, Any]) -> DiscreteModel:
    """``method.build(sys, T, opts)``, with the modal retry where its derived form disagrees."""
    if method.family not in RETRY_FAMILIES or not sys.is_siso:
        return method.build(sys, T, opts)
    pending: list[str] = []
    token = DEFERRED_WARNINGS.set(pending)
    try:
        model = method.build(sys, T, opts)
        chk = model.derived
        if chk is not None and not chk.reliable:
            got = _modal_retry(method, sys, T, opts, model)
            if got is not None:
                model._adopt(*got)
                pending.clear()
    finally:
        DEFERRED_WARNINGS.reset(token)
    for msg in pending:
        warnings.warn(msg, UserWarning, stacklevel=4)
    return model


def _modal_retry(method, sys, T, opts, model):
    msys = modal_system(sys)
    if msys is None:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            m2 = method.build(msys, T, opts)
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            return None
    zpk2 = (m2.zeros, m2.poles, m2.gain) if m2.derived is not None and m2.derived.reliable else None
    return zpk_from_equivalent(model.A, model.B, model.C, model.D, model._probe,
                               [(m2.A, m2.B, m2.C, m2.D, zpk2)], "modal retry")
