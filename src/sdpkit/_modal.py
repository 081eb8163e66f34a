"""Retry routes for a discrete model whose zeros-poles-gain failed their check.

Used only when a model's own derived form disagrees with its state space
(:mod:`sdpkit._derived`); whatever they give is accepted only if it agrees with that
state space at the check points *and* on a dense grid of :data:`DENSE` angles.

- :func:`deflate_zero_part`: multistep and predictor-corrector models keep the
  formula's whole history (past states *and* past derivatives), so their state space
  has a part with eigenvalues at z = 0 (nilpotent: computed as a cluster of moduli
  ~1e-9 by the eigensolver) that only delays the input. A real Schur form sorted by
  modulus and a Sylvester equation split it off exactly; its contribution is a finite
  impulse response ``sum_k c2 N^k b2 z^-(k+1)``, realized as one delay line. The zeros
  of the reduced system are then computed without the spurious near-zero cluster.
- :func:`modal_system`: the continuous system in real modal form (1x1 and 2x2
  blocks); discretizing it by the same method gives the same transfer function (every
  method here commutes with a change of state coordinates) from a better conditioned
  realization.
"""

from __future__ import annotations

import numpy as np

__all__ = ["DENSE", "deflate_zero_part", "dense_points", "modal_system", "zero_cluster_radii"]

#: the dense grid a retried form must also agree on
DENSE = 400


def dense_points(domain: str = "z", poles: np.ndarray | None = None) -> np.ndarray:
    """``DENSE`` points: angles 0 .. 0.999 pi on the unit circle (or the matching jw)."""
    if domain == "z":
        return np.exp(1j * np.linspace(0.0, 0.999 * np.pi, DENSE))
    p = np.abs(np.asarray(poles if poles is not None else [], complex))
    p = p[p > 0]
    lo, hi = (float(p.min()), float(p.max())) if len(p) else (1.0, 1.0)
    return 1j * np.concatenate([[0.0], np.geomspace(lo * 1e-2, hi * 1e2, DENSE - 1)])


def zero_cluster_radii(A: np.ndarray) -> list[float]:
    """Radii that separate a cluster of eigenvalues at z ~ 0 from the rest, largest first.

    A radius is placed in every gap of more than three decades between consecutive
    eigenvalue moduli whose lower side is below 1e-4 of the spectral radius.
    """
    ev = np.sort(np.abs(np.linalg.eigvals(A)))
    if len(ev) < 2:
        return []
    top = max(float(ev[-1]), 1e-300)
    out = []
    for lo, hi in zip(ev[:-1], ev[1:]):
        if lo < 1e-4 * top and hi > 1e3 * max(lo, 1e-300):
            out.append(float(np.sqrt(max(lo, 1e-300) * hi)))
    return out[::-1]


def deflate_zero_part(A, B, C, D, radius: float):
    """``(A', B', C', D')``: the part of ``(A, B, C, D)`` with |eigenvalues| > ``radius``,
    plus one delay line carrying the impulse response of the rest (treated as nilpotent).

    Returns None where the split fails (no eigenvalue on one side, or the Sylvester
    equation is singular or ill conditioned).
    """
    import scipy.linalg as sla

    n = A.shape[0]
    A = np.asarray(A, float)
    try:
        Tm, Z, k = sla.schur(A, output="real", sort=lambda re, im: np.hypot(re, im) > radius)
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover - schur reordering failure
        return None
    if k == 0 or k == n:
        return None
    T11, T12, T22 = Tm[:k, :k], Tm[:k, k:], Tm[k:, k:]
    try:
        X = sla.solve_sylvester(T11, -T22, -T12)
    except (ValueError, np.linalg.LinAlgError):  # pragma: no cover
        return None
    if not np.all(np.isfinite(X)) or np.max(np.abs(X), initial=0.0) > 1e8 * max(1.0, float(np.max(np.abs(T12), initial=0.0))):
        return None
    zb = Z.T @ np.asarray(B, float).reshape(n)
    cz = np.asarray(C, float).reshape(n) @ Z
    b1, b2 = zb[:k] - X @ zb[k:], zb[k:]
    c1, c2 = cz[:k], cz[:k] @ X + cz[k:]
    m = n - k
    fir = np.empty(m)
    v = b2.copy()
    for i in range(m):
        fir[i] = c2 @ v
        v = T22 @ v
    # what the cluster adds after m steps (T22^m b2) is its departure from nilpotency
    scale = float(np.abs(c2) @ np.abs(b2)) + 1e-300
    nz = np.flatnonzero(np.abs(fir) > 1e-15 * scale)
    L = int(nz[-1]) + 1 if len(nz) else 0
    Ar = np.zeros((k + L, k + L))
    Ar[:k, :k] = T11
    if L:
        Ar[k + 1:, k:-1] = np.eye(L - 1)
    Br = np.zeros((k + L, 1))
    Br[:k, 0] = b1
    if L:
        Br[k, 0] = 1.0
    Cr = np.zeros((1, k + L))
    Cr[0, :k] = c1
    Cr[0, k:] = fir[:L]
    return Ar, Br, Cr, np.asarray(D, float).reshape(1, 1)


