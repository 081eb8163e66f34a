"""The start-up of multistep models, compiled, over lanes (one run is one lane).

A multistep model (``model.history``) starts its history as ``simulate(startup=)`` says
(docs/integration.md): ``"rk4"`` / ``"euler"`` take the first ``H`` frames on the
continuous plant ``x' = A x + B u`` (classical RK4 through the held-input map
``x+ = Phi x + sum_c G_c u`` of :func:`sdpkit.integration._linear.rk_linear_maps`, or
forward Euler), with outputs ``y = C x + D u``; the model state is then built from the
states and derivatives so computed (``xd = h - B1 u``); ``"zero"`` / ``"repeat"`` build
it at frame 0 from ``f = 0`` / ``f = A x(0) + B u(0)``.

The arithmetic is that of the exported C start-up (:mod:`sdpkit.codegen._startup`), term
for term: every sum runs left to right over the nonzero entries, starting at its first
term (``0.0`` when there is none), ``G_c u`` terms added stage by stage onto ``Phi x``,
``xd_i = h_i + (-B1_ij) u_j``; no fused multiply-add. ``DiscreteModel.simulate``, a
:class:`~sdpkit._stepping.Stepper`, a batch of lanes (:mod:`sdpkit.batch`) and the exported
code therefore agree to the last bit in the start-up frames.

Arrays carry the lanes last: states ``(n, b)``, inputs ``(F, m, b)``.
"""

from __future__ import annotations

import weakref
from typing import Any

import numpy as np
from numba import njit

from .kernels import LIMIT

__all__ = ["StartupMaps", "build_state", "maps_of", "run_frames"]


@njit(cache=True, fastmath=False)
def _frames(M, p, n, m, q, T, rk, X, U, Ust, Y, XS, FS):  # pragma: no cover - compiled
    """F frames from the plant states X (n, b): Y (F, p, b) the outputs, FS (F, n, b) the
    derivatives f(k), XS (F, n, b) the states x(k + 1). ``M`` ((p + 2 n), n + q m): the
    rows ``[C D 0]``, ``[A B 0]`` and, for RK4, ``[Phi G_1 .. G_q]``. Ust (F, q, m, b):
    the input each stage of RK4 sees. Returns per lane whether a state left
    [-LIMIT, LIMIT]. One lane at a time, scalar (a few frames: compiled small and quick)."""
    F, b = U.shape[0], X.shape[1]
    bad = np.zeros(b, dtype=np.bool_)
    x = np.empty(n)
    xn = np.empty(n)
    fk = np.empty(n)
    for l in range(b):
        for i in range(n):
            x[i] = X[i, l]
            if not (abs(x[i]) <= LIMIT):
                bad[l] = True
        for k in range(F):
            for i in range(p + n):  # y = C x + D u, f = A x + B u: one sum each, left to right
                acc = 0.0
                started = False
                for j in range(n + m):
                    c = M[i, j]
                    if c != 0.0:
                        v = c * (x[j] if j < n else U[k, j - n, l])
                        acc = acc + v if started else v
                        started = True
                if i < p:
                    Y[k, i, l] = acc
                else:
                    fk[i - p] = acc
                    FS[k, i - p, l] = acc
            for i in range(n):
                if rk:  # Phi x, then stage by stage G_c u onto it
                    r = p + n + i
                    acc = 0.0
                    started = False
                    for j in range(n):
                        c = M[r, j]
                        if c != 0.0:
                            v = c * x[j]
                            acc = acc + v if started else v
                            started = True
                    for g in range(q):
                        for j in range(m):
                            c = M[r, n + g * m + j]
                            if c != 0.0:
                                acc = acc + c * Ust[k, g, j, l]
                    xn[i] = acc
                else:
                    xn[i] = x[i] + T * fk[i]
                if not (abs(xn[i]) <= LIMIT):
                    bad[l] = True
                XS[k, i, l] = xn[i]
            for i in range(n):
                x[i] = xn[i]
    return bad


def _sum_lanes(parts, rows: int, b: int) -> np.ndarray:
    """``sum_j M[i, j] V[j, l]`` over the (M, V) parts in order, left to right over the
    nonzero entries, each sum starting at its first term (0.0 when there is none); rows
    and lanes at once (elementwise IEEE operations, no fused multiply-add)."""
    acc = np.zeros((rows, b))
    started = np.zeros(rows, dtype=bool)
    for M, V in parts:
        for j in range(M.shape[1]):
            c = M[:, j]
            nz = c != 0.0
            if not nz.any():
                continue
            prod = c[nz, None] * V[j][None, :]
            go = started[nz]
            acc[nz] = np.where(go[:, None], acc[nz] + prod, prod)
            started |= nz
    return acc


#: the maps of each (frozen) model, per start-up: a memo of a pure function of the model,
#: dropped with the model
_MAPS: "weakref.WeakKeyDictionary[Any, dict[str, StartupMaps]]" = weakref.WeakKeyDictionary()


def maps_of(model, startup: str) -> "StartupMaps":
    """The start-up maps of ``model`` for ``startup`` (made once per model)."""
    per = _MAPS.get(model)
    if per is None:
        per = _MAPS.setdefault(model, {})
    if startup not in per:
        per[startup] = StartupMaps(model, startup)
    return per[startup]


