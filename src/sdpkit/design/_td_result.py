"""Results of the time-domain designer: one design (:class:`TDDesign`) and the set of
prototypes and the weighted model (:class:`TDResult`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .._frozen import delegate, freeze
from .._repr import notebook_repr
from ..model import DiscreteModel
from ..scoring import Scores, canonical_index
from ..signals import Signal
from ..systems import LTISystem
from ..table import Table, Tidy
from ._td_inputs import ERROR_KEYS, _aggregate
from .cascade import Cascade


# ---- results -----------------------------------------------------------------------------------
@notebook_repr
@dataclass(frozen=True, eq=False)
class TDDesign:
    """One time-domain design: a prototype for one input class, or the model for a
    weighted set of classes (fields as :class:`~sdpkit.design.fo.FOResult` where they
    mean the same).

    Attributes
    ----------
    label : str
        The class label (e.g. ``"step"``) or ``"weighted"``.
    inputs, weights : the design inputs (labels) and their weights.
    criterion : ``"minmax"``, ``"l1"`` or ``"l2"``.
    cascade, params : the eq. 1-2 structure and its parameters (see
        :class:`sdpkit.design.cascade.Cascade`; :attr:`a`, :attr:`b` give the report's).
    numerator : the numerator the design solved for, ascending powers of ``z^-1``
        (``numerator[0]`` is the gain ``A``; fixed factors included).
    model : the :class:`~sdpkit.model.DiscreteModel` (method ``"td"``), built from
        :attr:`numerator` and the cascade's poles.
    objective : the criterion on the design set: ``max|e|``, ``sum|e|`` or ``sum e^2``
        of every design input's error times its weight over its scale (the RMS of its
        exact response when normalized).
    start_objective : the same for the linear start (poles mapped, numerator exact);
        equal to ``objective`` for a linear design, never below it.
    errors : ``{class label: {"max", "l1", "l2", "mse", "mae"}}`` (:mod:`sdpkit.scoring`
        names; ``max_error``, ``l1_error``, ``l2_error`` read as aliases) for
        every class of the study, from an independent simulation of :attr:`model`
        (:meth:`DiscreteModel.simulate` against :func:`sdpkit.reference`).
    solver : what solved it (``"highs-lp (minmax)"``, ``"lstsq"``, SLSQP on the epigraph
        form + the exact numerator for the final poles, ...).
    linear : True when the response was linear in the free coefficients (all poles fixed).
    """

    label: str
    inputs: tuple[str, ...]
    weights: tuple[float, ...]
    criterion: str
    cascade: Cascade
    params: np.ndarray
    numerator: np.ndarray
    model: DiscreteModel
    objective: float
    start_objective: float
    errors: Mapping[str, Mapping[str, float]]
    solver: str
    linear: bool

    def __post_init__(self) -> None:
        freeze(self, ("params", "numerator"), float)
        object.__setattr__(self, "errors", {k: Scores(v) for k, v in self.errors.items()})

    num = delegate("model.num", "Numerator in descending powers of z (as :attr:`DiscreteModel.num`).")
    den = delegate("model.den", "Denominator in descending powers of z, ``den[0] = 1``.")

    @property
    def gain(self) -> float:
        """The gain ``A`` of eq. 1-2 (the leading numerator coefficient in ``z^-1``)."""
        return float(self.numerator[0])

    poles = delegate("model.poles")
    zeros = delegate("model.zeros")
    spectral_radius = delegate("model.spectral_radius")

    @property
    def coefficients(self) -> dict[str, Any]:
        """The eq. 1-2 coefficients the report's way (``A``, ``a``, ``b``, factors)."""
        return self.cascade.report_coefficients(self.params)

    @property
    def a(self) -> tuple[float, ...]:
        return tuple(self.coefficients["a"])

    @property
    def b(self) -> tuple[float, ...]:
        return tuple(self.coefficients["b"])

    def design_errors(self) -> dict[str, float]:
        """The indices over the design inputs: max of the max errors, sum of the L1
        errors, root-sum-square of the L2 errors, mean MSE and MAE (plain errors)."""
        return _aggregate(self.errors, self.inputs)

    @property
    def max_error(self) -> float:
        return self.design_errors()["max"]

    @property
    def l1_error(self) -> float:
        return self.design_errors()["l1"]

    @property
    def l2_error(self) -> float:
        return self.design_errors()["l2"]

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly summary (``num``/``den`` descending in z, ``den[0] == 1``)."""
        return {"label": self.label, "inputs": list(self.inputs), "weights": list(self.weights),
                "criterion": self.criterion, "num": self.num.tolist(), "den": self.den.tolist(), "gain": self.gain,
                "a": list(self.a), "b": list(self.b), "poles": [complex(p) for p in self.poles],
                "zeros": [complex(z) for z in self.zeros], "objective": self.objective,
                "start_objective": self.start_objective, "solver": self.solver, "linear": self.linear,
                **self.design_errors(), "errors": {k: dict(v) for k, v in self.errors.items()}}

    def __repr__(self) -> str:
        return (f"<TDDesign {self.label} {self.criterion} NZ={self.cascade.n_zeros} NP={self.cascade.n_poles} "
                f"max_error={self.max_error:.6g}>")


@notebook_repr
@dataclass(frozen=True, eq=False)
class TDResult(Tidy):
    """The prototypes (one per input class), the optional weighted design, and how each
    does on every class.

    :attr:`design` is the one to use when nothing else is said: the weighted design when
    there is one, else the prototype of the first class; :attr:`model`, :attr:`num`,
    :attr:`den`, :attr:`gain`, :attr:`max_error`, :attr:`l1_error`, :attr:`l2_error`
    are its. :meth:`cross` (as a report table: :func:`sdpkit.design._td_report.cross_table`) is the designer's table (design x
    class); :meth:`choose` picks the design whose worst ratio to the best error of each
    class is smallest.
    """

    system: LTISystem
    T: float
    criterion: str
    t_final: float
    exact_poles: bool
    radius: float | None
    steady_state: str
    classes: tuple[Signal, ...]
    prototypes: tuple[TDDesign, ...]
    weighted: TDDesign | None = None

    @property
    def designs(self) -> tuple[TDDesign, ...]:
        return self.prototypes + ((self.weighted,) if self.weighted is not None else ())

    @property
    def design(self) -> TDDesign:
        return self.weighted if self.weighted is not None else self.prototypes[0]

    # the chosen design's (:attr:`design`) model, coefficients and errors
    cascade = delegate("design.cascade")
    model = delegate("design.model")
    num = delegate("design.num")
    den = delegate("design.den")
    gain = delegate("design.gain")
    max_error = delegate("design.max_error")
    l1_error = delegate("design.l1_error")
    l2_error = delegate("design.l2_error")

    @property
    def class_labels(self) -> tuple[str, ...]:
        return tuple(s.label for s in self.classes)

    def prototype(self, label: str) -> TDDesign:
        """The design for the class ``label`` (or ``"weighted"``)."""
        for d in self.designs:
            if d.label == label:
                return d
        raise KeyError(f"no design {label!r}; designs: {', '.join(d.label for d in self.designs)}")

    def cross(self, key: str = "max") -> Table:
        """``key`` of every design (rows, :attr:`designs`) on every class (columns); an index
        name of :mod:`sdpkit.scoring` (``max``, ``l1``, ``l2``, ``mse``, ``mae``; the former
        ``max_error``, ``l1_error``, ``l2_error`` accepted)."""
        try:
            key = canonical_index(key)
        except ValueError:
            key = str(key)
        if key not in ERROR_KEYS:
            raise ValueError(f"unknown error key {key!r}; valid keys: {', '.join(ERROR_KEYS)}")
        return Table(np.array([[d.errors[c][key] for c in self.class_labels] for d in self.designs]),
                     [d.label for d in self.designs], self.class_labels, row_name="design", column_name="class",
                     value_name=key, title=f"{key} of each design on each input class")

    def tidy(self) -> list[dict[str, Any]]:
        """The cross table in long form: one dict per (design, class, error key)."""
        return [{"design": d.label, "class": c, "error": k, "value": float(d.errors[c][k])}
                for d in self.designs for c in self.class_labels for k in ERROR_KEYS]

    def choose(self, key: str = "max") -> TDDesign:
        """The design whose largest ratio ``error / best error of that class`` is smallest."""
        X = self.cross(key)
        best = np.min(X, axis=0)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(best > 0, X / np.where(best > 0, best, 1.0), np.where(X > 0, np.inf, 1.0))
        return self.designs[int(np.argmin(np.max(ratio, axis=1)))]

    def summary(self) -> dict[str, Any]:
        """What ``sdp design td --json`` prints: :attr:`design`'s coefficients and errors."""
        d = self.design
        return {"num": d.num.tolist(), "den": d.den.tolist(), "gain": d.gain, "max": d.max_error,
                "l1": d.l1_error, "l2": d.l2_error}

    def as_dict(self) -> dict[str, Any]:
        """JSON-friendly: the summary plus every design and the cross table."""
        return {**self.summary(), "T": self.T, "criterion": self.criterion, "t_final": self.t_final,
                "exact_poles": self.exact_poles, "radius": self.radius, "steady_state": self.steady_state,
                "classes": list(self.class_labels), "designs": [d.as_dict() for d in self.designs],
                "chosen": self.choose().label}

    def __repr__(self) -> str:
        return (f"<TDResult {self.criterion} T={self.T:g} classes={list(self.class_labels)} "
                f"designs={len(self.designs)}>")
