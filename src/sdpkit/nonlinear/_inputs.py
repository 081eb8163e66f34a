"""Input schedules of nonlinear models and maneuvers (named sets of schedules).

A schedule is a function of time. Simulations sample it at the frame instants
``t_k = k T`` and hold the sample over the frame, as the report assumes; the reference
solution uses exactly the same held samples. At an instant that coincides with a jump
(a step at ``t = 10`` with ``T = 0.5``) the sample takes the value *after* the jump
(schedules are right-continuous; the instant is nudged by ``1e-9 T``).

Schedules: :class:`Constant`, :class:`Step`, :class:`Ramp`, :class:`Piecewise`
(linear or hold interpolation; also what a CSV file becomes) and :class:`Sum`. In a
maneuver each schedule is an offset from the input's nominal (trimmed) value unless the
maneuver says ``relative = false``.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from .._repr import notebook_repr
from .._validate import real_number

__all__ = [
    "Schedule",
    "Constant",
    "Step",
    "Ramp",
    "Piecewise",
    "Sum",
    "Maneuver",
    "schedule_from_csv",
]


_finite = real_number


class Schedule:
    """Base class: ``schedule(t)`` for a scalar or an array of times."""

    def __call__(self, t):
        t = np.asarray(t, dtype=float)
        return self._eval(t)

    def _eval(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def breakpoints(self) -> tuple[float, ...]:
        """Instants where the schedule or its slope may jump (an ODE solver restarts there)."""
        return ()

    def __add__(self, other: "Schedule") -> "Sum":
        return Sum((self, other))


@notebook_repr
@dataclass(frozen=True)
class Constant(Schedule):
    value: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "value", _finite(self.value, "Constant value"))

    def _eval(self, t):
        return np.full(t.shape, self.value)


@notebook_repr
@dataclass(frozen=True)
class Step(Schedule):
    """``amplitude`` from ``time`` on (0 before)."""

    time: float
    amplitude: float

    def __post_init__(self):
        object.__setattr__(self, "time", _finite(self.time, "Step time"))
        object.__setattr__(self, "amplitude", _finite(self.amplitude, "Step amplitude"))

    def _eval(self, t):
        return np.where(t >= self.time, self.amplitude, 0.0)

    def breakpoints(self):
        return (self.time,)


@notebook_repr
@dataclass(frozen=True)
class Ramp(Schedule):
    """Slope ``slope`` from ``start``, held constant after ``end`` (if given)."""

    start: float
    slope: float
    end: float | None = None

    def __post_init__(self):
        object.__setattr__(self, "start", _finite(self.start, "Ramp start"))
        object.__setattr__(self, "slope", _finite(self.slope, "Ramp slope"))
        if self.end is not None:
            e = _finite(self.end, "Ramp end")
            if e < self.start:
                raise ValueError(f"Ramp end ({e}) must not be before its start ({self.start})")
            object.__setattr__(self, "end", e)

    def _eval(self, t):
        tt = np.clip(t, self.start, np.inf if self.end is None else self.end)
        return self.slope * (tt - self.start)

    def breakpoints(self):
        return (self.start,) if self.end is None else (self.start, self.end)


@notebook_repr
@dataclass(frozen=True, eq=False)
class Piecewise(Schedule):
    """Values at breakpoints, ``interpolation`` ``"linear"`` or ``"hold"``.

    Before the first time the first value holds, after the last the last value.
    """

    times: tuple[float, ...]
    values: tuple[float, ...]
    interpolation: str = "linear"

    def __post_init__(self):
        t = np.asarray(self.times, dtype=float).ravel()
        v = np.asarray(self.values, dtype=float).ravel()
        if t.size == 0 or t.size != v.size:
            raise ValueError(
                f"Piecewise needs as many times as values (at least one), got {t.size} times and {v.size} values"
            )
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(v))):
            raise ValueError("Piecewise times and values must be finite")
        if np.any(np.diff(t) < 0):
            raise ValueError("Piecewise times must be non-decreasing")
        if self.interpolation not in ("linear", "hold"):
            raise ValueError(f"interpolation must be 'linear' or 'hold', got {self.interpolation!r}")
        object.__setattr__(self, "times", tuple(t.tolist()))
        object.__setattr__(self, "values", tuple(v.tolist()))

    def _eval(self, t):
        ts = np.asarray(self.times)
        vs = np.asarray(self.values)
        if self.interpolation == "linear":
            return np.interp(t, ts, vs)
        idx = np.searchsorted(ts, t, side="right") - 1
        return vs[np.clip(idx, 0, len(vs) - 1)]

    def breakpoints(self):
        return self.times


@notebook_repr
@dataclass(frozen=True)
class Sum(Schedule):
    terms: tuple[Schedule, ...]

    def __post_init__(self):
        object.__setattr__(self, "terms", tuple(self.terms))
        for s in self.terms:
            if not isinstance(s, Schedule):
                raise ValueError(f"Sum terms must be schedules, got {type(s).__name__}")

    def _eval(self, t):
        out = np.zeros(t.shape)
        for s in self.terms:
            out = out + s(t)
        return out

    def breakpoints(self):
        return tuple(sorted({b for s in self.terms for b in s.breakpoints()}))


def schedule_from_csv(
    path: str | Path,
    value_column: str | int = 1,
    time_column: str | int = 0,
    interpolation: str = "linear",
) -> Piecewise:
    """Read a schedule from a CSV file (a header row naming the columns is optional)."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"CSV input file {str(path)!r} does not exist")
    with path.open(newline="", encoding="utf-8") as fh:
        rows = [r for r in csv.reader(fh) if r and any(c.strip() for c in r)]
    if not rows:
        raise ValueError(f"{path}: CSV input file is empty")
    header = None
    try:
        [float(c) for c in rows[0]]
    except ValueError:
        header = [c.strip() for c in rows[0]]
        rows = rows[1:]

    def col(c, what):
        if isinstance(c, str) and not c.strip().lstrip("-").isdigit():
            if header is None or c not in header:
                raise ValueError(f"{path}: no column named {c!r} for the {what}; columns: {header}")
            return header.index(c)
        return int(c)

    ti, vi = col(time_column, "time"), col(value_column, "value")
    try:
        t = [float(r[ti]) for r in rows]
        v = [float(r[vi]) for r in rows]
    except (ValueError, IndexError) as exc:
        raise ValueError(f"{path}: cannot read columns {ti} (time) and {vi} (value) as numbers: {exc}") from None
    try:
        return Piecewise(tuple(t), tuple(v), interpolation)
    except ValueError as exc:
        raise ValueError(f"{path}: {exc}") from None