class StartupMaps:
    """The plant of a multistep model and, for RK4, its held-input step maps."""

    def __init__(self, model, startup: str):
        from . import integration as integ
        from ._stepping import _plant
        from .integration._linear import rk_linear_maps

        A, B, C, D = (np.ascontiguousarray(np.asarray(M, dtype=float)) for M in _plant(model))
        lay = model.history
        self.A, self.B, self.C, self.D = A, B, C, D
        self.T = float(model.T)
        self.rk = startup == "rk4"
        self.cs: list[float] = []
        n, m = A.shape[0], B.shape[1]
        if self.rk:
            rk4 = integ.REGISTRY["rk4"]
            assert isinstance(rk4, integ.RungeKutta)
            Phi, gammas = rk_linear_maps(A, B, self.T, rk4)
            self.Phi = np.ascontiguousarray(Phi, dtype=float)
            self.cs = [float(c) for c, _ in gammas]
            self.G = np.ascontiguousarray(np.stack([np.asarray(Gc, dtype=float) for _, Gc in gammas]))
        else:
            self.Phi = np.zeros((n, n))
            self.G = np.zeros((0, n, m))
        self.B1 = np.ascontiguousarray(np.asarray(lay.B1, dtype=float).reshape(model.order, m))
        self.P, self.Q = int(lay.past_states), int(lay.past_derivatives)
        q = self.G.shape[0]
        p = C.shape[0]
        M = np.zeros((p + 2 * n, n + max(q, 1) * m))
        M[:p, :n], M[:p, n:n + m] = C, D
        M[p:p + n, :n], M[p:p + n, n:n + m] = A, B
        if self.rk:
            M[p + n:, :n] = self.Phi
            for g in range(q):
                M[p + n:, n + g * m:n + (g + 1) * m] = self.G[g]
        self.M = M


def run_frames(maps: StartupMaps, X: np.ndarray, U: np.ndarray, Ust: np.ndarray | None = None):
    """``(Y (F, p, b), XS (F, n, b), FS (F, n, b), bad (b,))``: F start-up frames from the
    plant states X (n, b) under the inputs U (F, m, b) (``Ust`` (F, q, m, b): each RK4
    stage's input, default the held U)."""
    F, m, b = U.shape
    n, p = maps.A.shape[0], maps.C.shape[0]
    q = maps.G.shape[0]
    if Ust is None:
        Ust = np.broadcast_to(U[:, None], (F, q, m, b))
    Y = np.empty((F, p, b))
    XS = np.empty((F, n, b))
    FS = np.empty((F, n, b))
    # small arrays (a few frames): copies, writable and contiguous, so one compiled variant
    bad = _frames(maps.M, p, n, m, q, maps.T, maps.rk, np.array(X, dtype=float, order="C"),
                  np.array(U, dtype=float, order="C"), np.array(Ust, dtype=float, order="C"), Y, XS, FS)
    return Y, XS, FS, bad


def build_state(maps: StartupMaps, startup: str, XS: np.ndarray, FS: np.ndarray, k: int, u: np.ndarray) -> np.ndarray:
    """The model states (order, b) at frame ``k`` from XS (k + 1, n, b) = x(0..k) and FS
    (k, n, b) = f(0..k-1), u (m, b) = u(k): ``xd = h - B1 u`` with ``h = [x(k), ..,
    x(k - P), f(k - 1), .., f(k - Q)]`` (x(0) and 0 before the start); for "zero" /
    "repeat" at k = 0, ``x(-j) = x(0) - j T f0`` and ``f(-j) = f0`` with f0 = 0 /
    ``A x(0) + B u(0)``. Elementwise over the lanes, the exported C's order."""
    n, b = XS.shape[1], XS.shape[2]
    P, Q, T = maps.P, maps.Q, maps.T
    u = np.asarray(u, dtype=float).reshape(-1, b)
    if startup in ("zero", "repeat") and k == 0:
        x0 = XS[0]
        f0 = _sum_lanes([(maps.A, x0), (maps.B, u)], n, b) if startup == "repeat" else np.zeros((n, b))
        rows = [x0] + [x0 - (j * T) * f0 for j in range(1, P + 1)] + [f0] * Q
    else:
        FSr = np.asarray(FS).reshape(-1, n, b)
        rows = [XS[max(k - j, 0)] for j in range(P + 1)] + [FSr[k - q] if k - q >= 0 else np.zeros((n, b))
                                                            for q in range(1, Q + 1)]
    h = np.concatenate(rows)
    xd = np.zeros((maps.B1.shape[0], b))
    xd[:h.shape[0]] = h
    started = np.arange(xd.shape[0]) < h.shape[0]
    for j in range(u.shape[0]):  # xd_i = h_i + (-B1_i0) u_0 + (-B1_i1) u_1 + ...
        c = -maps.B1[:, j]
        nz = c != 0.0
        prod = c[nz, None] * u[j][None, :]
        xd[nz] = np.where(started[nz, None], xd[nz] + prod, prod)
        started |= nz
    return xd
