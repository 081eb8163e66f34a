"""Exact reference responses of continuous LTI systems.

For an input with a linear generator (step, ramp, sine, polynomial and their sums; see
:mod:`sdpkit.signals`) the forced response is the free response of the plant augmented
with the generator::

    d/dt [x; w] = [[A, B H], [0, F]] [x; w],   [x; w](0) = [0; w0],   y = [C, D H] [x; w]

so ``y(t)`` is one matrix exponential away. On a uniform grid the transition matrix
``expm(M T)`` is applied step by step and the state is re-anchored with
``expm(M t_k)`` every :data:`ANCHOR` steps, which keeps the relative error near 1e-12
however long the horizon. A sampled input is treated as exactly its piecewise-linear
interpolation and propagated interval by interval with the same augmented exponential.

A SISO system given by its zeros and poles (zpk or tf) with distinct poles takes the
closed form of :mod:`sdpkit._closed_form` (partial fractions, every sample on its own)
for step, ramp, sine and polynomial inputs, where that is well conditioned.

The report's "ideal" response, classical RK4 at a finer step, is available as
``method="rk4"`` (``substeps`` RK4 steps per sampling period).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._lazy import sla  # scipy.linalg, imported on first use (about 0.4 s)
from ._repr import notebook_repr
from ._validate import check_period
from .signals import Sampled, Signal
from .systems import LTISystem, as_system, zpk_to_ss

__all__ = ["REFERENCE_METHODS", "Response", "reference", "time_grid", "uniform_states"]

#: re-anchor the propagated state with a fresh matrix exponential every ANCHOR steps
ANCHOR = 1024
REFERENCE_METHODS = ("exact", "rk4")


@notebook_repr
@dataclass(frozen=True, eq=False)
class Response:
    """A sampled response: times, outputs (n,) for one output or (n, p), and input;
    ``x`` the states (n, order) when asked for (``reference(..., states=True)``)."""

    t: np.ndarray
    y: np.ndarray
    u: np.ndarray
    label: str = ""
    method: str = "exact"
    x: np.ndarray | None = None

    def __post_init__(self) -> None:
        for k in ("t", "y", "u", "x"):
            if getattr(self, k) is None:
                continue
            a = np.array(getattr(self, k))
            a.setflags(write=False)
            object.__setattr__(self, k, a)

    @property
    def dynamic_range(self) -> float:
        """max(y) - min(y) over the samples (0 for a constant response)."""
        return float(np.max(self.y) - np.min(self.y)) if self.y.size else 0.0


def time_grid(T: float, t_final: float) -> np.ndarray:
    """Sampling instants ``0, T, 2T, ...`` up to ``t_final`` (included within 1e-9 T)."""
    T = check_period(T)
    try:
        t_final = float(t_final)
    except (TypeError, ValueError):
        raise TypeError(f"t_final must be a number of seconds, got {t_final!r}") from None
    if not math.isfinite(t_final) or t_final < 0:
        raise ValueError(f"t_final must be a finite number of seconds >= 0, got {t_final}")
    n = math.floor(t_final / T + 1e-9) + 1
    if n > 50_000_000:
        raise ValueError(f"t_final / T gives {n} samples; more than 5e7 is not supported")
    t = np.arange(n, dtype=float)
    t *= T
    return t


def _signals_for(system: LTISystem, signal: Signal | Sequence[Signal]) -> list[Signal]:
    sigs = [signal] if isinstance(signal, Signal) else list(signal)
    if not all(isinstance(s, Signal) for s in sigs):
        raise TypeError("the input must be an sdpkit signal (step, ramp, sine, ...) or a list of them, one per input")
    if len(sigs) != system.n_inputs:
        raise ValueError(f"the system has {system.n_inputs} inputs but {len(sigs)} input signals were given")
    return sigs


def _well_scaled(system: LTISystem) -> LTISystem:
    """The same SISO system realized with its gain distributed and [[A, B], [C, D]] balanced.

    Only where the cascade is badly scaled (``|B| / |C|`` outside [1e-3, 1e3]); a user's
    state space is kept as given (its states may mean something); a system given by zeros
    and poles is re-realized (see :func:`sdpkit.systems.zpk_to_ss`).
    """
    if not system.is_siso or system.zeros is None:
        return system
    nb, nc = float(np.linalg.norm(system.B)), float(np.linalg.norm(system.C))
    if nb == 0.0 or nc == 0.0 or 1e-3 <= nb / nc <= 1e3:
        return system  # well scaled already: keep the realization the models were built from
    if system.source_tf is None and not _from_zpk(system):
        return system
    A, B, C, D = zpk_to_ss(*system._zpk("balance"), distribute=True)
    return LTISystem(A, B, C, D, zeros=system.zeros, poles=system.poles, gain=system.gain, name=system.name)


def _from_zpk(system: LTISystem) -> bool:
    """True when the realization is sdpkit's own cascade of the zpk (not a user's ss)."""
    try:
        A, B, _, _ = zpk_to_ss(*system._zpk("balance"))
    except ValueError:
        return False
    return A.shape == system.A.shape and np.array_equal(A, system.A) and np.array_equal(B, system.B)


def _closed_form(system: LTISystem, sigs: list[Signal], t: np.ndarray) -> np.ndarray | None:
    """Partial fractions (:mod:`sdpkit._closed_form`): from the zeros and poles for a SISO system
    given by them (zpk or tf), else through the eigenvectors of A (a user's ss, MIMO), where
    the poles are distinct and the route is well conditioned; else None."""
    from ._closed_form import closed_form_response, modal_response

    if system.is_siso and system.zeros is not None and (system.source_tf is not None or _from_zpk(system)):
        y = closed_form_response(*system._zpk("reference"), sigs[0], t)
        if y is not None:
            return y.reshape(-1, 1)
    return modal_response(system.A, system.B, system.C, system.D, sigs, t)


def _augmented(system: LTISystem, sigs: list[Signal]):
    maybe = [s.generator() for s in sigs]
    gens = [g for g in maybe if g is not None]
    if len(gens) < len(maybe):
        return None
    system = _well_scaled(system)
    n = system.order
    F = sla.block_diag(*[g[0] for g in gens])
    H = sla.block_diag(*[g[1] for g in gens])  # (m, q)
    w0 = np.concatenate([g[2] for g in gens])
    q = F.shape[0]
    M = np.zeros((n + q, n + q))
    M[:n, :n] = system.A
    M[:n, n:] = system.B @ H
    M[n:, n:] = F
    Cz = np.hstack([system.C, system.D @ H])
    z0 = np.concatenate([np.zeros(n), w0])
    return M, Cz, z0


def _split_stiff(M, Cz, z0):
    """``[(M_i, C_i, z_i)]`` whose responses sum to ``Cz expm(M t) z0``: ``M`` split by a
    sorted real Schur form and a Sylvester equation at the widest gap (ratio >= 10) in the
    moduli of its eigenvalues, into the slow part (with the input's generator) and the
    fast part. Each part is propagated on its own, so the slow part's exponentials have
    norm |slow| t instead of |fast| t (their rounding, eps ||M t||, reached 5e-11 of the
    peak for a stiff user ss driven near resonance). One part where there is no such gap
    or the split would be ill conditioned."""
    ev = np.sort(np.abs(np.linalg.eigvals(M)))
    top = float(ev[-1]) if len(ev) else 0.0
    best, r = 10.0, None
    for lo, hi in zip(ev[:-1], ev[1:]):
        if lo > 1e-12 * top and hi / lo >= best:
            best, r = hi / lo, float(np.sqrt(lo * hi))
    if r is None:
        return [(M, Cz, z0)]
    try:
        Tm, Z, k = sla.schur(M, output="real", sort=lambda re, im: np.hypot(re, im) <= r)
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - reordering failure
        return [(M, Cz, z0)]
    n = M.shape[0]
    if k in (0, n):
        return [(M, Cz, z0)]
    T11, T12, T22 = Tm[:k, :k], Tm[:k, k:], Tm[k:, k:]
    try:
        X = sla.solve_sylvester(T11, -T22, -T12)
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover
        return [(M, Cz, z0)]
    if not np.all(np.isfinite(X)) or float(np.max(np.abs(X), initial=0.0)) > 1e6:
        return [(M, Cz, z0)]
    zz = Z.T @ z0
    cz = Cz @ Z
    return [(T11, cz[:, :k], zz[:k] - X @ zz[k:]), (T22, cz[:, :k] @ X + cz[:, k:], zz[k:])]


def _exact_uniform(M, Cz, z0, T, N):
    return sum(_uniform_part(Mi, Ci, zi, T, N) for Mi, Ci, zi in _split_stiff(M, Cz, z0))


def _exact_grid(M, Cz, z0, t):
    return sum(_grid_part(Mi, Ci, zi, t) for Mi, Ci, zi in _split_stiff(M, Cz, z0))


def _uniform_part(M, Cz, z0, T, N):
    from .kernels import ss_filter

    Phi = np.ascontiguousarray(sla.expm(M * T))
    q = len(z0)
    Y = np.empty((N, Cz.shape[0]))
    B0 = np.zeros((q, 1))
    D0 = np.zeros((Cz.shape[0], 1))
    Cz = np.ascontiguousarray(Cz)
    for start in range(0, N, ANCHOR):
        stop = min(start + ANCHOR, N)
        z = z0 if start == 0 else sla.expm(M * (start * T)) @ z0
        y, _, _ = ss_filter(Phi, B0, Cz, D0, np.zeros((stop - start, 1)), np.ascontiguousarray(z, dtype=float))
        Y[start:stop] = y
    return Y


def _grid_part(M, Cz, z0, t):
    Z = np.empty((len(t), len(z0)))
    z = z0.copy()
    tprev = 0.0
    cache: dict[float, np.ndarray] = {}
    for k, tk in enumerate(t):
        h = tk - tprev
        if h:
            key = round(h, 15)
            if key not in cache:
                cache[key] = sla.expm(M * h)
            z = cache[key] @ z
        Z[k] = z
        tprev = tk
    return Z @ Cz.T


def _exact_sampled(system: LTISystem, sigs: list[Signal], t: np.ndarray) -> np.ndarray:
    """Exact response to piecewise-linear inputs, propagated over every breakpoint."""
    n, m = system.order, system.n_inputs
    bps = [np.asarray(s.breakpoints) for s in sigs if isinstance(s, Sampled)]
    for s in sigs:
        if not isinstance(s, Sampled) and s.generator() is None:
            raise ValueError(f"no exact reference for the input {s.label!r}")
    if any(not isinstance(s, Sampled) for s in sigs):
        raise ValueError(
            "an exact reference for a mix of sampled and analytic inputs is not supported; "
            "sample the analytic ones (sdpkit.sampled) or use method='rk4'"
        )
    grid = np.unique(np.concatenate([t, *bps, [0.0]]))
    grid = grid[(grid >= 0) & (grid <= t[-1])]
    # augmented block for linear input over an interval: [x; u0; du]
    Ma = np.zeros((n + 2 * m, n + 2 * m))
    Ma[:n, :n] = system.A
    Ma[:n, n:n + m] = system.B
    Ma[n:n + m, n + m:] = np.eye(m)
    cache: dict[float, np.ndarray] = {}
    x = np.zeros(n)
    want = {float(v): i for i, v in enumerate(t)}
    Y = np.empty((len(t), system.n_outputs))
    for j, tj in enumerate(grid):
        u_now = np.array([s(tj) for s in sigs]).reshape(m)
        if tj in want:
            Y[want[tj]] = system.C @ x + system.D @ u_now
        if j + 1 < len(grid):
            h = grid[j + 1] - tj
            u_next = np.array([s(grid[j + 1]) for s in sigs]).reshape(m)
            key = round(h, 15)
            if key not in cache:
                cache[key] = sla.expm(Ma * h)[:n]
            E = cache[key]
            x = E[:, :n] @ x + E[:, n:n + m] @ u_now + E[:, n + m:] @ ((u_next - u_now) / h)
    return Y


def reference(
    system: Any,
    signal: Signal | Sequence[Signal],
    t: Any = None,
    *,
    T: float | None = None,
    t_final: float | None = None,
    method: str = "exact",
    substeps: int = 10,
    states: bool = False,
) -> Response:
    """The response of a continuous system to an input, at the instants ``t``.

    Give either ``t`` (increasing times from 0) or ``T`` and ``t_final`` (the grid
    ``0, T, ..., t_final``). ``method="exact"`` (default) uses the augmented matrix
    exponential; ``method="rk4"`` is the report's "ideal" (classical RK4 with
    ``substeps`` steps per interval, the input evaluated where RK4 needs it).
    ``states=True`` also returns the exact states ``x`` of the system as given (inputs
    with a linear generator, exact method; on a uniform grid by :func:`uniform_states`'s
    blocked propagation).
    """
    sys = as_system(system)
    sigs = _signals_for(sys, signal)
    if method not in REFERENCE_METHODS:
        raise ValueError(f"unknown reference method {method!r}; valid: {', '.join(REFERENCE_METHODS)}")
    if t is None:
        if T is None or t_final is None:
            raise ValueError("give the times t, or both the sampling period T and t_final")
        t = time_grid(T, t_final)
        uniform: float | None = float(T)
    else:
        t = np.asarray(t, dtype=float).ravel()
        if t.size == 0:
            raise ValueError("the time vector t is empty")
        if not np.all(np.isfinite(t)) or t[0] < 0 or np.any(np.diff(t) <= 0):
            raise ValueError("the times t must be finite, start at t >= 0 and increase strictly")
        d = np.diff(t)
        uniform = float(d[0]) if d.size and t[0] == 0 and np.allclose(d, d[0], rtol=1e-12, atol=0) else None
    u = np.column_stack([s(t) for s in sigs])
    label = " , ".join(s.label for s in sigs)
    if getattr(sys, "has_delay", False):  # each input's path at t - tau (sdpkit.delays)
        from .delays import reference_delayed

        y = reference_delayed(sys, sigs, t, method, int(substeps))
    elif method == "rk4":
        y = _rk4_ideal(sys, sigs, t, int(substeps))
    elif (yc := _closed_form(sys, sigs, t)) is not None:
        y = yc
    else:
        aug = _augmented(sys, sigs)
        if aug is None:
            y = _exact_sampled(sys, sigs, t)
        else:
            M, Cz, z0 = aug
            if uniform is not None:
                y = _exact_uniform(M, Cz, z0, uniform, len(t))
            else:
                y = _exact_grid(M, Cz, z0, t)
    if sys.n_outputs == 1:
        y = y.reshape(-1)
    if sys.n_inputs == 1:
        u = u.reshape(-1)
    if not np.all(np.isfinite(y)):
        raise ValueError("the exact response overflowed (an unstable system over too long a horizon)")
    x = _exact_states(sys, sigs, t, uniform, method) if states else None
    return Response(t=t, y=y, u=u, label=label, method=method, x=x)


def _rk4_ideal(sys: LTISystem, sigs: list[Signal], t: np.ndarray, substeps: int) -> np.ndarray:
    if substeps < 1:
        raise ValueError(f"substeps must be >= 1, got {substeps}")
    from .integration import REGISTRY, RungeKutta
    from .integration._linear import rk_linear_maps as linear_rk_maps

    tab = REGISTRY["rk4"]
    assert isinstance(tab, RungeKutta)
    n = sys.order
    Y = np.empty((len(t), sys.n_outputs))
    x = np.zeros(n)
    cache: dict[float, tuple] = {}
    for k, tk in enumerate(t):
        uk = np.array([s(tk) for s in sigs]).reshape(-1)
        Y[k] = sys.C @ x + sys.D @ uk
        if k + 1 < len(t):
            h = (t[k + 1] - tk) / substeps
            key = round(h, 15)
            if key not in cache:
                cache[key] = linear_rk_maps(sys.A, sys.B, h, tab)
            Phi, gammas = cache[key]
            for j in range(substeps):
                tj = tk + j * h
                xn = Phi @ x
                for c, G in gammas:
                    xn = xn + G @ np.array([s(tj + c * h) for s in sigs]).reshape(-1)
                x = xn
    return Y


# ---------------------------------------------------------------- exact states


def _exact_states(sys: LTISystem, sigs: list[Signal], t: np.ndarray, uniform: float | None, method: str) -> np.ndarray:
    if method != "exact" or getattr(sys, "has_delay", False):
        raise ValueError("states=True needs method='exact' and a system without delays")
    gens = [s.generator() for s in sigs]
    if any(g is None for g in gens):
        raise ValueError("states=True needs inputs with a linear generator (step, ramp, sine, polynomial)")
    n = sys.order
    F = sla.block_diag(*[g[0] for g in gens])  # type: ignore[index]
    H = sla.block_diag(*[g[1] for g in gens])  # type: ignore[index]
    q = F.shape[0]
    M = np.zeros((n + q, n + q))
    M[:n, :n] = sys.A
    M[:n, n:] = sys.B @ H
    M[n:, n:] = F
    z0 = np.concatenate([np.zeros(n), *[g[2] for g in gens]])  # type: ignore[index]
    if uniform is not None:
        Z = _blocked(M, z0, uniform, len(t))
    else:
        Z = _exact_grid(M, np.eye(n + q), z0, t)
    x = np.ascontiguousarray(Z[:, :n])
    if not np.all(np.isfinite(x)):
        raise ValueError("the exact states overflowed (an unstable system over too long a horizon)")
    return x


#: block length of :func:`uniform_states`' two-level propagation
BLOCK = 256


def _powers(Phi: np.ndarray, L: int) -> np.ndarray:
    P = np.empty((L, *Phi.shape))
    P[0] = np.eye(Phi.shape[0])
    for i in range(1, L):
        P[i] = Phi @ P[i - 1]
    return P


def _blocked(M: np.ndarray, z0: np.ndarray, T: float, N: int) -> np.ndarray:
    """``z(k T) = expm(M k T) z0``, k < N, by two levels of blocks: ``k = (s L + j) L + i``
    gives ``Phi**i Q**j S_s`` (``Phi = expm(M T)``, ``Q = expm(M L T)``,
    ``S_s = expm(M s L**2 T) z0``, L = :data:`BLOCK`): every power formed by at most L
    products (error ~ 2 L eps), one ``expm`` per L**2 steps, all anchors at once."""
    L = BLOCK
    P = _powers(sla.expm(M * T), min(L, N))
    n_blocks = -(-N // L)
    Qp = _powers(sla.expm(M * (L * T)), min(L, n_blocks))
    n_super = -(-n_blocks // L)
    S = np.array([z0 if s == 0 else sla.expm(M * (s * L * L * T)) @ z0 for s in range(n_super)])
    anchors = np.einsum("jab,sb->sja", Qp, S).reshape(-1, M.shape[0])[:n_blocks]
    return np.einsum("lab,jb->jla", P, anchors).reshape(-1, M.shape[0])[:N]


def uniform_states(A: Any, B: Any, u: Any, T: float, n_steps: int, x0: Any = None) -> np.ndarray:
    """Exact states ``x(k T)``, k = 0..n_steps, of ``x' = A x + B u`` for a constant input
    ``u`` (a step applied at t = 0: a number, or one per input) from ``x0`` (default 0).

    The augmented exponential ``d/dt [x; w] = [[A, B], [0, 0]] [x; w]`` propagated by the
    two-level blocks of :func:`reference`'s uniform states (float64; within about 1e-14
    relative of a 30-digit solution at 10**5 steps, one to two orders of magnitude faster
    than stepping on long grids). This is the word-length study's exact reference.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    n, m = B.shape
    if A.shape != (n, n):
        raise ValueError(f"A must be {n} x {n} (B has {n} rows), got shape {A.shape}")
    amp = np.broadcast_to(np.asarray(u, dtype=float).reshape(-1), (m,))
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    x0v = np.zeros(n) if x0 is None else np.asarray(x0, dtype=float).reshape(n)
    z0 = np.concatenate([x0v, amp])
    return np.ascontiguousarray(_blocked(M, z0, float(T), int(n_steps) + 1)[:, :n])
