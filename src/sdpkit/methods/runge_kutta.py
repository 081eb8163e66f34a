"""Explicit Runge-Kutta methods applied to linear systems.

For ``x' = A x + B u(t)`` an explicit RK step is linear in the state and in the input
values at the stage times: ``x(k+1) = Phi x(k) + sum_j G_j u((k + c_j) T)``
(:func:`sdpkit.integration.rk_linear_maps`, from the validated tableaus of
:mod:`sdpkit.integration`). The z-form (``B = sum_j G_j``) is the model for an input
held over each frame (what an array of samples and a frame-by-frame stepper see);
simulating an analytic signal evaluates it at the stages.
"""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np

from .. import integration as integ
from ..integration._linear import rk_linear_maps
from ..model import DiscreteModel
from ..systems import LTISystem
from . import Method, register

__all__: list[str] = []


def _rk_builder(key: str):
    tab = integ.REGISTRY[key]
    assert isinstance(tab, integ.RungeKutta)

    def build(sys: LTISystem, T: float, o: Mapping[str, Any]) -> DiscreteModel:
        Phi, gammas = rk_linear_maps(sys.A, sys.B, T, tab)
        Bheld = np.asarray(sum(G for _, G in gammas))
        stages = tuple((c, G) for c, G in gammas if np.any(G))
        return DiscreteModel(Phi, Bheld, sys.C, sys.D, T, key, o, stages=stages, system=sys)

    return build


for _k, _rec in integ.REGISTRY.items():
    if _rec.kind == "rk":
        register(Method(_k, "runge-kutta", _rec.summary, _rk_builder(_k), aliases=_rec.aliases, order=_rec.order,
                        z_form=False))
