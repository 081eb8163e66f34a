"""Continuous LTI systems: transfer function, zeros-poles-gain and state space.

One class, :class:`LTISystem`, holds every continuous system. Its canonical form is a
real state-space realization; SISO systems also keep their zeros, poles and gain, which
are computed once from what the user gave (the roots of the given polynomials, or the
given zeros and poles) and never recomputed through polynomial coefficients. The
state-space realization of a transfer function is built from the zeros and poles as a
cascade of real first- and second-order sections and then balanced, which stays
accurate for orders of 20 and more where the companion form of the polynomials does not
(compare scipy issue #5912, python-control issue #1241).

Conventions: coefficients in descending powers of s unless ``ascending=True`` (the
report's dialog order); frequencies in rad/s.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ._frozen import StateSpaceShape, freeze
from ._realization import pair_conjugates, zpk_to_ss
from ._repr import notebook_repr
from .diagnostics import StabilityWarning as _StabilityWarning

__all__ = ["LTISystem", "as_system", "ss", "tf", "zpk"]
_REEXPORTED = (pair_conjugates, zpk_to_ss)  # imported from here by methods and design


def _as_vector(x: Any, what: str, dtype: type) -> np.ndarray:
    kind = "real numbers" if dtype is float else "numbers"
    a: np.ndarray
    try:
        a = np.asarray(x, dtype=dtype)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be a sequence of {kind}, got {x!r}") from None
    if a.ndim == 0:
        a = a.reshape(1)
    if a.ndim != 1:
        raise ValueError(f"{what} must be one-dimensional, got shape {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} contains non-finite values (inf or nan)")
    return a


def _as_real_vector(x: Any, what: str) -> np.ndarray:
    return _as_vector(x, what, float)


def _as_complex_vector(x: Any, what: str) -> np.ndarray:
    return _as_vector(x, what, complex)


def _as_matrix(x: Any, what: str, shape: tuple[int | None, int | None]) -> np.ndarray:
    try:
        a = np.asarray(x, dtype=float)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be a real matrix, got {x!r}") from None
    if a.ndim == 0:
        a = a.reshape(1, 1)
    elif a.ndim == 1:
        # a vector: a row for C, a column for B; decided by the expected shape
        if shape[1] == 1 or (shape[0] is not None and shape[0] == a.size and shape[1] is None):
            a = a.reshape(-1, 1)
        else:
            a = a.reshape(1, -1)
    if a.ndim != 2:
        raise ValueError(f"{what} must be two-dimensional, got shape {a.shape}")
    for i, n in enumerate(shape):
        if n is not None and a.shape[i] != n:
            raise ValueError(f"{what} has shape {a.shape}, expected {'rows' if i == 0 else 'columns'} = {n}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} contains non-finite values (inf or nan)")
    return a


@notebook_repr
@dataclass(frozen=True, eq=False)
class LTISystem(StateSpaceShape):
    """A continuous linear time-invariant system.

    Attributes
    ----------
    A, B, C, D : ndarray
        A real state-space realization (read-only arrays).
    zeros, poles : ndarray or None
        Finite zeros and poles of a SISO system (conjugate pairs exact); None for MIMO.
    gain : float or None
        The zpk gain k of ``k prod(s - z) / prod(s - p)`` for SISO systems.
    name : str
        A label used in tables and plots.
    input_delay, output_delay : ndarray or None
        Transport delays in seconds, one per input / output (see :mod:`sdpkit.delays`).
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    zeros: np.ndarray | None = None
    poles: np.ndarray | None = None
    gain: float | None = None
    name: str = ""
    source_tf: tuple | None = None
    input_delay: np.ndarray | None = None
    output_delay: np.ndarray | None = None

    def __post_init__(self) -> None:
        freeze(self, ("A", "B", "C", "D", "zeros", "poles", "input_delay", "output_delay"))

    # ---- shape: order, n_inputs, n_outputs, is_siso (StateSpaceShape) ---------------

    def _require_siso(self, what: str) -> None:
        if not self.is_siso:
            raise ValueError(f"{what} needs a SISO system; this one has {self.n_inputs} inputs and {self.n_outputs} outputs")

    def _zpk(self, what: str) -> tuple[np.ndarray, np.ndarray, float]:
        """Zeros, poles and gain of a SISO system (``ValueError`` naming ``what`` otherwise)."""
        self._require_siso(what)
        if self.zeros is None or self.poles is None or self.gain is None:  # pragma: no cover - set for SISO
            raise ValueError(f"{what}: this system has no zero-pole-gain form")
        return self.zeros, self.poles, float(self.gain)

    # ---- views ------------------------------------------------------------------
    @property
    def num(self) -> np.ndarray:
        """Numerator coefficients in descending powers of s (from the zeros; a view only)."""
        z, _, k = self._zpk("num")
        return k * np.real(np.poly(z)) if len(z) else np.array([k])

    @property
    def den(self) -> np.ndarray:
        """Monic denominator coefficients in descending powers of s (a view only)."""
        _, p, _ = self._zpk("den")
        return np.real(np.poly(p)) if len(p) else np.array([1.0])

    @property
    def eigenvalues(self) -> np.ndarray:
        """Eigenvalues of A (the poles, also for MIMO systems)."""
        if self.poles is not None:
            return np.array(self.poles)
        return np.linalg.eigvals(self.A)

    @property
    def stable(self) -> bool:
        """True if every pole has a negative real part."""
        return bool(np.all(self.eigenvalues.real < 0))

    @property
    def integrators(self) -> int:
        """Number of poles at s = 0 (SISO)."""
        ev = self.eigenvalues
        return int(np.sum(np.abs(ev) <= 1e-12 * max(1.0, float(np.max(np.abs(ev), initial=0.0)))))

    def dc_gain(self) -> np.ndarray | float:
        """Steady-state gain H(0); inf where a pole sits at s = 0."""
        if self.is_siso:
            z, p, _ = self._zpk("dc_gain")
            if np.any(np.abs(p) <= 1e-14):
                if np.sum(np.abs(z) <= 1e-14) >= np.sum(np.abs(p) <= 1e-14):
                    pass
                else:
                    return float("inf")
            val = self.freqresp(np.array([0.0]))[0]
            return float(val.real)
        try:
            return self.D - self.C @ np.linalg.solve(self.A, self.B)
        except np.linalg.LinAlgError:
            return np.full((self.n_outputs, self.n_inputs), np.inf)

    def freqresp(self, w: Any) -> np.ndarray:
        """Frequency response H(jw) at frequencies ``w`` (rad/s).

        SISO: a complex vector, evaluated from zeros, poles and gain. MIMO: an array of
        shape (len(w), n_outputs, n_inputs) from the state space.
        """
        w = np.atleast_1d(np.asarray(w, dtype=float))
        s = 1j * w
        if self.is_siso:
            h = _zpk_eval(*self._zpk("freqresp"), s)
            if self.input_delay is not None or self.output_delay is not None:
                h = h * np.exp(-s * (_delay_sum(self.input_delay) + _delay_sum(self.output_delay)))
            return h
        n = self.order
        out = np.empty((len(w), self.n_outputs, self.n_inputs), dtype=complex)
        for i, si in enumerate(s):
            out[i] = self.C @ np.linalg.solve(si * np.eye(n) - self.A, self.B) + self.D
        if self.input_delay is not None:
            out = out * np.exp(-s[:, None, None] * self.input_delay[None, None, :])
        if self.output_delay is not None:
            out = out * np.exp(-s[:, None, None] * self.output_delay[None, :, None])
        return out

    @property
    def has_delay(self) -> bool:
        """True if the system has an input or output transport delay."""
        return self.input_delay is not None or self.output_delay is not None

    def to_scipy(self):
        """The system as a ``scipy.signal`` LTI object (ZerosPolesGain for SISO)."""
        import scipy.signal as sig

        if self.is_siso:
            return sig.ZerosPolesGain(np.array(self.zeros), np.array(self.poles), self.gain)
        return sig.StateSpace(self.A, self.B, self.C, self.D)

    def to_control(self):
        """The system as a python-control object (``control.StateSpace``; ``TransferFunction`` for SISO)."""
        try:
            import control
        except ImportError:  # pragma: no cover
            raise ImportError("python-control is not installed: pip install control") from None
        if self.is_siso:
            return control.tf(self.num, self.den)
        return control.ss(self.A, self.B, self.C, self.D)

    def __repr__(self) -> str:
        lab = f" {self.name!r}" if self.name else ""
        if self.is_siso:
            z, p, k = self._zpk("repr")
            return f"<LTISystem{lab} order={self.order} zeros={len(z)} poles={len(p)} gain={k:.6g}>"
        return f"<LTISystem{lab} order={self.order} inputs={self.n_inputs} outputs={self.n_outputs}>"


