"""What the simulation loop is given: checked arguments, the method program, stored values.

- the integrators (every record of :mod:`sdpkit.integration`, or the operator
  ``x(k+1) = x(k) + T sum_i lambda_i x'(k-i)`` of given lambdas);
- :func:`input_samples`: the input at the sampling (and stage) instants, in float64;
- :func:`program`: the method as the arrays of the compiled loop, coefficients stored;
- :class:`Storage`: the one rounding of stored values (coefficients, the initial state,
  input samples, times). Stochastic rounding takes its random bits from counter-based
  streams keyed by the run (:func:`mix63`): an input sample's bits depend on its global
  index only, so a run split into pieces stores exactly what one whole run stores.
"""

from __future__ import annotations

import numbers
from typing import Any, NamedTuple, Sequence

import numpy as np

from .. import integration as integ
from .._validate import positive_number
from ..integration import PredictorCorrector, RungeKutta
from . import _kernels as K

__all__ = ["get_integrator", "integrators", "operator_integrator", "input_samples", "method_arrays", "program", "Storage",
           "mix63"]

#: at most this many values in one simulated trajectory (n_steps + 1) * n_states
MAX_VALUES = 2**28


def operator_integrator(lambdas: Sequence[float], name: str | None = None) -> Any:
    """The method ``x(k+1) = x(k) + T * sum_i lambda_i x'(k-i)`` for the given lambdas."""
    m = integ.operator(lambdas, name, max_terms=8)
    if m.order == 0:
        raise ValueError(
            f"the lambdas {[float(v) for v in m.beta[1:]]} are not consistent: they must sum to 1 "
            "(x(k+1) = x(k) + T*sum(lambda_i x'(k-i)))"
        )
    return m


def integrators() -> dict[str, Any]:
    """The named integration methods: name -> record (the registry of :mod:`sdpkit.integration`)."""
    return dict(integ.REGISTRY)


def get_integrator(spec: Any) -> Any:
    """A record from itself, a name (any accepted spelling), or a sequence of lambdas."""
    if isinstance(spec, (list, tuple, np.ndarray)):
        return operator_integrator(spec)
    return integ.get(spec)


