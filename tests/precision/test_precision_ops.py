"""Correctly rounded add/sub/mul/div/sqrt for every t <= 53, against MPFR (gmpy2).

Rounding a float64 result to t > 26 bits would be a double rounding, wrong whenever the
float64 result lands on a t-bit tie (about 2**(t-53) of random cases): these tests are
built to hit those cases, and the ties themselves."""

import math

import numpy as np
import pytest
from precision_helpers import mpfr_op, same

from sdpkit.precision import Format, custom_format, get_format

FORMATS = [
    get_format("binary16"),
    get_format("binary32"),
    custom_format(30, emax=300),
    get_format("sdp47"),
    custom_format(52, emax=1023),
    get_format("binary64"),
    custom_format(53, emax=60, emin=-60),
]
N = 2500


def _operands(rng, fmt, n, spread):
    """Format values with exponents within +-spread (and some near the range's ends)."""
    e = rng.integers(-spread, spread + 1, size=n)
    m = rng.uniform(1, 2, size=n) * rng.choice([-1.0, 1.0], size=n)
    x = fmt.round(np.ldexp(m, e))
    k = n // 10  # some at the edges of the range: overflow, underflow, subnormals
    edge = np.concatenate([
        fmt.round(np.ldexp(rng.uniform(1, 2, k), rng.integers(fmt.emax - 2, fmt.emax + 1, k))),
        fmt.round(np.ldexp(rng.uniform(1, 2, k), rng.integers(fmt.emin - fmt.t, fmt.emin + 3, k))),
    ])
    x[: 2 * k] = edge * rng.choice([-1.0, 1.0], size=2 * k)
    return x


def _ties(rng, fmt, n):
    """Pairs (a, b) whose exact sum is a t-bit tie or a hair off it: a is a format value,
    b a small format value placed at half an ulp of a, plus or minus a few ulps of b."""
    a = fmt.round(rng.uniform(1, 2, n) * 2.0 ** rng.integers(-3, 4, n))
    ulp_a = np.ldexp(1.0, np.floor(np.log2(np.abs(a))).astype(int) - fmt.t + 1)
    tweak = rng.integers(-2, 3, n) * np.ldexp(1.0, -fmt.t - 1) * ulp_a
    b = fmt.round(ulp_a / 2 + tweak) * rng.choice([-1.0, 1.0], n)
    return a, b


@pytest.mark.parametrize("fmt", FORMATS, ids=lambda f: f"t{f.t}_{f.emin}_{f.emax}")
@pytest.mark.parametrize("rounding", ["nearest", "zero", "up", "down"])
def test_ops_against_mpfr(fmt, rounding):
    rng = np.random.default_rng(fmt.t * 7 + len(rounding))
    spread = min(fmt.emax, 60)
    a = _operands(rng, fmt, N, spread)
    b = _operands(rng, fmt, N, spread)
    # near-cancellation and near-equal operands for add/sub, ties
    a2 = fmt.round(b * (1 + rng.integers(-8, 9, N) * np.ldexp(1.0, -fmt.t)))
    ta, tb = _ties(rng, fmt, N)
    cases = {
        "add": (np.concatenate([a, a2, ta]), np.concatenate([b, -b, tb])),
        "sub": (np.concatenate([a, a2]), np.concatenate([b, b])),
        "mul": (a, b),
        "div": (a, b),
        "sqrt": (np.abs(a), None),
    }
    for op, (x, y) in cases.items():
        if op == "sqrt":
            got = fmt.sqrt(x, rounding)
        else:
            got = getattr(fmt, op)(x, y, rounding)
        ref = mpfr_op(fmt, rounding, op, x, y)
        ok = same(got, ref)
        assert ok.all(), (
            f"{op}: {(~ok).sum()} of {ok.size} differ; a={x[~ok][:3]}, "
            f"b={None if y is None else y[~ok][:3]}, got={got[~ok][:3]}, mpfr={ref[~ok][:3]}"
        )


def test_double_rounding_is_avoided():
    # a + b = 1 + 2**-47 + 2**-80 exactly: float64 rounds to 1 + 2**-47, the 47-bit tie,
    # and rounding that to nearest-even would give 1; the correct result is 1 + 2**-46
    f = get_format("sdp47")
    a, b = 1.0 + 2.0**-47, 2.0**-80
    assert float(np.float64(a) + b) == a  # the float64 sum lost the sticky bit
    assert f.round(f.round(a) + b) != f.add(a, b)
    assert f.add(a, b) == 1.0 + 2.0**-46 and f.add(a, -b) == 1.0
    # the binade edge: 2 - tiny rounds below 2 in chopping
    assert f.sub(2.0, 2.0**-100, "zero") == 2.0 - 2.0**-46
    assert f.sub(2.0, 2.0**-100) == 2.0


