"""Compiled rounding kernels: one correctly rounded conversion, and the arithmetic built on it
(the algorithm: docs/precision.md, "What is exact"). Values are float64 in and out, on the
format's grid. A format is ``(t, emin, emax, sub, sat)``: significand bits (leading bit
included), exponent range, subnormals (1/0), saturation on overflow (1/0); the rounding mode
an integer code (:data:`NEAREST` ... :data:`STOCHASTIC`).

:func:`round_core` rounds ``(x + tail) * 2**shift`` with ``x = RN64(x + tail)`` knowing only
the tail's direction ``d`` (+1 when it increases ``|x|``, -1, 0): enough for every t <= 53
(the midpoint of two doubles, an integer on a significand two bits longer, stands in for the
exact value). add/sub/mul/div/sqrt get ``x`` and ``d`` from error-free transformations
(TwoSum; TwoProd by one fused multiply-add; exact residuals), scaling extreme operands to
[0.5, 2): correctly rounded for t <= 53 in every mode but stochastic, whose probability comes
from that stand-in (off by at most 2**(t-54)). Random bits are 63-bit integers (an array for
the array drivers, a SplitMix64 state in simulations); no global random state.

One module on purpose: numba's disk cache checks only a function's own file, and the array
drivers at the end inline the scalar kernels (``_loop``'s loops are keyed by this file's hash).
"""

from __future__ import annotations

import math

import numpy as np
from numba import int64, njit
from numba.core import types as _nt
from numba.extending import intrinsic

NEAREST = 0
ZERO = 1
UP = 2
DOWN = 3
STOCHASTIC = 4

#: a typed zero for round_core's calls (a literal 0 compiles another copy: ~2.5 s for three)
_Z = np.int64(0)


@njit(cache=True, inline="always", error_model="numpy")
def bitlen(n):
    """Number of bits of a non-negative int64 (0 for 0)."""
    b = 0
    s = 32
    while s:  # binary search over the shifts 32, 16, ..., 1 (unrolled by the compiler)
        if n >> s:
            n >>= s
            b += s
        s >>= 1
    return b + n


@njit(cache=True, inline="always", error_model="numpy")
def splitmix63(state):
    """Next 63-bit random integer from a SplitMix64 state ``state[0]`` (uint64), advanced."""
    z = state[0] + np.uint64(0x9E3779B97F4A7C15)
    state[0] = z
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return int64(z >> np.uint64(1))


_ABS = 0x7FFFFFFFFFFFFFFF
_FRAC = 0xFFFFFFFFFFFFF  # 52 fraction bits
_HIDDEN = 0x10000000000000  # 2**52


@njit(cache=True, inline="always", error_model="numpy")
def _bits(x):
    return np.float64(x).view(np.int64)


@njit(cache=True, inline="always", error_model="numpy")
def _from_bits(b):
    return np.int64(b).view(np.float64)


@njit(cache=True, error_model="numpy")
def _overflow(neg, t, emax, sat, mode):
    """The result of an overflow: the largest finite value or an infinity, by mode."""
    maxf = _from_bits(((emax + 1023) << 52) | (((int64(1) << (t - 1)) - 1) << (53 - t)))
    if sat or mode == ZERO:
        big = maxf
    elif mode == UP:
        big = maxf if neg else math.inf
    elif mode == DOWN:
        big = math.inf if neg else maxf
    else:
        big = math.inf
    return -big if neg else big


@njit(cache=True, error_model="numpy")
def _compose(neg, K, q):
    """The double ``(-1)**neg * K * 2**q`` (exact: the caller guarantees it is a double)."""
    if K == 0:
        return -0.0 if neg else 0.0
    bl = bitlen(K)
    er = q + bl - 1
    if er >= -1022:
        if bl <= 53:
            sig = K << (53 - bl)
        else:
            sig = K >> (bl - 53)
        b = ((er + 1023) << 52) | (sig & _FRAC)
    else:
        b = K << (q + 1074)
    if neg:
        b |= np.int64(-9223372036854775807 - 1)
    return _from_bits(b)


