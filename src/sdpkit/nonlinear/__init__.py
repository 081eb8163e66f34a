"""Nonlinear models, fixed-step integrators, ARSO and the report's aircraft study (§1.2).

- Models: :func:`load_model` (a TOML model file: states, inputs, parameters, equations
  parsed into sympy, initial state, trim, limits, maneuvers) or
  :func:`model_from_function` (a Python callable); both compiled with numba.
- Integrators: :data:`INTEGRATORS` (forward difference, AB-2..AB-5, delayed Tustin,
  RK-2, RK-4, Milne-Reynolds, Hamming) and any coefficient vector of the operator family
  ``x(k+1) = x(k) + T sum_j lambda_j x'(k-j)``; :func:`simulate`.
- Reference and J: :func:`reference_solution` (DOP853, rtol 1e-10, the same held
  input), :func:`performance`, :class:`OperatorObjective` (J as a function of lambdas).
- Search: :class:`ARSO` (ask/tell), :func:`arso`, :func:`arso_multistart` (parallel
  restarts), :func:`cmaes` and :func:`compare_with_arso` (CMA-ES on the same objective).
- Study: :func:`arso_study` (Tables 1.1 - 1.5), plots in :mod:`._plots`.

See ``docs/nonlinear.md``.
"""

from . import _inputs
from ._arso import (
    ARSO,
    ARSOHistory,
    ARSOResult,
    MultiStartResult,
    arso,
    arso_multistart,
    dominates,
)
from ._cmaes import (
    CMAESResult,
    Comparison,
    cmaes,
    compare_with_arso,
    evaluations_to_reach,
)
from ._expr import ModelFileError
from ._inputs import *  # noqa: F403 - the schedules of _inputs.__all__ (added to __all__ below)
from ._integrators import (
    INTEGRATORS,
    START_MODES,
    Integrator,
    Trajectory,
    amplification,
    integrator,
    operator,
    operator_order,
    simulate,
    spectral_radius,
)
from ._model import Linearization, NonlinearModel, TrimResult, model_from_function
from ._modelfile import load_model, model_from_toml
from ._performance import OperatorObjective, Performance, performance
from ._plots import plot_arso_history, plot_errors, plot_study, plot_trajectories
from ._reference import (
    REFERENCE_ATOL,
    REFERENCE_RTOL,
    ReferenceCheck,
    reference_check,
    reference_solution,
)
from ._stepper import NonlinearState, NonlinearStepper
from ._study import DEFAULT_ARSO_OPTIONS, ARSOLevel, ARSOStudy, StabilityRow, arso_study
from ._tune import OperatorTuning, tune_operator

__all__ = [
    # models
    "NonlinearModel",
    "ModelFileError",
    "Linearization",
    "TrimResult",
    "load_model",
    "model_from_toml",
    "model_from_function",
    # integrators
    "INTEGRATORS",
    "START_MODES",
    "Integrator",
    "Trajectory",
    "NonlinearState",
    "NonlinearStepper",
    "OperatorTuning",
    "tune_operator",
    "integrator",
    "operator",
    "operator_order",
    "simulate",
    "amplification",
    "spectral_radius",
    # reference and J
    "reference_solution",
    "reference_check",
    "ReferenceCheck",
    "REFERENCE_RTOL",
    "REFERENCE_ATOL",
    "Performance",
    "performance",
    "OperatorObjective",
    # search
    "ARSO",
    "ARSOHistory",
    "ARSOResult",
    "MultiStartResult",
    "arso",
    "arso_multistart",
    "dominates",
    "CMAESResult",
    "Comparison",
    "cmaes",
    "compare_with_arso",
    "evaluations_to_reach",
    # study and plots
    "DEFAULT_ARSO_OPTIONS",
    "ARSOLevel",
    "ARSOStudy",
    "StabilityRow",
    "arso_study",
    "plot_trajectories",
    "plot_errors",
    "plot_arso_history",
    "plot_study",
]
__all__ += _inputs.__all__  # inputs