def _delay_sum(d: np.ndarray | None) -> float:
    return 0.0 if d is None else float(d[0])


def _zpk_eval(z: np.ndarray, p: np.ndarray, k: float, s: np.ndarray) -> np.ndarray:
    s = np.asarray(s, dtype=complex)
    num = np.ones_like(s)
    for zi in z:
        num = num * (s - zi)
    den = np.ones_like(s)
    for pi in p:
        den = den * (s - pi)
    with np.errstate(divide="ignore", invalid="ignore"):
        return k * num / den


def tf(num: ArrayLike, den: ArrayLike, *, ascending: bool = False, name: str | None = None,
       delay: Any = None) -> LTISystem:
    """A SISO transfer function ``num(s)/den(s)``.

    Coefficients are in descending powers of s, or ascending with ``ascending=True`` (the
    report's dialog order). Leading zeros of the numerator are dropped; the leading
    (highest-power) denominator coefficient must be nonzero. The system must be proper.
    """
    from ._tf_mimo import is_nested, tf_mimo

    if delay is not None:
        from .delays import with_delay

        return with_delay(tf(num, den, ascending=ascending, name=name), delay)
    if is_nested(num):
        return tf_mimo(num, den, ascending=ascending, name=name)
    n = _as_real_vector(num, "numerator")
    d = _as_real_vector(den, "denominator")
    if n.size == 0:
        raise ValueError("numerator is empty; give at least one coefficient")
    if d.size == 0:
        raise ValueError("denominator is empty; give at least one coefficient")
    if ascending:
        n, d = n[::-1], d[::-1]
    if d[0] == 0:
        which = "last (highest power, ascending order)" if ascending else "first (highest power)"
        raise ValueError(
            f"the {which} denominator coefficient is zero; drop it to state the true order"
        )
    nz = np.flatnonzero(n)
    if nz.size == 0:
        raise ValueError("numerator is identically zero")
    n = n[nz[0]:]
    if len(n) > len(d):
        raise ValueError(
            f"improper transfer function: numerator degree {len(n) - 1} exceeds denominator degree {len(d) - 1}"
        )
    k = n[0] / d[0]
    zeros = np.roots(n) if len(n) > 1 else np.zeros(0, complex)
    poles = np.roots(d) if len(d) > 1 else np.zeros(0, complex)
    sys = zpk(zeros, poles, k, name=name)
    n.setflags(write=False)
    d.setflags(write=False)
    object.__setattr__(sys, "source_tf", (n, d))
    return sys


