"""From a discrete model to C: C99 source and header, an FMU, compiled and verified.

- :func:`export_c`: C99 for a linear :class:`~sdpkit.DiscreteModel` (SISO as second-order
  sections or state space, MIMO as state space) or a nonlinear model file integrated by
  an operator, in ``double``, ``float`` or fixed point ``Qm.n``; no heap, no globals, no
  libm for linear models. API: ``NAME_init``, ``NAME_reset``, ``NAME_step``.
- :func:`load`: compile with the system compiler (:data:`CFLAGS`) and run via ctypes.
- :func:`export_fmu`: an FMI 2.0 co-simulation FMU built from the same C.

The operation order is that of :mod:`sdpkit.precision._discrete` (emulated bit for bit by
:func:`sdpkit.precision._discrete.simulate_discrete`); see docs/export.md.
"""

from __future__ import annotations

from typing import Any

from ._ccode import Arith, CCode, arith_spec
from ._compile import (
    CFLAGS,
    CompiledModel,
    CompilerNotFound,
    compile_shared,
    find_compiler,
    load,
)

__all__ = [
    "CFLAGS",
    "Arith",
    "CCode",
    "CompiledModel",
    "CompilerNotFound",
    "arith_spec",
    "compile_shared",
    "export_c",
    "export_fmu",
    "find_compiler",
    "load",
]


def export_c(model: Any, arith: Any = "double", *, name: str = "model", form: str = "auto", **options: Any) -> CCode:
    """C99 source and header for ``model``.

    ``model``: a :class:`~sdpkit.DiscreteModel` (``form``: ``"sos"``, ``"ss"`` or
    ``"auto"``; ``startup``: for a multistep model in double, the registry's start-up
    ``"rk4"`` (default: the model's own), ``"euler"``, ``"repeat"`` or ``"zero"``, run
    in the C as ``simulate`` runs it; float and fixed exports run the z-form from rest), or a :class:`~sdpkit.nonlinear.NonlinearModel` (``options``: ``T``,
    ``method`` -- an operator name or lambdas -- and ``startup``; double only).
    ``arith``: ``"double"``, ``"float"`` or ``"Qm.n"`` / a FixedFormat (signed, <= 32 bits).
    ``name``: the C prefix of every generated identifier.
    """
    from ..model import DiscreteModel

    if isinstance(model, DiscreteModel):
        startup = options.pop("startup", None)
        if options:
            raise ValueError(f"unknown option(s) for a linear model: {sorted(options)}; valid: startup")
        from ._linear import export_linear

        return export_linear(model, arith, name=name, form=form, startup=startup)
    from ..nonlinear import NonlinearModel

    if isinstance(model, NonlinearModel):
        from ._nonlinear import export_nonlinear

        return export_nonlinear(model, arith, name=name, **options)
    raise ValueError(f"export_c takes a DiscreteModel or a NonlinearModel, got {type(model).__name__}")


def export_fmu(*args: Any, **kwargs: Any):
    """An FMI 2.0 co-simulation FMU (see :func:`sdpkit.codegen._fmu.export_fmu`)."""
    from ._fmu import export_fmu as _export_fmu

    return _export_fmu(*args, **kwargs)
