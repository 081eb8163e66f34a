"""Input signals and the generators that make exact references possible.

Every analytic signal here is the output of a small autonomous linear system, its
*generator*: ``u(t) = H expm(F t) w0`` for ``t >= 0``. Augmenting the plant with the
generator turns the forced response into a free response, which a single matrix
exponential gives exactly (see :mod:`sdpkit.reference`).

All signals start at ``t = 0`` and are zero before it (the system rests for ``t < 0``);
``u(0)`` is the right-hand limit (a unit step has ``u(0) = 1``).

Signals add: ``step(1) + sine(0.1, 2.0)`` is a :class:`SumSignal` whose generator is
the block-diagonal union of the parts'.
"""

from __future__ import annotations

import csv
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Sequence

import numpy as np

from ._lazy import sla  # scipy.linalg, imported on first use (about 0.4 s)
from ._validate import real_number

__all__ = [
    "Signal",
    "Step",
    "Ramp",
    "Sine",
    "Polynomial",
    "SumSignal",
    "Sampled",
    "step",
    "ramp",
    "sine",
    "polynomial",
    "sampled",
    "from_csv",
    "signal_from_spec",
    "SIGNAL_KINDS",
]


_finite = real_number


class Signal:
    """Base class of input signals (frozen dataclasses)."""

    kind: str = "signal"

    def __call__(self, t: Any) -> np.ndarray:
        t = np.asarray(t, dtype=float)
        out = np.where(t >= 0, self._eval(np.maximum(t, 0.0)), 0.0)
        return out

    def _eval(self, t: np.ndarray) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def generator(self) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
        """``(F, H, w0)`` with ``u(t) = H @ expm(F t) @ w0``, or None (no exact generator)."""
        return None

    @property
    def label(self) -> str:
        return self.kind

    def spec(self) -> dict[str, Any]:
        """A JSON-able description (inverse of :func:`signal_from_spec`)."""
        raise NotImplementedError  # pragma: no cover

    def __add__(self, other: "Signal") -> "SumSignal":
        if not isinstance(other, Signal):
            return NotImplemented
        a = self.terms if isinstance(self, SumSignal) else (self,)
        b = other.terms if isinstance(other, SumSignal) else (other,)
        return SumSignal(tuple(a) + tuple(b))


class _Scaled(Signal):
    """A unit signal times one number, the field named by ``_scale`` (step: amplitude, ramp:
    slope): its check, its label (``step``, ``step(2)``) and its spec."""

    _scale: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, self._scale, _finite(getattr(self, self._scale), f"{self.kind} {self._scale}"))

    @property
    def label(self) -> str:
        v = getattr(self, self._scale)
        return self.kind if v == 1 else f"{self.kind}({v:g})"

    def spec(self):
        return {"kind": self.kind, self._scale: getattr(self, self._scale)}


@dataclass(frozen=True)
class Step(_Scaled):
    """``u(t) = amplitude`` for ``t >= 0``."""

    amplitude: float = 1.0
    kind = "step"
    _scale = "amplitude"

    def _eval(self, t):
        return np.full_like(t, self.amplitude, dtype=float)

    def generator(self):
        return np.zeros((1, 1)), np.ones((1, 1)), np.array([self.amplitude])


@dataclass(frozen=True)
class Ramp(_Scaled):
    """``u(t) = slope * t`` for ``t >= 0``."""

    slope: float = 1.0
    kind = "ramp"
    _scale = "slope"

    def _eval(self, t):
        return self.slope * t

    def generator(self):
        return np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[1.0, 0.0]]), np.array([0.0, self.slope])


