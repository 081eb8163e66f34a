"""Transport delays: input and output delays of continuous systems, their exact
discretization, the documented approximations, and exact delayed references.

A continuous system carries ``input_delay`` (one delay in seconds per input) and
``output_delay`` (one per output): ``y_i(t) = sum_j G_ij(s) e^{-s (tau_in_j + tau_out_i)}
u_j``, every signal zero before t = 0. Give them with ``tf(..., delay=...)``,
``zpk(..., delay=...)``, ``ss(..., delay=..., output_delay=...)`` or
:func:`with_delay`. (Internal delays, a delay inside a feedback loop, are
:class:`sdpkit.delay_loops.DelayLoop`.)

**Exact discretization** (``zoh``, ``foh``, ``impulse``; the modified z-transform, as
MATLAB's ``c2d`` does): a total delay ``tau = m T + f`` (``0 <= f < T``) of one input is
split into the integer part, realized as ``m`` (or ``m + 1``) shift-register states (poles
at z = 0), and the fraction, absorbed exactly into the input matrices. Over a frame
``[kT, (k+1)T)`` the delayed held input is ``u[k-m-1]`` on ``[kT, kT+f)`` and ``u[k-m]``
after, so

    zoh:  x[k+1] = Phi x[k] + e^{A (T-f)} Gamma(f) u[k-m-1] + Gamma(T-f) u[k-m]

with ``Gamma(L) = int_0^L e^{A s} ds B``; the triangle hold splits its two linear pieces
the same way (three input samples), impulse invariance samples ``T h(kT - tau)``. The
result is exact at the sampling instants for held (zoh), piecewise-linear (foh) inputs
and the impulse response (tests: closed forms in mpmath).

**Approximations** (every other method, including ``tustin`` and ``matched``): the
method discretizes the delay-free system and the delay, ``D = tau/T`` samples, is put in
series on the input: rounded to the nearest integer ``z^-round(D)`` (MATLAB's default;
a ``UserWarning`` says so when D is fractional) or, with the option
``thiran_order=N``, the integer part ``z^-k`` and a Thiran all-pass of order
``N' = min(N, ceil(D))`` for the remaining ``D - k`` in ``(N'-1, N']`` samples
(maximally flat group delay; T. Laakso et al., "Splitting the unit delay", IEEE SP
Magazine 13(1), 1996). Methods that evaluate the input inside the step (Runge-Kutta) are
refused for delayed systems.

**Frame delay** (:func:`add_frame_delay`, ``discretize(..., frame_delay=k, phase_at=w)``,
``sweep(..., frame_delay=k)``): the discrete model's output used k frames late, the
computation delay of a real-time simulator, with the phase error at a frequency of
interest.

**Exact references**: the response of each input's path is the delay-free exact
response at ``t - tau`` (zero before), summed over the inputs.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from collections.abc import Mapping
from typing import Any

import numpy as np

from ._lazy import sla  # scipy.linalg, imported on first use (about 0.4 s)

__all__ = ["DELAY_EXACT_METHODS", "add_frame_delay", "delay_free", "discretize_delayed", "frame_delay_phase", "has_delay",
           "reference_delayed", "thiran", "with_delay"]

DELAY_EXACT_METHODS = ("zoh", "foh", "impulse")
_INT_TOL = 1e-9  # a delay within 1e-9 samples of an integer is that integer


def _delay_vector(v: Any, count: int, what: str) -> np.ndarray | None:
    if v is None:
        return None
    if isinstance(v, bool):
        raise ValueError(f"{what} must be a time in seconds >= 0, got {v!r}")  # noqa: TRY004
    try:
        a = np.atleast_1d(np.asarray(v, dtype=float)).ravel()
    except (TypeError, ValueError):
        raise ValueError(f"{what} must be a time in seconds >= 0 (or one per channel), got {v!r}") from None
    if a.size == 1:
        a = np.full(count, float(a[0]))
    if a.size != count:
        raise ValueError(f"{what} needs one delay per channel ({count}), got {a.size}")
    if not np.all(np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{what} must be finite times in seconds >= 0, got {a.tolist()}")
    if not np.any(a > 0):
        return None
    return a


def with_delay(system: Any, input_delay: Any = None, output_delay: Any = None):
    """``system`` with input delays (s, one per input or one for all) and output delays
    (one per output) added to the ones it has."""
    from .systems import as_system

    sys = as_system(system)
    di = _delay_vector(input_delay, sys.n_inputs, "input delay")
    do = _delay_vector(output_delay, sys.n_outputs, "output delay")
    if di is not None and getattr(sys, "input_delay", None) is not None:
        di = di + sys.input_delay
    if do is not None and getattr(sys, "output_delay", None) is not None:
        do = do + sys.output_delay
    kw: dict[str, Any] = {}
    if di is not None:
        kw["input_delay"] = di
    if do is not None:
        kw["output_delay"] = do
    return dataclasses.replace(sys, **kw) if kw else sys


def has_delay(sys: Any) -> bool:
    return getattr(sys, "input_delay", None) is not None or getattr(sys, "output_delay", None) is not None


def delay_free(sys: Any):
    """The same system without its delays."""
    if not has_delay(sys):
        return sys
    return dataclasses.replace(sys, input_delay=None, output_delay=None)


def _total_delays(sys) -> list[tuple[np.ndarray, np.ndarray]]:
    """Groups of outputs with one output delay: (rows, per-input total delay)."""
    di = sys.input_delay if sys.input_delay is not None else np.zeros(sys.n_inputs)
    do = sys.output_delay if sys.output_delay is not None else np.zeros(sys.n_outputs)
    groups = []
    for v in np.unique(do):
        rows = np.flatnonzero(do == v)
        groups.append((rows, di + v))
    return groups


def _split(tau: float, T: float) -> tuple[int, float]:
    """tau = m T + f with 0 <= f < T (f = 0 within _INT_TOL samples of an integer)."""
    D = tau / T
    m = math.floor(D + _INT_TOL)
    f = (D - m) * T
    if f < _INT_TOL * T:
        f = 0.0
    return m, f


# ---- exact hold discretization ----------------------------------------------------------------------
def _hold_blocks(A: np.ndarray, B: np.ndarray, L: float):
    """(e^{A L}, P0, P1): the state change over a segment of length L under an input that is
    linear from a at its start to b at its end is ``P0 a + P1 (b - a)``... returned as
    e^{AL}, G_const = int_0^L e^{A(L-s)} B ds and G_ramp = int_0^L e^{A(L-s)} B s/L ds."""
    n, m = B.shape
    if L == 0:
        return np.eye(n), np.zeros((n, m)), np.zeros((n, m))
    em = np.zeros((n + 2 * m, n + 2 * m))
    em[:n, :n] = A * L
    em[:n, n:n + m] = B * L
    em[n:n + m, n + m:] = np.eye(m)
    ms = sla.expm(em)
    return ms[:n, :n], ms[:n, n:n + m], ms[:n, n + m:]


def _exact_terms(A, B, C, D, T, method, taus):
    """G[j], H[j] (j >= -1): x[k+1] = Phi x[k] + sum_j G_j u[k-j], y = C x + sum_j H_j u[k-j]."""
    n, m = B.shape
    p = C.shape[0]
    Phi = sla.expm(A * T)
    G: dict[int, np.ndarray] = {}
    H: dict[int, np.ndarray] = {}

    def add(dct, j, i, vec, rows):
        if j not in dct:
            dct[j] = np.zeros((rows, m))
        dct[j][:, i] += vec

    for i in range(m):
        b = B[:, [i]]
        d = D[:, i]
        mi, f = _split(float(taus[i]), T)
        if method == "zoh":
            E2, g2, _ = _hold_blocks(A, b, T - f)
            add(G, mi, i, g2[:, 0], n)
            if f > 0:
                _, g1, _ = _hold_blocks(A, b, f)
                add(G, mi + 1, i, (E2 @ g1)[:, 0], n)
                add(H, mi + 1, i, d, p)
            else:
                add(H, mi, i, d, p)
        elif method == "foh":
            r = f / T
            E2, c2, l2 = _hold_blocks(A, b, T - f)
            # second piece: from u[k-m] to v((k+1)T) = r u[k-m] + (1-r) u[k-m+1]
            # contribution (c2 - l2) a + l2 b
            add(G, mi, i, ((c2 - l2) + l2 * r)[:, 0], n)
            add(G, mi - 1, i, (l2 * (1 - r))[:, 0], n)
            if f > 0:
                _, c1, l1 = _hold_blocks(A, b, f)
                # first piece: from v(kT) = r u[k-m-1] + (1-r) u[k-m] to u[k-m]
                a1 = E2 @ (c1 - l1)
                b1 = E2 @ l1
                add(G, mi + 1, i, (a1 * r)[:, 0], n)
                add(G, mi, i, (a1 * (1 - r) + b1)[:, 0], n)
                add(H, mi + 1, i, d * r, p)
                add(H, mi, i, d * (1 - r), p)
            else:
                add(H, mi, i, d, p)
        elif method == "impulse":
            if f > 0:
                E2 = sla.expm(A * (T - f))
                add(G, mi, i, (T * E2 @ b)[:, 0], n)
            else:
                add(G, mi, i, (T * Phi @ b)[:, 0], n)
                add(H, mi, i, (T * C @ b)[:, 0], p)
        else:  # pragma: no cover - guarded by the caller
            raise ValueError(method)
    return Phi, G, H


def _fir_input_ss(Phi, G, H, C, m):
    """The state space of x[k+1] = Phi x + sum_j G_j u[k-j], y = C x + sum_j H_j u[k-j]
    (j >= -1), with shift registers u_i[k-1..k-J_i] and, for j = -1, x~ = x - G_{-1} u."""
    n = Phi.shape[0]
    p = C.shape[0]
    J = [0] * m
    for dct in (G, H):
        for j, M in dct.items():
            for i in range(m):
                if j > J[i] and np.any(M[:, i] != 0):
                    J[i] = j
    nr = sum(J)
    N = n + nr
    A = np.zeros((N, N))
    Bm = np.zeros((N, m))
    Cm = np.zeros((p, N))
    Dm = np.zeros((p, m))
    A[:n, :n] = Phi
    Cm[:, :n] = C
    Gm1 = G.get(-1, np.zeros((n, m)))
    Bm[:n] = G.get(0, np.zeros((n, m))) + Phi @ Gm1
    Dm[:] = H.get(0, np.zeros((p, m))) + C @ Gm1
    off = n
    for i in range(m):
        for j in range(1, J[i] + 1):
            col = off + j - 1
            if j in G:
                A[:n, col] = G[j][:, i]
            if j in H:
                Cm[:, col] = H[j][:, i]
            if j == 1:
                Bm[col, i] = 1.0
            else:
                A[col, col - 1] = 1.0
        off += J[i]
    return A, Bm, Cm, Dm


# ---- the delay filters of the approximations ---------------------------------------------------------
def thiran(D: float, order: int) -> tuple[np.ndarray, np.ndarray]:
    """Thiran all-pass approximating a delay of ``D`` samples, order ``order``: (num, den),
    descending powers of z, ``den[0] = 1``; ``num`` is ``den`` reversed. Needs D > order - 1
    (stability)."""
    N = int(order)
    if N < 1:
        raise ValueError(f"the Thiran order must be >= 1, got {order}")
    if not D > N - 1:
        raise ValueError(f"a Thiran filter of order {N} needs a delay above {N - 1} samples, got {D}")
    a = np.empty(N + 1)
    for k in range(N + 1):
        prod = 1.0
        for i in range(N + 1):
            prod *= (D - N + i) / (D - N + k + i)
        a[k] = (-1) ** k * math.comb(N, k) * prod
    return a[::-1].copy(), a


def _delay_filter(Dsamp: float, thiran_order: int, note: list[str]):
    """A SISO discrete (A, B, C, D) delaying by Dsamp samples (rounded or Thiran)."""
    k_near = math.floor(Dsamp + 0.5)  # halves round up, as MATLAB
    if abs(Dsamp - k_near) <= _INT_TOL or thiran_order <= 0:
        if abs(Dsamp - k_near) > _INT_TOL:
            note.append(f"{Dsamp:.6g} samples rounded to {k_near}")
        return _shift(k_near)
    Nt = min(int(thiran_order), math.ceil(Dsamp - _INT_TOL))
    k = math.ceil(Dsamp - _INT_TOL) - Nt
    num, den = thiran(Dsamp - k, Nt)
    import scipy.signal as sig

    a, b, c, d = sig.tf2ss(num, den)
    note.append(f"{Dsamp:.6g} samples as z^-{k} and a Thiran all-pass of order {Nt}")
    if k == 0:
        return a, b, c, d
    sa, sb, sc, sd = _shift(k)
    return _series((sa, sb, sc, sd), (a, b, c, d))


def _shift(k: int):
    if k == 0:
        return np.zeros((0, 0)), np.zeros((0, 1)), np.zeros((1, 0)), np.ones((1, 1))
    A = np.diag(np.ones(k - 1), -1)
    B = np.zeros((k, 1))
    B[0, 0] = 1.0
    C = np.zeros((1, k))
    C[0, -1] = 1.0
    return A, B, C, np.zeros((1, 1))


def _series(first, second):
    """first then second (second's input is first's output)."""
    a1, b1, c1, d1 = first
    a2, b2, c2, d2 = second
    n1, n2 = a1.shape[0], a2.shape[0]
    A = np.zeros((n1 + n2, n1 + n2))
    A[:n1, :n1] = a1
    A[n1:, :n1] = b2 @ c1
    A[n1:, n1:] = a2
    B = np.vstack([b1, b2 @ d1])
    C = np.hstack([d2 @ c1, c2])
    return A, B, C, d2 @ d1


def _blockdiag_filters(filters):
    As = [f[0] for f in filters]
    A = sla.block_diag(*As) if any(a.size for a in As) else np.zeros((0, 0))
    n = A.shape[0]
    m = len(filters)
    B = np.zeros((n, m))
    C = np.zeros((m, n))
    D = np.zeros((m, m))
    off = 0
    for i, (a, b, c, d) in enumerate(filters):
        q = a.shape[0]
        B[off:off + q, i] = b[:, 0]
        C[i, off:off + q] = c[0]
        D[i, i] = d[0, 0]
        off += q
    return A, B, C, D


def _stack_groups(parts, p, m):
    """Outputs of several (rows, A, B, C, D) parts with the same inputs, states side by side."""
    A = sla.block_diag(*[q[1] for q in parts]) if parts else np.zeros((0, 0))
    B = np.vstack([q[2] for q in parts])
    N = A.shape[0]
    C = np.zeros((p, N))
    D = np.zeros((p, m))
    off = 0
    for rows, a, _, c, d in parts:
        q = a.shape[0]
        C[rows, off:off + q] = c
        D[rows] = d
        off += q
    return A, B, C, D


def discretize_delayed(sys, T: float, method, options: Mapping[str, Any]):
    """The registry's discretization of a delayed system (``method`` a registry Method)."""
    from .model import DiscreteModel

    opts = dict(options)
    thiran_order = opts.pop("thiran_order", 0)
    if isinstance(thiran_order, bool) or float(thiran_order) != int(float(thiran_order)) or thiran_order < 0:
        raise ValueError(f"thiran_order must be a whole number >= 0 (0: round the delay), got {thiran_order!r}")
    thiran_order = int(thiran_order)
    free = delay_free(sys)
    groups = _total_delays(sys)
    m, p = sys.n_inputs, sys.n_outputs
    note: list[str] = []
    if method.name in DELAY_EXACT_METHODS:
        if method.name == "impulse" and not np.allclose(free.D, 0):
            raise ValueError("the impulse method needs a strictly proper system (D = 0)")
        resolved = method.resolve_options(T, opts)
        parts = []
        for rows, taus in groups:
            Phi, G, H = _exact_terms(free.A, free.B, free.C[rows], free.D[rows], T, method.name, taus)
            a, b, c, d = _fir_input_ss(Phi, G, H, free.C[rows], m)
            parts.append((rows, a, b, c, d))
        A, B, C, D = _stack_groups(parts, p, m)
        info = {"delays": "exact (modified z-transform)"}
    else:
        if method.name in ("rk2", "rk2-midpoint", "rk3", "rk4") or getattr(method, "family", "") == "runge-kutta":
            raise ValueError(f"method {method.name!r} evaluates the input inside the step; it cannot take a transport "
                             "delay. Use a z-form method (zoh, foh, tustin, ...)")
        resolved = method.resolve_options(T, opts)
        base = method.build(free, T, resolved)
        if base.stages:
            raise ValueError(f"method {method.name!r} evaluates the input inside the step; it cannot take a transport "
                             "delay. Use a z-form method (zoh, foh, tustin, ...)")
        parts = []
        for rows, taus in groups:
            filt = _blockdiag_filters([_delay_filter(float(t) / T, thiran_order, note) for t in taus])
            a, b, c, d = _series(filt, (base.A, base.B, base.C[rows], base.D[rows]))
            parts.append((rows, a, b, c, d))
        A, B, C, D = _stack_groups(parts, p, m)
        info = {"delays": "; ".join(note) if note else "integer samples (exact shift)"}
        rounded = [s for s in note if "rounded" in s]
        if rounded:
            warnings.warn(f"{method.name} with a fractional delay: {', '.join(rounded)} (give thiran_order=N for a "
                          "Thiran all-pass, or use zoh/foh/impulse, which are exact)", UserWarning, stacklevel=3)
    if thiran_order:
        resolved = dict(resolved, thiran_order=thiran_order)
    return DiscreteModel(A, B, C, D, T, method.name, resolved, system=sys, info=info)


