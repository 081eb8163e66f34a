"""Second-order sections of a discrete zpk with scipy.signal's ``zpk2sos`` semantics
(``pairing="nearest"``, digital), in numpy only.

The time-domain designer filters its regressors through sections of ``Nfix(q^-1) /
D(q^-1)``: zeros are padded at the origin to the number of poles (numerators
left-aligned, as scipy does, which is what the regressor basis means), poles taken
nearest the unit circle first and placed last, each with the zero nearest to it. Importing
``scipy.signal`` for this one conversion costs about 1 s, on every run that designs
``sage-ls`` or ``td`` models, so the algorithm is written out here, step for step as
scipy 1.17 writes it (a test compares both on seeded cases). :mod:`sdpkit._sections` is
the model's own pairing (numerators right-aligned, no time advance); a different form.
"""

from __future__ import annotations

import numpy as np

__all__ = ["zpk2sos_nearest"]

_TOL = 100 * np.finfo(float).eps


def _cplxreal(z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Conjugate pairs (one member, positive imaginary part, averaged) and real values,
    in scipy's order: pairs by real part then |imag|, reals ascending."""
    z = np.atleast_1d(np.asarray(z, complex))
    if z.size == 0:
        return np.array([], complex), np.array([], float)
    z = z[np.lexsort((abs(z.imag), z.real))]
    real = abs(z.imag) <= _TOL * abs(z)
    zr = z[real].real
    if len(zr) == len(z):
        return np.array([], complex), zr
    z = z[~real]
    zp = z[z.imag > 0]
    zn = z[z.imag < 0]
    if len(zp) != len(zn):
        raise ValueError("a complex zero or pole has no conjugate")
    same = np.diff(zp.real) <= _TOL * abs(zp[:-1])
    d = np.diff(np.concatenate(([0], same, [0])))
    for a, b in zip(np.nonzero(d > 0)[0], np.nonzero(d < 0)[0] + 1):
        for chunk in (zp[a:b], zn[a:b]):
            chunk[...] = chunk[np.lexsort([abs(chunk.imag)])]
    if np.any(abs(zp - zn.conj()) > _TOL * abs(zn)):
        raise ValueError("a complex zero or pole has no conjugate")
    return (zp + zn.conj()) / 2, zr


def _nearest(fro: np.ndarray, to: complex, which: str) -> int:
    order = np.argsort(np.abs(fro - to))
    if which == "any":
        return int(order[0])
    mask = np.isreal(fro[order])
    if which == "complex":
        mask = ~mask
    return int(order[np.nonzero(mask)[0][0]])


def _poly(r: list[complex]) -> np.ndarray:
    """np.poly's coefficients, real part (scipy stores them into a real array)."""
    a = np.ones(1, complex)
    for x in r:
        a = np.convolve(a, np.array([1.0, -x], complex))
    return a.real.copy()


def _section(z: list[complex], p: list[complex]) -> np.ndarray:
    s = np.zeros(6)
    b, a = _poly(z), _poly(p)
    s[3 - len(b):3] = b
    s[6 - len(a):6] = a
    return s


def zpk2sos_nearest(z, p, k: float) -> np.ndarray:
    """``scipy.signal.zpk2sos(z, p, k)`` (digital, nearest pairing): rows ``[b0, b1, b2,
    1, a1, a2]``, the poles nearest the unit circle in the last section, the gain in the
    first."""
    z = np.asarray(z, complex).ravel()
    p = np.asarray(p, complex).ravel()
    k = float(np.real(k))
    if len(z) == len(p) == 0:
        return np.array([[k, 0.0, 0.0, 1.0, 0.0, 0.0]])
    p = np.concatenate((p, np.zeros(max(len(z) - len(p), 0))))
    z = np.concatenate((z, np.zeros(max(len(p) - len(z), 0))))
    n = (max(len(p), len(z)) + 1) // 2
    if len(p) % 2 == 1:
        p = np.concatenate((p, [0.0]))
        z = np.concatenate((z, [0.0]))
    z = np.concatenate(_cplxreal(z))
    p = np.concatenate(_cplxreal(p))

    def worst(q: np.ndarray) -> int:
        return int(np.argmin(np.abs(1 - np.abs(q))))

    sos = np.zeros((n, 6))
    for si in range(n - 1, -1, -1):
        i = worst(p)
        p1 = p[i]
        p = np.delete(p, i)
        if np.isreal(p1) and np.isreal(p).sum() == 0:  # the last real pole
            j = _nearest(z, p1, "real")
            z1 = z[j]
            z = np.delete(z, j)
            sos[si] = _section([z1, 0], [p1, 0])
        elif len(p) + 1 == len(z) and not np.isreal(p1) and np.isreal(p).sum() == 1 and np.isreal(z).sum() == 1:
            j = _nearest(z, p1, "complex")  # one real pole and zero left: take a complex zero
            z1 = z[j]
            z = np.delete(z, j)
            sos[si] = _section([z1, z1.conjugate()], [p1, p1.conjugate()])
        else:
            if np.isreal(p1):
                reals = np.flatnonzero(np.isreal(p))
                i2 = reals[worst(p[reals])]
                p2 = p[i2]
                p = np.delete(p, i2)
            else:
                p2 = p1.conjugate()
            if len(z) > 0:
                j = _nearest(z, p1, "any")
                z1 = z[j]
                z = np.delete(z, j)
                if not np.isreal(z1):
                    sos[si] = _section([z1, z1.conjugate()], [p1, p2])
                elif len(z) > 0:
                    j = _nearest(z, p1, "real")
                    z2 = z[j]
                    z = np.delete(z, j)
                    sos[si] = _section([z1, z2], [p1, p2])
                else:
                    sos[si] = _section([z1], [p1, p2])
            else:
                sos[si] = _section([], [p1, p2])
    sos[0, :3] *= k
    return sos
