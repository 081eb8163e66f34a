"""Every integration operator of sdpkit as validated data (exact fractions).

Three shapes cover them all; every simulator (the linear :class:`~sdpkit.DiscreteModel`,
the nonlinear model loops, the emulated-arithmetic simulations) is a loop over these
records, never over a table of its own.

- :class:`Multistep`, a linear multistep formula::

      x(k+1) = sum_{i>=1} alpha_i x(k+1-i) + T sum_{i>=0} beta_i f(k+1-i),  f(j) = f(x(j), u(j))

  ``alpha = (alpha_1, alpha_2, ...)`` starts at x(k), ``beta = (beta_0, beta_1, ...)``
  at f(k+1); ``beta_0 != 0`` makes it implicit. Adams methods have ``alpha = (1,)``.
- :class:`PredictorCorrector`: an explicit predictor and an implicit corrector in PECE
  mode (predict ``xp``, evaluate ``fp = f(xp, u(k+1))``, correct with ``fp`` in place of
  ``f(k+1)``, evaluate f at the corrected state in the next frame).
- :class:`RungeKutta`: an explicit Butcher tableau.

Each record is checked when it is made: a multistep formula must satisfy the order
conditions up to its stated order (and fail the next one, which gives its error
constant); a tableau the Runge-Kutta conditions up to order 4. Error constants:

- multistep: ``C`` in the local error ``x(k+1) - formula = C T^(p+1) x^(p+1)(t_k) + ...``
  for exact values ``x(j)`` (``C_q = (1 - sum alpha_i (1-i)^q) / q!
  - sum beta_i (1-i)^(q-1) / (q-1)!``, expanded about ``t_k``); a PECE pair has its
  corrector's constant when the predictor is of the same order;
- Runge-Kutta: ``C`` in ``exp(z) - R(z) = C z^(p+1) + ...`` for the stability polynomial
  ``R`` (the local error on ``x' = lambda x``, ``C (lambda T)^(p+1) x``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from fractions import Fraction as Fr
from typing import Any, Sequence, TypeAlias

from .._repr import notebook_repr

__all__ = [
    "Multistep",
    "PredictorCorrector",
    "RungeKutta",
    "Integrator",
    "multistep_condition",
]


def _fr(*xs) -> tuple[Fr, ...]:
    return tuple(Fr(x) for x in xs)


def multistep_condition(alpha: Sequence, beta: Sequence, q: int) -> Fr:
    """``C_q`` of the formula (zero for q = 0..p, the error constant at q = p + 1)."""
    a = [Fr(v) for v in alpha]
    b = [Fr(v) for v in beta]
    lhs = Fr(1) - sum((ai * Fr(1 - (i + 1)) ** q for i, ai in enumerate(a)), Fr(0))
    c = lhs / math.factorial(q)
    if q >= 1:
        c -= sum((bi * Fr(1 - i) ** (q - 1) for i, bi in enumerate(b)), Fr(0)) / math.factorial(q - 1)
    return c


def _order_of(alpha, beta, tol: float = 0.0, top: int = 12) -> tuple[int, Fr | float]:
    p = -1
    for q in range(0, top + 2):
        c = multistep_condition(alpha, beta, q)
        if abs(c) > tol:
            return p, c
        p = q
    return p, Fr(0)  # pragma: no cover - no formula here is exact to order 12


class _WithHistory:
    """What a method with a history derives from its ``past_states`` and ``past_derivatives``."""

    @property
    def startup_steps(self) -> int:
        """Frames before the formula has its history: max(past states, past derivatives)."""
        return max(self.past_states, self.past_derivatives, 0)  # type: ignore[attr-defined]


@notebook_repr
@dataclass(frozen=True)
class Multistep(_WithHistory):
    """``x(k+1) = sum alpha_i x(k+1-i) + T sum beta_i f(k+1-i)`` (see the module docs)."""

    name: str
    beta: tuple[Any, ...]  # Fractions after construction (floats for user coefficients)
    order: int
    summary: str
    alpha: tuple[Any, ...] = (Fr(1),)
    aliases: tuple[str, ...] = ()
    error_constant: Fr | float = field(default=Fr(0), compare=False)
    exact: bool = True  # False for user coefficients given as floats
    kind: str = field(default="multistep", init=False)

    def __post_init__(self) -> None:
        if len(self.beta) < 2:
            raise ValueError(f"{self.name}: beta needs at least beta_0 and beta_1")
        if not self.alpha:
            raise ValueError(f"{self.name}: alpha needs at least one coefficient")
        if self.exact:
            object.__setattr__(self, "beta", _fr(*self.beta))
            object.__setattr__(self, "alpha", _fr(*self.alpha))
            p, c = _order_of(self.alpha, self.beta)
            if p != self.order:
                raise ValueError(f"{self.name}: the order conditions give order {p}, not {self.order}")
            object.__setattr__(self, "error_constant", c)

    @property
    def implicit(self) -> bool:
        return self.beta[0] != 0

    @property
    def past_states(self) -> int:
        """States the formula uses besides x(k): x(k-1), ..., (0 for Adams methods)."""
        return len(self.alpha) - 1

    @property
    def past_derivatives(self) -> int:
        """Stored derivatives f(k-1), ..., f(k-q+1) the formula needs (q = len(beta) - 1)."""
        return len(self.beta) - 2

    @property
    def evaluations(self) -> int:
        return 1

    @property
    def lambdas(self) -> tuple[float, ...]:
        """The report's operator coefficients of an explicit Adams formula, newest first."""
        if self.implicit or tuple(self.alpha) != (1,):
            raise ValueError(f"{self.name} is not of the operator form x(k+1) = x(k) + T sum lambda_i f(k-i)")
        return tuple(float(b) for b in self.beta[1:])