@njit(cache=True, error_model="numpy")
def round_core(x, d, shift, t, emin, emax, sub, sat, mode, r63):
    """Round ``(x + tail) * 2**shift`` to the format; ``x`` finite and non-zero, ``d`` the
    tail's direction (module text), ``r63`` uniform in [0, 2**63) (stochastic rounding only)."""
    u = _bits(x)
    neg = u < 0
    a = u & _ABS
    ef = a >> 52
    e = ef - 1023 + shift
    # fast path: x normal, the result's binade normal in the format, tail not on the grid
    if ef != 0 and e >= emin and e <= emax and t <= 52:
        sh = 53 - t
        rem = a & ((int64(1) << sh) - 1)
        if d == 0 or rem != 0:
            # branch-free within a mode: add an increment, drop the low bits
            if mode == NEAREST:
                # the last kept bit (t = 1 keeps only the leading bit, which is odd)
                lsb = ((a >> sh) & 1) | int64(t == 1)
                adj = int64(d > 0) | (int64(d == 0) & lsb)
                inc = (int64(1) << (sh - 1)) - 1 + adj
            elif mode == STOCHASTIC:
                inc = int64(r63 < (((rem << 2) + 2 * d) << (61 - sh))) << sh
            elif mode == ZERO:
                inc = int64(0)
            else:
                inc = ((int64(1) << sh) - 1) * int64((mode == UP) != neg)
            a2 = (((a + inc) >> sh) << sh) + (int64(shift) << 52)
            if (a2 >> 52) - 1023 > emax:
                return _overflow(neg, t, emax, sat, mode)
            if neg:
                a2 |= np.int64(-9223372036854775807 - 1)
            return _from_bits(a2)
    # general path: extended significand N with two extra bits, exponent E2
    if ef == 0:
        M = a  # double subnormal (then d == 0)
        E2 = -1076 + shift
    else:
        M = (a & _FRAC) | _HIDDEN
        E2 = ef - 1077 + shift
    if d == 0:
        N = M << 2
    elif d > 0:
        N = (M << 2) + 2
    elif M == _HIDDEN:  # x a power of two, exact value just below it
        N = (M << 2) - 1
    else:
        N = (M << 2) - 2
    em = E2 + bitlen(N) - 1  # exponent of the leading bit of the exact value
    if em < emin:
        q = emin - t + 1 if sub else emin
    else:
        q = em - t + 1
    sh = q - E2
    if sh <= 0:  # already on the grid (only possible when d == 0)
        K = N
        q = E2
    else:
        if sh >= 63:
            kept = int64(0)
            # N < 2**55 <= 2**(sh-1): strictly below half a quantum, and not zero
            above = False
            tie = False
            inexact = True
            thr = N >> (sh - 63) if sh - 63 < 63 else int64(0)
        else:
            kept = N >> sh
            rem = N & ((int64(1) << sh) - 1)
            half = int64(1) << (sh - 1)
            above = rem > half
            tie = rem == half
            inexact = rem != 0
            thr = rem << (63 - sh)
        up = False
        if mode == NEAREST:
            if above:
                up = True
            elif tie:
                if d == 0:
                    up = (kept & 1) == 1
                else:
                    # the midpoint stand-in is a grid midpoint (t = 53): the exact value
                    # is on the side of x, which is RN64 of it
                    up = d < 0
        elif mode == UP:
            up = inexact and not neg
        elif mode == DOWN:
            up = inexact and neg
        elif mode == STOCHASTIC:
            up = r63 < thr
        K = kept + 1 if up else kept
    if K == 0:
        return -0.0 if neg else 0.0
    if q + bitlen(K) - 1 > emax:
        return _overflow(neg, t, emax, sat, mode)
    return _compose(neg, K, q)


@njit(cache=True, inline="always", error_model="numpy")
def _direction(s, tail):
    """+1 if the tail increases |s|, -1 if it decreases it, 0 if it is zero (branch-free)."""
    return (int64(tail > 0.0) - int64(tail < 0.0)) * (int64(s > 0.0) - int64(s < 0.0))


