"""Nonlinear state-space models ``x' = f(x, u)``: model files, Python callables, trim, Jacobians.

A model file is TOML (see ``docs/nonlinear.md`` for the full format)::

    [model]
    name = "point-mass aircraft"
    states = ["x", "h", "v", "gamma", "alpha", "w"]
    inputs = { u = 0.0 }            # names with nominal values (or a list of names)

    [model.parameters]              # numbers, or expressions of earlier parameters
    g = 32.174
    m = "W / g"

    [model.definitions]             # auxiliary expressions, in order
    CL = "CL0 + CLa*alpha"

    [model.equations]               # one per state: its time derivative
    x = "v*cos(gamma)"

    [model.initial]                 # initial state
    [model.units]  [model.limits]  [model.trim]  [model.outputs]

    [maneuvers.one]                 # input schedules
    t_final = 150.0
    inputs.u = { kind = "piecewise", times = [...], values = [...] }

Expressions are parsed by a small whitelist parser (Python syntax: ``+ - * / ** ^``,
numbers, the names declared in the file, and the functions ``sin cos tan asin acos atan
atan2 sinh cosh tanh exp log sqrt abs min max sign`` and constants ``pi e``) into sympy
expressions; nothing in a model file is ever evaluated as Python code. Every problem
in a file is reported as ``file:line: [table] key: problem`` (:class:`ModelFileError`,
a ``ValueError``), never as a sympy traceback.

The right-hand side is generated from the sympy expressions (after common
subexpression elimination) and compiled with numba together with the integration loops
(:mod:`sdpkit.nonlinear._codegen`); the Jacobian comes from sympy.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Callable, Mapping, Sequence

import numpy as np

from ._expr import ModelFileError
from ._inputs import Maneuver

__all__ = [
    "NonlinearModel",
    "ModelFileError",
    "Linearization",
    "TrimResult",
    "model_from_function",
]


# --------------------------------------------------------------------------- results


@dataclass(frozen=True, eq=False)
class Linearization:
    """``dx' = A dx + B du`` at ``(x, u)``; ``characteristic_frequency`` is max |eigenvalue| (rad/s)."""

    x: np.ndarray
    u: np.ndarray
    A: np.ndarray
    B: np.ndarray
    eigenvalues: np.ndarray
    states: tuple[str, ...]
    inputs: tuple[str, ...]

    @property
    def characteristic_frequency(self) -> float:
        return float(np.max(np.abs(self.eigenvalues))) if self.eigenvalues.size else 0.0


@dataclass(frozen=True)
class TrimResult:
    """The trimmed values of the unknowns and the largest remaining derivative."""

    values: Mapping[str, float]
    zero: tuple[str, ...]
    residual: float


# --------------------------------------------------------------------------- the model


