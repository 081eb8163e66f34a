"""Fixed point Q(m, n): rounding modes, saturation, wrap-around and the event counts."""

from fractions import Fraction
import math

import numpy as np
import pytest

from sdpkit.precision import FixedFormat, Q


def _exact_round(x, n, mode):
    """Reference rounding of x to a multiple of 2**-n, with exact rational arithmetic."""
    y = Fraction(x) * 2**n
    fl = math.floor(y)
    if mode == "zero":
        k = math.trunc(y)
    elif mode == "up":
        k = math.ceil(y)
    elif mode == "down":
        k = fl
    else:
        r = y - fl
        k = fl + 1 if r > Fraction(1, 2) or (r == Fraction(1, 2) and fl % 2 == 1) else fl
    return k


@pytest.mark.parametrize("mode", ["nearest", "zero", "up", "down"])
def test_rounding_against_exact_rationals(mode):
    q = Q(3, 5)
    rng = np.random.default_rng(1)
    x = np.concatenate([rng.uniform(-8, 8, 3000), np.arange(-256, 256) / 64.0, np.arange(-256, 256) / 32.0 + 1 / 64])
    res = q.quantize(x, mode)
    kmax, kmin = 2**8 - 1, -(2**8)
    ref = np.array([min(max(_exact_round(v, 5, mode), kmin), kmax) / 32 for v in x])
    assert np.array_equal(res.values, ref)
    assert res.n_values == x.size
    assert res.n_inexact == int(sum(Fraction(v) * 32 != int(Fraction(v) * 32) for v in x))


def test_saturation_counts():
    q = Q(1, 2)  # values -2 .. 1.75 in steps of 0.25
    assert (q.min, q.max, q.resolution, q.word_bits) == (-2.0, 1.75, 0.25, 4)
    r = q.quantize([0.1, 0.125, 1.9, 5.0, -2.0, -2.2, -1e300, np.inf, 0.0, 0.05, -0.1])
    assert r.values.tolist() == [0.0, 0.0, 1.75, 1.75, -2.0, -2.0, -2.0, 1.75, 0.0, 0.0, -0.0]
    assert (r.n_saturated, r.n_wrapped, r.n_overflow) == (5, 0, 5)
    assert r.n_underflow == 4  # 0.1, 0.125 (tie to even 0), 0.05, -0.1
    assert r.n_inexact == 6  # 0.1, 0.125, 1.9, -2.2, 0.05, -0.1


def test_wrap_is_twos_complement():
    q = Q(1, 2, overflow="wrap")
    r = q.quantize([1.75, 2.0, 2.25, -2.25, 5.5, -7.0, 1e20 + 0.0])
    # modulo 4 into [-2, 2)
    assert r.values.tolist() == [1.75, -2.0, -1.75, 1.75, 1.5, 1.0, 0.0]
    assert r.n_wrapped == 6 and r.n_saturated == 0
    rng = np.random.default_rng(4)
    x = rng.uniform(-1000, 1000, 20000)
    w = Q(3, 6, overflow="wrap").quantize(x, "down").values
    k = np.floor(x * 64)
    assert np.array_equal(((k + 512) % 1024 - 512) / 64, w)
    with pytest.raises(ValueError, match="cannot be wrapped"):
        q.quantize([np.inf])


def test_stochastic_fixed_point():
    q = Q(2, 3)
    n = 200_000
    r = q.quantize(np.full(n, 0.125 * 0.3 + 1.0), "stochastic", rng=np.random.default_rng(9))
    p = (r.values > 1.0).mean()
    assert abs(p - 0.3) < 5 * np.sqrt(0.21 / n)
    assert set(np.unique(r.values)) == {1.0, 1.125}
    a = q.quantize(np.linspace(-3, 3, 101), "stochastic", rng=4).values
    assert np.array_equal(a, q.quantize(np.linspace(-3, 3, 101), "stochastic", rng=4).values)


def test_unsigned_and_errors():
    u = FixedFormat(4, 4, signed=False)
    assert u.name == "UQ4.4" and u.min == 0 and u.max == 16 - 1 / 16
    r = u.quantize([-1.0, 3.03, 20.0])
    assert r.values.tolist() == [0.0, 3.0, u.max] and r.n_saturated == 2
    assert u.quantize(3.0).values.shape == ()
    with pytest.raises(ValueError, match="NaN"):
        Q(2, 2).quantize([1.0, np.nan])
    with pytest.raises(ValueError, match="53 bits"):
        Q(40, 20)
    with pytest.raises(ValueError, match="overflow"):
        Q(2, 2, overflow="clip")
    with pytest.raises(ValueError, match="non-negative integer"):
        Q(-1, 2)
    with pytest.raises(ValueError, match="valid roundings"):
        Q(2, 2).quantize([1.0], "odd")
    with pytest.raises(ValueError, match="needs rng"):
        Q(2, 2).quantize([1.0], "stochastic")