@notebook_repr
@dataclass(frozen=True)
class PredictorCorrector(_WithHistory):
    """An explicit ``predictor`` and an implicit ``corrector`` run as PECE."""

    name: str
    predictor: Multistep
    corrector: Multistep
    summary: str
    aliases: tuple[str, ...] = ()
    kind: str = field(default="pc", init=False)

    def __post_init__(self) -> None:
        if self.predictor.implicit or not self.corrector.implicit:
            raise ValueError(f"{self.name}: the predictor must be explicit and the corrector implicit")
        if self.predictor.order < self.corrector.order:
            raise ValueError(f"{self.name}: a predictor of lower order than the corrector changes the error constant")

    @property
    def order(self) -> int:
        return min(self.predictor.order + 1, self.corrector.order)

    @property
    def error_constant(self) -> Fr | float:
        return self.corrector.error_constant

    @property
    def implicit(self) -> bool:
        return False

    @property
    def past_states(self) -> int:
        return max(self.predictor.past_states, self.corrector.past_states)

    @property
    def past_derivatives(self) -> int:
        return max(self.predictor.past_derivatives, self.corrector.past_derivatives)

    @property
    def evaluations(self) -> int:
        return 2


def _rk_conditions(a, b, c) -> dict[int, list[tuple[Fr, Fr]]]:
    s = len(b)
    A = [[a[i][j] if j < i else Fr(0) for j in range(s)] for i in range(s)]
    rng = range(s)
    return {
        1: [(sum(b, Fr(0)), Fr(1))],
        2: [(sum(b[i] * c[i] for i in rng), Fr(1, 2))],
        3: [(sum(b[i] * c[i] ** 2 for i in rng), Fr(1, 3)),
            (sum(b[i] * A[i][j] * c[j] for i in rng for j in rng), Fr(1, 6))],
        4: [(sum(b[i] * c[i] ** 3 for i in rng), Fr(1, 4)),
            (sum(b[i] * c[i] * A[i][j] * c[j] for i in rng for j in rng), Fr(1, 8)),
            (sum(b[i] * A[i][j] * c[j] ** 2 for i in rng for j in rng), Fr(1, 12)),
            (sum(b[i] * A[i][j] * A[j][k] * c[k] for i in rng for j in rng for k in rng), Fr(1, 24))],
    }


