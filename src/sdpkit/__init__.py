"""sdpkit: the Simulator Design Package.

Turn continuous models into discrete simulation models that are accurate at the frame
time you can afford, with exact references, error studies and reports.

The public API is what this module exports; everything in underscored modules and the
submodules' internals may change.
"""

import importlib as _importlib
import sys as _sys
import types as _types

#: public name -> the module that defines it; imported on first use (PEP 562), so
#: ``import sdpkit`` loads no scipy, numba or designer module until something needs it.
#: A new public name goes here (``__all__`` is built from it; tests/core/test_layering.py imports each).
_EXPORTS = {
    **dict.fromkeys(("BudgetEntry", "Recommendation", "parse_budget"), "budget"),
    **dict.fromkeys(("AliasingWarning", "HorizonWarning", "PeriodWarning", "PoleMappingWarning", "SdpkitWarning",
                     "StabilityWarning"), "diagnostics"),
    **dict.fromkeys(("ClosedLoop", "Controller"), "loops"),
    **dict.fromkeys(("d2c", "d2d"), "conversions"),
    "with_delay": "delays",
    **dict.fromkeys(("Method", "discretize", "get_method", "methods"), "methods"),
    **dict.fromkeys(("INDICES", "StepInfo", "error_index", "error_indices", "frequency_errors", "step_info"),
                    "metrics"),
    **dict.fromkeys(("DiscreteModel", "DiscreteResponse"), "model"),
    **dict.fromkeys(("SimState", "Stepper"), "_stepping"),
    **dict.fromkeys(("BatchResponse", "simulate_batch"), "batch"),
    **dict.fromkeys(("Response", "reference", "time_grid"), "reference"),
    **dict.fromkeys(("Signal", "from_csv", "polynomial", "ramp", "sampled", "signal_from_spec", "sine", "step"),
                    "signals"),
    **dict.fromkeys(("SweepRecord", "SweepResult", "sweep"), "study"),
    **dict.fromkeys(("LTISystem", "as_system", "ss", "tf", "zpk"), "systems"),
    "Table": "table",
    "Progress": "_progress",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        value = getattr(_importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
        globals()[name] = value
        return value
    if name == "__version__":
        try:
            from importlib.metadata import version as _version

            value = _version("sdpkit")
        except Exception:  # pragma: no cover
            value = "0.0.0"
        globals()[name] = value
        return value
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(_types.ModuleType):
    """The package module: importing the subpackage ``sdpkit.methods`` must not replace
    the public function :func:`sdpkit.methods` (as an eager ``from .methods import
    methods`` guaranteed before the imports became lazy)."""

    def __setattr__(self, name: str, value) -> None:
        if name in _EXPORTS and isinstance(value, _types.ModuleType):
            return
        super().__setattr__(name, value)


_sys.modules[__name__].__class__ = _Package
