"""The exact state response to a step, on a long uniform grid, fast.

The word-length study needs the exact states at up to 10**5 .. 10**6 sampling instants
for each of many steps T. This is :func:`sdpkit.reference` specialised for that case
(states instead of outputs, a step input, a uniform grid): the same augmented matrix
exponential, ``d/dt [x; w] = [[A, B], [0, 0]] [x; w]`` with ``w = amplitude``, computed in
float64, anchored with a fresh ``expm(M * t_j)`` every :data:`BLOCK` steps and filled in
between with the powers ``expm(M T)**i`` (i < BLOCK) applied to all anchors at once.
It agrees with :func:`sdpkit.reference` to about 1e-13 relative (checked in the tests);
the batching makes it one to two orders of magnitude faster on long grids.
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
    step ``u = amplitude`` (a number, or one per input) applied at t = 0."""
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if B.ndim == 1:
        B = B.reshape(-1, 1)
    amp = np.broadcast_to(np.asarray(amplitude, dtype=float).reshape(-1), (B.shape[1],)).copy()
    n = A.shape[0]
    M, z0 = _augmented(A, B, amp)
    q = M.shape[0]
    N = int(n_steps) + 1
    L = min(BLOCK, N)
    Phi = sla.expm(M * T)
    # powers Phi**i, i = 0..L-1, stacked (L, q, q)
    P = np.empty((L, q, q))
    P[0] = np.eye(q)
    for i in range(1, L):
        P[i] = Phi @ P[i - 1]
    n_blocks = -(-N // L)
    anchors = np.empty((n_blocks, q))
    for j in range(n_blocks):
        anchors[j] = z0 if j == 0 else sla.expm(M * (j * L * T)) @ z0
    Z = np.einsum("lab,jb->jla", P, anchors).reshape(n_blocks * L, q)[:N]
    return np.ascontiguousarray(Z[:, :n])
