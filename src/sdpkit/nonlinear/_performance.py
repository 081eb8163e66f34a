"""The performance vector J and the operator objective ARSO minimizes.

``J_i`` is the RMS error of state ``i`` at the frame instants ``t_1 .. t_n`` against
the reference (the report's J1..J6 for the aircraft: range, altitude, speed, flight-path
angle, angle of attack and its rate). A run that aborted (non-finite state or a state
outside the model's limits) has ``J = inf`` for every state: the report's overflow
guard, a failed trial. Table 1.5's relative form divides each ``J_i`` by the dynamic
range (max - min) of state ``i`` in the reference.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from .._frozen import freeze
from .._repr import notebook_repr
from ..integration import resolve_startup, startup_code
from ._inputs import Maneuver
from ._integrators import Trajectory
from ._reference import reference_solution

__all__ = ["Performance", "performance", "OperatorObjective"]


@notebook_repr
@dataclass(frozen=True, eq=False)
class Performance:
    """J of one simulated run against its reference."""

    J: np.ndarray
    dynamic_range: np.ndarray
    states: tuple[str, ...]
    method: str
    T: float
    completed: bool
    reason: str = ""

    def __post_init__(self):
        freeze(self, ("J", "dynamic_range"), float)

    @property
    def relative(self) -> np.ndarray:
        """``J / dynamic range`` per state (NaN for a state with no range)."""
        with np.errstate(divide="ignore", invalid="ignore"):
            return np.where(self.dynamic_range > 0, self.J / np.where(self.dynamic_range > 0, self.dynamic_range, 1), np.nan)

    @property
    def percent(self) -> np.ndarray:
        """Table 1.5: J as a percentage of each state's dynamic range."""
        return 100.0 * self.relative


def performance(sim: Trajectory, ref: Trajectory) -> Performance:
    """RMS error of each state of ``sim`` against ``ref`` over frames 1..n."""
    if sim.t.shape != ref.t.shape or not np.allclose(sim.t, ref.t, rtol=0, atol=1e-9 * max(sim.T, 1e-300)):
        raise ValueError(
            f"sim and ref must share the frame instants (T = {sim.T} vs {ref.T}, {sim.t.size} vs {ref.t.size} frames)"
        )
    if sim.completed:
        J = np.sqrt(np.mean((sim.X[1:] - ref.X[1:]) ** 2, axis=0))
    else:
        J = np.full(len(sim.states), np.inf)
    return Performance(J, ref.dynamic_range, sim.states, sim.method, sim.T, sim.completed, sim.reason)


@notebook_repr
@dataclass(frozen=True, eq=False)
class OperatorObjective:
    """``J(lambdas)``: the performance vector of the operator family on one maneuver.

    Calling the objective with a coefficient vector (newest derivative first) runs the
    compiled operator loop and the RMS error against the stored reference in one call.
    It pickles (the model by its source), so it can be sent to worker processes.
    ``weights`` (1 / dynamic range of the reference) scalarize it: ``sum(J * weights)``.
    """

    model: object
    maneuver: Maneuver | str | None = None
    T: float | None = None  # the frame time (s): required, no default
    start: str = "rk4"
    reference: Trajectory | None = None
    _U: np.ndarray = field(default=None, repr=False)

    def __post_init__(self):
        object.__setattr__(self, "start", resolve_startup(self.start))
        man = self.maneuver if isinstance(self.maneuver, Maneuver) else self.model.maneuver(self.maneuver)
        object.__setattr__(self, "maneuver", man)
        from ._stepper import check_T

        object.__setattr__(self, "T", check_T(self.T))
        ref = self.reference
        if ref is None:
            ref = reference_solution(self.model, man, self.T)
        elif abs(ref.T - self.T) > 1e-12:
            raise ValueError(f"reference has T = {ref.T}, the objective T = {self.T}")
        object.__setattr__(self, "reference", ref)
        _t, U = man.sample(self.T, self.model.inputs, self.model.nominal_inputs)
        object.__setattr__(self, "_U", np.ascontiguousarray(U))

    @property
    def states(self) -> tuple[str, ...]:
        return tuple(self.model.states)

    @property
    def dynamic_range(self) -> np.ndarray:
        return self.reference.dynamic_range

    @property
    def weights(self) -> np.ndarray:
        r = self.dynamic_range
        return np.where(r > 0, 1.0 / np.where(r > 0, r, 1.0), 0.0)

    def __call__(self, lambdas: Sequence[float]) -> np.ndarray:
        lam = np.ascontiguousarray(np.asarray(lambdas, dtype=float).ravel())
        if lam.size == 0:
            raise ValueError("lambdas must have at least one coefficient")
        if not np.all(np.isfinite(lam)):
            return np.full(self.model.n_states, np.inf)
        k = self.model.kernels
        R = self.reference.X
        X = np.empty_like(R)
        J = np.empty(R.shape[1])
        k.k_operator_J(
            np.ascontiguousarray(self.model.initial), self._U, np.ascontiguousarray(self.model.parameter_vector),
            self.T, lam, startup_code(self.start), np.ascontiguousarray(self.model.lower),
            np.ascontiguousarray(self.model.upper), R, X, J,
        )
        return J

    def scalar(self, lambdas: Sequence[float]) -> float:
        """``sum(J_i / range_i)``: the scalarized criterion (inf for an aborted run)."""
        return float(np.sum(self(lambdas) * self.weights))

    def simulate(self, method) -> Trajectory:
        """Run any method on this objective's maneuver and frame time."""
        from ._integrators import simulate

        return simulate(self.model, method, self.T, self.maneuver, startup=self.start)

    def performance(self, method) -> Performance:
        return performance(self.simulate(method), self.reference)
