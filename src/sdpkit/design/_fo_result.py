"""The result of an FO design and the frequency error of any model (eq. 1-1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from .._frozen import delegate, freeze
from .._repr import notebook_repr
from ..methods import check_period
from ..model import DiscreteModel
from ..systems import LTISystem, as_system
from ._fo_grid import _weights, frequency_grid
from .cascade import Cascade


# ---------------------------------------------------------------------------------------------
# result
# ---------------------------------------------------------------------------------------------
@notebook_repr
@dataclass(frozen=True, eq=False)
class FOResult:
    """An FO design: the discrete model, its eq. 1-2 parameters and how it was found.

    ``model`` is a :class:`~sdpkit.model.DiscreteModel` (simulate it, sweep it, plot it);
    ``gain`` is ``A`` of eq. 1-2 (equal to ``model.gain``); ``a``/``b`` are the report's
    coefficients (see :meth:`Cascade.report_coefficients`); ``numerator_factors`` and
    ``denominator_factors`` the free factors as ascending ``z^-1`` coefficients;
    ``zeros``/``poles`` the z-plane roots of ``model``; ``cost`` is E at the optimum;
    ``iterations``/``history`` belong to the best start (``history``: E per iteration);
    ``start_costs`` holds the final E of every start and hop, ``evaluations`` counts the
    evaluations of E and its gradient over all of them; ``gradient_norm`` is the largest
    entry of the projected gradient ``|dE/dtheta_j| max(1, |theta_j|)`` at the result (bounds
    that are active left out); ``converged`` means that ``gradient_norm <= 1e-2 E`` (or
    ``<= 1e-9 sum v|H|^2`` for nearly exact fits; :data:`CONVERGENCE`, :data:`GRADIENT_FLOOR`:
    first-order optimality relative to the error) or that the final optimizer stopped on
    its own convergence test (``message`` says which).
    """

    model: DiscreteModel
    system: LTISystem
    T: float
    cascade: Cascade
    params: np.ndarray
    gain: float
    cost: float
    zeros: np.ndarray
    poles: np.ndarray
    a: tuple[float, ...]
    b: tuple[float, ...]
    numerator_factors: tuple[tuple[float, ...], ...]
    denominator_factors: tuple[tuple[float, ...], ...]
    grid: np.ndarray
    weights: np.ndarray
    radius: float
    exact_poles: bool
    min_phase: bool
    steady_state: str
    optimizer: str
    iterations: int
    evaluations: int
    converged: bool
    message: str
    history: tuple[float, ...]
    start_costs: tuple[float, ...]
    seconds: float
    gradient_norm: float = 0.0

    def __post_init__(self) -> None:
        freeze(self, ("params", "zeros", "poles", "grid", "weights"))

    num = delegate("model.num", "Numerator in descending powers of z (padded to the length of ``den``).")
    den = delegate("model.den", "Denominator in descending powers of z, ``den[0] == 1``.")
    spectral_radius = delegate("model.spectral_radius")

    def at_period(self, T: float) -> DiscreteModel:
        """The same difference equation run at frame time ``T`` (see :func:`at_period`)."""
        return at_period(self.model, T)

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (``num``/``den`` descending in z, ``den[0] == 1``)."""
        return {
            "num": self.num.tolist(), "den": self.den.tolist(), "gain": self.gain, "cost": self.cost,
            "poles": [complex(p) for p in self.poles], "zeros": [complex(z) for z in self.zeros],
            "a": list(self.a), "b": list(self.b), "T": self.T, "radius": self.radius,
            "exact_poles": self.exact_poles, "min_phase": self.min_phase, "steady_state": self.steady_state,
            "optimizer": self.optimizer, "iterations": self.iterations, "evaluations": self.evaluations,
            "converged": self.converged, "grid": self.grid.tolist(), "start_costs": list(self.start_costs),
        }

    def __repr__(self) -> str:
        return (f"<FOResult T={self.T:g} NZ={self.cascade.n_zeros} NP={self.cascade.n_poles} "
                f"NCP={self.cascade.n_complex_poles} cost={self.cost:.6g} gain={self.gain:.6g}>")


def at_period(model: DiscreteModel, T: float) -> DiscreteModel:
    """The same discrete coefficients run at another frame time ``T`` (report Fig. 1-6).

    A difference equation designed at one period and run at another is the same
    ``A, B, C, D`` with another ``T``; compare it against the exact reference on the new
    grid to see what the change of frame time costs.
    """
    T = check_period(T)
    if model.stages:
        raise ValueError("at_period needs a z-form model (this one evaluates the input inside the step)")
    info = dict(model.info)
    info["designed_for_T"] = model.T
    return DiscreteModel(model.A, model.B, model.C, model.D, T, model.method, dict(model.options),
                         zeros=model.zeros, poles=model.poles, gain=model.gain, system=model.system, info=info)


def frequency_error(model: DiscreteModel | FOResult, system: Any, grid: Any = None, weights: Any = None) -> float:
    """E of eq. 1-1 for any discrete model of ``system`` on ``grid`` (default: the FO
    default for the model's T; for an :class:`FOResult`, its own grid and weights)."""
    if isinstance(model, FOResult):
        if grid is None:
            grid, weights = model.grid, model.weights if weights is None else weights
        model = model.model
    sys = as_system(system)
    w = frequency_grid(grid, model.T)
    H = sys.freqresp(w)
    v = _weights(weights, w, H)
    Hd = model.freqresp(w)
    return float(np.sum(v * np.abs(H - Hd) ** 2))
