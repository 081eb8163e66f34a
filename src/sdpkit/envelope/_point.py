"""Envelope points: the grid, and the trim and exact linearization at one point.

A point sets values of a model's parameters, states or inputs. At each point the model's
trim (its ``[model.trim]`` unknowns, e.g. the elevator and the thrust, solved so the listed
derivatives vanish) is solved again with those values held, starting from the model's own
trim; a model without a trim is linearized where the point puts it. The linearization
``dx' = A dx + B du`` is the exact Jacobian of the model equations (sympy, for a model
file), evaluated at the trimmed state, inputs and parameters.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._validate import check_size
from ..errors import InputError

__all__ = ["MAX_POINTS", "OperatingPoint", "grid_points", "operating_point"]

#: the most points an envelope may have (checked before anything is trimmed)
MAX_POINTS = 100_000


@dataclass(frozen=True, eq=False)
class OperatingPoint:
    """One trimmed point of the envelope and its linearization.

    ``values``: what the point sets; ``x``, ``u``, ``p``: the trimmed state, inputs and
    parameters; ``residual``: the largest derivative left by the trim (0 without one);
    ``A``, ``B``: the exact Jacobians df/dx, df/du there."""

    values: Mapping[str, float]
    x: np.ndarray
    u: np.ndarray
    p: np.ndarray
    residual: float
    A: np.ndarray
    B: np.ndarray

    @property
    def eigenvalues(self) -> np.ndarray:
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, complex)

    def label(self) -> str:
        return ", ".join(f"{k} = {v:g}" for k, v in self.values.items())


def grid_points(grid: Mapping[str, Sequence[float]] | None = None,
                points: Sequence[Mapping[str, float]] | None = None) -> list[dict[str, float]]:
    """The envelope's points: every combination of ``grid`` (name -> values; the first
    name varies slowest) followed by the explicit ``points`` (each a table name -> value)."""
    out: list[dict[str, float]] = []
    if grid:
        names = list(grid)
        axes = []
        n = 1.0
        for k in names:
            vals = grid[k]
            if isinstance(vals, (str, bytes)) or not isinstance(vals, Sequence) or not len(vals):
                raise InputError(f"grid {k!r} must be a non-empty list of numbers, got {vals!r}")
            axes.append([_num(v, f"grid {k!r}") for v in vals])
            n *= len(vals)
        check_size(n + len(points or ()), MAX_POINTS, "the number of envelope points")
        out += [dict(zip(names, combo)) for combo in itertools.product(*axes)]
    for i, pt in enumerate(points or ()):
        if not isinstance(pt, Mapping) or not pt:
            raise InputError(f"points[{i}] must be a table name -> value, got {pt!r}")
        out.append({str(k): _num(v, f"points[{i}] {k!r}") for k, v in pt.items()})
    check_size(len(out), MAX_POINTS, "the number of envelope points")
    if not out:
        raise InputError("the envelope has no points: give a grid (name -> values) or a list of points")
    return out


def _num(v: Any, what: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{what} must be a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise InputError(f"{what} must be finite, got {v!r}")
    return f


def _slots(model: Any, names: Sequence[str], what: str) -> list[tuple[str, int]]:
    params = list(model.parameters)
    out = []
    for n in names:
        if n in model.states:
            out.append(("x", model.states.index(n)))
        elif n in model.inputs:
            out.append(("u", model.inputs.index(n)))
        elif n in params:
            out.append(("p", params.index(n)))
        else:
            raise InputError(f"{what} {n!r} is not a state, input or parameter of model {model.name!r} "
                             f"(states {list(model.states)}, inputs {list(model.inputs)}, parameters {params})")
    return out


def operating_point(model: Any, values: Mapping[str, float], *, tolerance: float | None = None) -> OperatingPoint:
    """Trim ``model`` with ``values`` held and linearize it there (see the module docs)."""
    from scipy.optimize import root

    impl = model._impl
    x = np.array(model.initial, dtype=float)
    u = np.array(model.nominal_inputs, dtype=float)
    p = np.array(model.parameter_vector, dtype=float)
    vec = {"x": x, "u": u, "p": p}
    for (kind, i), v in zip(_slots(model, list(values), "envelope point value"), values.values()):
        vec[kind][i] = float(v)
    residual = 0.0
    trim = model.trim
    if trim is not None and trim.values:
        unknowns = list(trim.values)
        held = sorted(set(unknowns) & set(values))
        if held:
            raise InputError(f"{held} are solved by the model's trim (unknowns {unknowns}); an envelope point "
                             "cannot set them: vary the conditions the trim holds instead")
        slots = _slots(model, unknowns, "trim unknown")
        zi = [model.states.index(z) for z in trim.zero]
        tol = max(float(tolerance) if tolerance is not None else 1e-9, 0.0)

        def unpack(z):
            for (kind, i), v in zip(slots, z):
                vec[kind][i] = v
            return x, u, p

        def F(z):
            xx, uu, pp = unpack(z)
            try:
                d = impl.evaluate(xx, uu, pp)
            except (ValueError, ZeroDivisionError, OverflowError):
                return np.full(len(zi), 1e10)
            return np.asarray(d, dtype=float)[zi]

        z0 = np.array([vec[k][i] for k, i in slots], dtype=float)
        sol = root(F, z0, method="hybr", options={"xtol": 1e-15})
        r = F(sol.x)
        residual = float(np.max(np.abs(r))) if len(zi) else 0.0
        if not (np.all(np.isfinite(sol.x)) and residual <= tol):
            pt = ", ".join(f"{k} = {v:g}" for k, v in values.items())
            raise InputError(f"the trim does not converge at the envelope point {pt} (largest remaining derivative "
                             f"{residual:.3g} > {tol:g}); the point may lie outside the model's trimmable range")
        unpack(sol.x)
    A, B = impl.jacobian(x, u, p)
    A = np.asarray(A, dtype=float).reshape(len(model.states), len(model.states))
    B = np.asarray(B, dtype=float).reshape(len(model.states), len(model.inputs))
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise InputError(f"the linearization at the envelope point {dict(values)} is not finite")
    for a in (x, u, p, A, B):
        a.setflags(write=False)
    return OperatingPoint(dict(values), x, u, p, residual, A, B)
