"""Optimal discrete designs: the cascade form of eq. 1-2 and the designers built on it.

- :mod:`.cascade`: the eq. 1-2 parameterization (zeros by coefficients, complex poles by
  radius and angle), the steady-state gain rule, bounds, analytic gradients;
- :mod:`.optimizers`: Fletcher-Powell (DFP) and scipy's quasi-Newton methods behind one
  interface;
- :mod:`.fo`: frequency-domain optimization (the report's FO method, §1.1.1);
- :mod:`.td`: time-domain min-max, L1 and L2 designs over input classes (§1.1.2), of
  which the least-squares reading of Sage (`sage-ls`) is the special case.
"""

from . import td as _td_module
from .cascade import Cascade, CascadeGrid, steady_state_target
from .fo import (
    FOOptions,
    FOResult,
    ModelResponse,
    at_period,
    compare_responses,
    default_pole_radius,
    fo,
    frequency_error,
    frequency_grid,
)
from .optimizers import OPTIMIZERS, OptimizeResult, minimize
from .td import *  # noqa: F403 - the names of td.__all__ (added to __all__ below)

__all__ = [
    "fo",
    "FOOptions",
    "FOResult",
    "frequency_grid",
    "frequency_error",
    "at_period",
    "compare_responses",
    "ModelResponse",
    "default_pole_radius",
    "Cascade",
    "CascadeGrid",
    "steady_state_target",
    "minimize",
    "OptimizeResult",
    "OPTIMIZERS",
]
__all__ += _td_module.__all__