@njit(cache=True, error_model="numpy")
def round_scalar(x, t, emin, emax, sub, sat, mode, r63):
    """Round one double to the format (NaN, infinities and zeros pass unchanged)."""
    if x != x or x == 0.0 or math.isinf(x):
        return x
    return round_core(x, _Z, _Z, t, emin, emax, sub, sat, mode, r63)


@intrinsic
def _fma(typingctx, a, b, c):
    """``a * b + c`` rounded once (``llvm.fma.f64``: the FMA instruction, or libm's ``fma``)."""
    if not all(isinstance(x, _nt.Float) for x in (a, b, c)):
        return None
    sig = _nt.float64(_nt.float64, _nt.float64, _nt.float64)

    def codegen(context, builder, signature, args):
        return builder.fma(*(context.cast(builder, v, ty, _nt.float64) for v, ty in zip(args, signature.args)))

    return sig, codegen


@njit(cache=True, inline="always", error_model="numpy")
def _two_prod_err(a, b, p):
    """The exact error ``a*b - p`` of ``p = RN(a*b)`` when it does not underflow (the callers'
    ranges): one fused multiply-add, exact as the error is a double (Dekker's value too)."""
    return _fma(a, b, -p)


@njit(cache=True, inline="always", error_model="numpy")
def _two_prod(a, b):
    p = a * b
    return p, _two_prod_err(a, b, p)


