"""Internal delays: a delay inside a feedback loop (MATLAB's ``InternalDelay``).

A :class:`DelayLoop` is the linear fractional form MATLAB's ``setDelayModel`` uses::

    x' = A x + B1 u + B2 w          y = C1 x + D11 u + D12 w
    z  = C2 x + D21 u               w(t) = z(t - tau)   (zero for t < tau)

with one delay ``tau`` shared by every delay channel (``q`` channels) and no direct path
from w to z (``D22 = 0``: no algebraic loop through the delay). :func:`delayed_feedback`
builds the common case, a strictly proper plant in a loop closed through a delay.

Supported: the frequency response (``G = H11 + H12 D (I - H22 D)^-1 H21``, ``D = e^{-s tau} I``);
the exact response to step, ramp, sine and polynomial inputs (:meth:`DelayLoop.response`,
the method of steps with the augmented matrix exponential: on ``[k tau, (k+1) tau]`` the
state is a chain of ``k + 1`` copies of the plant, each driven by the one before through
the delay, so the response is exact to rounding; the chain length ``t_final/tau`` is
bounded to keep it cheap); and :meth:`DelayLoop.discretize`: the delay-free part by any
z-form registry method and the delay as ``round(tau/T) >= 1`` frames of shift registers on
``z`` (an approximation, also for zoh: ``w`` is not held over a frame; the error falls as T
does, see the tests). Internal delays do not go through ``sdpkit.sweep`` or the designs.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._lazy import sla  # scipy.linalg, imported on first use (about 0.4 s)

__all__ = ["DelayLoop", "delay_loop", "delayed_feedback"]

#: most states of the method-of-steps chain ((t_final/tau + 1) x (n + generator))
MAX_CHAIN_STATES = 800


@dataclass(frozen=True, eq=False)
class DelayLoop:
    """A continuous system with an internal delay ``tau`` on ``q`` channels (see the module)."""

    A: np.ndarray
    B1: np.ndarray
    B2: np.ndarray
    C1: np.ndarray
    C2: np.ndarray
    D11: np.ndarray
    D12: np.ndarray
    D21: np.ndarray
    tau: float
    name: str = ""

    @property
    def n_inputs(self) -> int:
        return self.B1.shape[1]

    @property
    def n_outputs(self) -> int:
        return self.C1.shape[0]

    def freqresp(self, w: Any) -> np.ndarray:
        """The frequency response at ``w`` rad/s: (len(w),) for SISO, else (len(w), p, m)."""
        w = np.atleast_1d(np.asarray(w, dtype=float))
        n, q = self.A.shape[0], self.B2.shape[1]
        out = np.empty((len(w), self.n_outputs, self.n_inputs), dtype=complex)
        for i, wi in enumerate(w):
            s = 1j * wi
            R = np.linalg.solve(s * np.eye(n) - self.A, np.hstack([self.B1, self.B2]))
            H11 = self.C1 @ R[:, :self.n_inputs] + self.D11
            H12 = self.C1 @ R[:, self.n_inputs:] + self.D12
            H21 = self.C2 @ R[:, :self.n_inputs] + self.D21
            H22 = self.C2 @ R[:, self.n_inputs:]
            d = np.exp(-s * self.tau)
            out[i] = H11 + H12 @ np.linalg.solve(np.eye(q) - d * H22, d * H21)
        return out[:, 0, 0] if out.shape[1:] == (1, 1) else out

    def response(self, signal: Any, t: Any) -> np.ndarray:
        """The exact response to analytic inputs (one signal per input) at the times ``t``
        (increasing, from 0): (len(t),) for one output, else (len(t), p)."""
        from .signals import Signal

        sigs = [signal] if isinstance(signal, Signal) else list(signal)
        if len(sigs) != self.n_inputs or not all(isinstance(s, Signal) for s in sigs):
            raise ValueError(f"give one sdpkit signal per input ({self.n_inputs})")
        maybe = [s.generator() for s in sigs]
        gens = [g for g in maybe if g is not None]
        if len(gens) != len(maybe):
            raise ValueError("the exact response of a delay loop needs analytic inputs (step, ramp, sine, polynomial)")
        t = np.asarray(t, dtype=float).ravel()
        if t.size == 0 or not np.all(np.isfinite(t)) or t[0] < 0 or np.any(np.diff(t) <= 0):
            raise ValueError("the times t must be finite, start at t >= 0 and increase strictly")
        F = sla.block_diag(*[g[0] for g in gens])
        Hg = sla.block_diag(*[g[1] for g in gens])
        w0 = np.concatenate([g[2] for g in gens])
        n, r = self.A.shape[0], F.shape[0]
        K = math.floor(t[-1] / self.tau) + 1
        if (K + 1) * (n + r) > MAX_CHAIN_STATES:
            raise ValueError(f"t_final / tau = {t[-1] / self.tau:.4g} delay intervals need a chain of "
                             f"{(K + 1) * (n + r)} states (at most {MAX_CHAIN_STATES}); shorten the horizon")
        Bu, Du = self.B1 @ Hg, self.D11 @ Hg
        Y = np.zeros((len(t), self.n_outputs))
        x_start = [np.zeros(n)]  # x_j(0) for j = 0, 1, ...
        k_of = np.minimum(np.floor(t / self.tau + 1e-12).astype(int), K - 1)
        for k in range(K):
            c = k + 1  # chain x_0..x_k and generators g_0..g_k
            N = c * (n + r)
            M = np.zeros((N, N))
            for j in range(c):
                xs, gs = slice(j * n, (j + 1) * n), slice(c * n + j * r, c * n + (j + 1) * r)
                M[xs, xs] = self.A
                M[xs, gs] = Bu
                M[gs, gs] = F
                if j:
                    xp, gp = slice((j - 1) * n, j * n), slice(c * n + (j - 1) * r, c * n + j * r)
                    M[xs, xp] = self.B2 @ self.C2
                    M[xs, gp] = self.B2 @ self.D21 @ Hg
            z0 = np.zeros(N)
            for j in range(c):
                z0[j * n:(j + 1) * n] = x_start[j]
                z0[c * n + j * r:c * n + (j + 1) * r] = sla.expm(F * (j * self.tau)) @ w0
            # outputs at the requested times of this interval
            sel = np.flatnonzero(k_of == k)
            for i in sel:
                z = sla.expm(M * (t[i] - k * self.tau)) @ z0
                xk, gk = z[k * n:(k + 1) * n], z[c * n + k * r:c * n + (k + 1) * r]
                y = self.C1 @ xk + Du @ gk
                if k:
                    xp, gp = z[(k - 1) * n:k * n], z[c * n + (k - 1) * r:c * n + k * r]
                    y = y + self.D12 @ (self.C2 @ xp + self.D21 @ Hg @ gp)
                Y[i] = y
            zend = sla.expm(M * self.tau) @ z0
            x_start.append(zend[k * n:(k + 1) * n])
        if not np.all(np.isfinite(Y)):
            raise ValueError("the exact response overflowed (an unstable loop over too long a horizon)")
        return Y[:, 0] if self.n_outputs == 1 else Y

    def discretize(self, T: float, method: str = "zoh", **options: Any):
        """A discrete model: the delay-free part (inputs [u; w], outputs [y; z]) by ``method``,
        the delay as ``round(tau/T)`` frames of shift registers on z (at least one frame)."""
        from ._validate import check_period
        from .methods import discretize
        from .model import DiscreteModel
        from .systems import ss

        T = check_period(T)
        N = math.floor(self.tau / T + 0.5)
        if N < 1:
            raise ValueError(f"the internal delay {self.tau} s is shorter than half a frame T = {T} s; "
                             "it would close an algebraic loop")
        if abs(self.tau / T - N) > 1e-9:
            warnings.warn(f"internal delay {self.tau / T:.6g} frames rounded to {N}", UserWarning, stacklevel=2)
        m, p, q = self.n_inputs, self.n_outputs, self.B2.shape[1]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            H = ss(self.A, np.hstack([self.B1, self.B2]), np.vstack([self.C1, self.C2]),
                   np.block([[self.D11, self.D12], [self.D21, np.zeros((q, q))]]))
        d = discretize(H, T, method, **options)
        if d.stages:
            raise ValueError(f"method {method!r} evaluates the input inside the step; use a z-form method")
        A, B, C, D = d.A, d.B, d.C, d.D
        n = A.shape[0]
        Bu, Bw = B[:, :m], B[:, m:]
        Cy, Cz = C[:p], C[p:]
        Dyu, Dyw, Dzu, Dzw = D[:p, :m], D[:p, m:], D[p:, :m], D[p:, m:]
        # registers r_1 = z[k-1], ..., r_N = z[k-N]; w[k] = r_N
        S = n + N * q
        Ad = np.zeros((S, S))
        Bd = np.zeros((S, m))
        Cd = np.zeros((p, S))
        last = slice(n + (N - 1) * q, n + N * q)
        Ad[:n, :n] = A
        Ad[:n, last] = Bw
        Bd[:n] = Bu
        Ad[n:n + q, :n] = Cz
        Ad[n:n + q, last] += Dzw
        Bd[n:n + q] = Dzu
        for j in range(1, N):
            Ad[n + j * q:n + (j + 1) * q, n + (j - 1) * q:n + j * q] = np.eye(q)
        Cd[:, :n] = Cy
        Cd[:, last] = Dyw
        return DiscreteModel(Ad, Bd, Cd, Dyu, T, d.method, d.options,
                             info={"internal_delay": f"{N} frame(s) of shift registers on z (approximation)"})


def delay_loop(H: Any, tau: float, n_delay: int = 1, name: str = "") -> DelayLoop:
    """A :class:`DelayLoop` from a state space H whose last ``n_delay`` inputs are w and last
    ``n_delay`` outputs are z (MATLAB's ``setDelayModel(H, tau)`` with one delay value)."""
    from .systems import as_system

    H = as_system(H)
    q = int(n_delay)
    m, p = H.n_inputs - q, H.n_outputs - q
    if q < 1 or m < 1 or p < 1:
        raise ValueError(f"H needs at least one input and output besides the {q} delay channels")
    tau = float(tau)
    if not (math.isfinite(tau) and tau > 0):
        raise ValueError(f"the internal delay must be a time in seconds > 0, got {tau}")
    if np.any(H.D[p:, m:] != 0):
        raise ValueError("H has a direct path from w to z (D22 != 0): an algebraic loop through the delay is "
                         "not supported")
    return DelayLoop(H.A, H.B[:, :m], H.B[:, m:], H.C[:p], H.C[p:], H.D[:p, :m], H.D[:p, m:], H.D[p:, :m], tau, name)


def delayed_feedback(G: Any, tau: float, sign: float = -1.0, name: str = "") -> DelayLoop:
    """The loop ``y = G (r + sign * y(t - tau))`` (negative feedback by default) of a strictly
    proper square plant G: the closed loop from r to y with the delay inside it."""
    from .systems import as_system

    G = as_system(G)
    if G.n_inputs != G.n_outputs:
        raise ValueError("delayed feedback needs a square plant (as many outputs as inputs)")
    if np.any(G.D != 0):
        raise ValueError("delayed feedback needs a strictly proper plant (D = 0): else y(t) depends on "
                         "y(t - tau) algebraically")
    s = float(sign)
    tau = float(tau)
    if not (math.isfinite(tau) and tau > 0):
        raise ValueError(f"the internal delay must be a time in seconds > 0, got {tau}")
    return DelayLoop(G.A, G.B, s * G.B, G.C, G.C, G.D, np.zeros_like(G.D), np.zeros_like(G.D), tau, name)
