"""Real state-space realizations of a SISO zeros-poles-gain: a cascade of real sections.

Each section has at most two poles and two zeros, realized in observable canonical form,
and the sections are connected in series. No polynomial of degree above two is formed.

Two choices decide how well the realization keeps the transfer function in floating
point (and so everything computed from it: discrete models, exact references, zeros):

- **pairing**: every pole group (a complex pair, or two real poles) takes the zeros
  *nearest* to it (in frequency: the log of the moduli), so a section's zeros and
  poles partly cancel instead of producing large intermediate gains;
- **gain distribution** (default): each section is scaled to unit gain at its natural
  frequency and what is left of the gain is shared evenly among the sections; the whole
  system matrix ``[[A, B], [C, D]]`` is then balanced. Without it a gain of 1e12 travels
  through D into the later sections' B (``|B| = 1e13`` next to ``C = 1``), which costs
  digits in the DC gain of stiff, lightly damped systems of order 10 and more.
"""

from __future__ import annotations

import numpy as np

from ._linalg import balance_scaling

__all__ = ["pair_conjugates", "zpk_to_ss"]


def pair_conjugates(r: np.ndarray, what: str = "roots", tol: float = 1e-8) -> np.ndarray:
    """Return roots of a real polynomial with exact conjugate symmetry.

    Real roots come first (sorted), then complex pairs as (a+jb, a-jb) with b > 0.
    Raises ValueError if the roots do not come in conjugate pairs.
    """
    r = np.asarray(r, dtype=complex)
    scale = np.maximum(1.0, np.abs(r))
    is_real = np.abs(r.imag) <= tol * scale
    reals = np.sort(r[is_real].real)
    cplx = list(r[~is_real])
    pos = sorted([c for c in cplx if c.imag > 0], key=lambda c: (c.real, c.imag))
    neg = [c for c in cplx if c.imag < 0]
    if len(pos) != len(neg):
        raise ValueError(f"{what} must come in complex-conjugate pairs for a real system")
    out = [complex(x) for x in reals]
    for c in pos:
        j = int(np.argmin([abs(c.conjugate() - d) for d in neg]))
        d = neg.pop(j)
        if abs(c.conjugate() - d) > 1e-6 * max(1.0, abs(c)):
            raise ValueError(f"{what} must come in complex-conjugate pairs for a real system")
        m = 0.5 * (c + d.conjugate())
        out.extend([m, m.conjugate()])
    return np.array(out, dtype=complex)


def _pole_groups(p: np.ndarray) -> list[list[complex]]:
    """Complex pairs, then the real poles two by two (sorted), a last odd one alone."""
    groups = [[x, x.conjugate()] for x in p if x.imag > 0]
    reals = sorted(x.real for x in p if x.imag == 0)
    groups += [[complex(reals[i]), complex(reals[i + 1])] for i in range(0, len(reals) - 1, 2)]
    if len(reals) % 2:
        groups.append([complex(reals[-1])])
    return groups


def _rel(a: complex, g: list[complex]) -> float:
    """How far a zero is from a pole group in frequency: ``|log(|a| / |p|)|`` (a zero at
    2 is nearer a pole pair at 2.2j than one at 160j), the plain distance as tie-break."""
    x = g[0]
    la, lx = np.log(max(abs(a), 1e-300)), np.log(max(abs(x), 1e-300))
    return float(abs(la - lx)) + 1e-3 * min(abs(a - y) for y in g) / max(abs(a), abs(x), 1e-300)


def pair_sections(zeros: np.ndarray, poles: np.ndarray) -> list[tuple[list[complex], list[complex]]]:
    """``(zeros, poles)`` of each section: every pole group with its nearest zeros.

    Complex zero pairs go to two-pole groups (there are enough: ``2 c <= n``), nearest
    pair first over all (pair, group) combinations; then each real zero, nearest first,
    to a group with room.
    """
    groups = _pole_groups(poles)
    mine: list[list[complex]] = [[] for _ in groups]
    zc = [q for q in zeros if q.imag > 0]
    two = [i for i, g in enumerate(groups) if len(g) == 2]
    cand = sorted((_rel(q, groups[i]), k, i) for k, q in enumerate(zc) for i in two)
    used_z: set[int] = set()
    for _, k, i in cand:
        if k in used_z or mine[i]:
            continue
        mine[i] = [zc[k], zc[k].conjugate()]
        used_z.add(k)
    if len(used_z) < len(zc):
        raise ValueError("improper system: more zeros than poles")
    zr = [complex(q.real) for q in zeros if q.imag == 0]
    cand = sorted((_rel(q, g), k, i) for k, q in enumerate(zr) for i, g in enumerate(groups))
    used_r: set[int] = set()
    for _, k, i in cand:
        if k in used_r or len(mine[i]) >= len(groups[i]):
            continue
        mine[i].append(zr[k])
        used_r.add(k)
    if len(used_r) < len(zr):
        raise ValueError("improper system: more zeros than poles")
    return list(zip(mine, groups))


