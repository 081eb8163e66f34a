"""Compiled FO error and gradient (numba): one pass over the grid and the factors.

Computes the same quantities as :meth:`sdpkit.design.cascade.CascadeGrid.evaluate`
followed by ``E = sum v |Hd - H|^2`` and its gradient, without temporary arrays (the
NumPy version stays the reference implementation, and the tests compare the two).
Factor kinds and signs follow :mod:`sdpkit.design.cascade`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["fo_cost_grad"]


@njit(cache=True, error_model="numpy")
def _coefficients(theta, kind, min_phase, c1, c2, d1, d2):  # pragma: no cover - compiled
    i = 0
    for f in range(kind.size):
        k = kind[f]
        if k == 0:
            if min_phase:
                k1 = theta[i]
                k2 = theta[i + 1]
                c1[f] = k1 * (1.0 + k2)
                c2[f] = k2
                d1[i] = 1.0 + k2
                d2[i] = 0.0
                d1[i + 1] = k1
                d2[i + 1] = 1.0
            else:
                c1[f] = theta[i]
                c2[f] = theta[i + 1]
                d1[i] = 1.0
                d2[i] = 0.0
                d1[i + 1] = 0.0
                d2[i + 1] = 1.0
            i += 2
        elif k == 1:
            c1[f] = theta[i]
            c2[f] = 0.0
            d1[i] = 1.0
            d2[i] = 0.0
            i += 1
        elif k == 2:
            rho = theta[i]
            phi = theta[i + 1]
            cs = np.cos(phi)
            sn = np.sin(phi)
            c1[f] = -2.0 * rho * cs
            c2[f] = rho * rho
            d1[i] = -2.0 * cs
            d2[i] = 2.0 * rho
            d1[i + 1] = 2.0 * rho * sn
            d2[i + 1] = 0.0
            i += 2
        else:
            c1[f] = -theta[i]
            c2[f] = 0.0
            d1[i] = -1.0
            d2[i] = 0.0
            i += 1


@njit(cache=True, error_model="numpy")
def fo_cost_grad(theta, kind, sign, pfactor, min_phase, free_gain, S, fixed_one,
                 x, fixed, H, v, want_grad, g, scale):  # pragma: no cover - compiled
    """``scale * E(theta)``; fills ``g`` with ``scale * dE/dtheta`` when ``want_grad``.

    Returns inf (and a zero gradient) where E or its gradient is not finite.
    """
    K = kind.size
    P = theta.size
    M = x.size
    c1 = np.empty(K)
    c2 = np.empty(K)
    d1 = np.zeros(P)
    d2 = np.zeros(P)
    _coefficients(theta, kind, min_phase, c1, c2, d1, d2)
    G1 = np.zeros(P)
    if free_gain:
        A = theta[P - 1]
    else:
        R1 = fixed_one
        for f in range(K):
            F1 = 1.0 + c1[f] + c2[f]
            if sign[f] > 0:
                R1 *= F1
            else:
                R1 /= F1
        A = S / R1
        for j in range(P):
            f = pfactor[j]
            if f >= 0:
                G1[j] = sign[f] * (d1[j] + d2[j]) / (1.0 + c1[f] + c2[f])
    for j in range(P):
        g[j] = 0.0
    E = 0.0
    Fm = np.empty(K, dtype=np.complex128)
    for m in range(M):
        xm = x[m]
        x2m = xm * xm
        R = fixed[m]
        for f in range(K):
            F = 1.0 + c1[f] * xm + c2[f] * x2m
            Fm[f] = F
            if sign[f] > 0:
                R = R * F
            else:
                R = R / F
        Hd = A * R
        e = Hd - H[m]
        E += v[m] * (e.real * e.real + e.imag * e.imag)
        if want_grad:
            w2 = 2.0 * v[m] * np.conj(e)
            wh = w2 * Hd
            for j in range(P):
                f = pfactor[j]
                if f < 0:
                    g[j] += (w2 * R).real
                else:
                    G = sign[f] * (d1[j] * xm + d2[j] * x2m) / Fm[f] - G1[j]
                    g[j] += (wh * G).real
    E *= scale
    ok = np.isfinite(E)
    if want_grad:
        for j in range(P):
            g[j] *= scale
            if not np.isfinite(g[j]):
                ok = False
    if not ok:
        for j in range(P):
            g[j] = 0.0
        return np.inf
    return E
