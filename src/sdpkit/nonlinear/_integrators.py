"""Fixed-step integrators for nonlinear models ``x' = f(x, u)``: the registry and the loops.

Every method advances the state over one frame ``T`` with the input held at its sample
``u(k)`` (the report's frame-rate sampled input, a zero-order hold).

- **Operator family** (eq. 1-23): ``x(k+1) = x(k) + T * sum_j lam[j] * x'(k-j)`` with
  ``lam[0]`` multiplying the newest derivative (the report's lambda_N), so the vector is
  in descending powers of z as in eq. 1-22. Forward difference is ``[1]``, AB-2
  ``[1.5, -0.5]``, delayed Tustin ``[0.5, 0.5]``. One derivative evaluation per frame.
- **rk-2** (Heun's method) and **rk-4** (classical): 2 and 4 evaluations per frame.
- **milne-reynolds**: Milne's 4-step predictor and Simpson's corrector in PECE mode
  (2 evaluations per frame). The "Reynolds" variant is not defined in the report.
- **hamming**: Milne's predictor with Hamming's stable corrector (PECE), a
  predictor-corrector that, unlike Milne's, is not weakly unstable.

Start-up of multistep methods (operator family with more than one term, Milne,
Hamming), choose with ``start``:

- ``"rk4"`` (default): the first ``N - 1`` frames (3 for Milne/Hamming) are classical
  RK4 steps; the derivative history is then made of ``f`` at those accurately computed
  states. General and accurate; costs 3 extra evaluations on each start-up frame.
- ``"steady"``: the history before t = 0 is filled with ``f(x(0), u(0))``, as if the
  model had been in that state forever. Exact when the run starts from trim (a steady
  state, up to states with a constant derivative such as range); one evaluation per
  frame from the first frame on.
- ``"euler"``: the first ``N - 1`` frames are forward-difference steps (a lower-order
  start, one evaluation per frame).

The loops below are *templates*: plain functions that call a global ``rhs(x, u, p, out)``.
:mod:`sdpkit.nonlinear._codegen` compiles them with numba next to each model's ``rhs``
(in a generated module, so numba's on-disk cache works), or runs them as plain Python.
Each loop checks every new state: a non-finite value or one outside ``[lo, hi]`` stops
the run (the report's overflow guard) and the loop returns the index of the last good
frame; ``n`` means the run completed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

import numpy as np

__all__ = [
    "Integrator",
    "Trajectory",
    "simulate",
    "INTEGRATORS",
    "START_MODES",
    "integrator",
    "operator",
    "amplification",
    "spectral_radius",
    "operator_order",
]

#: start-up modes of multistep methods -> code used by the loops
START_MODES: dict[str, int] = {"rk4": 0, "steady": 1, "euler": 2}


@dataclass(frozen=True)
class Integrator:
    """A fixed-step integration method.

    ``kind`` is ``"operator"`` (coefficients ``lambdas``, newest derivative first),
    ``"rk"`` (``order`` 2 or 4), ``"milne"`` or ``"hamming"``. ``evaluations`` is the
    number of derivative evaluations per frame in steady running.
    """

    name: str
    kind: str
    lambdas: tuple[float, ...] = ()
    order: int = 1
    evaluations: int = 1
    description: str = ""

    @property
    def history(self) -> int:
        """Past frames the method needs (0 for one-step methods)."""
        if self.kind == "operator":
            return len(self.lambdas) - 1
        if self.kind in ("milne", "hamming"):
            return 3
        return 0


def _ab(n: int) -> tuple[float, ...]:
    table = {
        2: (3 / 2, -1 / 2),
        3: (23 / 12, -16 / 12, 5 / 12),
        4: (55 / 24, -59 / 24, 37 / 24, -9 / 24),
        5: (1901 / 720, -2774 / 720, 2616 / 720, -1274 / 720, 251 / 720),
    }
    return table[n]


#: the registry of named integrators (lower-case-with-hyphens names)
INTEGRATORS: dict[str, Integrator] = {
    "forward-difference": Integrator(
        "forward-difference", "operator", (1.0,), 1, 1, "Euler: x(k+1) = x(k) + T x'(k)"
    ),
    **{
        f"ab-{n}": Integrator(f"ab-{n}", "operator", _ab(n), n, 1, f"Adams-Bashforth, {n} steps")
        for n in (2, 3, 4, 5)
    },
    "delayed-tustin": Integrator(
        "delayed-tustin", "operator", (0.5, 0.5), 1, 1,
        "trapezoid with one frame of delay: x(k+1) = x(k) + T/2 (x'(k) + x'(k-1))",
    ),
    "rk-2": Integrator("rk-2", "rk", (), 2, 2, "Heun's 2nd-order Runge-Kutta"),
    "rk-4": Integrator("rk-4", "rk", (), 4, 4, "classical 4th-order Runge-Kutta"),
    "milne-reynolds": Integrator(
        "milne-reynolds", "milne", (), 4, 2, "Milne predictor + Simpson corrector, PECE"
    ),
    "hamming": Integrator("hamming", "hamming", (), 4, 2, "Milne predictor + Hamming corrector, PECE"),
}

_ALIASES = {
    "euler": "forward-difference",
    "fd": "forward-difference",
    "ab2": "ab-2",
    "ab3": "ab-3",
    "ab4": "ab-4",
    "ab5": "ab-5",
    "rk2": "rk-2",
    "rk4": "rk-4",
    "heun": "rk-2",
    "milne": "milne-reynolds",
}


def integrator(method: "str | Integrator | Sequence[float]") -> Integrator:
    """Look up a named integrator, or make an operator from a coefficient vector.

    Names are case-insensitive; a few aliases (``euler``, ``ab2``, ``rk4``, ``milne``)
    are accepted. An unknown name raises ``ValueError`` listing the valid ones.
    """
    if isinstance(method, Integrator):
        return method
    if isinstance(method, str):
        key = method.strip().lower()
        key = _ALIASES.get(key, key)
        if key not in INTEGRATORS:
            raise ValueError(
                f"unknown integrator {method!r}; valid names: {sorted(INTEGRATORS)} "
                f"(aliases: {sorted(_ALIASES)}), or a coefficient vector"
            )
        return INTEGRATORS[key]
    return operator(method)


def operator(lambdas: Sequence[float], name: str | None = None) -> Integrator:
    """The operator ``x(k+1) = x(k) + T sum_j lambdas[j] x'(k-j)`` (newest first)."""
    lam = np.asarray(lambdas, dtype=float).ravel()
    if lam.size == 0 or lam.size > 20:
        raise ValueError(f"lambdas must have 1 to 20 coefficients, got {lam.size}")
    if not np.all(np.isfinite(lam)):
        raise ValueError(f"lambdas must be finite numbers, got {lam.tolist()}")
    lam_t = tuple(float(v) for v in lam)
    if name is None:
        name = "operator[" + ", ".join(f"{v:.6g}" for v in lam_t) + "]"
    return Integrator(name, "operator", lam_t, operator_order(lam_t), 1, "x(k+1) = x(k) + T sum_j lambda_j x'(k-j)")


