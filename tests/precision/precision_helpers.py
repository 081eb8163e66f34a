"""Shared helpers of the precision tests: corner values of a format, and MPFR rounding."""

from __future__ import annotations

import gmpy2
import numpy as np

MODES = {
    "nearest": gmpy2.RoundToNearest,
    "zero": gmpy2.RoundToZero,
    "up": gmpy2.RoundUp,
    "down": gmpy2.RoundDown,
}


def mpfr_context(fmt, rounding):
    """An MPFR context for a Format: MPFR's exponents are one more (m in [0.5, 1))."""
    if fmt.subnormals:
        return gmpy2.context(precision=fmt.t, emax=fmt.emax + 1, emin=fmt.emin - fmt.t + 2,
                             subnormalize=True, round=MODES[rounding])
    return gmpy2.context(precision=fmt.t, emax=fmt.emax + 1, emin=fmt.emin + 1,
                         subnormalize=False, round=MODES[rounding])


def mpfr_round(fmt, rounding, xs):
    ctx = mpfr_context(fmt, rounding)
    return np.array([float(ctx.plus(gmpy2.mpfr(float(x), 53))) for x in xs])


def mpfr_op(fmt, rounding, op, a, b=None):
    ctx = mpfr_context(fmt, rounding)
    f = {"add": ctx.add, "sub": ctx.sub, "mul": ctx.mul, "div": ctx.div}.get(op)
    out = []
    for i in range(len(a)):
        x = gmpy2.mpfr(float(a[i]), 53)
        if op == "sqrt":
            r = ctx.sqrt(x)
        else:
            r = f(x, gmpy2.mpfr(float(b[i]), 53))
        out.append(float(r))
    return np.array(out)


def corner_values(fmt) -> np.ndarray:
    """Every edge of the format: binade edges and their neighbours, ties and their
    neighbours, overflow thresholds, subnormal/underflow boundaries, zeros, inf, NaN."""
    with np.errstate(over="ignore", invalid="ignore"):
        return _corner_values(fmt)


def _corner_values(fmt) -> np.ndarray:
    t, emin, emax = fmt.t, fmt.emin, fmt.emax
    vals = [0.0, -0.0, np.inf, -np.inf, np.nan, 5e-324, 2.2250738585072014e-308, 1.7976931348623157e308]
    lo_e = emin - t - 3
    # every binade of a narrow format; of a wide one, the edges of the range, those
    # around 1 and every 37th
    binades = set(range(max(lo_e, -1074), min(emax + 3, 1024)))
    if len(binades) > 120:
        binades = {e for e in binades if e < emin + 4 or e > emax - 4 or -8 <= e <= 8 or e % 37 == 0}
    for e in sorted(binades):
        p = np.ldexp(1.0, e)
        if not np.isfinite(p):
            continue
        q = max(e, emin) - t + 1 if fmt.subnormals else (e - t + 1 if e >= emin else emin)
        ulp = np.ldexp(1.0, q)
        cands = [p, np.nextafter(p, 0), np.nextafter(p, np.inf), p + ulp, p - ulp / 2, p + ulp / 2,
                 p + ulp * 1.5, p + 2.5 * ulp, p - ulp / 4, 3 * p / 2]
        for c in cands:
            if np.isfinite(c) and c > 0:
                vals += [c, np.nextafter(c, 0), np.nextafter(c, np.inf)]
    # the largest finite value, the overflow threshold (max + half ulp) and around
    mx = fmt.max
    half = np.ldexp(1.0, emax - t)
    for c in (mx, mx + half, mx + 2 * half, mx - half):
        if np.isfinite(c):
            vals += [c, np.nextafter(c, 0), np.nextafter(c, np.inf)]
    # underflow: half the smallest positive, the smallest normal and neighbours
    for c in (fmt.min_positive, fmt.min_positive / 2, fmt.min_positive * 1.5, fmt.min_normal,
              fmt.min_normal / 2, fmt.min_normal * 0.75, fmt.min_normal - fmt.min_positive / 2):
        if c > 0:
            vals += [c, np.nextafter(c, 0), np.nextafter(c, np.inf)]
    v = np.array(vals, dtype=float)
    v = v[np.isnan(v) | (np.abs(v) >= 0)]
    return np.concatenate([v, -v])


def random_values(rng, fmt, n) -> np.ndarray:
    """Random doubles: half with uniform random bit patterns (every kind of double), half
    with exponents spread over the format's range and beyond, random significands."""
    a = rng.integers(0, 2**64, size=n // 2, dtype=np.uint64).view(np.float64)
    e = rng.integers(fmt.emin - fmt.t - 4, fmt.emax + 3, size=n - n // 2)
    m = rng.uniform(1.0, 2.0, size=e.size) * rng.choice([-1.0, 1.0], size=e.size)
    b = np.ldexp(m, np.clip(e, -1074, 1023))
    return np.concatenate([a, b])


def same(a, b) -> np.ndarray:
    """Element-wise bit identity up to NaN payloads (and the sign of zero counted)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    return ((a == b) & (np.signbit(a) == np.signbit(b))) | (np.isnan(a) & np.isnan(b))