@dataclass(frozen=True, eq=False)
class NonlinearModel:
    """A nonlinear model ``x' = f(x, u; p)`` with its initial state, inputs and maneuvers.

    Build one with :func:`load_model` (a TOML model file) or :func:`model_from_function`.
    ``initial``, ``nominal_inputs`` and ``parameters`` already include the trim, if the
    model has one. The compiled right-hand side is built on first use and the model
    pickles by its source (a worker process rebuilds it, loading numba's disk cache).
    """

    name: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    parameters: Mapping[str, float]
    initial: np.ndarray
    nominal_inputs: np.ndarray
    units: Mapping[str, str] = field(default_factory=dict)
    lower: np.ndarray | None = None
    upper: np.ndarray | None = None
    maneuvers: Mapping[str, Maneuver] = field(default_factory=dict)
    trim: TrimResult | None = None
    equations: Mapping[str, str] = field(default_factory=dict)
    outputs: Mapping[str, str] = field(default_factory=dict)
    description: str = ""
    source: str = ""
    _impl: Any = field(default=None, repr=False)

    def __post_init__(self):
        for k in ("initial", "nominal_inputs"):
            a = np.array(getattr(self, k), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, k, a)
        n = len(self.states)
        lo = np.full(n, -np.inf) if self.lower is None else np.array(self.lower, dtype=float)
        hi = np.full(n, np.inf) if self.upper is None else np.array(self.upper, dtype=float)
        for a in (lo, hi):
            a.setflags(write=False)
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        object.__setattr__(self, "parameters", dict(self.parameters))
        object.__setattr__(self, "maneuvers", dict(self.maneuvers))

    # -- basics
    @property
    def n_states(self) -> int:
        return len(self.states)

    @property
    def parameter_vector(self) -> np.ndarray:
        return np.array(list(self.parameters.values()), dtype=float)

    def unit(self, name: str) -> str:
        return self.units.get(name, "")

    def maneuver(self, name: str | None = None) -> Maneuver:
        """A maneuver by name (the first one when ``name`` is None)."""
        if not self.maneuvers:
            raise ValueError(f"model {self.name!r} defines no maneuvers; add a [maneuvers.NAME] table")
        if name is None:
            return next(iter(self.maneuvers.values()))
        if name not in self.maneuvers:
            raise ValueError(f"unknown maneuver {name!r}; the model defines {list(self.maneuvers)}")
        return self.maneuvers[name]

    @property
    def kernels(self):
        """The compiled right-hand side and integration loops (built on first use)."""
        return self._impl.kernels()

    def rhs(self, x: Sequence[float] | None = None, u: Sequence[float] | None = None) -> np.ndarray:
        """``f(x, u)`` (defaults: the initial state and the nominal inputs)."""
        x = self.initial if x is None else np.asarray(x, dtype=float)
        u = self.nominal_inputs if u is None else np.asarray(u, dtype=float)
        if x.shape != (self.n_states,):
            raise ValueError(f"x must have {self.n_states} elements ({list(self.states)}), got shape {x.shape}")
        if u.shape != (len(self.inputs),):
            raise ValueError(f"u must have {len(self.inputs)} elements ({list(self.inputs)}), got shape {u.shape}")
        return self._impl.evaluate(x, u, self.parameter_vector)

    def jacobian(self, x=None, u=None) -> tuple[np.ndarray, np.ndarray]:
        """``(A, B) = (df/dx, df/du)`` at ``(x, u)``: from sympy for model files, central
        differences for Python callables."""
        x = self.initial if x is None else np.asarray(x, dtype=float)
        u = self.nominal_inputs if u is None else np.asarray(u, dtype=float)
        return self._impl.jacobian(x, u, self.parameter_vector)

    def linearize(self, x=None, u=None) -> Linearization:
        """Linearization at ``(x, u)`` (default: the initial, trimmed, point)."""
        x = self.initial if x is None else np.asarray(x, dtype=float)
        u = self.nominal_inputs if u is None else np.asarray(u, dtype=float)
        A, B = self.jacobian(x, u)
        return Linearization(x.copy(), u.copy(), A, B, np.linalg.eigvals(A), self.states, self.inputs)

    def evaluate_outputs(self, X: np.ndarray, U: np.ndarray) -> dict[str, np.ndarray]:
        """The named outputs along a trajectory (the states when the model defines none)."""
        X = np.asarray(X, dtype=float)
        if not self.outputs:
            return {s: X[:, i].copy() for i, s in enumerate(self.states)}
        return self._impl.outputs(X, np.asarray(U, dtype=float), self.parameter_vector)

    def simulate(self, method: Any = "euler", T: float | None = None, maneuver: Any = None, **options: Any):
        """:func:`sdpkit.nonlinear.simulate` of this model (``state=``, ``u=``, ``x0=``,
        ``t_final=``, ``startup=`` as there)."""
        from ._integrators import simulate

        return simulate(self, method, T, maneuver, **options)

    def stepper(self, method: Any, T: float, *, startup: Any = None, x0: Any = None):
        """A frame-by-frame :class:`~sdpkit.nonlinear.NonlinearStepper` (``reset``, ``step``,
        ``state``) running the same loop as :func:`~sdpkit.nonlinear.simulate`."""
        from ._stepper import NonlinearStepper

        return NonlinearStepper(self, method, T, startup=startup, x0=x0)

    def with_parameters(self, **values: float) -> "NonlinearModel":
        """A copy with some parameters changed (the trim, if any, is solved again)."""
        unknown = set(values) - set(self.parameters)
        if unknown:
            raise ValueError(f"unknown parameters {sorted(unknown)}; parameters: {list(self.parameters)}")
        for k, v in values.items():
            if not math.isfinite(float(v)):
                raise ValueError(f"parameter {k!r} must be finite, got {v!r}")
        return self._impl.rebuild({k: float(v) for k, v in values.items()})

    def __reduce__(self):
        return self._impl.reduce()


# --------------------------------------------------------------------------- callables


class _FuncImpl:
    def __init__(self, kwargs):
        self.kwargs = kwargs
        self._kernels = None
        f = kwargs["func"]
        self.returns = kwargs["returns"]
        self.f = f

    def reduce(self):
        return (_rebuild_func_model, (self.kwargs,))

    def rebuild(self, values):
        kw = dict(self.kwargs)
        p = dict(kw["parameters"])
        p.update(values)
        kw["parameters"] = p
        return _rebuild_func_model(kw)

    def kernels(self):
        if self._kernels is None:
            from ._codegen import kernels_from_function

            self._kernels = kernels_from_function(self.f, returns=self.returns, jit=self.kwargs["jit"])
        return self._kernels

    def evaluate(self, x, u, p):
        x, u, p = (np.asarray(a, dtype=float) for a in (x, u, p))
        if self.returns:
            return np.array(self.f(x, u, p), dtype=float)
        out = np.empty(x.shape[0])
        self.f(x, u, p, out)
        return out

    def jacobian(self, x, u, p):
        def fd(vec, which):
            n = vec.size
            J = np.empty((x.size, n))
            for i in range(n):
                h = 1e-6 * max(1.0, abs(vec[i]))
                a, b = vec.copy(), vec.copy()
                a[i] += h
                b[i] -= h
                if which == "x":
                    J[:, i] = (self.evaluate(a, u, p) - self.evaluate(b, u, p)) / (2 * h)
                else:
                    J[:, i] = (self.evaluate(x, a, p) - self.evaluate(x, b, p)) / (2 * h)
            return J

        return fd(np.asarray(x, float), "x"), fd(np.asarray(u, float), "u")

    def outputs(self, X, U, p):  # pragma: no cover - callables define no outputs
        return {}