@dataclass(frozen=True)
class Sine(Signal):
    """``u(t) = amplitude * sin(frequency * t + phase)``, frequency in rad/s, phase in rad."""

    amplitude: float = 1.0
    frequency: float = 1.0
    phase: float = 0.0
    kind = "sine"

    def __post_init__(self) -> None:
        object.__setattr__(self, "amplitude", _finite(self.amplitude, "sine amplitude"))
        object.__setattr__(self, "frequency", _finite(self.frequency, "sine frequency"))
        object.__setattr__(self, "phase", _finite(self.phase, "sine phase"))
        if self.frequency <= 0:
            raise ValueError(f"sine frequency must be > 0 rad/s, got {self.frequency}")

    def _eval(self, t):
        return self.amplitude * np.sin(self.frequency * t + self.phase)

    def generator(self):
        w = self.frequency
        F = np.array([[0.0, w], [-w, 0.0]])
        w0 = self.amplitude * np.array([math.sin(self.phase), math.cos(self.phase)])
        return F, np.array([[1.0, 0.0]]), w0

    @property
    def label(self) -> str:
        ph = f", {self.phase:g} rad" if self.phase else ""
        return f"sine({self.amplitude:g}, {self.frequency:g} rad/s{ph})"

    def spec(self):
        return {"kind": "sine", "amplitude": self.amplitude, "frequency": self.frequency, "phase": self.phase}


@dataclass(frozen=True)
class Polynomial(Signal):
    """``u(t) = c[0] t^d + ... + c[d]`` (descending powers of t) for ``t >= 0``."""

    coeffs: tuple[float, ...] = (1.0,)
    kind = "polynomial"

    def __post_init__(self) -> None:
        c = tuple(_finite(x, "polynomial coefficient") for x in np.atleast_1d(self.coeffs))
        if not c:
            raise ValueError("a polynomial input needs at least one coefficient")
        object.__setattr__(self, "coeffs", c)

    def _eval(self, t):
        return np.polyval(np.array(self.coeffs), t)

    def generator(self):
        d = len(self.coeffs) - 1
        F = np.diag(np.ones(d), 1) if d else np.zeros((1, 1))
        H = np.zeros((1, d + 1))
        H[0, 0] = 1.0
        asc = self.coeffs[::-1]  # asc[j] = coefficient of t^j
        w0 = np.array([math.factorial(j) * asc[j] for j in range(d + 1)])
        return F, H, w0

    @property
    def label(self) -> str:
        return "poly(" + ", ".join(f"{c:g}" for c in self.coeffs) + ")"

    def spec(self):
        return {"kind": "polynomial", "coeffs": list(self.coeffs)}


@dataclass(frozen=True)
class SumSignal(Signal):
    """The sum of several signals; its generator is the block-diagonal union."""

    terms: tuple[Signal, ...] = ()
    kind = "sum"

    def __post_init__(self) -> None:
        if not self.terms:
            raise ValueError("a sum of signals needs at least one term")

    def _eval(self, t):
        return sum(s(t) for s in self.terms)

    def generator(self):
        gens = [s.generator() for s in self.terms]
        if any(g is None for g in gens):
            return None
        F = sla.block_diag(*[g[0] for g in gens])
        H = np.hstack([g[1] for g in gens])
        w0 = np.concatenate([g[2] for g in gens])
        return F, H, w0

    @property
    def label(self) -> str:
        return " + ".join(s.label for s in self.terms)

    def spec(self):
        return {"kind": "sum", "terms": [s.spec() for s in self.terms]}


@dataclass(frozen=True, eq=False)
class Sampled(Signal):
    """A sampled signal, linearly interpolated between its samples (held after the last).

    Its exact reference treats the input as exactly this piecewise-linear function.
    """

    t: np.ndarray
    u: np.ndarray
    name: str = "sampled"
    kind = "sampled"

    def __post_init__(self) -> None:
        t = np.asarray(self.t, dtype=float).ravel()
        u = np.asarray(self.u, dtype=float).ravel()
        if t.size < 2:
            raise ValueError("a sampled signal needs at least two samples")
        if t.shape != u.shape:
            raise ValueError(f"sample times and values differ in length: {t.size} and {u.size}")
        if not (np.all(np.isfinite(t)) and np.all(np.isfinite(u))):
            raise ValueError("a sampled signal contains non-finite values")
        if np.any(np.diff(t) <= 0):
            raise ValueError("sample times must be strictly increasing")
        if t[0] < 0:
            raise ValueError("sample times must start at t >= 0")
        t.setflags(write=False)
        u.setflags(write=False)
        object.__setattr__(self, "t", t)
        object.__setattr__(self, "u", u)

    def _eval(self, t):
        return np.interp(t, self.t, self.u, left=self.u[0], right=self.u[-1])

    @property
    def breakpoints(self) -> np.ndarray:
        return self.t

    @property
    def label(self) -> str:
        return self.name

    def spec(self):
        return {"kind": "sampled", "name": self.name, "n": int(self.t.size)}


