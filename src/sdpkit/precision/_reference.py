"""The exact state response to a step, on a long uniform grid, fast.

The word-length study needs the exact states at up to 10**5 .. 10**6 sampling instants
for each of many steps T. This is :func:`sdpkit.reference` specialised for that case
(states instead of outputs, a step input, a uniform grid): the same augmented matrix
exponential, ``d/dt [x; w] = [[A, B], [0, 0]] [x; w]`` with ``w = amplitude``, computed in
float64, anchored with a fresh ``expm(M * t)`` every BLOCK**2 steps and filled in
between with powers of ``expm(M T)`` and ``expm(M BLOCK T)`` applied to all anchors at
once. Against a 30-digit mpmath solution it is within 1e-14 relative at 10**5 steps
(checked in the tests); the batching makes it one to two orders of magnitude faster than
:func:`sdpkit.reference` on long grids.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla

__all__ = ["step_states", "BLOCK"]

#: anchor spacing (steps) of the batched propagation
BLOCK = 256


def _augmented(A: np.ndarray, B: np.ndarray, amplitude: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    n, m = B.shape
    M = np.zeros((n + m, n + m))
    M[:n, :n] = A
    M[:n, n:] = B
    z0 = np.concatenate([np.zeros(n), amplitude])
    return M, z0


def step_states(A: np.ndarray, B: np.ndarray, amplitude, T: float, n_steps: int) -> np.ndarray:
    """Exact states ``x(k T)``, k = 0..n_steps, for ``x' = A x + B u``, ``x(0) = 0`` and a
    step ``u = amplitude`` (a number, or one per input) applied at t = 0.

    Two levels of blocks keep both the cost and the error small: ``z(k T)`` is
    ``Phi**i @ Q**j @ S_s`` with ``k = (s*L + j)*L + i``, ``Phi = expm(M T)``,
    ``Q = expm(M L T)``, ``S_s = expm(M s L**2 T) z0`` and L = :data:`BLOCK`, every power
    formed by at most L products (error ~ 2 L eps) and one ``expm`` per L**2 steps.
    """
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    amp = np.broadcast_to(np.asarray(amplitude, dtype=float).reshape(-1), (B.shape[1],)).copy()
    n = A.shape[0]
    M, z0 = _augmented(A, B, amp)
    N = int(n_steps) + 1
    L = BLOCK
    P = _powers(sla.expm(M * T), min(L, N))  # (L, q, q)
    n_blocks = -(-N // L)
    Qp = _powers(sla.expm(M * (L * T)), min(L, n_blocks))
    n_super = -(-n_blocks // L)
    S = np.array([z0 if s == 0 else sla.expm(M * (s * L * L * T)) @ z0 for s in range(n_super)])
    anchors = np.einsum("jab,sb->sja", Qp, S).reshape(-1, M.shape[0])[:n_blocks]
    Z = np.einsum("lab,jb->jla", P, anchors).reshape(-1, M.shape[0])[:N]
    return np.ascontiguousarray(Z[:, :n])


def _powers(Phi: np.ndarray, L: int) -> np.ndarray:
    q = Phi.shape[0]
    P = np.empty((L, q, q))
    P[0] = np.eye(q)
    for i in range(1, L):
        P[i] = Phi @ P[i - 1]
    return P