#: the most frames one nonlinear run may have (checked before the history is allocated)
MAX_FRAMES = 2_000_000


def frame_count(t_final: float, T: float) -> int:
    """Number of frames ``n`` with ``n T = t_final`` (``t_final`` rounded down to a frame)."""
    T = _finite(T, "T")
    if T <= 0:
        raise ValueError(f"T must be > 0, got {T}")
    n_float = t_final / T
    if not math.isfinite(n_float) or n_float > MAX_FRAMES:
        from ..errors import LimitError

        raise LimitError(f"t_final / T = {n_float:.4g} frames (t_final = {t_final} s, T = {T:g} s) is above "
                         f"the limit of {MAX_FRAMES:,} frames; use a larger T")
    n = int(math.floor(n_float + 1e-9))
    if n < 1:
        raise ValueError(f"t_final = {t_final} is shorter than one frame of T = {T}")
    return n


@notebook_repr
@dataclass(frozen=True, eq=False)
class Maneuver:
    """A named input history: one schedule per input over ``[0, t_final]``.

    ``offsets`` are added to the model's nominal (trimmed) input values; inputs without
    a schedule stay at their nominal value. ``absolute`` names the inputs whose schedule
    is the input itself instead of an offset.
    """

    name: str
    t_final: float
    schedules: Mapping[str, Schedule] = field(default_factory=dict)
    absolute: tuple[str, ...] = ()
    description: str = ""

    def __post_init__(self):
        tf = _finite(self.t_final, f"maneuver {self.name!r} t_final")
        if tf <= 0:
            raise ValueError(f"maneuver {self.name!r}: t_final must be > 0, got {tf}")
        object.__setattr__(self, "t_final", tf)
        object.__setattr__(self, "schedules", dict(self.schedules))
        object.__setattr__(self, "absolute", tuple(self.absolute))

    def times(self, T: float) -> np.ndarray:
        """The frame instants ``0, T, ..., n T``."""
        n = frame_count(self.t_final, T)
        return np.arange(n + 1) * float(T)

    def values(self, t: float, inputs: Sequence[str], nominal: Sequence[float]) -> np.ndarray:
        """The continuous input vector at time ``t`` (no frame sampling, no hold)."""
        u = np.empty(len(inputs))
        for j, name in enumerate(inputs):
            base = 0.0 if name in self.absolute else float(nominal[j])
            s = self.schedules.get(name)
            u[j] = base if s is None else base + float(s(t))
        return u

    def breakpoints(self) -> tuple[float, ...]:
        """Every instant in ``(0, t_final)`` where an input or its slope may jump."""
        return tuple(sorted({b for s in self.schedules.values() for b in s.breakpoints() if 0 < b < self.t_final}))

    def sample(self, T: float, inputs: Sequence[str], nominal: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """``(t, U)``: frame instants and the input samples, ``U[k]`` held over frame k."""
        t = self.times(T)
        return t, self.sample_at(t, T, inputs, nominal)

    def sample_at(self, t: np.ndarray, T: float, inputs: Sequence[str], nominal: Sequence[float]) -> np.ndarray:
        """The input samples at the frame instants ``t`` (``U[k]`` held over frame k)."""
        unknown = set(self.schedules) - set(inputs)
        if unknown:
            raise ValueError(f"maneuver {self.name!r} schedules unknown inputs {sorted(unknown)}; inputs: {list(inputs)}")
        U = np.empty((t.size, len(inputs)))
        tq = t + 1e-9 * float(T)
        for j, name in enumerate(inputs):
            base = 0.0 if name in self.absolute else float(nominal[j])
            s = self.schedules.get(name)
            U[:, j] = base if s is None else base + s(tq)
        return U