def step(amplitude: float = 1.0) -> Step:
    """A step of the given amplitude at t = 0."""
    return Step(amplitude)


def ramp(slope: float = 1.0) -> Ramp:
    """A ramp ``slope * t`` from t = 0."""
    return Ramp(slope)


def sine(amplitude: float = 1.0, frequency: float = 1.0, phase: float = 0.0) -> Sine:
    """``amplitude * sin(frequency t + phase)``; frequency in rad/s."""
    return Sine(amplitude, frequency, phase)


def polynomial(coeffs: Sequence[float]) -> Polynomial:
    """A polynomial in t, coefficients in descending powers."""
    return Polynomial(tuple(np.atleast_1d(coeffs).tolist()))


def sampled(t: Sequence[float], u: Sequence[float], name: str = "sampled") -> Sampled:
    """A sampled signal (linear interpolation between samples)."""
    return Sampled(np.asarray(t, float), np.asarray(u, float), name)


def from_csv(path: str | Path, time_column: int | str = 0, value_column: int | str = 1) -> Sampled:
    """Read a sampled signal from a CSV file (a header row is detected and skipped)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"input file {str(path)!r} does not exist")
    with path.open(newline="") as fh:
        rows = [r for r in csv.reader(fh) if r and not r[0].lstrip().startswith("#")]
    if not rows:
        raise ValueError(f"{path}: no rows")
    header = None
    try:
        float(rows[0][0])
    except ValueError:
        header = [h.strip() for h in rows[0]]
        rows = rows[1:]

    def col(c):
        if isinstance(c, str):
            if header is None or c not in header:
                raise ValueError(f"{path}: no column named {c!r}; columns: {header}")
            return header.index(c)
        return int(c)

    ti, ui = col(time_column), col(value_column)
    try:
        t = [float(r[ti]) for r in rows]
        u = [float(r[ui]) for r in rows]
    except (ValueError, IndexError) as exc:
        raise ValueError(f"{path}: could not read numbers from columns {ti} and {ui}: {exc}") from None
    return Sampled(np.array(t), np.array(u), name=path.stem)


SIGNAL_KINDS = ("step", "ramp", "sine", "polynomial", "csv", "sum")


def signal_from_spec(spec: Mapping[str, Any], base_dir: Path | None = None) -> Signal:
    """Build a signal from a dict such as ``{"kind": "sine", "amplitude": 1, "frequency": 2}``.

    For a ramp, ``slope`` (or ``amplitude``) is the slope. ``{"kind": "csv", "path": ...}``
    reads a file (relative to ``base_dir``); ``{"kind": "sum", "terms": [...]}`` adds.
    """
    s = dict(spec)
    kind = str(s.pop("kind", s.pop("type", ""))).lower()
    try:
        if kind == "step":
            sig: Signal = Step(s.pop("amplitude", 1.0))
        elif kind == "ramp":
            sig = Ramp(s.pop("slope", s.pop("amplitude", 1.0)))
        elif kind == "sine":
            sig = Sine(s.pop("amplitude", 1.0), s.pop("frequency", 1.0), s.pop("phase", 0.0))
        elif kind == "polynomial":
            sig = polynomial(s.pop("coeffs"))
        elif kind == "csv":
            p = Path(s.pop("path"))
            if base_dir is not None and not p.is_absolute():
                p = base_dir / p
            sig = from_csv(p, s.pop("time_column", 0), s.pop("value_column", 1))
        elif kind == "sum":
            terms = [signal_from_spec(t, base_dir) for t in s.pop("terms")]
            sig = SumSignal(tuple(terms))
        else:
            raise ValueError(f"unknown input kind {kind!r}; valid kinds: {', '.join(SIGNAL_KINDS)}")
    except KeyError as exc:
        raise ValueError(f"input of kind {kind!r} needs the key {exc.args[0]!r}") from None
    if s:
        raise ValueError(f"input of kind {kind!r}: unknown keys {sorted(s)}")
    return sig