@njit(cache=True, error_model="numpy")
def _add_exact(a, b, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded ``a + b`` (both doubles) in the format."""
    s = a + b
    if s == 0.0:
        if a != 0.0 or b != 0.0:  # exact cancellation x + (-x)
            return -0.0 if mode == DOWN else 0.0
        if mode == DOWN:  # signed zeros: -0 unless both are +0
            neg = math.copysign(1.0, a) < 0.0 or math.copysign(1.0, b) < 0.0
            return -0.0 if neg else 0.0
        return s
    if s != s:
        return s
    shift = 0
    if math.isinf(s):
        if math.isinf(a) or math.isinf(b):
            return s
        # overflow of the double sum: halve both (exact at these magnitudes)
        a = a * 0.5
        b = b * 0.5
        s = a + b
        shift = 1
    bb = s - a
    err = (a - (s - bb)) + (b - bb)
    return round_core(s, _direction(s, err), shift, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, error_model="numpy")
def _mul_exact(a, b, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded ``a * b``."""
    p = a * b
    ap = abs(p)
    shift = 0
    if ap > 1e-290 and ap < 1e300 and abs(a) < 1e290 and abs(b) < 1e290:
        # TwoProd is exact here: no overflow in the split, no underflow in the error
        err = _two_prod_err(a, b, p)
    else:
        if a == 0.0 or b == 0.0 or a != a or b != b or math.isinf(a) or math.isinf(b):
            return p
        # extreme magnitudes: scale both operands to [0.5, 1) and carry the exponent
        ma, ea = math.frexp(a)
        mb, eb = math.frexp(b)
        p = ma * mb
        err = _two_prod_err(ma, mb, p)
        shift = ea + eb
    return round_core(p, _direction(p, err), shift, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, error_model="numpy")
def _div_exact(a, b, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded ``a / b`` (the tail's sign from the exact residual)."""
    if a == 0.0 or b == 0.0 or a != a or b != b or math.isinf(a) or math.isinf(b):
        return round_scalar(a / b, t, emin, emax, sub, sat, mode, r63)
    ma, ea = math.frexp(a)
    mb, eb = math.frexp(b)
    q = ma / mb
    p, e = _two_prod(q, mb)
    r = (ma - p) - e  # exact: ma = q*mb + r
    tail = r if mb > 0.0 else -r  # sign of r/mb
    return round_core(q, _direction(q, tail), ea - eb, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, error_model="numpy")
def _sqrt_exact(a, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded square root (the tail's sign from the exact residual a - s*s)."""
    if a != a or a == 0.0:  # NaN, and sqrt(-0) = -0
        return a
    if a < 0.0:
        return math.nan
    if math.isinf(a):
        return a
    m, e = math.frexp(a)  # a = m 2**e, m in [0.5, 1)
    if e % 2 != 0:
        m2 = m * 2.0
        k = (e - 1) // 2
    else:
        m2 = m * 4.0
        k = (e - 2) // 2
    s = math.sqrt(m2)  # in [1, 2)
    p, err = _two_prod(s, s)
    r = (m2 - p) - err
    return round_core(s, _direction(s, r), k, t, emin, emax, sub, sat, mode, r63)


# ---------------------------------------------------------------- the fast front end
# RN64(v) rounds to the same format value as the exact v unless it lies on a rounding boundary
# of the format (a grid point for the directed modes, a midpoint for nearest): the boundaries
# are doubles. Only then is the error-free transformation needed, and only its sign. A result
# on a boundary known to be exact (x * 2**k, x * 0, a zero TwoSum error) in a normal binade of
# the format is its own rounding (tests/precision/test_precision_ops.py checks all against MPFR).
_SIGN = np.int64(-9223372036854775807 - 1)


@njit(cache=True, inline="always", error_model="numpy")
def _fast(s, t, emin, emax, sat, mode):
    """``(True, round(s))`` when that is the rounding of the exact value, else ``(False, s)``."""
    u = _bits(s)
    a = u & _ABS
    ef = a >> 52
    sh = 53 - t
    mask = (int64(1) << sh) - 1
    rem = a & mask
    half = (mask + 1) >> 1
    lo = max(emin + 1023, 1)  # a normal binade of the double and the format: one unsigned test
    ok = mode != STOCHASTIC and np.uint64(ef - lo) <= np.uint64(emax + 1023 - lo)
    # nearest: not a midpoint (t = 53: no remainder is -1, RN64 is it); directed: off the grid
    ok = ok and (rem != (half if sh > 0 else int64(-1)) if mode == NEAREST else rem != 0)
    down = mode == ZERO or (mode == UP) == (u < 0)
    inc = half if mode == NEAREST else (int64(0) if down else mask)
    # the increment on the signed pattern rounds the magnitude (no carry reaches the sign)
    r = _from_bits((u + inc) & ~mask)
    if ok and ((a + inc) & ~mask) >> 52 > emax + 1023:
        r = _overflow(u < 0, t, emax, sat, mode)
    return ok, (r if ok else s)


@njit(cache=True, inline="always", error_model="numpy")
def _on_grid(s, t, emin, emax, mode):
    """``s`` a format value in a normal binade of the format, mode not stochastic: then an
    exact result ``s`` rounds to ``s`` in every mode (what the slow paths return for it)."""
    a = _bits(s) & _ABS
    lo = max(emin + 1023, 1)  # a normal double too: one unsigned range test, as in _fast
    return (mode != STOCHASTIC and np.uint64((a >> 52) - lo) <= np.uint64(emax + 1023 - lo)
            and (a & ((int64(1) << (53 - t)) - 1)) == 0)


@njit(cache=True, inline="always", error_model="numpy")
def _pow2(x):
    """``x`` a normal power of two (its products are exact unless they leave the normal doubles)."""
    b = _bits(x)
    return (b & _FRAC) == 0 and ((b >> 52) & 0x7FF) != 0


# forceinline (LLVM inlines them, compiled once), not inline="always" (numba's typed IR at
# every call site: ~4 s more compilation on a first word-length run, measured)
@njit(cache=True, forceinline=True, error_model="numpy")
def _off_grid(a, d, grow, step, lo):
    """Directed rounding of ``s + tail``, ``s`` on the grid in a normal binade (``a``: |s|'s bits,
    ``grow``: the mode rounds |s| up): the result's magnitude bits, or -1 below binade ``lo``
    (round_core decides). A step down from 2**e is the binade below's point: the decrement."""
    # branch-free in d (the sign of a rounding error: a branch on it is mispredicted half the time)
    up = int64(grow) & int64(d > 0)
    down = (int64(1) - int64(grow)) & int64(d < 0)
    a2 = a + (up - down) * step
    if down & int64((a2 >> 52) < lo):
        return int64(-1)
    return a2


@njit(cache=True, forceinline=True, error_model="numpy")
def _directed_on_grid(s, d, t, emin, emax, sat, mode):
    """``(True, rounding)`` of ``s + tail`` in a directed mode, ``s`` as :func:`_on_grid` says;
    ``(False, s)`` when the result leaves the format's normal binades downwards."""
    u = _bits(s)
    grow = mode != ZERO and (mode == UP) != (u < 0)
    a2 = _off_grid(u & _ABS, d, grow, int64(1) << (53 - t), emin + 1023)
    if a2 < 0:
        return False, s
    if (a2 >> 52) > emax + 1023:
        return True, _overflow(u < 0, t, emax, sat, mode)
    return True, _from_bits(a2 | (u & _SIGN))


@njit(cache=True, error_model="numpy")
def _settle(s, d, t, emin, emax, sub, sat, mode, r63):
    """Round ``s + tail`` with ``s = RN64(s + tail)`` and ``d`` the tail's direction (as in
    :func:`round_core`), on the bit pattern when ``s``'s binade is normal in the format."""
    u = _bits(s)
    a = u & _ABS
    ef = a >> 52
    lo = emin + 1023
    if mode != STOCHASTIC and ef != 0 and ef >= lo and ef <= emax + 1023:
        sh = 53 - t
        step = int64(1) << sh
        mask = step - 1
        rem = a & mask
        a2 = a
        if mode == NEAREST:
            if sh > 0:
                half = step >> 1
                if rem != half or d > 0:
                    a2 = (a + half) & ~mask
                elif d < 0:
                    a2 = a & ~mask
                else:  # an exact tie: to even (t = 1 keeps only the odd leading bit)
                    a2 = (a + half - 1 + (((a >> sh) & 1) | int64(t == 1))) & ~mask
        else:
            grow = mode != ZERO and (mode == UP) != (u < 0)
            if rem != 0:
                a2 = (a + mask) & ~mask if grow else a & ~mask
            else:
                a2 = _off_grid(a, d, grow, step, lo)
        if a2 >= 0:
            if (a2 >> 52) > emax + 1023:
                return _overflow(u < 0, t, emax, sat, mode)
            return _from_bits(a2 | (u & _SIGN))
    return round_core(s, d, _Z, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, error_model="numpy")
def _add_slow(a, b, s, t, emin, emax, sub, sat, mode, r63):
    if s != 0.0 and s - s == 0.0:  # finite, not zero: TwoSum is exact
        bb = s - a
        err = (a - (s - bb)) + (b - bb)
        return _settle(s, _direction(s, err), t, emin, emax, sub, sat, mode, r63)
    return _add_exact(a, b, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, inline="always", error_model="numpy")
def add_scalar(a, b, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded ``a + b`` (both doubles) in the format."""
    s = a + b
    ok, v = _fast(s, t, emin, emax, sat, mode)
    if ok:
        return v
    if _on_grid(s, t, emin, emax, mode):  # directed modes (t = 53: every normal sum), s finite
        bb = s - a
        err = (a - (s - bb)) + (b - bb)  # TwoSum's error, exact
        if err == 0.0:  # s is exact (x + 0, ...)
            return s
        ok, v = _directed_on_grid(s, _direction(s, err), t, emin, emax, sat, mode)
        if ok:
            return v
    return _add_slow(a, b, s, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, error_model="numpy")
def _mul_slow(a, b, p, t, emin, emax, sub, sat, mode, r63):
    ap = abs(p)
    if ap > 1e-290 and ap < 1e300 and abs(a) < 1e290 and abs(b) < 1e290:
        err = _two_prod_err(a, b, p)
        return _settle(p, _direction(p, err), t, emin, emax, sub, sat, mode, r63)
    return _mul_exact(a, b, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, inline="always", error_model="numpy")
def mul_scalar(a, b, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded ``a * b``."""
    p = a * b
    ok, v = _fast(p, t, emin, emax, sat, mode)
    if ok:
        return v
    if a == 0.0 or b == 0.0:  # an exact zero (or NaN for 0 * inf): the slow path returns p
        return p
    if _on_grid(p, t, emin, emax, mode):  # directed modes (t = 53: every normal product)
        if _pow2(a) or _pow2(b):  # x * 1.0 and the like: exact
            return p
        if abs(p) > 1e-290:  # the error does not underflow (p normal in the format: no overflow)
            err = _two_prod_err(a, b, p)
            if err == 0.0:
                return p
            ok, v = _directed_on_grid(p, _direction(p, err), t, emin, emax, sat, mode)
            if ok:
                return v
    return _mul_slow(a, b, p, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, inline="always", error_model="numpy")
def div_scalar(a, b, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded ``a / b`` (the tail's sign from the exact residual)."""
    ok, v = _fast(a / b, t, emin, emax, sat, mode)
    if ok:
        return v
    return _div_exact(a, b, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, inline="always", error_model="numpy")
def sqrt_scalar(a, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded square root (the tail's sign from the exact residual a - s*s)."""
    if a > 0.0:
        ok, v = _fast(math.sqrt(a), t, emin, emax, sat, mode)
        if ok:
            return v
    return _sqrt_exact(a, t, emin, emax, sub, sat, mode, r63)


@njit(cache=True, inline="always", error_model="numpy")
def sub_scalar(a, b, t, emin, emax, sub, sat, mode, r63):
    """Correctly rounded ``a - b``."""
    return add_scalar(a, -b, t, emin, emax, sub, sat, mode, r63)


# ---------------------------------------------------------------- vectorized drivers


@njit(cache=True, error_model="numpy")
def round_array(xb, ob, t, emin, emax, sub, sat, mode, rnd):
    """``ob[i] = bits(round(x[i]))`` on the int64 views of float64 arrays; ``rnd``: a 63-bit
    random integer per element (stochastic) or a length-1 dummy. Normal binades of the format
    are rounded on the bit pattern (a carry into the exponent is the binade change); the rest
    through :func:`round_core`."""
    sh = 53 - t
    mask = (int64(1) << sh) - 1
    keep = ~mask
    half_m1 = mask >> 1
    lo = emin + 1023
    hi = emax + 1023
    sign = np.int64(-9223372036854775807 - 1)
    for i in range(xb.size):
        u = xb[i]
        a = u & _ABS
        ef = a >> 52
        if ef >= lo and ef <= hi:
            if sh == 0:
                ob[i] = u
                continue
            neg = u < 0
            if mode == NEAREST:
                a2 = (a + half_m1 + (((a >> sh) & 1) | int64(t == 1))) & keep
            elif mode == ZERO:
                a2 = a & keep
            elif mode == UP:
                a2 = a & keep if neg else (a + mask) & keep
            elif mode == DOWN:
                a2 = (a + mask) & keep if neg else a & keep
            else:
                a2 = (a + (rnd[i] >> (63 - sh))) & keep
            if (a2 >> 52) > hi:
                ob[i] = _bits(_overflow(neg, t, emax, sat, mode))
            else:
                ob[i] = (u & sign) | a2
        elif ef == 2047 or a == 0:
            ob[i] = u
        else:
            r = rnd[i] if mode == STOCHASTIC else int64(0)
            ob[i] = _bits(round_core(_from_bits(u), _Z, _Z, t, emin, emax, sub, sat, mode, r))


@njit(cache=True, error_model="numpy")
def binop_array(op, a, b, out, t, emin, emax, sub, sat, mode, rnd):
    """Element-wise correctly rounded op: 0 add, 1 sub, 2 mul, 3 div."""
    stoch = mode == STOCHASTIC
    for i in range(a.size):
        r = rnd[i] if stoch else int64(0)
        if op == 0:
            out[i] = add_scalar(a[i], b[i], t, emin, emax, sub, sat, mode, r)
        elif op == 1:
            out[i] = sub_scalar(a[i], b[i], t, emin, emax, sub, sat, mode, r)
        elif op == 2:
            out[i] = mul_scalar(a[i], b[i], t, emin, emax, sub, sat, mode, r)
        else:
            out[i] = div_scalar(a[i], b[i], t, emin, emax, sub, sat, mode, r)


@njit(cache=True, error_model="numpy")
def sqrt_array(a, out, t, emin, emax, sub, sat, mode, rnd):
    stoch = mode == STOCHASTIC
    for i in range(a.size):
        r = rnd[i] if stoch else int64(0)
        out[i] = sqrt_scalar(a[i], t, emin, emax, sub, sat, mode, r)
