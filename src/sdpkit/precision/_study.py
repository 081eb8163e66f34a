"""The word-length study: total error against step for formats x roundings x methods.

For each configuration (integration method, number format, rounding mode) and each step
``T`` of a log-spaced range, the step response of ``x' = A x + B u`` is simulated in the
emulated arithmetic (:func:`sdpkit.precision.simulate_linear`) and compared with the exact
response (:func:`sdpkit.precision._reference.step_states`, float64). The error measure of
each state is :func:`error_measure`:

    E_i(T) = mean_{k=1..N} |x_i(k) - x_i(kT)| / R_i,     R_i = max_t x_i - min_t x_i

the mean absolute error over the sampling instants of [0, t_final], divided by the
state's dynamic range over [0, t_final] (taken from the exact response on a fixed fine
grid, so it is the same for every T). A state that passes through zero, or starts at zero
with zero slope, is no problem for it; a state that stays exactly zero (R_i = 0) is
measured in absolute terms. The configuration's total error is the mean of E_i over the
states; its optimum is the step of the grid with the least total error ("interior" when
it is not at either end of the range, i.e. the curve has a minimum in the range).

The report's claim (Part II): AB-2 on 32-bit arithmetic at T = 2 ms against AB-2 on the
60-bit mainframe at T = 1/32 s; :class:`ClaimResult` gives both errors and their ratio.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Mapping, Sequence

import numpy as np

from .._blas import single_threaded_blas
from .._progress import with_progress
from .._repr import notebook_repr
from .._validate import check_size
from ..errors import InputError
from ..reference import uniform_states as step_states
from ..table import Tidy
from ._errormodel import ErrorModel, characteristic_frequency, error_model
from ._formats import canonical_rounding, get_format
from ._program import get_integrator, method_arrays
from ._program import matrix as _matrix
from ._simulate import simulate_linear
from ._studyrun import configuration_errors, run_tasks, stacked_references

__all__ = [
    "error_measure",
    "Curve",
    "Optimum",
    "ClaimCase",
    "ClaimResult",
    "WordLengthStudy",
    "wordlength_study",
    "DEFAULT_CLAIM",
]

#: the most steps (t_final / T) one simulation of the study may take, claim cases included
MAX_STEPS = 20_000_000


def error_measure(x: np.ndarray, x_ref: np.ndarray, ranges: np.ndarray) -> np.ndarray:
    """Per state: mean over k >= 1 of ``|x[k] - x_ref[k]|`` divided by the state's range
    (``ranges[i]``; a zero range means absolute error). ``x``, ``x_ref``: (N+1, n)."""
    x = np.asarray(x, dtype=float)
    x_ref = np.asarray(x_ref, dtype=float)
    if x.shape != x_ref.shape or x.ndim != 2 or x.shape[0] < 2:
        raise ValueError(f"x and x_ref must have the same shape (N+1, n) with N >= 1, got {x.shape} and {x_ref.shape}")
    R = np.asarray(ranges, dtype=float).reshape(-1)
    R = np.where(R > 0, R, 1.0)
    with np.errstate(invalid="ignore", over="ignore"):
        e = np.mean(np.abs(x[1:] - x_ref[1:]), axis=0) / R
    return np.where(np.isfinite(e), e, np.inf)


@notebook_repr
@dataclass(frozen=True)
class Curve:
    """Errors of one configuration over the steps: ``state_error[j, i]`` of state i at
    ``T[j]``; ``error[j]`` the mean over the states."""

    method: str
    format: str
    rounding: str
    T: np.ndarray
    state_error: np.ndarray
    error: np.ndarray

    @property
    def label(self) -> str:
        return f"{self.method} / {self.format} / {self.rounding}"


@notebook_repr
@dataclass(frozen=True)
class Optimum:
    """The least total error of one configuration over the step grid.

    ``interior``: the least error is not at an end of the range (the curve has a
    minimum). ``rise``: error at the smallest step divided by the least error (1 when
    the least error is at the smallest step). ``state_T_opt``/``state_error``: the same
    per state. ``T_cross``: the step where the analytic truncation and round-off lines
    cross (eqs. 2-9/2-13 with the method's order, the format's unit roundoff in this
    rounding mode and the report's constant 1/(p+1)!); ``T_model``: the step minimising
    the model's truncation + median round-off.
    """

    method: str
    format: str
    rounding: str
    T_opt: float
    error: float
    interior: bool
    rise: float
    state_T_opt: tuple[float, ...]
    state_error: tuple[float, ...]
    T_cross: float
    T_model: float


@notebook_repr
@dataclass(frozen=True)
class ClaimCase:
    method: str
    format: str
    rounding: str
    T: float


DEFAULT_CLAIM = {
    "fast": {"method": "ab2", "format": "binary32", "rounding": "nearest", "T": 0.002},
    "slow": {"method": "ab2", "format": "sdp47", "rounding": "nearest", "T": 1 / 32},
}


@notebook_repr
@dataclass(frozen=True)
class ClaimResult:
    """The report's comparison: ``ratio = slow_error / fast_error`` (total errors), and
    per state."""

    fast: ClaimCase
    slow: ClaimCase
    fast_error: float
    slow_error: float
    ratio: float
    fast_state_error: tuple[float, ...]
    slow_state_error: tuple[float, ...]
    state_ratio: tuple[float, ...]


@notebook_repr
@dataclass(frozen=True)
class WordLengthStudy(Tidy):
    """All results of :func:`wordlength_study` (see the module docstring)."""

    A: np.ndarray
    B: np.ndarray
    amplitude: float
    t_final: float
    T: np.ndarray
    state_names: tuple[str, ...]
    ranges: np.ndarray
    w_c: complex
    curves: tuple[Curve, ...]
    optimum: tuple[Optimum, ...]
    claim: ClaimResult | None
    seed: int
    startup: str
    models: Mapping[tuple[str, str, str], ErrorModel] = field(default_factory=dict)

    def curve(self, method: str, format: str, rounding: str) -> Curve:
        key = (get_integrator(method).name, get_format(format).name, canonical_rounding(rounding))
        for c in self.curves:
            if (c.method, c.format, c.rounding) == key:
                return c
        raise ValueError(f"no curve for {key}; the study has {[(c.method, c.format, c.rounding) for c in self.curves]}")

    def best(self, method: str, format: str, rounding: str) -> Optimum:
        c = self.curve(method, format, rounding)
        for o in self.optimum:
            if (o.method, o.format, o.rounding) == (c.method, c.format, c.rounding):
                return o
        raise AssertionError("unreachable")  # pragma: no cover

    def tidy(self) -> list[dict[str, Any]]:
        """One dict per (configuration, step, state): method, format, rounding, T, state
        (``"mean"`` for the mean over the states) and error (:meth:`to_pandas`)."""
        return [{"method": c.method, "format": c.format, "rounding": c.rounding, "T": float(T), "state": s,
                 "error": float(c.error[j] if s == "mean" else c.state_error[j, self.state_names.index(s)])}
                for c in self.curves for j, T in enumerate(c.T) for s in (*self.state_names, "mean")]

    def to_dict(self) -> dict[str, Any]:
        """``{"optimum": [...], "curves": [...], "claim": {...}, ...}``, JSON-ready."""
        opt = [
            {
                "method": o.method,
                "format": o.format,
                "rounding": o.rounding,
                "T_opt": o.T_opt,
                "error": o.error,
                "interior": o.interior,
                "rise": o.rise,
                "T_cross": o.T_cross,
                "T_model": o.T_model,
                "states": {n: {"T_opt": T, "error": e} for n, T, e in zip(self.state_names, o.state_T_opt, o.state_error)},
            }
            for o in self.optimum
        ]
        curves = [
            {
                "method": c.method,
                "format": c.format,
                "rounding": c.rounding,
                "T": c.T.tolist(),
                "error": c.error.tolist(),
                "states": {n: c.state_error[:, i].tolist() for i, n in enumerate(self.state_names)},
            }
            for c in self.curves
        ]
        out: dict[str, Any] = {
            "optimum": opt,
            "curves": curves,
            "w_c": {"re": self.w_c.real, "im": self.w_c.imag, "abs": abs(self.w_c)},
            "t_final": self.t_final,
            "states": list(self.state_names),
            "ranges": self.ranges.tolist(),
            "error_measure": "mean over k of |x_i(k) - x_i(kT)| / (max x_i - min x_i), averaged over the states",
        }
        if self.claim is not None:
            cl = self.claim
            out["claim"] = {
                "fast": vars(cl.fast) | {"error": cl.fast_error},
                "slow": vars(cl.slow) | {"error": cl.slow_error},
                "ratio": cl.ratio,
                "state_ratio": dict(zip(self.state_names, cl.state_ratio)),
            }
        return out


def _claim_case(spec: Any, what: str) -> ClaimCase:
    if not isinstance(spec, Mapping):
        raise ValueError(f"claim.{what} must be a table with method, format, rounding, T")
    bad = set(spec) - {"method", "format", "rounding", "T"}
    if bad:
        raise ValueError(f"claim.{what}: unknown keys {sorted(bad)}; valid: ['format', 'T', 'method', 'rounding']")
    missing = {"method", "format", "T"} - set(spec)
    if missing:
        raise ValueError(f"claim.{what} needs {sorted(missing)}")
    T = float(spec["T"])
    if not (math.isfinite(T) and T > 0):
        raise ValueError(f"claim.{what}.T must be a positive step in seconds, got {spec['T']!r}")
    return ClaimCase(
        get_integrator(spec["method"]).name,
        get_format(spec["format"]).name,
        canonical_rounding(spec.get("rounding", "nearest")),
        T,
    )


def _steps_grid(T: Any, T_min: float | None, T_max: float | None, n_T: int, t_final: float) -> np.ndarray:
    if T is not None:
        try:
            arr = np.array(sorted(float(v) for v in T))
        except (TypeError, ValueError):
            raise ValueError(f"T must be a list of steps in seconds, got {T!r}") from None
    else:
        if T_min is None or T_max is None:
            raise ValueError("give the steps T=[...] or the range T_min=, T_max= (seconds); there is no default")
        if not (isinstance(n_T, (int, np.integer)) and not isinstance(n_T, bool) and 2 <= n_T <= 1000):
            raise ValueError(f"n_T must be an integer from 2 to 1000, got {n_T!r}")
        if not (math.isfinite(T_min) and math.isfinite(T_max) and 0 < T_min < T_max):
            raise ValueError(f"need 0 < T_min < T_max, got T_min={T_min!r}, T_max={T_max!r}")
        arr = np.logspace(math.log10(T_min), math.log10(T_max), int(n_T))
    if arr.size == 0 or not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ValueError("the steps T must be positive finite numbers")
    if arr[-1] > t_final:
        raise ValueError(f"the largest step {arr[-1]:g} s exceeds t_final = {t_final:g} s")
    check_size(t_final / arr[0], MAX_STEPS, f"the steps t_final / T of the smallest step {arr[0]:g} s")
    return arr


def _cost(f: Any, r: str) -> float:
    """Rough cost of a step in format ``f``, rounding ``r`` (to start the longest runs first):
    the hardware shortcut (binary32/binary64, nearest) is cheap, 53-bit directed rounding dear."""
    if r == "nearest" and f.name in ("binary32", "binary64"):
        return 0.25
    return 1.8 if f.params[0] == 53 else 1.0


@with_progress
def wordlength_study(
    A: Any,
    B: Any,
    *,
    amplitude: float = 1.0,
    t_final: float = 10.0,
    T: Sequence[float] | None = None,
    T_min: float | None = None,
    T_max: float | None = None,
    n_T: int = 25,
    formats: Sequence[Any] = ("binary32", "sdp47"),
    roundings: Sequence[str] = ("nearest", "zero"),
    methods: Sequence[Any] = ("euler", "ab2"),
    claim: Mapping[str, Any] | None | bool = True,
    rng: Any = 0,
    state_names: Sequence[str] | None = None,
    startup: str = "rk4",
    progress: Any = None,
    seed: Any = None,
    workers: int | None = None,
) -> WordLengthStudy:
    """Run the word-length study (see the module docstring).

    ``T`` (explicit steps) or ``T_min``, ``T_max``, ``n_T`` (log-spaced); there is no
    default range (the report's is ``T_min=1e-4, T_max=0.1``). Every
    combination of ``formats`` x ``roundings`` x ``methods`` is one configuration.
    ``claim``: True for :data:`DEFAULT_CLAIM`, a mapping ``{"fast": {...}, "slow": {...}}``
    or None/False. ``rng`` (an integer seed or a Generator) drives stochastic rounding
    (each configuration and step gets its own stream, from the seed and its indices);
    ``seed=`` is its former name (deprecated). ``workers``: threads running the
    compiled simulations side by side (default: up to 2, the CPU count; 1 runs them one
    by one; the results do not depend on it). ``progress``: see :mod:`sdpkit._progress`
    (one unit per simulation).
    """
    A = _matrix("A", A)
    n = A.shape[0]
    if A.shape != (n, n):
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = _matrix("B", B, rows=n)
    amp = float(amplitude)
    if not math.isfinite(amp) or amp == 0:
        raise ValueError(f"amplitude must be a non-zero finite number, got {amplitude!r}")
    t_final = float(t_final)
    if not (math.isfinite(t_final) and t_final > 0):
        raise ValueError(f"t_final must be a positive number of seconds, got {t_final!r}")
    if seed is not None:
        import warnings

        warnings.warn("wordlength_study(seed=) is now rng= (a seed or a numpy Generator)", DeprecationWarning,
                      stacklevel=2)
        rng = seed
    if isinstance(rng, np.random.Generator):
        seed = int(rng.integers(0, 2**63))
    elif isinstance(rng, bool) or not isinstance(rng, (int, np.integer)) or rng < 0:
        raise ValueError(f"rng must be a non-negative integer seed or a numpy Generator, got {rng!r}")
    else:
        seed = int(rng)
    hs = _steps_grid(T, T_min, T_max, n_T, t_final)
    fmts = [get_format(f) for f in formats]
    rnds = [canonical_rounding(r) for r in roundings]
    meths = [get_integrator(m) for m in methods]
    if not fmts or not rnds or not meths:
        raise ValueError("formats, roundings and methods must each name at least one entry")
    if state_names is None:
        names = tuple(f"x{i + 1}" for i in range(n))
    else:
        names = tuple(str(s) for s in state_names)
        if len(names) != n:
            raise ValueError(f"state_names must name the {n} states, got {len(names)}")
    if claim is True:
        claim = DEFAULT_CLAIM
    cl_fast = cl_slow = None
    if claim:
        if not isinstance(claim, Mapping) or set(claim) != {"fast", "slow"}:
            raise ValueError("claim must be a table with exactly 'fast' and 'slow'")
        cl_fast = _claim_case(claim["fast"], "fast")
        cl_slow = _claim_case(claim["slow"], "slow")
        for case, what in ((cl_fast, "fast"), (cl_slow, "slow")):
            check_size(t_final / case.T, MAX_STEPS, f"claim.{what}: the steps t_final / T")

    Ns = [max(1, int(round(t_final / float(T)))) for T in hs]
    claims = [] if cl_fast is None else [
        ((get_integrator(c.method), get_format(c.format), c.rounding), c.T, (10**6, i))
        for i, c in enumerate((cl_fast, cl_slow))]
    import scipy.linalg  # noqa: F401 - loaded before the limit below, so that it covers scipy's own BLAS

    # ~50 expm of (n+m)-square matrices: ~8 ms each on two OpenBLAS threads of a loaded
    # 2-core machine, ~50 us on one (the same results: tested byte for byte)
    with single_threaded_blas():
        w_c = characteristic_frequency(A)
        with np.errstate(over="ignore", invalid="ignore"):
            fine = step_states(A, B, amp, t_final / 4000, 4000)
            ranges = fine.max(axis=0) - fine.min(axis=0)
        finite = bool(np.all(np.isfinite(fine)) and np.all(np.isfinite(ranges)))
        # the exact references, each (T, N) once (shared by every configuration)
        refs: dict[tuple[float, int], np.ndarray] = {}
        for T, N in [*zip(map(float, hs), Ns), *((T, max(1, int(round(t_final / T)))) for _, T, _ in claims)]:
            if finite and (T, N) not in refs:
                refs[(T, N)] = step_states(A, B, amp, T, N)
    if not finite:
        raise InputError(f"amplitude = {amp:g}: the exact response overflows floating point over t_final = "
                         f"{t_final:g} s; use a moderate amplitude (the errors are relative to each state's range)")

    configs = [(m, f, r) for m in meths for f in fmts for r in rnds]
    total = len(configs) * hs.size + (2 if cl_fast else 0)
    advance = progress("word-length study", total) if progress else (lambda n=1: None)
    grid_ref = stacked_references([refs[(float(T), N)] for T, N in zip(hs, Ns)])

    def run(m, f, r, T: float, stream: Sequence[int]) -> np.ndarray:
        """One run through simulate_linear (stochastic rounding: its streams are keyed by the run)."""
        N = max(1, int(round(t_final / T)))
        g = np.random.default_rng([seed, *stream]) if r == "stochastic" else None
        sim = simulate_linear(A, B, amp, T, N, method=m, format=f, rounding=r, rng=g, startup=startup)
        return error_measure(sim.x, refs[(T, N)], ranges)

    arrays = {m.name: [method_arrays(m, float(T)) for T in hs] for m in meths}  # per method, not per format

    def batch(cfg, Ts, NN, ref, streams, arr=None):
        m, f, r = cfg
        if r == "stochastic":
            return np.array([run(m, f, r, float(T), st) for T, st in zip(Ts, streams)])
        return configuration_errors(A, B, amp, m, f, r, startup, Ts, NN, ref[0], ref[1], ranges, arr)

    # one task per configuration (all its steps), and one per claim case
    def grid_task(ci: int, cfg: tuple) -> tuple[float, Any]:
        job = lambda: batch(cfg, hs, Ns, grid_ref, [(ci, j) for j in range(hs.size)], arrays[cfg[0].name])  # noqa: E731
        return sum(Ns) * _cost(cfg[1], cfg[2]), job

    tasks = [grid_task(ci, cfg) for ci, cfg in enumerate(configs)]
    for cfg, T, st in claims:
        N = max(1, int(round(t_final / T)))
        tasks.append((N * _cost(cfg[1], cfg[2]), (lambda cfg=cfg, T=T, N=N, st=st: batch(cfg, [T], [N], stacked_references(
            [refs[(T, N)]]), [st]))))
    results: dict[int, np.ndarray] = {}

    def done(i: int, E: np.ndarray) -> None:
        results[i] = E
        advance(E.shape[0])

    run_tasks(tasks, workers, done)
    curves: list[Curve] = []
    optima: list[Optimum] = []
    models: dict[tuple[str, str, str], ErrorModel] = {}
    for ci, (m, f, r) in enumerate(configs):
        E = results[ci]
        tot = E.mean(axis=1)
        curves.append(Curve(m.name, f.name, r, hs.copy(), E, tot))
        model = error_model(m.order, w_c, u=f.unit_roundoff(r))
        models[(m.name, f.name, r)] = model
        if not np.any(np.isfinite(tot)):
            raise InputError(f"{m.name} in {f.name} ({r} rounding): no step from {hs[0]:g} to {hs[-1]:g} s gives a "
                             "finite error (every run overflowed or diverged), so there is no optimum; use a wider "
                             "format, a moderate amplitude or other steps")
        tot_f = np.where(np.isfinite(tot), tot, np.inf)
        j = int(np.argmin(tot_f))
        js = np.argmin(np.where(np.isfinite(E), E, np.inf), axis=0)
        optima.append(
            Optimum(
                method=m.name,
                format=f.name,
                rounding=r,
                T_opt=float(hs[j]),
                error=float(tot[j]),
                interior=bool(0 < j < hs.size - 1),
                rise=float(tot[0] / tot[j]) if tot[j] > 0 else 1.0,
                state_T_opt=tuple(float(hs[k]) for k in js),
                state_error=tuple(float(E[k, i]) for i, k in enumerate(js)),
                T_cross=model.T_cross,
                T_model=model.T_optimum(),
            )
        )
    claim_res = None
    if cl_fast is not None:
        e_f, e_s = results[len(configs)][0], results[len(configs) + 1][0]
        with np.errstate(divide="ignore", invalid="ignore"):
            sr = np.where(e_f > 0, e_s / e_f, np.inf)
        tf_, ts_ = float(e_f.mean()), float(e_s.mean())
        claim_res = ClaimResult(
            cl_fast, cl_slow, tf_, ts_, ts_ / tf_ if tf_ > 0 else math.inf,
            tuple(map(float, e_f)), tuple(map(float, e_s)), tuple(map(float, sr)),
        )
    return WordLengthStudy(
        A=A, B=B, amplitude=amp, t_final=t_final, T=hs, state_names=names, ranges=ranges, w_c=w_c,
        curves=tuple(curves), optimum=tuple(optima), claim=claim_res, seed=int(seed), startup=startup,
        models=models,
    )