def operator_order(lambdas: Sequence[float], tol: float = 1e-9) -> int:
    """Order of accuracy of the operator: the largest p with sum_j lambda_j (-j)^q = 1/(q+1)
    for q = 0 .. p-1 (0 when it is not consistent, sum lambda != 1)."""
    lam = np.asarray(lambdas, dtype=float)
    j = np.arange(lam.size, dtype=float)
    p = 0
    while p < lam.size + 1 and abs(float(np.sum(lam * (-j) ** p)) - 1.0 / (p + 1)) <= tol:
        p += 1
    return p


def spectral_radius(method: "str | Integrator | Sequence[float]", T: float, eigenvalues: Sequence[complex]) -> float:
    """Largest :func:`amplification` over the modes ``s`` in ``eigenvalues`` at step ``T``."""
    ev = np.atleast_1d(np.asarray(eigenvalues, dtype=complex))
    return max((amplification(method, T * s) for s in ev), default=0.0)


def amplification(method: "str | Integrator | Sequence[float]", hs: complex) -> float:
    """Spectral radius of one frame of ``method`` on the test equation ``y' = s y``.

    ``hs = T * s``. The method is (linearly) unstable for that mode when the radius
    exceeds 1 while ``Re(s) <= 0``. Includes the parasitic roots of multistep methods.
    """
    m = integrator(method)
    hs = complex(hs)
    if m.kind == "operator":
        lam = m.lambdas
        n = len(lam) - 1
        c = np.zeros(n + 2, dtype=complex)
        c[0], c[1] = 1.0, -1.0
        for j, v in enumerate(lam):
            c[1 + j] -= hs * v
        return float(np.max(np.abs(np.roots(c)))) if n + 1 > 0 else 0.0
    if m.kind == "rk":
        if m.order == 2:
            return abs(1 + hs + hs * hs / 2)
        return abs(1 + hs + hs**2 / 2 + hs**3 / 6 + hs**4 / 24)
    # predictor-correctors: the 4x4 map of (y_k, y_k-1, y_k-2, y_k-3)
    M = np.zeros((4, 4), dtype=complex)
    for b in range(4):
        y = np.zeros(4, dtype=complex)
        y[b] = 1.0
        yp = y[3] + 4.0 / 3.0 * hs * (2 * y[0] - y[1] + 2 * y[2])
        if m.kind == "milne":
            yn = y[1] + hs / 3.0 * (yp + 4 * y[0] + y[1])
        else:
            yn = (9 * y[0] - y[2]) / 8 + 3 * hs / 8 * (yp + 2 * y[0] - y[1])
        M[:, b] = [yn, y[0], y[1], y[2]]
    return float(np.max(np.abs(np.linalg.eigvals(M))))