# ---- exact references --------------------------------------------------------------------------------
def reference_delayed(sys, sigs, t: np.ndarray, method: str, substeps: int) -> np.ndarray:
    """Outputs (len(t), p) of a delayed system: each input's path at t - tau, summed."""
    from .reference import reference
    from .systems import ss

    free = delay_free(sys)
    p, m = sys.n_outputs, sys.n_inputs
    Y = np.zeros((len(t), p))
    for rows, taus in _total_delays(sys):
        for i in range(m):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                sub = ss(free.A, free.B[:, i:i + 1], free.C[rows], free.D[rows][:, i:i + 1])
            ts = t - taus[i]
            keep = ts >= -1e-12 * max(1.0, float(t[-1]))
            if not np.any(keep):
                continue
            tt = np.maximum(ts[keep], 0.0)
            pad = tt[0] > 0
            grid = np.concatenate([[0.0], tt]) if pad else tt
            r = reference(sub, sigs[i], grid, method=method, substeps=substeps)
            y = np.asarray(r.y).reshape(len(grid), -1)
            if pad:
                y = y[1:]
            Y[np.ix_(np.flatnonzero(keep), rows)] += y
    return Y


def frame_delay_phase(model, w: float, frames: int = 1) -> dict[str, float]:
    """Phase of the discrete model used ``frames`` frames late against the continuous system
    at ``w`` rad/s: ``{"phase_error_deg", "phase_delay_s", "frame_phase_deg"}``. The frame
    delay alone costs ``w T frames`` rad; ``phase_delay_s`` is the total phase error as a
    time delay (positive: the model lags)."""
    sys = model.system
    if sys is None:
        raise ValueError("the model does not carry its continuous system")
    if not (math.isfinite(w) and 0 < w < math.pi / model.T):
        raise ValueError(f"the frequency of interest must lie in (0, pi/T = {math.pi / model.T:.6g}) rad/s, got {w}")
    hd = np.asarray(model.freqresp([w])).reshape(-1)[0] * np.exp(-1j * w * model.T * frames)
    hc = np.asarray(sys.freqresp([w])).reshape(-1)[0]
    dphi = float(np.angle(hd / hc))
    return {"phase_error_deg": math.degrees(dphi), "phase_delay_s": -dphi / w,
            "frame_phase_deg": math.degrees(w * model.T * frames)}