def stability_polynomial(a, b) -> tuple[Fr, ...]:
    """Coefficients ``r_0, r_1, ...`` of ``R(z) = sum r_q z^q`` of an explicit tableau."""
    s = len(b)
    A = [[Fr(a[i][j]) if j < i else Fr(0) for j in range(s)] for i in range(s)]
    # R(z) = 1 + sum_q z^q b^T A^(q-1) 1
    out = [Fr(1)]
    v = [Fr(1)] * s
    for _q in range(1, s + 1):
        out.append(sum((Fr(b[i]) * v[i] for i in range(s)), Fr(0)))
        v = [sum((A[i][j] * v[j] for j in range(s)), Fr(0)) for i in range(s)]
    return tuple(out)


@notebook_repr
@dataclass(frozen=True)
class RungeKutta:
    """An explicit Butcher tableau ``(a, b, c)``, checked for its order."""

    name: str
    a: tuple[tuple[Any, ...], ...]  # Fractions after construction
    b: tuple[Any, ...]
    c: tuple[Any, ...]
    order: int
    summary: str
    aliases: tuple[str, ...] = ()
    error_constant: Fr = field(default=Fr(0), compare=False)
    kind: str = field(default="rk", init=False)

    def __post_init__(self) -> None:
        s = len(self.b)
        object.__setattr__(self, "a", tuple(_fr(*row) for row in self.a))
        object.__setattr__(self, "b", _fr(*self.b))
        object.__setattr__(self, "c", _fr(*self.c))
        if len(self.c) != s or len(self.a) != s:
            raise ValueError(f"{self.name}: tableau sizes differ")
        for i, row in enumerate(self.a):
            if len(row) != i:
                raise ValueError(f"{self.name}: explicit tableau row {i} must have {i} entries")
            if sum(row, Fr(0)) != self.c[i]:
                raise ValueError(f"{self.name}: row sum of a differs from c at stage {i}")
        if not 1 <= self.order <= 4:
            raise ValueError(f"{self.name}: orders 1..4 can be checked, got {self.order}")
        conds = _rk_conditions(self.a, self.b, self.c)
        for q in range(1, self.order + 1):
            for lhs, rhs in conds[q]:
                if lhs != rhs:
                    raise ValueError(f"{self.name}: order condition of order {q} fails")
        if self.order < 4 and all(lhs == rhs for lhs, rhs in conds[self.order + 1]):
            raise ValueError(f"{self.name}: the tableau is of order {self.order + 1}, more than stated")
        r = stability_polynomial(self.a, self.b)
        p = self.order
        rp1 = r[p + 1] if p + 1 < len(r) else Fr(0)
        object.__setattr__(self, "error_constant", Fr(1, math.factorial(p + 1)) - rp1)

    @property
    def stages(self) -> int:
        return len(self.b)

    @property
    def implicit(self) -> bool:
        return False

    @property
    def startup_steps(self) -> int:
        return 0

    @property
    def past_states(self) -> int:
        return 0

    @property
    def past_derivatives(self) -> int:
        return 0

    @property
    def evaluations(self) -> int:
        return len(self.b)

    @property
    def weights(self) -> tuple[Fr, tuple[int, ...]]:
        """``b = g * w`` with integer weights ``w`` (for a fixed operation order)."""
        den = 1
        for v in self.b:
            den = den * v.denominator // math.gcd(den, v.denominator)
        w = [int(v * den) for v in self.b]
        g = math.gcd(*[abs(x) for x in w if x]) or 1
        return Fr(g, den), tuple(x // g for x in w)


Integrator: TypeAlias = Multistep | PredictorCorrector | RungeKutta
