"""Second-order sections of a discrete zpk (the view :attr:`DiscreteModel.sos` is built on).

The sections are a *derived* form: :mod:`sdpkit._derived` checks them against the
state space before a model simulates on them.
"""

from __future__ import annotations

import numpy as np

__all__ = ["zpk_sections"]


def zpk_sections(zeros, poles, gain) -> np.ndarray:
    """Second-order sections ``[b0, b1, b2, 1, a1, a2]`` of a proper real zpk in z.

    Poles are taken nearest the unit circle first, each with the zeros nearest to it
    (scipy's "nearest" pairing), and those sections are placed last; the gain goes into
    the first section. A section with fewer zeros than poles keeps its numerator
    right-aligned, so the sections realize exactly ``H(z)`` (no time advance), and a
    section with one pole has denominator ``[1, -p, 0]``.
    """
    from ._realization import pair_conjugates

    z = list(pair_conjugates(np.asarray(zeros, complex), "zeros", tol=1e-7))
    p = pair_conjugates(np.asarray(poles, complex), "poles", tol=1e-7)
    if len(z) > len(p):
        raise ValueError("improper discrete model: more zeros than poles")
    # pole groups: complex pairs, real poles two by two (closest to the circle together)
    cp = [x for x in p if x.imag > 0]
    rp = sorted([x.real for x in p if x.imag == 0], key=lambda r: abs(1 - abs(r)))
    groups = [[x, x.conjugate()] for x in cp]
    groups += [[complex(rp[i]), complex(rp[i + 1])] for i in range(0, len(rp) - 1, 2)]
    if len(rp) % 2:
        groups.append([complex(rp[-1])])
    groups.sort(key=lambda g: abs(1 - abs(g[0])))  # nearest the circle first
    # complex zero pairs first, one per two-pole section (there are enough: 2 c <= zeros
    # <= poles), then real zeros into the remaining room; each time the nearest
    zc = [q for q in z if q.imag > 0]
    zr = [q.real for q in z if q.imag == 0]
    mine: list[list[complex]] = [[] for _ in groups]
    for gi, g in enumerate(groups):
        if len(g) == 2 and zc:
            i = min(range(len(zc)), key=lambda i: abs(zc[i] - g[0]))
            q = zc.pop(i)
            mine[gi] = [q, q.conjugate()]
    for gi, g in enumerate(groups):
        while len(mine[gi]) < len(g) and zr:
            i = min(range(len(zr)), key=lambda i: abs(zr[i] - g[0]))
            mine[gi].append(complex(zr.pop(i)))
    z = zc + zr
    secs = []
    for g, mz in zip(groups, mine):
        num = np.real(np.poly(mz)) if mz else np.array([1.0])
        den = np.real(np.poly(g))
        if len(g) == 1:
            den = np.concatenate([den, [0.0]])
            num = np.concatenate([num, [0.0]])
        secs.append(np.concatenate([np.zeros(3 - len(num)), num, den]))
    if z:  # pragma: no cover - more zeros than poles was refused above
        raise ValueError("could not pair the zeros into sections")
    if not secs:
        return np.array([[float(gain), 0.0, 0.0, 1.0, 0.0, 0.0]])
    out = np.array(secs[::-1], dtype=float)  # nearest the circle last
    out[0, :3] *= float(gain)
    return out