# ---- the real-time simulator's computation delay -----------------------------------------------------
def add_frame_delay(model, frames: int, phase_at: float | None = None):
    """``model`` with its output used ``frames`` frames late, as a real-time simulator uses the
    frame computed during the previous one: ``y_used[k] = y[k - frames]`` (zero before).

    The delay is ``frames`` shift-register states per output (poles at z = 0), so the
    error indices of a sweep measure it with the rest. ``info["frame_delay"]`` records the
    frames and, with ``phase_at`` (rad/s, below pi/T), the phase error against the
    continuous system and that error as a time delay (:func:`frame_delay_phase`).
    """
    from .model import DiscreteModel

    if isinstance(frames, bool) or float(frames) != int(float(frames)) or frames < 0:
        raise ValueError(f"frame_delay must be a whole number of frames >= 0, got {frames!r}")
    k = int(frames)
    if phase_at is not None:
        phase_at = float(phase_at)
        if not (math.isfinite(phase_at) and 0 < phase_at < math.pi / model.T):
            raise ValueError(f"phase_at must be a frequency in rad/s in (0, pi/T = {math.pi / model.T:.6g}), "
                             f"got {phase_at}")
    if k == 0 and phase_at is None:
        return model
    A0, B0, C0, D0 = model.A, model.B, model.C, model.D
    n, m, p = A0.shape[0], B0.shape[1], C0.shape[0]
    N = n + k * p
    A = np.zeros((N, N))
    A[:n, :n] = A0
    B = np.zeros((N, m))
    B[:n] = B0
    C = np.zeros((p, N))
    D = np.zeros((p, m))
    if k == 0:
        A, B, C, D = A0, B0, C0, D0
    else:
        # registers r_1 = y[k-1], ..., r_k = y[k-k]; each block p wide
        A[n:n + p, :n] = C0
        B[n:n + p] = D0
        for j in range(1, k):
            A[n + j * p:n + (j + 1) * p, n + (j - 1) * p:n + j * p] = np.eye(p)
        C[:, n + (k - 1) * p:] = np.eye(p)
    stages = model.stages
    if stages and k:
        pad = np.zeros((N - n, m))
        stages = tuple((c, np.vstack([Bc, pad])) for c, Bc in stages)
        Dst = np.zeros((N, m))
        Dst[n:n + p] = D0
        stages = (*stages, (0.0, Dst))
    info = dict(model.info)
    entry: dict[str, Any] = {"frames": k}
    out = DiscreteModel(A, B, C, D, model.T, model.method, dict(model.options, frame_delay=k), stages=stages,
                        system=model.system, info=info)
    if phase_at is not None and model.system is not None:
        ph = frame_delay_phase(model, phase_at, frames=k)
        entry.update({"phase_at": phase_at, **ph})
    info["frame_delay"] = entry
    object.__setattr__(out, "info", info)
    return out
