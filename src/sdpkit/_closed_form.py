"""Exact responses in closed form: partial fractions of a SISO zpk with distinct poles.

For an input that is a sum of terms ``a t^k e^(q t)`` (step, ramp, polynomial: q = 0;
sine: q = +-j w) the response from rest is the sum of the residues of
``H(s) U(s) e^(s t)``::

    y(t) = sum_i r_i U(p_i) e^(p_i t)  +  a k! sum_m c_m t^(k-m) / (k-m)! e^(q t)

with ``r_i`` the residue of H at its pole ``p_i`` (from the zeros and poles as products,
never from polynomial coefficients), ``U(p_i) = a k! / (p_i - q)^(k+1)`` and ``c_m`` the
Taylor coefficients of H at q (series arithmetic on the factors, so a zero at q is fine).
Every sample is evaluated on its own: nothing is propagated over the horizon, so the
error does not grow with its length. The route is taken only where it is well
conditioned: poles distinct (relative separation > 1e-6), no input pole near a plant
pole, and the terms' sum not more than ``MAX_CANCELLATION`` times the response's peak
(the terms cancel to the response: their rounding, relative to the peak, is eps times
that ratio). Elsewhere the caller uses the augmented matrix exponential.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["MAX_CANCELLATION", "TARGET", "closed_form_response", "input_terms", "modal_response"]

#: the sum of the terms' moduli may exceed the response's peak by at most this
MAX_CANCELLATION = 1e3
#: the eigenvector matrix of the (balanced) A may have at most this condition number
MAX_COND = 1e4
#: the modal route is taken only where the eigensolver's errors bound the result's error
#: below this, relative to the peak (else the augmented exponential)
TARGET = 1e-12
_EPS = float(np.finfo(float).eps)
_CHUNK = 32768


def input_terms(sig) -> list[tuple[complex, int, complex]] | None:
    """``[(q, k, a), ...]`` with ``u(t) = Re sum a t^k e^(q t)`` exactly, or None."""
    from .signals import Polynomial, Ramp, Sine, Step, SumSignal

    if isinstance(sig, Step):
        return [(0j, 0, complex(sig.amplitude))]
    if isinstance(sig, Ramp):
        return [(0j, 1, complex(sig.slope))]
    if isinstance(sig, Polynomial):
        asc = list(sig.coeffs)[::-1]
        return [(0j, j, complex(c)) for j, c in enumerate(asc) if c != 0]
    if isinstance(sig, Sine):
        # A sin(w t + phi) = Re(-j A e^(j phi) e^(j w t)), one term (the real part is taken)
        return [(1j * sig.frequency, 0, -1j * sig.amplitude * complex(math.cos(sig.phase), math.sin(sig.phase)))]
    if isinstance(sig, SumSignal):
        out: list[tuple[complex, int, complex]] = []
        for s in sig.terms:
            t = input_terms(s)
            if t is None:
                return None
            out += t
        return out
    return None


def _taylor(zeros, poles, gain, q: complex, order: int) -> np.ndarray:
    """Taylor coefficients ``c_0 .. c_order`` of ``H`` about ``q`` (series products)."""
    c = np.zeros(order + 1, complex)
    c[0] = gain
    for z in zeros:
        nxt = c * (q - z)
        nxt[1:] += c[:-1]
        c = nxt
    for p in poles:
        inv = 1.0 / (q - p)
        geo = inv * (-inv) ** np.arange(order + 1)  # 1/(s - p) = sum_m (-1)^m (s-q)^m / (q-p)^(m+1)
        c = np.convolve(c, geo)[:order + 1]
    return c


def closed_form_response(zeros, poles, gain, sig, t: np.ndarray) -> np.ndarray | None:
    """The exact response ``y(t)`` from rest (see the module), or None where not applicable."""
    terms = input_terms(sig)
    if terms is None or not len(poles):
        return None
    z = np.asarray(zeros, complex)
    p = np.asarray(poles, complex)
    if not _distinct(p):
        return None
    # residues of H at its poles, as products
    r = np.empty(len(p), complex)
    for i, pi in enumerate(p):
        num = gain * np.prod(pi - z) if len(z) else complex(gain)
        r[i] = num / np.prod(np.delete(pi - p, i))
    y = _sum_residues(p, r.reshape(-1, 1, 1), [terms], lambda q, k: _taylor(z, p, gain, q, k).reshape(-1, 1, 1), t)
    return None if y is None else y[:, 0]


def modal_response(A, B, C, D, sigs, t: np.ndarray) -> np.ndarray | None:
    """The same closed form for a state space (MIMO too) through its eigenvectors.

    Residues ``(C v_i)(w_i B)``; Taylor coefficients at an input pole q from the state
    space (``C (qI - A)^-(m+1) B``). Taken only where the eigenvector matrix is well
    conditioned (``cond(V) <= MAX_COND`` after balancing: the residues are then as accurate as the cancellation
    bound assumes) and the poles are distinct; returns (N, p) or None.
    """
    terms = [input_terms(s) for s in sigs]
    if any(tm is None for tm in terms) or A.shape[0] == 0:
        return None
    import scipy.linalg as sla

    A = np.asarray(A, float)
    _, (sc, _) = sla.matrix_balance(A, permute=False, separate=True)  # a diagonal similarity
    A = A * sc[None, :] / sc[:, None]
    B = np.asarray(B, float) / sc[:, None]
    C = np.asarray(C, float) * sc[None, :]
    lam, V = np.linalg.eig(A)
    if not _distinct(lam) or not np.all(np.isfinite(V)):
        return None
    condV = float(np.linalg.cond(V))
    if condV > MAX_COND:
        return None
    W = np.linalg.inv(V)
    CV = C @ V
    WB = W @ B
    R = CV.T[:, :, None] * WB[:, None, :]  # (n, p, m)
    n = A.shape[0]
    # the eigensolver's error: each eigenvalue off by about eps |A| kappa_i (kappa_i its
    # condition number), each residue by eps cond(V) relative; a slow mode of a stiff A
    # then carries a phase error eps |A| kappa t that its amplitude can lift above 1e-11
    # (a lightly damped pair driven near resonance: 1.2e-10 measured) - _sum_residues
    # turns the route down where that bound is above TARGET of the peak
    kappa = np.linalg.norm(W, axis=1) * np.linalg.norm(V, axis=0)
    err = (_EPS * float(np.linalg.norm(A, 2)) * kappa, _EPS * condV)

    def taylor(q, k):
        M = q * np.eye(n) - A
        out = [C @ np.linalg.solve(M, B) + D]
        X = np.linalg.solve(M, B.astype(complex))
        for m in range(1, k + 1):
            X = np.linalg.solve(M, X)
            out.append((-1) ** m * (C @ X))
        return np.array(out)

    return _sum_residues(lam, R, terms, taylor, t, err)


def _distinct(p: np.ndarray) -> bool:
    if len(p) < 2:
        return True
    scale = np.maximum(np.abs(p), 1e-300)
    d = np.abs(p[:, None] - p[None, :]) + np.diag(np.full(len(p), np.inf))
    return bool(np.all(d.min(axis=1) > 1e-6 * scale))


def _sum_residues(p, R, terms, taylor, t, err=None):
    """``y(t)``, (N, outputs): residues ``R`` (n, p, m) at the poles, ``terms[j]`` the input
    terms of input j, ``taylor(q, k)`` the (k + 1, p, m) Taylor coefficients of H at q.
    ``err = (dp, dr)``: the poles' absolute errors (n,) and the residues' relative error,
    where they were computed (eigenvectors); None where they are exact inputs (a zpk)."""
    t = np.asarray(t, float)
    n_out = R.shape[1]
    y = np.zeros((len(t), n_out))
    bound = np.zeros((len(t), n_out))
    drift = np.zeros((len(t), n_out))  # what the poles' and residues' errors can add
    scale = np.maximum(np.abs(p), 1e-300)
    for j, tj in enumerate(terms):
        for q, k, a in tj:
            if np.any(np.abs(p - q) <= 1e-6 * np.maximum(scale, abs(q))):
                return None  # the input excites a pole of the plant: resonant, not this formula
            ci = R[:, :, j] * (a * math.factorial(k) / (p - q) ** (k + 1))[:, None]  # (n, p)
            tc = taylor(q, k)[:, :, j]  # (k + 1, p)
            fk = math.factorial(k)
            for s0 in range(0, len(t), _CHUNK):
                tt = t[s0:s0 + _CHUNK]
                E = np.exp(np.outer(tt, p))
                acc = E @ ci
                bnd = np.abs(E) @ np.abs(ci)
                if err is not None:
                    drift[s0:s0 + len(tt)] += (np.abs(E) * (err[0][None, :] * tt[:, None] + err[1])) @ np.abs(ci)
                eq = np.exp(q * tt)
                for m in range(k + 1):
                    w = (a * fk / math.factorial(k - m) * tt ** (k - m) * eq)[:, None] * tc[m][None, :]
                    acc += w
                    bnd += np.abs(w)
                y[s0:s0 + len(tt)] += acc.real
                bound[s0:s0 + len(tt)] += bnd
    peak = float(np.max(np.abs(y), initial=0.0))
    if not np.all(np.isfinite(y)) or peak == 0.0 or float(np.max(bound)) > MAX_CANCELLATION * peak:
        return None
    if float(np.max(drift)) > TARGET * peak:
        return None
    return y