def test_ops_specials_and_signed_zero():
    f = get_format("binary32")
    assert np.signbit(f.add(1.0, -1.0, "down")) and not np.signbit(f.add(1.0, -1.0))
    assert np.signbit(f.add(-0.0, -0.0)) and not np.signbit(f.add(0.0, -0.0))
    assert np.signbit(f.add(0.0, -0.0, "down"))
    assert np.signbit(f.mul(-0.0, 3.0)) and np.isnan(f.mul(0.0, np.inf))
    assert f.div(1.0, 0.0) == np.inf and f.div(-1.0, 0.0) == -np.inf and np.isnan(f.div(0.0, 0.0))
    assert np.signbit(f.sqrt(-0.0)) and np.isnan(f.sqrt(-1.0)) and f.sqrt(np.inf) == np.inf
    assert f.add(np.inf, -np.inf) != f.add(np.inf, -np.inf)  # NaN
    big = float(np.finfo(np.float32).max)
    assert f.add(big, big) == np.inf and f.add(big, big, "zero") == big
    assert f.mul(1e30, 1e30, "down") == big and f.mul(-1e30, 1e30, "up") == -big
    d = get_format("binary64")
    assert d.add(1.7e308, 1.7e308) == np.inf and d.add(1.7e308, 1.7e308, "zero") == np.finfo(float).max
    assert d.mul(1e-300, 1e-300, "up") == 5e-324 and d.mul(1e-300, 1e-300) == 0.0
    sat = Format("sat32", 24, 127, overflow="saturate")
    assert sat.mul(1e30, 1e30) == big and sat.add(-big, -big) == -big
    # broadcasting and shapes
    assert f.add(np.ones((2, 3)), [1.0, 2.0, 3.0]).shape == (2, 3)
    assert isinstance(f.mul(1.5, 2.0), float)
    with pytest.raises(ValueError, match="broadcast"):
        f.add(np.ones(3), np.ones(4))


def test_stochastic_add_frequencies_and_seeds():
    f = get_format("binary16")
    n = 100_000
    x = np.full(n, 1.0)
    y = np.full(n, 0.3 * 2**-10)  # 1 + 0.3 ulp
    r = f.add(x, y, "stochastic", rng=np.random.default_rng(2))
    assert set(np.unique(r)) == {1.0, 1.0 + 2**-10}
    p = (r > 1).mean()
    assert abs(p - 0.3) < 5 * np.sqrt(0.21 / n)
    assert np.array_equal(f.mul(x * 1.1, y, "stochastic", rng=5), f.mul(x * 1.1, y, "stochastic", rng=5))


def test_native_ops_one_type_for_both_dtypes():
    """NativeOps (the linear loop's hardware arithmetic, float32 or float64 by a run-time
    field) against numpy's IEEE float32 / float64 operations, compiled and from Python, on
    seeded operands of every magnitude (subnormal results, overflow, signed zeros)."""
    from numba import njit

    from sdpkit.precision._ops import NativeOps, NativeOps32, NativeOps64

    @njit
    def every_op(o, a, b, out):
        for i in range(a.size):
            x, y = a[i], b[i]
            out[i, 0] = o.add(x, y)
            out[i, 1] = o.sub(x, y)
            out[i, 2] = o.mul(x, y)
            out[i, 3] = o.div(x, y)
            out[i, 4] = o.sqrt(abs(x))
            out[i, 5] = o.store(x * 1.0000001)
            out[i, 6] = o.sin(x)
            out[i, 7] = o.atan2(x, y)
            out[i, 8] = o.neg(x)

    rng = np.random.default_rng(17)
    n = 400
    for f32, dt, peer in ((1, np.float32, NativeOps32()), (0, np.float64, NativeOps64())):
        info = np.finfo(dt)
        mag = 10.0 ** rng.uniform(np.log10(info.tiny) - 2, np.log10(info.max), n)
        a = (np.sign(rng.standard_normal(n)) * mag).astype(dt).astype(float)
        b = (np.sign(rng.standard_normal(n)) * 10.0 ** rng.uniform(-3, 3, n)).astype(dt).astype(float)
        a[:4] = [0.0, -0.0, float(info.max), float(info.tiny)]
        out = np.empty((n, 9))
        with np.errstate(all="ignore"):
            every_op(NativeOps(f32), a, b, out)
            A, B = a.astype(dt), b.astype(dt)
            want = np.stack([A + B, A - B, A * B, A / B, np.sqrt(np.abs(A)), (a * 1.0000001).astype(dt),
                             np.array([math.sin(v) for v in a]).astype(dt),  # libm's, as numba's
                             np.array([math.atan2(v, w) for v, w in zip(a, b)]).astype(dt), -A], axis=1).astype(float)
        assert np.array_equal(out.view(np.int64), want.view(np.int64)), f32
        o = NativeOps(f32)  # the Python methods are NativeOps32's / NativeOps64's
        for i in range(0, n, 37):
            assert o.add(a[i], b[i]) == peer.add(a[i], b[i]) == out[i, 0]
            assert o.sqrt(abs(a[i])) == peer.sqrt(abs(a[i]))


@pytest.mark.parametrize("fmt", [*FORMATS, custom_format(11, emax=15, subnormals=False), get_format("bfloat16")],
                         ids=lambda f: f"t{f.t}_{f.emin}_{f.emax}_{int(f.subnormals)}")
