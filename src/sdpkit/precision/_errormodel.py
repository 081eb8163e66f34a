"""The report's analytic model of truncation against round-off (Part II, eqs. 2-7 .. 2-13).

For the test equation ``x' = w x`` (``w`` the characteristic frequency, complex) and
``z = T w``, a method of order p advances the state by the increment

    dx / x = g_p(z) = z + z**2/2! + ... + z**p/p!                     (eq. 2-8 for p = 2)

and its local truncation error relative to that increment is

    eps_tr = |C| |z|**(p+1) / |g_p(z)|                                (eqs. 2-7, 2-9)

with ``C = 1/(p+1)!`` in the report's reading (the Taylor remainder: 1/2 for first order,
1/6 for second), or the method's own error constant when given (AB-2: 5/12). One
rounding of the state with ``Nb`` mantissa bits errs by at most ``2**-Nb |x|`` (eq. 2-10);
relative to the increment that is

    eps_r <= 2**-Nb / |g_p(z)|                                        (eqs. 2-11 .. 2-13)

modelled as uniform on [0, eps_r], median eps_r / 2. For a format, ``2**-Nb`` is its unit
roundoff in the rounding mode: ``2**-t`` rounding to nearest, ``2**(1-t)`` chopping
(so the report's Nb = 23 is sdp23 rounding to nearest, or binary32 chopping).

Both errors share the denominator, so the lines cross exactly where
``|C| |z|**(p+1) = 2**-Nb``: ``|z| = (2**-Nb / |C|)**(1/(p+1))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._repr import notebook_repr

__all__ = [
    "increment",
    "truncation_error",
    "roundoff_error",
    "crossing",
    "characteristic_frequency",
    "ErrorModel",
    "error_model",
    "taylor_constant",
]


def _order(order: Any) -> int:
    if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 1 <= int(order) <= 12:
        raise ValueError(f"order must be an integer from 1 to 12, got {order!r}")
    return int(order)


def _z(z: Any) -> np.ndarray:
    arr = np.asarray(z)
    if arr.dtype.kind not in "biufc":
        raise ValueError(f"T*w_c must be numbers, got {z!r}")
    arr = arr.astype(complex)
    if not np.all(np.isfinite(arr)):
        raise ValueError("T*w_c must be finite")
    return arr


def taylor_constant(order: int) -> float:
    """The report's error constant 1/(p+1)! (1/2 for eq. 2-7, 1/6 for eq. 2-9)."""
    return 1.0 / math.factorial(_order(order) + 1)


def increment(z: Any, order: int) -> np.ndarray:
    """``g_p(z) = sum_{j=1..p} z**j / j!``: the method's relative increment dx/x (eq. 2-8)."""
    p = _order(order)
    zz = _z(z)
    g = np.zeros_like(zz)
    term = np.ones_like(zz)
    for j in range(1, p + 1):
        term = term * zz / j
        g = g + term
    return g


def _out(v: np.ndarray, z: Any):
    return float(v) if np.ndim(z) == 0 else v


def truncation_error(z: Any, order: int = 2, constant: float | None = None):
    """Local truncation error relative to the increment (eqs. 2-7, 2-9, any order)."""
    p = _order(order)
    C = taylor_constant(p) if constant is None else abs(float(constant))
    zz = _z(z)
    g = np.abs(increment(zz, p))
    with np.errstate(divide="ignore", invalid="ignore"):
        v = C * np.abs(zz) ** (p + 1) / g
    return _out(np.where(g == 0, np.inf, v), z)


def _u(nb: float | None, u: float | None) -> float:
    if (nb is None) == (u is None):
        raise ValueError("give exactly one of nb (mantissa bits) or u (unit roundoff)")
    if u is None:
        nb = float(nb)
        if not (math.isfinite(nb) and 0 < nb <= 1100):
            raise ValueError(f"nb must be a positive number of bits, got {nb!r}")
        return 2.0 ** (-nb)
    u = float(u)
    if not (math.isfinite(u) and 0 < u < 1):
        raise ValueError(f"u must be in (0, 1), got {u!r}")
    return u