def matrix(name: str, M: Any, rows: int | None = None) -> np.ndarray:
    try:
        arr = np.array(M, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a matrix of real numbers") from None
    if arr.ndim == 1 and name == "B":
        arr = arr.reshape(-1, 1)
    if arr.ndim != 2 or arr.size == 0:
        raise ValueError(f"{name} must be a non-empty 2-D matrix, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite (no NaN or infinity)")
    if rows is not None and arr.shape[0] != rows:
        raise ValueError(f"{name} must have {rows} rows (one per state), got {arr.shape[0]}")
    return arr


def positive(name: str, v: Any) -> float:
    return positive_number(v, name)


def steps(T: float, n_steps: Any, t_final: Any, n_states: int) -> int:
    """The number of steps (``n_steps``, or ``round(t_final / T)``), size-checked."""
    if n_steps is None and t_final is None:
        raise ValueError("give n_steps or t_final")
    if n_steps is not None:
        if isinstance(n_steps, bool) or not isinstance(n_steps, numbers.Integral) or int(n_steps) < 1:
            raise ValueError(f"n_steps must be a positive integer, got {n_steps!r}")
        n = int(n_steps)
    else:
        tf = positive("t_final", t_final)
        n = int(round(tf / T))
        if n < 1:
            raise ValueError(f"t_final = {tf} is shorter than one step T = {T}")
    if (n + 1) * max(n_states, 1) > MAX_VALUES:
        raise ValueError(f"{n} steps of {n_states} states is too long a trajectory: at most "
                         f"{MAX_VALUES} values ((n_steps + 1) * n_states); simulate it in pieces (state=)")
    return n


def input_samples(u: Any, times: np.ndarray, m: int) -> np.ndarray:
    """Input values at ``times`` as an array (len(times), m), in float64.

    ``u``: a number (a constant, i.e. a step applied at t = 0), a sequence of m numbers,
    or a callable ``u(t)`` returning a number or m numbers (called with the array of
    times first, then point by point if that fails).
    """
    N = times.size
    if callable(u):
        out = None
        try:
            v = np.asarray(u(times), dtype=float)
            if v.shape == (N,) and m == 1:
                out = v.reshape(N, 1)
            elif v.shape == (N, m):
                out = v
        except Exception:
            out = None
        if out is None:
            try:
                vals = [np.asarray(u(float(t)), dtype=float).reshape(-1) for t in times]
            except Exception as exc:
                raise ValueError(f"the input function u(t) failed: {exc}") from None
            if any(v.size != m for v in vals):
                raise ValueError(f"the input function u(t) must return {m} value(s) (B has {m} columns)")
            out = np.array(vals).reshape(N, m)
    else:
        try:
            v = np.asarray(u, dtype=float).reshape(-1)
        except (TypeError, ValueError):
            raise ValueError("u must be a number, a sequence of numbers or a callable u(t)") from None
        if v.size != m:
            raise ValueError(f"u must have {m} value(s) (B has {m} columns), got {v.size}")
        out = np.broadcast_to(v, (N, m)).copy()
    if not np.all(np.isfinite(out)):
        raise ValueError("the input u has non-finite values")
    return np.ascontiguousarray(out)


_GAMMA = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


def mix63(key: int, index: np.ndarray) -> np.ndarray:
    """63-bit random integers: SplitMix64's output for the state ``key + (index+1) gamma``
    (what :func:`sdpkit.precision._kernels.splitmix63` gives after ``index + 1`` draws)."""
    with np.errstate(over="ignore"):
        z = np.uint64(key) + (np.asarray(index, dtype=np.uint64) + np.uint64(1)) * _GAMMA
        z = (z ^ (z >> np.uint64(30))) * _M1
        z = (z ^ (z >> np.uint64(27))) * _M2
        z = z ^ (z >> np.uint64(31))
    return (z >> np.uint64(1)).astype(np.int64)


class Storage:
    """The rounding of stored values: a format and mode (keyed bits for stochastic), or a
    native dtype. ``coef(a)`` stores coefficients (one stream, in call order);
    ``samples(a, index, lane)`` stores input samples or times with bits keyed by each
    value's global index (``lane`` 0..3 separates inputs, stage inputs, times, stage times)."""

    def __init__(self, params: tuple | None, code: int, keys: tuple[int, int], dtype: Any = None):
        self.params = params
        self.code = code
        self.keys = keys
        self.dtype = dtype
        self._n = 0

    def _round(self, a: np.ndarray, rnd: np.ndarray) -> np.ndarray:
        a = np.ascontiguousarray(a, dtype=np.float64)
        if self.params is None:
            return np.ascontiguousarray(a.astype(self.dtype).astype(np.float64))
        flat = a.ravel()
        out = np.empty_like(flat)
        K.round_array(flat.view(np.int64), out.view(np.int64), *self.params, self.code, rnd)
        return out.reshape(a.shape)

    def _bits(self, key: int, index: np.ndarray) -> np.ndarray:
        if self.code != K.STOCHASTIC:
            return np.zeros(1, dtype=np.int64)
        return mix63(key, index)

    def coef(self, a: Any) -> np.ndarray:
        a = np.asarray(a, dtype=float)
        idx = self._n + np.arange(max(a.size, 1))
        self._n += a.size
        return self._round(a, self._bits(self.keys[0], idx))

    def scalar(self, v: float) -> float:
        return float(self.coef(np.array([v]))[0])

    def samples(self, a: np.ndarray, index: Any, lane: int) -> np.ndarray:
        """``a`` with ``index`` (same shape) the global index of each value, or a function
        returning it (called for stochastic rounding only: the other modes need no bits)."""
        if self.code != K.STOCHASTIC:
            return self._round(a, np.zeros(1, dtype=np.int64))
        idx = index() if callable(index) else index
        return self._round(a, self._bits(self.keys[1], 4 * np.asarray(idx).ravel() + lane))


def sample_index(k0: int, N: int, m: int, n_stage: int = 0, stage: int = 0) -> np.ndarray:
    """Global indices of the values ``(k, j)`` for k = k0..k0+N (stage ``stage`` of
    ``n_stage``), j < m: ``(k * max(n_stage, 1) + stage) * m + j``."""
    k = np.arange(k0, k0 + N + 1, dtype=np.int64)[:, None]
    return (k * max(n_stage, 1) + stage) * m + np.arange(m, dtype=np.int64)[None, :]


class MethodArrays(NamedTuple):
    """A method as the arrays of the compiled loop, before storage rounding (see
    :mod:`sdpkit.precision._loopsrc`): ``kind`` 0 explicit multistep, 1 PECE, 2 implicit,
    3 Runge-Kutta; ``tab`` the Runge-Kutta tableau (RK4's, the start-up's, for kinds 0..2)."""

    kind: int
    pa: np.ndarray
    pc: np.ndarray
    ca: np.ndarray
    cc: np.ndarray
    R: int
    vT: np.ndarray
    aT: np.ndarray
    w: np.ndarray
    gT: float
    tab: Any


def method_arrays(m: Any, T: float) -> MethodArrays:
    """The method ``m`` at step ``T`` as loop arrays (the one home of this layout: the
    simulator's :func:`program` and the C export of :mod:`sdpkit.codegen` both use it)."""
    def arr(v):
        return np.array([float(x) for x in v], dtype=float)

    z1, z2 = np.zeros(1), np.zeros(2)
    if isinstance(m, RungeKutta):
        kind, pa, pc, ca, cc = 3, z1, z1, z1, z2
        tab = m
    else:
        tab = integ.REGISTRY["rk4"]  # the start-up's
        if isinstance(m, PredictorCorrector):
            p, c = m.predictor, m.corrector
            kind, pa, pc, ca, cc = 1, arr(p.alpha), T * arr(p.beta[1:]), arr(c.alpha), T * arr(c.beta)
        elif m.implicit:
            kind, pa, pc, ca, cc = 2, z1, z1, arr(m.alpha), T * arr(m.beta)
        else:
            kind, pa, pc, ca, cc = 0, arr(m.alpha), T * arr(m.beta[1:]), z1, z2
    R = max(pa.size, pc.size, ca.size, cc.size) + 1
    vT = -T * np.arange(1, R + 1, dtype=float)
    s = tab.stages
    aT = np.zeros((s, s))
    for i, row in enumerate(tab.a):
        for j, v in enumerate(row):
            aT[i, j] = T * float(v)
    g, w = tab.weights
    gT = T * g.numerator / g.denominator
    return MethodArrays(kind, pa, pc, ca, cc, R, vT, aT, np.array(w, dtype=float), gT, tab)


def program(m: Any, T: float, store: Storage, tol: float):
    """The method as the arrays of the compiled loop, coefficients stored by ``store``.

    Returns ``(prog, aT, w, sc, cs)``: see :mod:`sdpkit.precision._loopsrc`; ``cs`` are
    the stage offsets (other than 0 and 1) at which the input is sampled.
    """
    a = method_arrays(m, T)
    cs, sc = _stage_codes(a.tab)
    r = store.coef
    prog = (int(a.kind), r(a.pa), r(a.pc), r(a.ca), r(a.cc), r(a.vT), store.scalar(a.gT), store.scalar(T), float(tol))
    return prog, r(a.aT), a.w, sc, cs


def _stage_codes(tab: Any) -> tuple[list[float], np.ndarray]:
    """The stage offsets other than 0 and 1, and each stage's input code (see ``_stage``)."""
    cs = sorted({float(c) for c in tab.c if c not in (0, 1)})
    sc = np.array([-1 if c == 0 else (-2 if c == 1 else cs.index(float(c))) for c in tab.c], dtype=np.int64)
    return cs, sc


class ProgramRows(NamedTuple):
    """:func:`program` for several steps at once, one row per step (the study's layout):
    ``PA[j]`` ... ``TT[j]`` and ``AT[j]`` are row j's stored ``pa`` ... ``T`` and ``aT``."""

    kind: int
    PA: np.ndarray
    PC: np.ndarray
    CA: np.ndarray
    CC: np.ndarray
    VT: np.ndarray
    GT: np.ndarray
    TT: np.ndarray
    tol: float
    AT: np.ndarray
    w: np.ndarray
    sc: np.ndarray
    cs: list[float]


def program_rows(m: Any, Ts: Sequence[float], store: Storage, tol: float,
                 arrays: Sequence[MethodArrays] | None = None) -> ProgramRows:
    """The values :func:`program` stores for each step of ``Ts``, stacked; every array is
    rounded in one call. Only for deterministic rounding: the stored values are then
    element-wise roundings, equal to :func:`program`'s one by one (a stochastic stream
    depends on the order of the values, so stochastic runs use :func:`program`).
    ``arrays``: ``method_arrays(m, T)`` for each step, when the caller has them already."""
    if store.code == K.STOCHASTIC:
        raise ValueError("program_rows is for deterministic rounding modes (stochastic: program)")
    rows = list(arrays) if arrays is not None else [method_arrays(m, float(T)) for T in Ts]
    a0 = rows[0]
    cs, sc = _stage_codes(a0.tab)

    def stack(name: str) -> np.ndarray:
        return np.ascontiguousarray(store.coef(np.array([getattr(a, name) for a in rows], dtype=float)))

    return ProgramRows(int(a0.kind), stack("pa"), stack("pc"), stack("ca"), stack("cc"), stack("vT"), stack("gT"),
                       np.ascontiguousarray(store.coef(np.array([float(T) for T in Ts]))), float(tol), stack("aT"),
                       a0.w, sc, cs)


def startup_of(startup: Any, m: Any) -> tuple[str, int, int]:
    """``(name, code, n_start)`` of the start-up for method ``m``."""
    su = integ.resolve_startup(startup)
    code = integ.STARTUPS[su]
    n_start = m.startup_steps if su in ("rk4", "euler") else 0
    return su, code, n_start
