"""Tune the operator's coefficients for one maneuver: the library behind ``sdp arso``.

:func:`tune_operator` runs ARSO on the operator family
``x(k+1) = x(k) + T sum_j lambda_j x'(k-j)`` for a model and one maneuver and returns an
:class:`OperatorTuning` (the kept result, every run, the nested levels, and the settings,
with :meth:`OperatorTuning.to_dict` the JSON ``sdp arso --json`` prints).
:func:`sdpkit.nonlinear._project.tuning_settings` reads the ``[nonlinear]`` table of a
project file (the project's own reader) so the CLI only merges its flags over it.

Three search shapes: nested (default: ARSO-1 from forward difference, then each
ARSO-(j+1) from ARSO-j padded with a zero, so the k-term result is never worse in every
element than the (k-1)-term one), one run (``nested=False`` or a given ``x0``) and
``restarts`` independent runs from the same start (the best kept).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .._progress import with_progress
from .._random import UNSET, take_rng
from .._repr import notebook_repr
from ._arso import KeptRun

__all__ = ["OperatorTuning", "tune_operator"]


@notebook_repr
@dataclass(frozen=True, eq=False)
class OperatorTuning(KeptRun):
    """The outcome of :func:`tune_operator`: ``result`` is the kept run, ``runs`` every
    run of the last level, ``levels`` the nested levels (empty for a flat search)."""

    model: Any
    maneuver: str
    T: float
    terms: int
    rng: Any
    result: Any
    runs: tuple
    levels: tuple
    objective: Any
    restarts: int
    nested: bool
    convention: str
    startup: str
    options: Mapping[str, Any] = field(default_factory=dict)

    @property
    def J_percent_of_range(self) -> np.ndarray:
        r = self.objective.dynamic_range
        return 100.0 * self.result.J / np.where(r > 0, r, np.nan)

    @property
    def label(self) -> str:
        res = self.result
        if self.nested:
            return self.levels[-1].label
        if res.successes:
            return f"ARSO-{self.terms} (ARSO result: {res.successes} success{'' if res.successes == 1 else 'es'})"
        return f"ARSO-{self.terms} = its start (0 successes)"

    def to_dict(self) -> dict[str, Any]:
        """The JSON of ``sdp arso --json``."""
        from ._arso import ARSO

        res, model = self.result, self.model
        return {
            "lambdas": res.x.tolist(),
            "J": res.J.tolist(),
            "trials": int(sum(r.trials for r in self.runs)),
            "successes": int(sum(r.successes for r in self.runs)),
            "states": list(model.states),
            "units": [model.unit(s) for s in model.states],
            "J_percent_of_range": self.J_percent_of_range.tolist(),
            "sum": float(np.sum(res.x)),
            "maneuver": self.maneuver,
            "T": self.T,
            "seed": self.rng,
            "criterion": self.options.get("criterion", "vector"),
            "stop_reason": res.stop_reason,
            "restarts": self.restarts,
            "convention": self.convention,
            "mean_rule": ARSO(res.x0, **self.options).mean_rule,
            "nested": self.nested,
            "start": res.x0.tolist(),
            "label": self.label,
            "levels": [
                {"terms": lev.terms, "label": lev.label, "lambdas": lev.lambdas.tolist(), "J": lev.J.tolist(),
                 "start": lev.kept_start, "trials": lev.search.trials, "successes": lev.search.successes,
                 "arso_result": lev.is_arso_result}
                for lev in self.levels
            ],
            # which coefficient is which (the --json of discretize and design say the same)
            "coefficient_order": {"lambdas": "newest derivative first: x(k+1) = x(k) + T sum_i lambdas[i] f(k - i)"},
        }


@with_progress
def tune_operator(
    model: Any,
    T: float,
    *,
    terms: int = 2,
    maneuver: str | None = None,
    rng: int | None = None,
    restarts: int = 1,
    workers: int | None = None,
    x0: Sequence[float] | None = None,
    nested: bool = True,
    startup: str = "rk4",
    convention: str = "held",
    progress: Any = None,
    executor: Any = None,
    seed: Any = UNSET,
    **arso_options: Any,
) -> OperatorTuning:
    """ARSO on the operator's ``terms`` coefficients for ``model`` over one maneuver at ``T``.

    ``x0``: the starting coefficients (then one flat search); without it the search is
    nested (``nested=True``) or one run from forward difference padded with zeros.
    ``rng``: the seed (``seed=`` is its deprecated former name). ``arso_options`` override
    :data:`~sdpkit.nonlinear.DEFAULT_ARSO_OPTIONS`. ``progress``: see
    :mod:`sdpkit._progress` (a stage counting the runs, or the trials of a single run). ``executor``: where
    the restarts run (see :func:`~sdpkit.nonlinear.arso_multistart`).
    """
    from ._arso import ARSO, arso, arso_multistart
    from ._performance import OperatorObjective
    from ._reference import CONVENTIONS, reference_solution
    from ._stepper import check_T
    from ._study import DEFAULT_ARSO_OPTIONS, nested_levels

    rng = take_rng(rng, seed, "tune_operator")
    rng = 0 if rng is None else rng
    if isinstance(rng, bool) or not isinstance(rng, (int, np.integer)) or rng < 0:
        raise ValueError(f"rng must be a whole number >= 0, got {rng!r}")
    rng = int(rng)
    T = check_T(T)
    if isinstance(terms, bool) or not isinstance(terms, (int, np.integer)) or not 1 <= terms <= 10:
        raise ValueError(f"terms must be from 1 to 10, got {terms!r}")
    if isinstance(restarts, bool) or not isinstance(restarts, (int, np.integer)) or restarts < 1:
        raise ValueError(f"restarts must be >= 1, got {restarts!r}")
    if convention not in CONVENTIONS:
        raise ValueError(f"convention must be one of {list(CONVENTIONS)}, got {convention!r}")
    man_obj = model.maneuver(maneuver)
    options = dict(DEFAULT_ARSO_OPTIONS)
    options.update(arso_options)
    if x0 is not None:
        start = np.asarray(x0, dtype=float).ravel()
        if start.size != terms:
            raise ValueError(f"x0 has {start.size} coefficients but terms is {terms}")
        nested = False
    else:
        start = np.zeros(terms)
        start[0] = 1.0
    ARSO(start, **options)  # validate the options before the (slower) reference
    ref = reference_solution(model, man_obj, T, convention=convention)
    obj = OperatorObjective(model, man_obj, T, startup, ref)
    obj(start)  # compile before any progress starts
    levels: list = []
    if nested:
        tick = progress(f"ARSO-1 .. ARSO-{terms} runs", terms * restarts) if progress else None
        levels = nested_levels(obj, range(1, terms + 1), ss=np.random.SeedSequence(rng), restarts=restarts,
                               workers=workers or 1, progress=tick, options=options, classical=restarts > 1,
                               executor=executor)
        res, runs = levels[-1].result, levels[-1].search.runs
    elif restarts == 1:
        cb = None
        if progress is not None:
            step = progress("ARSO trials", int(options.get("max_trials", 0)) or 1)

            def cb(opt):
                step()

        res = arso(obj, start, rng=rng, callback=cb, **options)
        runs = (res,)
    else:
        tick = progress("ARSO runs", restarts) if progress else None
        ms = arso_multistart(obj, [start] * restarts, rng=rng, workers=workers, progress=tick, executor=executor,
                             **options)
        res, runs = ms.best, ms.runs
    return OperatorTuning(model, man_obj.name, T, int(terms), rng, res, tuple(runs), tuple(levels), obj,
                          int(restarts), bool(nested), convention, startup, dict(options))