# ---------------------------------------------------------------------------------------
# Loop templates. They call the global ``rhs`` bound by _codegen; never call them here.
# Order matters: helpers first (the generated module defines them in this order).
# ---------------------------------------------------------------------------------------


def _k_ok(x, lo, hi):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        v = x[i]
        if not (v >= lo[i] and v <= hi[i]):  # also false for NaN
            return False
        if v - v != 0.0:  # inf
            return False
    return True


def _k_rk4_step(x, u, P, T, k1, k2, k3, k4, xt, xn):  # pragma: no cover - compiled
    nx = x.shape[0]
    rhs(x, u, P, k1)  # noqa: F821
    for i in range(nx):
        xt[i] = x[i] + 0.5 * T * k1[i]
    rhs(xt, u, P, k2)  # noqa: F821
    for i in range(nx):
        xt[i] = x[i] + 0.5 * T * k2[i]
    rhs(xt, u, P, k3)  # noqa: F821
    for i in range(nx):
        xt[i] = x[i] + T * k3[i]
    rhs(xt, u, P, k4)  # noqa: F821
    for i in range(nx):
        xn[i] = x[i] + T / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])


def _k_rk(x0, U, P, T, order, lo, hi, X):  # pragma: no cover - compiled
    n = X.shape[0] - 1
    nx = x0.shape[0]
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    xt = np.empty(nx)
    for i in range(nx):
        X[0, i] = x0[i]
    for k in range(n):
        if order == 4:
            _k_rk4_step(X[k], U[k], P, T, k1, k2, k3, k4, xt, X[k + 1])
        else:
            rhs(X[k], U[k], P, k1)  # noqa: F821
            for i in range(nx):
                xt[i] = X[k, i] + T * k1[i]
            rhs(xt, U[k], P, k2)  # noqa: F821
            for i in range(nx):
                X[k + 1, i] = X[k, i] + 0.5 * T * (k1[i] + k2[i])
        if not _k_ok(X[k + 1], lo, hi):
            return k
    return n


def _k_start(x0, U, P, T, nhist, start, lo, hi, X, F):  # pragma: no cover - compiled
    """Fill X[0..nhist] and the derivative history F (row j = x'(nhist - j)).

    Returns the index of the last good frame (nhist when the start-up succeeded).
    With start == 1 (steady) only X[0] is set and F holds f(x0, u0) in every row.
    """
    nx = x0.shape[0]
    m = F.shape[0]
    k1 = np.empty(nx)
    k2 = np.empty(nx)
    k3 = np.empty(nx)
    k4 = np.empty(nx)
    xt = np.empty(nx)
    d = np.empty(nx)
    for i in range(nx):
        X[0, i] = x0[i]
    if start == 1:
        rhs(X[0], U[0], P, d)  # noqa: F821
        for j in range(m):
            for i in range(nx):
                F[j, i] = d[i]
        return 0
    # derivatives at frames 0..nhist go to rows nhist..0
    for k in range(nhist):
        rhs(X[k], U[k], P, d)  # noqa: F821
        for i in range(nx):
            F[nhist - k, i] = d[i]
        if start == 0:
            _k_rk4_step(X[k], U[k], P, T, k1, k2, k3, k4, xt, X[k + 1])
        else:
            for i in range(nx):
                X[k + 1, i] = X[k, i] + T * d[i]
        if not _k_ok(X[k + 1], lo, hi):
            return k
    return nhist