@pytest.mark.parametrize("rounding", ["nearest", "zero", "up", "down"])
def test_exact_results_against_mpfr(fmt, rounding):
    """The kernels' shortcut for exact results (a product by zero or by a power of two, a sum
    whose TwoSum error is zero) against MPFR: format values and arbitrary doubles, products
    pushed into the format's subnormals, below them and past its overflow threshold, signed
    zeros, infinities and NaN."""
    rng = np.random.default_rng(fmt.t * 11 + len(rounding))
    n = 700
    x = np.concatenate([_operands(rng, fmt, n, min(fmt.emax, 60)),   # format values
                        rng.standard_normal(n // 2) * 10.0 ** rng.uniform(-30, 30, n // 2)])  # any doubles
    m = x.size
    k = rng.integers(-fmt.t - 8, 9, m)  # powers of two, many carrying products out of the range
    k[: m // 3] = rng.integers(fmt.emin - fmt.t - 4, fmt.emax + 4, m // 3) - np.floor(
        np.log2(np.abs(x[: m // 3]) + 1e-300)).astype(int)
    p2 = np.ldexp(rng.choice([-1.0, 1.0], m), np.clip(k, -1074, 1023))
    p2[:8] = [1.0, -1.0, 0.5, 2.0, 0.0, -0.0, np.inf, -np.inf]
    x[8:12] = [0.0, -0.0, np.inf, np.nan]
    mul_a, mul_b = np.concatenate([x, p2, x]), np.concatenate([p2, x, np.where(np.arange(m) % 2, 0.0, -0.0)])
    # sums: x + 0, 0 + x, x + (-x), and sums of format values of related magnitudes (many exact)
    zeros = np.where(np.arange(m) % 2, 0.0, -0.0)
    with np.errstate(all="ignore"):
        y = fmt.round(x * rng.integers(-3, 4, m) * 0.25)
    add_a = np.concatenate([x, zeros, x, fmt.round(x)])
    add_b = np.concatenate([zeros, x, -x, y])
    with np.errstate(all="ignore"):
        for op, (a, b) in {"mul": (mul_a, mul_b), "add": (add_a, add_b), "sub": (add_a, -add_b)}.items():
            got = getattr(fmt, op)(a, b, rounding)
            ref = mpfr_op(fmt, rounding, op, a, b)
            ok = same(got, ref)
            assert ok.all(), (f"{op}: {(~ok).sum()} of {ok.size} differ; a={a[~ok][:3]}, b={b[~ok][:3]}, "
                              f"got={got[~ok][:3]}, mpfr={ref[~ok][:3]}")


@pytest.mark.parametrize("fmt", [*FORMATS, custom_format(11, emax=15, subnormals=False)],
                         ids=lambda f: f"t{f.t}_{f.emin}_{f.emax}_{int(f.subnormals)}")
@pytest.mark.parametrize("rounding", ["zero", "up", "down"])
def test_directed_results_on_the_grid_against_mpfr(fmt, rounding):
    """The directed modes' shortcut for a double result ``s`` that lies on the format's grid
    but is not exact (every inexact normal result when t = 53): one step off the grid by the
    error's sign. Built to land there at binade edges: ``2**e`` plus or minus a tail below
    half an ulp (the step down from a power of two lands on the binade below), products
    ``(1 + 2**-k)(1 - 2**-k) 2**e = 2**e (1 - 2**-2k)``, both near the format's least normal
    binade (the step leaves the normal range) and its overflow threshold."""
    rng = np.random.default_rng(fmt.t * 13 + len(rounding))
    n = 600
    top = min(fmt.emax, 1000)
    e = np.concatenate([rng.integers(-40, 41, n), rng.integers(fmt.emin, fmt.emin + 3, n // 4),
                        rng.integers(top - 2, top + 1, n // 4)])
    sgn = rng.choice([-1.0, 1.0], e.size)
    grid = fmt.round(np.ldexp(sgn * rng.choice([1.0, 1.5, 2.0 - 2.0 ** (1 - fmt.t)], e.size), e))
    tail = np.ldexp(rng.uniform(0.01, 0.49, e.size) * rng.choice([-1.0, 1.0], e.size), e - fmt.t - rng.integers(0, 30, e.size))
    with np.errstate(all="ignore"):
        k = rng.integers(max(1, fmt.t // 2), fmt.t, e.size)
        x = fmt.round(np.ldexp(1.0 + np.ldexp(1.0, -k), rng.integers(-20, 21, e.size)))
        y = fmt.round(np.ldexp(sgn * (1.0 - np.ldexp(1.0, -k)), e - np.floor(np.log2(np.abs(x))).astype(int)))
        for op, (a, b) in {"add": (grid, tail), "sub": (grid, -tail), "mul": (x, y)}.items():
            got = getattr(fmt, op)(a, b, rounding)
            ref = mpfr_op(fmt, rounding, op, a, b)
            ok = same(got, ref)
            assert ok.all(), (f"{op}: {(~ok).sum()} of {ok.size} differ; a={a[~ok][:3]}, b={b[~ok][:3]}, "
                              f"got={got[~ok][:3]}, mpfr={ref[~ok][:3]}")