def zpk_to_ss(zeros: np.ndarray, poles: np.ndarray, gain: float, *, distribute: bool = True):
    """Real state-space realization of a proper SISO zpk, as a balanced cascade of sections.

    See the module: nearest pairing of zeros to poles, and (``distribute=True``, the
    default) each section at unit gain at its natural frequency with the rest of the gain
    shared evenly and the whole system matrix balanced; ``distribute=False`` keeps the
    gain in D and balances A only.
    """
    zeros = pair_conjugates(zeros, "zeros")
    poles = pair_conjugates(poles, "poles")
    n = len(poles)
    if len(zeros) > n:
        raise ValueError("improper system: more zeros than poles")
    secs = [(np.real(np.poly(z)) if z else np.array([1.0]), np.real(np.poly(g)))
            for z, g in pair_sections(zeros, poles)]
    scales = [_section_scale(num, den) if distribute else 1.0 for num, den in secs]
    rest = float(gain) / float(np.prod(scales)) if secs else float(gain)
    if distribute and secs:
        share = abs(rest) ** (1.0 / len(secs))
        secs = [(num * (g * share), den) for (num, den), g in zip(secs, scales)]
        d0 = float(np.sign(rest))
    else:
        d0 = float(gain)
    A = np.zeros((0, 0))
    B = np.zeros((0, 1))
    C = np.zeros((1, 0))
    D = np.array([[d0]])
    for num, den in secs:
        a, b, c, d = _tf2ss_small(num, den)
        na = A.shape[0]
        A = np.block([[A, np.zeros((na, a.shape[0]))], [b @ C, a]])
        B = np.vstack([B, b @ D])
        C = np.hstack([d @ C, c])
        D = d @ D
    if n:
        # balance for conditioning (diagonal similarity, exact in floating point)
        if distribute:
            sca = balance_scaling(np.block([[A, B], [C, D]]))  # scipy's matrix_balance, exactly
            sca = sca[:n] / sca[n]
        else:
            sca = balance_scaling(A)
        A = A * sca[None, :] / sca[:, None]
        B = B / sca[:, None]
        C = C * sca[None, :]
    return A, B, C, D


def _section_scale(num: np.ndarray, den: np.ndarray) -> float:
    """1 / |num(j w) / den(j w)| at the section's natural frequency w (1 if degenerate)."""
    w = float(np.sqrt(abs(den[-1]))) if len(den) == 3 else abs(float(den[-1]))
    w = w if w > 0 else 1.0
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        h = float(abs(np.polyval(num, 1j * w) / np.polyval(den, 1j * w)))
    if not (np.isfinite(h) and h > 0):  # a zero (or pole) on the natural frequency: the DC gain, else 1
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            h = float(abs(num[-1] / den[-1])) if den[-1] != 0 else 0.0
    return 1.0 / h if np.isfinite(h) and h > 0 else 1.0


def _tf2ss_small(num: np.ndarray, den: np.ndarray):
    """Observable canonical form of a monic real section of degree <= 2."""
    n = len(den) - 1
    num = np.concatenate([np.zeros(n + 1 - len(num)), num])
    d = num[0]
    r = num[1:] - d * den[1:]
    A = np.zeros((n, n))
    A[:, 0] = -den[1:]
    if n > 1:
        A[: n - 1, 1:] = np.eye(n - 1)
    B = r.reshape(n, 1)
    C = np.zeros((1, n))
    C[0, 0] = 1.0
    return A, B, C, np.array([[d]])
