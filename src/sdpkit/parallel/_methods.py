"""Integration methods as coefficient tables, the form the block integrators consume.

A partitioned simulation needs, for each method, only data: the multistep coefficients
(``x(k+1) = x(k) + T sum_i lambda_i x'(k-i)``, newest derivative first) or an explicit
Runge-Kutta tableau (``a``, nodes ``c`` and weights ``b``). The block loops of
:mod:`sdpkit.parallel._engine` are written over these tables, so any table of the same
shape runs partitioned.

The multistep coefficients are read from the word-length simulator's registry
(:func:`sdpkit.precision.get_integrator`), so a partitioned run with P = 1 is the same
arithmetic as :func:`sdpkit.precision.simulate_linear` step for step. The two explicit
Runge-Kutta tableaus (Heun's ``rk2``, classical ``rk4``) are written as exact fractions;
the weights are stored as one common factor ``w`` times small integers ``beta`` so the
final sum is formed exactly as the serial simulator forms it
(``s = k1 + (k2 + k2); s = s + (k3 + k3); s = s + k4; x = x + (T/6) s``).
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from .._repr import notebook_repr

__all__ = ["METHOD_NAMES", "Method", "method"]


@notebook_repr
@dataclass(frozen=True)
class Method:
    """One integration method as data.

    ``kind`` is ``"multistep"`` (``lambdas``) or ``"rk"`` (``a``, ``c``, ``beta``, ``w``
    with ``b_j = w * beta_j``). ``stages`` is the number of derivative evaluations per
    frame in steady running, which is also the number of state exchanges per frame a
    synchronous partitioned run needs.
    """

    name: str
    kind: str
    order: int
    lambdas: tuple[float, ...] = ()
    a: tuple[tuple[Fraction, ...], ...] = ()
    c: tuple[Fraction, ...] = ()
    beta: tuple[int, ...] = ()
    w: Fraction = Fraction(1)

    @property
    def stages(self) -> int:
        return len(self.c) if self.kind == "rk" else 1

    @property
    def history(self) -> int:
        """Derivatives the update uses (1 for one-step methods)."""
        return len(self.lambdas) if self.kind == "multistep" else 1

    @property
    def exchanges(self) -> int:
        """State exchanges per frame in synchronous coupling."""
        return self.stages


_F = Fraction
_RK: dict[str, Method] = {
    "rk2": Method(
        "rk2", "rk", 2, a=((), (_F(1),)), c=(_F(0), _F(1)), beta=(1, 1), w=_F(1, 2)
    ),
    "rk4": Method(
        "rk4",
        "rk",
        4,
        a=((), (_F(1, 2),), (_F(0), _F(1, 2)), (_F(0), _F(0), _F(1))),
        c=(_F(0), _F(1, 2), _F(1, 2), _F(1)),
        beta=(1, 2, 2, 1),
        w=_F(1, 6),
    ),
}
_ALIASES = {"rk-2": "rk2", "heun": "rk2", "rk-4": "rk4", "runge-kutta-4": "rk4"}
_MULTISTEP = ("euler", "ab2", "ab3", "ab4", "delayed-tustin")

#: names accepted by :func:`method` (aliases of the word-length registry also work)
METHOD_NAMES: tuple[str, ...] = _MULTISTEP + tuple(_RK)


def method(spec: Any) -> Method:
    """A :class:`Method` from itself or a name (``euler``, ``ab2``, ``ab3``, ``ab4``,
    ``delayed-tustin``, ``rk2``, ``rk4`` and the registry's aliases)."""
    if isinstance(spec, Method):
        return spec
    if not isinstance(spec, str):
        raise ValueError(f"a method must be a name, one of {list(METHOD_NAMES)}; got {spec!r}")
    key = spec.strip().lower().replace("_", "-")
    key = _ALIASES.get(key, key)
    if key in _RK:
        return _RK[key]
    from ..precision import get_integrator

    try:
        integ = get_integrator(key)
    except ValueError:
        raise ValueError(f"unknown method {spec!r}; valid methods: {list(METHOD_NAMES)}") from None
    if integ.kind == "rk4":
        return _RK["rk4"]
    return Method(integ.name, "multistep", integ.order, lambdas=tuple(integ.lambdas))