def roundoff_error(z: Any, order: int = 2, *, nb: float | None = None, u: float | None = None,
                   statistic: str = "bound"):
    """Round-off relative to the increment: ``2**-Nb / |g_p(z)|`` (eqs. 2-12, 2-13).

    ``statistic="bound"`` (the report's lines) or ``"median"`` (half of it: the report's
    uniform model of the round-off).
    """
    p = _order(order)
    uu = _u(nb, u)
    if statistic not in ("bound", "median"):
        raise ValueError(f"statistic must be 'bound' or 'median', got {statistic!r}")
    g = np.abs(increment(_z(z), p))
    with np.errstate(divide="ignore"):
        v = uu / g
    if statistic == "median":
        v = v / 2
    return _out(v, z)


def crossing(order: int = 2, *, nb: float | None = None, u: float | None = None,
             constant: float | None = None) -> float:
    """``|T w_c|`` where the truncation and round-off lines cross: ``(u/|C|)**(1/(p+1))``."""
    p = _order(order)
    uu = _u(nb, u)
    C = taylor_constant(p) if constant is None else abs(float(constant))
    if C == 0:
        raise ValueError("the error constant is zero: the truncation line never crosses")
    return (uu / C) ** (1.0 / (p + 1))


def characteristic_frequency(A: Any) -> complex:
    """The eigenvalue of ``A`` of largest modulus (rad/s): the report's w_c
    (eq. 2-14's system: -0.4023 + 1.0786j, |w_c| = 1.1512)."""
    try:
        M = np.asarray(A, dtype=float)
    except (TypeError, ValueError):
        raise ValueError("A must be a square matrix of real numbers") from None
    if M.ndim != 2 or M.shape[0] != M.shape[1] or M.size == 0:
        raise ValueError(f"A must be a square matrix, got shape {M.shape}")
    if not np.all(np.isfinite(M)):
        raise ValueError("A must be finite")
    ev = np.linalg.eigvals(M)
    i = int(np.argmax(np.abs(ev)))
    w = complex(ev[i])
    if w.imag < 0:
        w = w.conjugate()
    if abs(w) == 0:
        raise ValueError("A has only zero eigenvalues: no characteristic frequency")
    return w


@notebook_repr
@dataclass(frozen=True)
class ErrorModel:
    """The analytic model for one method order, arithmetic and system.

    ``u`` the unit roundoff (2**-Nb), ``constant`` the truncation constant C, ``w_c`` the
    characteristic frequency. ``z_cross`` = |T w_c| at the crossing, ``T_cross`` the step.
    """

    order: int
    u: float
    constant: float
    w_c: complex

    @property
    def nb(self) -> float:
        return -math.log2(self.u)

    @property
    def z_cross(self) -> float:
        return crossing(self.order, u=self.u, constant=self.constant)

    @property
    def T_cross(self) -> float:
        return self.z_cross / abs(self.w_c)

    def truncation(self, T: Any):
        return truncation_error(np.asarray(T) * self.w_c, self.order, self.constant)

    def roundoff(self, T: Any, statistic: str = "bound"):
        return roundoff_error(np.asarray(T) * self.w_c, self.order, u=self.u, statistic=statistic)

    def total(self, T: Any):
        """Truncation plus the median round-off (the report's expected total)."""
        return np.asarray(self.truncation(T)) + np.asarray(self.roundoff(T, "median"))

    def T_optimum(self) -> float:
        """The step minimising :meth:`total` (a log grid of 0.1 % spacing around the
        crossing, then a parabola through the least point and its neighbours)."""
        s = np.linspace(-6.0, 6.0, 12001) + math.log(self.T_cross)
        v = np.log(self.total(np.exp(s)))
        j = int(np.clip(np.argmin(v), 1, s.size - 2))
        d = v[j - 1] - 2 * v[j] + v[j + 1]
        off = 0.5 * (v[j - 1] - v[j + 1]) / d if d > 0 else 0.0
        return math.exp(s[j] + off * (s[1] - s[0]))


def error_model(order: int, w_c: complex, *, nb: float | None = None, u: float | None = None,
                constant: float | None = None) -> ErrorModel:
    """An :class:`ErrorModel` (C defaults to the report's 1/(p+1)!)."""
    p = _order(order)
    uu = _u(nb, u)
    C = taylor_constant(p) if constant is None else abs(float(constant))
    w = complex(w_c)
    if not (math.isfinite(abs(w)) and abs(w) > 0):
        raise ValueError(f"w_c must be a non-zero finite frequency, got {w_c!r}")
    return ErrorModel(p, uu, C, w)