def _rebuild_func_model(kwargs):
    return model_from_function(**kwargs)


def model_from_function(
    func: Callable,
    *,
    states: Sequence[str],
    inputs: Sequence[str] = (),
    parameters: Mapping[str, float] | None = None,
    initial: Sequence[float] | Mapping[str, float],
    nominal_inputs: Sequence[float] | None = None,
    units: Mapping[str, str] | None = None,
    limits: Mapping[str, tuple[float, float]] | None = None,
    maneuvers: Mapping[str, Maneuver] | Sequence[Maneuver] | None = None,
    name: str = "model",
    returns: bool | None = None,
    jit: bool = True,
) -> NonlinearModel:
    """A model from a Python function of ``(x, u, p)``.

    ``func(x, u, p, out)`` writes the derivatives into ``out``, or ``func(x, u, p)``
    returns them (``returns`` is inferred from the number of arguments). ``p`` is the
    array of ``parameters`` values in their order. With ``jit=True`` the function is
    compiled with numba (it must then be numba-compatible: numpy/math on floats and
    arrays); ``jit=False`` runs everything in plain Python. For parallel restarts the
    function must be importable by name (defined at module level). The Jacobian is by
    central differences.
    """
    import inspect

    if not callable(func):
        raise ValueError(f"func must be callable, got {type(func).__name__}")
    states = list(states)
    if not states:
        raise ValueError("states must name at least one state")
    if returns is None:
        try:
            nargs = len(inspect.signature(func).parameters)
        except (TypeError, ValueError):
            nargs = 4
        if nargs not in (3, 4):
            raise ValueError(f"func must take (x, u, p) or (x, u, p, out), it takes {nargs} arguments")
        returns = nargs == 3
    params = dict(parameters or {})
    for k, v in params.items():
        if not math.isfinite(float(v)):
            raise ValueError(f"parameter {k!r} must be finite, got {v!r}")
    if isinstance(initial, Mapping):
        missing = [s for s in states if s not in initial]
        if missing:
            raise ValueError(f"initial has no value for states {missing}")
        x0 = [float(initial[s]) for s in states]
    else:
        x0 = [float(v) for v in initial]
    if len(x0) != len(states):
        raise ValueError(f"initial must have {len(states)} values ({states}), got {len(x0)}")
    u0 = [0.0] * len(inputs) if nominal_inputs is None else [float(v) for v in nominal_inputs]
    if len(u0) != len(inputs):
        raise ValueError(f"nominal_inputs must have {len(inputs)} values, got {len(u0)}")
    lo = np.full(len(states), -np.inf)
    hi = np.full(len(states), np.inf)
    for k, (a, b) in (limits or {}).items():
        if k not in states:
            raise ValueError(f"limits: {k!r} is not a state; states: {states}")
        if not float(a) < float(b):
            raise ValueError(f"limits: {k!r} needs lower < upper, got ({a}, {b})")
        lo[states.index(k)], hi[states.index(k)] = float(a), float(b)
    if maneuvers is None:
        man = {}
    elif isinstance(maneuvers, Mapping):
        man = dict(maneuvers)
    else:
        man = {m.name: m for m in maneuvers}
    kwargs = dict(
        func=func, states=tuple(states), inputs=tuple(inputs), parameters=params, initial=tuple(x0),
        nominal_inputs=tuple(u0), units=dict(units or {}), limits=dict(limits or {}), maneuvers=man,
        name=name, returns=returns, jit=jit,
    )
    impl = _FuncImpl(kwargs)
    return NonlinearModel(
        name=name,
        states=tuple(states),
        inputs=tuple(inputs),
        parameters=params,
        initial=np.array(x0),
        nominal_inputs=np.array(u0),
        units=dict(units or {}),
        lower=lo,
        upper=hi,
        maneuvers=man,
        source=getattr(func, "__qualname__", "callable"),
        _impl=impl,
    )


def __getattr__(name: str):
    # the file readers live in ._modelfile (which imports this module); kept reachable here
    if name in ("load_model", "model_from_toml"):
        from . import _modelfile

        return getattr(_modelfile, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
