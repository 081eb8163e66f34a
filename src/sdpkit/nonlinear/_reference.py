"""Accurate reference solutions of nonlinear models, in two input conventions.

``convention="held"`` (default): the reference sees the input as the digital
simulation does, its sample ``u(k)`` held over frame k (a zero-order hold), so J
measures the integration error alone. ``convention="continuous"``: the reference is
driven by the schedule itself, ``u(t)``, as the continuous aircraft would be, so J also
holds the error of sampling and holding the input (the simulation still sees
``u(k)``). The report does not say which it used; ``docs/nonlinear.md`` compares both
on its aircraft.

The reference solves ``x' = f(x, u)`` frame by frame with scipy's adaptive
``solve_ivp`` (``DOP853``, an 8th-order Dormand-Prince pair, by default; ``Radau`` or
``LSODA`` for stiff models), restarting at every frame instant (and, for the continuous input, at every
breakpoint of a schedule) so no jump of the input or its slope is stepped over. Default tolerances: ``rtol = 1e-10``, ``atol = 1e-12``
(absolute, in each state's units). :func:`reference_check` solves again with both
tolerances divided by ``factor`` and reports how much the solution moved; the test
suite checks this change is far below the errors of the methods compared.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._inputs import Maneuver
from ._integrators import Trajectory

__all__ = ["reference_solution", "reference_check", "ReferenceCheck", "REFERENCE_RTOL", "REFERENCE_ATOL",
           "CONVENTIONS"]

REFERENCE_RTOL = 1e-10
REFERENCE_ATOL = 1e-12
_SOLVERS = ("DOP853", "Radau", "LSODA", "RK45", "BDF")
#: input conventions of the reference (see the module docs)
CONVENTIONS = ("held", "continuous")


def reference_solution(
    model,
    maneuver=None,
    T: float | None = None,
    *,
    rtol: float = REFERENCE_RTOL,
    atol: float = REFERENCE_ATOL,
    solver: str = "DOP853",
    convention: str = "held",
) -> Trajectory:
    """The accurate solution at the frame instants ``k T``; ``convention`` ``"held"``
    (the input samples held over each frame) or ``"continuous"`` (the schedule itself)."""
    from scipy.integrate import solve_ivp

    if convention not in CONVENTIONS:
        raise ValueError(f"unknown reference convention {convention!r}; valid: {list(CONVENTIONS)}")
    if solver not in _SOLVERS:
        raise ValueError(f"unknown reference solver {solver!r}; valid: {list(_SOLVERS)}")
    if not (0 < rtol < 1):
        raise ValueError(f"rtol must be in (0, 1), got {rtol!r}")
    if not atol > 0:
        raise ValueError(f"atol must be > 0, got {atol!r}")
    from ._stepper import check_T

    T = check_T(T)
    man = maneuver if isinstance(maneuver, Maneuver) else model.maneuver(maneuver)
    t, U = man.sample(T, model.inputs, model.nominal_inputs)
    P = np.ascontiguousarray(model.parameter_vector)
    ev = model.kernels.k_eval
    X = np.empty((t.size, model.n_states))
    X[0] = model.initial
    x = np.array(model.initial, dtype=float)
    nfev = 0
    brk = np.asarray(man.breakpoints(), dtype=float)
    names, nominal = model.inputs, model.nominal_inputs
    for k in range(t.size - 1):
        if convention == "held":
            uk = np.ascontiguousarray(U[k])

            def fun(_t, y, uk=uk):
                return ev(y, uk, P)

            pieces = [(t[k], t[k + 1])]
        else:

            def fun(s, y):
                return ev(y, np.ascontiguousarray(man.values(s, names, nominal)), P)

            inner = brk[(brk > t[k] + 1e-9 * T) & (brk < t[k + 1] - 1e-9 * T)]
            edges = [t[k], *inner.tolist(), t[k + 1]]
            pieces = list(zip(edges[:-1], edges[1:]))
        for a, b in pieces:
            sol = solve_ivp(fun, (a, b), x, method=solver, rtol=rtol, atol=atol)
            if not sol.success:
                raise ValueError(f"reference solution failed at t = {a:g} s: {sol.message}")
            nfev += sol.nfev
            x = sol.y[:, -1]
        X[k + 1] = x
    return Trajectory(t, X, U, model.states,
                      f"reference ({solver}, rtol={rtol:g}, atol={atol:g}, {convention} input)", float(T),
                      True, t.size - 1, "", nfev)


@dataclass(frozen=True, eq=False)
class ReferenceCheck:
    """How much the reference moves when its tolerances are tightened by ``factor``."""

    max_change: np.ndarray  # per state, over all frames
    factor: float
    rtol: float
    atol: float


def reference_check(model, maneuver=None, T: float | None = None, *, rtol: float = REFERENCE_RTOL,
                    atol: float = REFERENCE_ATOL, factor: float = 10.0, solver: str = "DOP853",
                    convention: str = "held") -> ReferenceCheck:
    """Solve at ``(rtol, atol)`` and at ``(rtol, atol) / factor``; the largest change per state."""
    if not factor > 1:
        raise ValueError(f"factor must be > 1, got {factor!r}")
    a = reference_solution(model, maneuver, T, rtol=rtol, atol=atol, solver=solver, convention=convention)
    b = reference_solution(model, maneuver, T, rtol=rtol / factor, atol=atol / factor, solver=solver,
                           convention=convention)
    return ReferenceCheck(np.max(np.abs(a.X - b.X), axis=0), float(factor), rtol, atol)