def modal_system(system):
    """The continuous SISO ``system`` in real modal form (block diagonal, 1x1/2x2 blocks).

    None where the eigenvector matrix is ill conditioned (defective or nearly so), where
    the modal form would be worse than the original.
    """
    from .systems import LTISystem

    A = np.asarray(system.A, float)
    n = A.shape[0]
    if n == 0:
        return None
    lam, V = np.linalg.eig(A)
    if not np.all(np.isfinite(V)) or np.linalg.cond(V) > 1e8:
        return None
    # real basis: for each conjugate pair (a + jb, v = vr + j vi) the columns vr, vi give [[a, b], [-b, a]]
    cols, used = [], np.zeros(n, bool)
    for i in range(n):
        if used[i]:
            continue
        used[i] = True
        if abs(lam[i].imag) <= 1e-12 * max(1.0, abs(lam[i])):
            cols.append(V[:, i].real / np.linalg.norm(V[:, i].real))
            continue
        j = int(np.argmin(np.where(used, np.inf, np.abs(lam - np.conj(lam[i])))))
        used[j] = True
        v = V[:, i] if lam[i].imag > 0 else V[:, j]
        nv = np.linalg.norm(v)
        cols += [v.real / nv, v.imag / nv]
    W = np.column_stack(cols)
    try:
        Wi = np.linalg.inv(W)
    except np.linalg.LinAlgError:  # pragma: no cover
        return None
    Am = Wi @ A @ W
    # exact block structure: entries outside the 1x1/2x2 diagonal blocks are rounding
    mask = np.zeros((n, n), bool)
    i = 0
    while i < n:
        sz = 2 if i + 1 < n and abs(Am[i + 1, i]) > 1e-12 * (abs(Am[i, i]) + abs(Am[i + 1, i + 1]) + 1e-300) else 1
        mask[i:i + sz, i:i + sz] = True
        i += sz
    Am = np.where(mask, Am, 0.0)
    Bm = Wi @ np.asarray(system.B, float)
    Cm = np.asarray(system.C, float) @ W
    # balance input and output per block (a diagonal similarity; the blocks stay blocks)
    scale = np.sqrt(np.abs(Bm[:, 0]) / np.maximum(np.abs(Cm[0]), 1e-300))
    i = 0
    while i < n:
        sz = 2 if i + 1 < n and mask[i, i + 1] else 1
        g = float(np.sqrt(np.mean(scale[i:i + sz] ** 2))) or 1.0
        scale[i:i + sz] = g if np.isfinite(g) and g > 0 else 1.0
        i += sz
    Am = Am * scale[None, :] / scale[:, None]
    Bm = Bm / scale[:, None]
    Cm = Cm * scale[None, :]
    return LTISystem(Am, Bm, Cm, np.asarray(system.D, float), zeros=system.zeros, poles=system.poles,
                     gain=system.gain, name=system.name)
