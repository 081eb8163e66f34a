"""The registry's retry of a model whose zeros-poles-gain failed their check (issue #9).

A model's derived zpk is checked against its state space when it is first used
(:mod:`sdpkit._derived`, :meth:`sdpkit.model.DiscreteModel._derive`). Where the check
fails for a SISO model of a method that commutes with a change of state coordinates
(every mapping, multistep, Runge-Kutta and z-form method), the continuous system is put
in real modal form (:func:`sdpkit._modal.modal_system`), discretized by the same method
with the same options, and that model's zpk (or its deflated staircase) is adopted if it
agrees with the *original* model's state space at the check points and on the dense
grid. Otherwise the warning is issued and the state space stays the source of truth.
:func:`build_checked` gives each such model the retry (a :class:`ModalRetry`), which the
model runs at that first use, before the warning and before any derived form is returned.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._derived import zpk_from_equivalent
from .._modal import modal_system
from ..model import DiscreteModel

__all__ = ["RETRY_FAMILIES", "ModalRetry", "build_checked"]

#: families whose discretization commutes with a change of state coordinates (cheap to rebuild)
RETRY_FAMILIES = ("mapping", "multistep", "runge-kutta", "z-form")


@dataclass(frozen=True)
class ModalRetry:
    """The retry of one model (picklable: the method by its registry name)."""

    method: str
    system: Any
    T: float
    options: dict

    def __call__(self, model: DiscreteModel, probe: tuple):
        from . import get_method

        return _modal_retry(get_method(self.method), self.system, self.T, self.options, model, probe)


def build_checked(method, sys, T: float, opts: dict[str, Any]) -> DiscreteModel:
    """``method.build(sys, T, opts)``, with the modal retry where its derived form disagrees
    (run when the derived form is first used)."""
    model = method.build(sys, T, opts)
    if method.family in RETRY_FAMILIES and sys.is_siso and model.is_siso and "_zpk" not in model.__dict__:
        model.__dict__["_retry"] = ModalRetry(method.name, sys, T, dict(opts))
    return model


def _modal_retry(method, sys, T, opts, model, probe=None):
    """``(zeros, poles, gain, DerivedCheck)`` of ``model`` from the modal form of ``sys``, or
    None; ``probe``: the model's state space at its check points (default ``model._probe``)."""
    import warnings

    msys = modal_system(sys)
    if msys is None:
        return None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            m2 = method.build(msys, T, opts)
            zpk2 = (m2.zeros, m2.poles, m2.gain) if m2.derived is not None and m2.derived.reliable else None
        except (ValueError, ArithmeticError, np.linalg.LinAlgError):
            return None
    return zpk_from_equivalent(model.A, model.B, model.C, model.D, model._probe if probe is None else probe,
                               [(m2.A, m2.B, m2.C, m2.D, zpk2)], "modal retry")
