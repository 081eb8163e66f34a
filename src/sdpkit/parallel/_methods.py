"""Integration methods as coefficient tables, the form the block integrators consume.

A partitioned simulation needs, for each method, only data: the multistep coefficients
(``x(k+1) = x(k) + T sum_i lambda_i x'(k-i)``, newest derivative first) or an explicit
Runge-Kutta tableau (``a``, nodes ``c`` and weights ``b``). The block loops of
:mod:`sdpkit.parallel._engine` are written over these tables, so any table of the same
shape runs partitioned.

The tables are read from the one registry of integration operators
(:mod:`sdpkit.integration`): every explicit method of the Adams form
``x(k+1) = x(k) + T sum_i lambda_i x'(k-i)`` (euler, ab2..ab5, delayed-tustin) and every
explicit Runge-Kutta tableau (rk2, rk2-midpoint, rk3, rk4), by any accepted spelling.
A Runge-Kutta method's weights are one common factor ``w`` times small integers
``beta`` (the registry's ``weights``), so the final sum is formed exactly as the serial
simulator forms it (``s = k1 + (k2 + k2); s = s + (k3 + k3); s = s + k4;
x = x + (T/6) s`` for rk4). A partitioned run with P = 1 is the same arithmetic as
:func:`sdpkit.precision.simulate_linear` step for step.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from typing import Any

__all__ = ["METHOD_NAMES", "Method", "method"]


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


def _from_record(rec: Any) -> Method | None:
    """The :class:`Method` of a registry record, or None when the partitioned loops
    cannot run it (implicit formulas, predictor-correctors, formulas in past states)."""
    from ..integration import Multistep, RungeKutta

    if isinstance(rec, RungeKutta):
        w, beta = rec.weights
        return Method(rec.name, "rk", rec.order, a=tuple(tuple(r) for r in rec.a), c=tuple(rec.c),
                      beta=tuple(int(b) for b in beta), w=Fraction(w))
    if isinstance(rec, Multistep) and not rec.implicit and tuple(rec.alpha) == (1,) and rec.beta[0] == 0:
        return Method(rec.name, "multistep", rec.order, lambdas=tuple(float(b) for b in rec.beta[1:]))
    return None


def _names() -> tuple[str, ...]:
    from ..integration import REGISTRY

    return tuple(n for n, r in REGISTRY.items() if _from_record(r) is not None)


#: names accepted by :func:`method` (every alias of these in the registry also works)
METHOD_NAMES: tuple[str, ...] = _names()


def method(spec: Any) -> Method:
    """A :class:`Method` from itself or a name of the integration registry that the
    partitioned loops run (:data:`METHOD_NAMES`, any accepted spelling)."""
    if isinstance(spec, Method):
        return spec
    if not isinstance(spec, str):
        raise ValueError(f"a method must be a name, one of {list(METHOD_NAMES)}; got {spec!r}")
    from .. import integration as integ

    try:
        rec = integ.get(spec)
    except ValueError:
        raise ValueError(f"unknown method {spec!r}; valid methods: {list(METHOD_NAMES)}") from None
    m = _from_record(rec)
    if m is None:
        raise ValueError(f"method {rec.name!r} is not an explicit Adams or Runge-Kutta formula the partitioned "
                         f"loops run; valid methods: {list(METHOD_NAMES)}")
    return m
