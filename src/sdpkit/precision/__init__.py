"""Word length: emulated arithmetic of any format, and round-off against truncation.

- :class:`Format` (``formats()``, ``get_format``, ``custom_format``): binary
  floating-point formats with ``t <= 53`` significand bits, any exponent range,
  subnormals on/off, overflow to infinity or saturation; ``Format.round`` (one correct
  rounding of each double) and correctly rounded ``add``/``sub``/``mul``/``div``/``sqrt``
  in the modes of :func:`roundings` (nearest-even, zero, up, down, stochastic).
- :class:`FixedFormat` / :func:`Q`: fixed point Q(m, n) with saturation or wrap-around,
  returning the counts of what happened (:class:`FixedResult`).
- :func:`simulate_linear`, :func:`simulate_native`, :func:`simulate_model`: simulations
  in which every operation is rounded (Euler, AB-2.., RK4, any operator
  ``x(k+1) = x(k) + T sum lambda_i x'(k-i)``), compiled with numba.
- the analytic error model of the report's eqs. 2-7 .. 2-13 (:func:`truncation_error`,
  :func:`roundoff_error`, :func:`crossing`, :func:`characteristic_frequency`,
  :func:`error_model`), and the study (:func:`wordlength_study`).

See docs/precision.md for the definitions, the operation order and what is exact.
"""

from . import _formats
from ._errormodel import (
    ErrorModel,
    characteristic_frequency,
    crossing,
    error_model,
    increment,
    roundoff_error,
    taylor_constant,
    truncation_error,
)
from ._fixed import FixedFormat, FixedResult, Q
from ._formats import *  # noqa: F403 - the names of _formats.__all__ (added to __all__ below)
from ._ops import EmulatedOps, NativeOps32, NativeOps64, emulated_ops, native_ops
from ._simulate import (
    Integrator,
    PrecisionState,
    Simulation,
    get_integrator,
    integrators,
    operator_integrator,
    simulate_linear,
    simulate_model,
    simulate_native,
)
from ._study import (
    DEFAULT_CLAIM,
    ClaimCase,
    ClaimResult,
    Curve,
    Optimum,
    WordLengthStudy,
    error_measure,
    wordlength_study,
)

__all__ = [
    "FixedFormat",
    "FixedResult",
    "Q",
    "emulated_ops",
    "native_ops",
    "Integrator",
    "integrators",
    "get_integrator",
    "operator_integrator",
    "Simulation",
    "PrecisionState",
    "EmulatedOps",
    "NativeOps32",
    "NativeOps64",
    "simulate_linear",
    "simulate_native",
    "simulate_model",
    "increment",
    "truncation_error",
    "roundoff_error",
    "crossing",
    "taylor_constant",
    "characteristic_frequency",
    "ErrorModel",
    "error_model",
    "error_measure",
    "wordlength_study",
    "WordLengthStudy",
    "Curve",
    "Optimum",
    "ClaimCase",
    "ClaimResult",
    "DEFAULT_CLAIM",
]
__all__ += _formats.__all__