def _k_operator(x0, U, P, T, lam, start, lo, hi, X):  # pragma: no cover - compiled
    n = X.shape[0] - 1
    nx = x0.shape[0]
    m = lam.shape[0]
    nhist = m - 1
    if start == 1:
        nhist = 0
    if nhist > n:
        nhist = n
    F = np.empty((m, nx))
    d = np.empty(nx)
    good = _k_start(x0, U, P, T, nhist, start, lo, hi, X, F)
    if good < nhist:
        return good
    # F rows 1..m-1 hold x'(k-1), x'(k-2), ... for k = nhist (row 0 is filled below)
    for k in range(nhist, n):
        rhs(X[k], U[k], P, d)  # noqa: F821
        if k > nhist or start == 1:
            for j in range(m - 1, 0, -1):
                for i in range(nx):
                    F[j, i] = F[j - 1, i]
        for i in range(nx):
            F[0, i] = d[i]
        for i in range(nx):
            s = 0.0
            for j in range(m):
                s += lam[j] * F[j, i]
            X[k + 1, i] = X[k, i] + T * s
        if not _k_ok(X[k + 1], lo, hi):
            return k
    return n


def _k_pc(x0, U, P, T, hamming, start, lo, hi, X):  # pragma: no cover - compiled
    """Milne (hamming == 0) or Hamming (hamming == 1) predictor-corrector, PECE."""
    n = X.shape[0] - 1
    nx = x0.shape[0]
    nhist = 3
    if start == 1:
        nhist = 0
    if nhist > n:
        nhist = n
    F = np.empty((4, nx))
    xp = np.empty(nx)
    fp = np.empty(nx)
    d = np.empty(nx)
    good = _k_start(x0, U, P, T, nhist, start, lo, hi, X, F)
    if good < nhist:
        return good
    for k in range(nhist, n):
        rhs(X[k], U[k], P, d)  # noqa: F821
        if k > nhist or start == 1:
            for j in range(3, 0, -1):
                for i in range(nx):
                    F[j, i] = F[j - 1, i]
        for i in range(nx):
            F[0, i] = d[i]
        # past states (steady start: before t = 0 the state is x0 moved back along f)
        for i in range(nx):
            if k >= 3:
                x3 = X[k - 3, i]
            else:
                x3 = X[0, i] - (3 - k) * T * F[3, i]
            xp[i] = x3 + 4.0 * T / 3.0 * (2.0 * F[0, i] - F[1, i] + 2.0 * F[2, i])
        rhs(xp, U[k], P, fp)  # noqa: F821
        for i in range(nx):
            if hamming == 0:
                if k >= 1:
                    x1 = X[k - 1, i]
                else:
                    x1 = X[0, i] - T * F[1, i]
                X[k + 1, i] = x1 + T / 3.0 * (fp[i] + 4.0 * F[0, i] + F[1, i])
            else:
                if k >= 2:
                    x2 = X[k - 2, i]
                else:
                    x2 = X[0, i] - (2 - k) * T * F[2, i]
                X[k + 1, i] = (9.0 * X[k, i] - x2) / 8.0 + 3.0 * T / 8.0 * (fp[i] + 2.0 * F[0, i] - F[1, i])
        if not _k_ok(X[k + 1], lo, hi):
            return k
    return n


def _k_rms(X, R, good, J):  # pragma: no cover - compiled
    """RMS error of each state over frames 1..n; inf for every state if the run aborted."""
    n = R.shape[0] - 1
    nx = R.shape[1]
    if good < n:
        for i in range(nx):
            J[i] = math.inf
        return
    for i in range(nx):
        s = 0.0
        for k in range(1, n + 1):
            e = X[k, i] - R[k, i]
            s += e * e
        J[i] = math.sqrt(s / n) if n > 0 else 0.0


def _k_operator_J(x0, U, P, T, lam, start, lo, hi, R, X, J):  # pragma: no cover - compiled
    good = _k_operator(x0, U, P, T, lam, start, lo, hi, X)
    _k_rms(X, R, good, J)
    return good


def _k_eval(x, u, P):  # pragma: no cover - compiled
    out = np.empty(x.shape[0])
    rhs(x, u, P, out)  # noqa: F821
    return out


#: the templates, in definition order, compiled next to each model's rhs
KERNEL_TEMPLATES = (_k_ok, _k_rk4_step, _k_rk, _k_start, _k_operator, _k_pc, _k_rms, _k_operator_J, _k_eval)