def zpk(zeros: ArrayLike, poles: ArrayLike, gain: float, *, name: str | None = None,
        delay: Any = None) -> LTISystem:
    """A SISO system ``gain * prod(s - zeros) / prod(s - poles)`` (``delay``: a transport delay, s)."""
    if delay is not None:
        from .delays import with_delay

        return with_delay(zpk(zeros, poles, gain, name=name), delay)
    z = _as_complex_vector(zeros, "zeros") if len(np.atleast_1d(zeros)) else np.zeros(0, complex)
    p = _as_complex_vector(poles, "poles") if len(np.atleast_1d(poles)) else np.zeros(0, complex)
    try:
        k = float(gain)
    except (TypeError, ValueError):
        raise TypeError(f"gain must be a real number, got {gain!r}") from None
    if not np.isfinite(k):
        raise ValueError("gain must be finite")
    if k == 0:
        raise ValueError("gain is zero: the system is identically zero")
    if len(z) > len(p):
        raise ValueError(f"improper system: {len(z)} zeros but only {len(p)} poles")
    z = pair_conjugates(z, "zeros")
    p = pair_conjugates(p, "poles")
    A, B, C, D = zpk_to_ss(z, p, k)
    sys = LTISystem(A, B, C, D, zeros=z, poles=p, gain=k, name=name or "")
    if np.any(p.real > 0):
        warnings.warn(
            "the continuous system is unstable (a pole has a positive real part): studies judge its models against its "
            "growth and compute error indices relative to the exact response's envelope",
            _StabilityWarning,
            stacklevel=2,
        )
    return sys


def siso_zpk_from_ss(A, B, C, D):
    """Zeros, poles and gain of a continuous SISO state space, checked against it.

    Poles are the eigenvalues of A; zeros come from the staircase deflation of infinite
    zeros and the Rosenbrock pencil (:func:`sdpkit._derived.derive_siso_zpk`, no
    polynomials), the candidate kept that reproduces ``C (sI - A)^-1 B + D`` on the
    imaginary axis; the gain is fitted where the response is well conditioned. If no
    candidate agrees, a warning says by how much (the state space stays the system).
    """
    n = A.shape[0]
    if n == 0:
        return np.zeros(0, complex), np.zeros(0, complex), float(D[0, 0])
    from ._derived import derive_siso_zpk

    z, p, k, chk, _ = derive_siso_zpk(np.asarray(A, float), np.asarray(B, float), np.asarray(C, float),
                                      np.asarray(D, float), domain="s")
    if z is None or k is None:
        return np.zeros(0, complex), p, 0.0
    if not chk.reliable:
        warnings.warn(f"ss: the zeros-poles-gain {chk.describe()}", UserWarning, stacklevel=3)
    return z, p, float(k)