# ---------------------------------------------------------------------------------------
# Simulation API
# ---------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Trajectory:
    """A simulated (or reference) run at the frame instants.

    ``X[k]`` is the state at ``t[k] = k T`` and ``U[k]`` the input held over frame k.
    ``completed`` is False when the run was aborted (a state became non-finite or left
    the model's limits); then only ``X[:last_good + 1]`` is meaningful and ``reason``
    says which state failed at which time.
    """

    t: np.ndarray
    X: np.ndarray
    U: np.ndarray
    states: tuple[str, ...]
    method: str
    T: float
    completed: bool = True
    last_good: int = -1
    reason: str = ""
    evaluations: int = 0

    def __post_init__(self):
        for k in ("t", "X", "U"):
            a = np.array(getattr(self, k), dtype=float)
            a.setflags(write=False)
            object.__setattr__(self, k, a)
        if self.last_good < 0:
            object.__setattr__(self, "last_good", self.t.size - 1)

    def state(self, name: str) -> np.ndarray:
        if name not in self.states:
            raise ValueError(f"unknown state {name!r}; states: {list(self.states)}")
        return self.X[:, self.states.index(name)]

    @property
    def dynamic_range(self) -> np.ndarray:
        """max - min of each state over the good frames."""
        Xg = self.X[: self.last_good + 1]
        return Xg.max(axis=0) - Xg.min(axis=0)


def _start_code(start: str) -> int:
    if start not in START_MODES:
        raise ValueError(f"unknown start-up {start!r}; valid: {sorted(START_MODES)}")
    return START_MODES[start]


def run_method(kernels, m: Integrator, x0, U, P, T, lo, hi, start: str = "rk4") -> tuple[np.ndarray, int]:
    """Run one method with compiled ``kernels``; returns ``(X, last_good)``."""
    n = U.shape[0] - 1
    X = np.full((n + 1, x0.size), np.nan)
    code = _start_code(start)
    x0 = np.ascontiguousarray(x0, dtype=float)
    U = np.ascontiguousarray(U, dtype=float)
    P = np.ascontiguousarray(P, dtype=float)
    lo = np.ascontiguousarray(lo, dtype=float)
    hi = np.ascontiguousarray(hi, dtype=float)
    if m.kind == "operator":
        good = kernels.k_operator(x0, U, P, float(T), np.asarray(m.lambdas, dtype=float), code, lo, hi, X)
    elif m.kind == "rk":
        good = kernels.k_rk(x0, U, P, float(T), int(m.order), lo, hi, X)
    elif m.kind in ("milne", "hamming"):
        good = kernels.k_pc(x0, U, P, float(T), 0 if m.kind == "milne" else 1, code, lo, hi, X)
    else:  # pragma: no cover - registry is closed
        raise ValueError(f"unknown integrator kind {m.kind!r}")
    return X, int(good)


def _evaluations(m: Integrator, n: int, start: str) -> int:
    h = 0 if start == "steady" else min(m.history, n)
    extra = 3 * h if start == "rk4" else 0
    return m.evaluations * n + extra


def simulate(
    model,
    method: "str | Integrator | Sequence[float]" = "forward-difference",
    T: float = 0.5,
    maneuver=None,
    *,
    start: str = "rk4",
) -> Trajectory:
    """Simulate ``model`` over a maneuver with a fixed-step method at frame time ``T``.

    ``method`` is a registry name (see :data:`INTEGRATORS`), an :class:`Integrator`, or
    a coefficient vector of the operator family (newest derivative first).
    ``maneuver`` is a name, a :class:`~sdpkit.nonlinear.Maneuver`, or None (the model's
    first maneuver). ``start`` is the multistep start-up (see the module docs).
    """
    from ._inputs import Maneuver

    m = integrator(method)
    man = maneuver if isinstance(maneuver, Maneuver) else model.maneuver(maneuver)
    T = float(T)
    if not (T > 0 and math.isfinite(T)):
        raise ValueError(f"T must be a positive number of seconds, got {T!r}")
    _start_code(start)
    t, U = man.sample(T, model.inputs, model.nominal_inputs)
    X, good = run_method(model.kernels, m, model.initial, U, model.parameter_vector, T, model.lower, model.upper, start)
    n = t.size - 1
    reason = ""
    if good < n:
        bad = X[good + 1]
        which = [
            s for s, v, lo, hi in zip(model.states, bad, model.lower, model.upper)
            if not (np.isfinite(v) and lo <= v <= hi)
        ]
        reason = f"aborted at t = {t[good + 1]:g} s: {', '.join(which) or 'a state'} non-finite or outside its limits"
    return Trajectory(t, X, U, model.states, m.name, T, good == n, good, reason, _evaluations(m, n, start))