def ss(A: Any, B: Any, C: Any, D: Any = None, *, name: str | None = None, delay: Any = None,
       output_delay: Any = None) -> LTISystem:
    """A state-space system ``x' = A x + B u, y = C x + D u`` (MIMO allowed); ``delay`` and
    ``output_delay`` are input and output transport delays in seconds (one for all
    channels, or one per channel; :mod:`sdpkit.delays`)."""
    if delay is not None or output_delay is not None:
        from .delays import with_delay

        return with_delay(ss(A, B, C, D, name=name), delay, output_delay)
    A = _as_matrix(A, "A", (None, None))
    n = A.shape[0]
    if A.shape[1] != n:
        raise ValueError(f"A must be square, got shape {A.shape}")
    B = _as_matrix(B, "B", (n, None))
    C = _as_matrix(C, "C", (None, n))
    m, p = B.shape[1], C.shape[0]
    D = np.zeros((p, m)) if D is None else _as_matrix(D, "D", (p, m))
    if p == 1 and m == 1:
        z, pl, k = siso_zpk_from_ss(A, B, C, D)
        if k == 0 or not np.isfinite(k):
            z, pl, k = np.zeros(0, complex), np.linalg.eigvals(A), 0.0
        else:
            z = pair_conjugates(z, "zeros")
            pl = pair_conjugates(pl, "poles")
        sys = LTISystem(A, B, C, D, zeros=z, poles=pl, gain=k, name=name or "")
    else:
        sys = LTISystem(A, B, C, D, name=name or "")
    if np.any(np.linalg.eigvals(A).real > 0):
        warnings.warn(
            "the continuous system is unstable (an eigenvalue has a positive real part): studies judge its models against its "
            "growth and compute error indices relative to the exact response's envelope",
            _StabilityWarning,
            stacklevel=2,
        )
    return sys


def as_system(obj: Any) -> LTISystem:
    """Convert an :class:`LTISystem`, a scipy.signal LTI object, a python-control
    system or a ``(num, den)`` tuple into an :class:`LTISystem`."""
    if isinstance(obj, LTISystem):
        return obj
    mod = type(obj).__module__ or ""
    if mod.startswith("scipy.signal"):
        import scipy.signal as sig

        if getattr(obj, "dt", None) is not None:
            raise ValueError(f"expected a continuous scipy.signal system, got a discrete one (dt = {obj.dt!r}); "
                             "convert it with sdpkit.conversions.d2c")
        if isinstance(obj, sig.TransferFunction):
            return tf(obj.num, obj.den)
        if isinstance(obj, sig.ZerosPolesGain):
            return zpk(obj.zeros, obj.poles, obj.gain)
        if isinstance(obj, sig.StateSpace):
            return ss(obj.A, obj.B, obj.C, obj.D)
    if mod.startswith("control"):
        dt = getattr(obj, "dt", 0)
        if dt is True or dt not in (0, None):
            raise ValueError(f"expected a continuous python-control system (dt = 0), got dt = {dt!r}; "
                             "convert it with sdpkit.conversions.d2c")
        cls = type(obj).__name__
        if cls == "TransferFunction":
            if obj.ninputs != 1 or obj.noutputs != 1:
                nums = [[np.atleast_1d(np.squeeze(obj.num[i][j])) for j in range(obj.ninputs)] for i in range(obj.noutputs)]
                dens = [[np.atleast_1d(np.squeeze(obj.den[i][j])) for j in range(obj.ninputs)] for i in range(obj.noutputs)]
                return tf(nums, dens)
            return tf(np.squeeze(obj.num[0][0]), np.squeeze(obj.den[0][0]))
        if cls == "StateSpace":
            return ss(obj.A, obj.B, obj.C, obj.D)
    if isinstance(obj, tuple) and len(obj) == 2:
        return tf(obj[0], obj[1])
    if type(obj).__name__ == "DiscreteModel":
        raise ValueError(f"expected a continuous system, got a discrete model (T = {obj.T:g} s, method "
                         f"{obj.method!r}); convert it with sdpkit.conversions.d2c")
    raise TypeError(
        f"cannot make a continuous system from {type(obj).__name__}; give sdpkit.tf/zpk/ss, "
        "a scipy.signal lti object, a python-control system or a (num, den) tuple"
    )
