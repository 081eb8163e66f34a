"""Format.round: bit-exact against numpy's float16/float32 casts and ml_dtypes, and
against MPFR (gmpy2) for custom precisions, ranges and the directed rounding modes."""

import warnings

import ml_dtypes
import numpy as np
import pytest
from precision_helpers import corner_values, mpfr_round, random_values, same

from sdpkit.precision import Format, custom_format, formats, get_format, roundings

N_RANDOM = 1_000_000  # per reference dtype (three of them: 3 million values in all)


def _cast(x, dtype):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        return x.astype(dtype).astype(np.float64)


@pytest.mark.parametrize(
    "name, dtype",
    [("binary16", np.float16), ("binary32", np.float32), ("bfloat16", ml_dtypes.bfloat16)],
)
def test_bit_exact_against_hardware_casts(name, dtype):
    fmt = get_format(name)
    rng = np.random.default_rng(20240611)
    x = np.concatenate([corner_values(fmt), random_values(rng, fmt, N_RANDOM)])
    got = fmt.round(x)
    ok = same(got, _cast(x, dtype))
    assert ok.all(), f"{(~ok).sum()} mismatches, first inputs {x[~ok][:5]}"


def test_extra_ieee_like_formats_against_ml_dtypes():
    # float8_e5m2 and float8_e4m3 are IEEE-like (infinities, subnormals): t = 3 / 4
    rng = np.random.default_rng(3)
    for fmt, dtype in ((Format("e5m2", 3, 15), ml_dtypes.float8_e5m2), (Format("e4m3", 4, 7), ml_dtypes.float8_e4m3)):
        x = np.concatenate([corner_values(fmt), random_values(rng, fmt, 200_000)])
        ok = same(fmt.round(x), _cast(x, dtype))
        assert ok.all(), (fmt.name, x[~ok][:5])


def test_binade_edge_just_below_a_power_of_two():
    # pychop 0.6.2's fast path took the exponent of nextafter(2**e, 0) as e
    for name in ("binary16", "bfloat16", "binary32"):
        fmt = get_format(name)
        for e in range(-5, 6):
            x = np.nextafter(np.ldexp(1.0, e), 0)
            assert fmt.round(x) == np.ldexp(1.0, e)
            assert fmt.round(x, "zero") == np.ldexp(1.0, e) - np.ldexp(1.0, e - fmt.t)
            assert fmt.round(-x, "down") == -np.ldexp(1.0, e)


def test_specials_and_signed_zeros():
    f = get_format("binary16")
    x = np.array([0.0, -0.0, np.inf, -np.inf, np.nan, -1e-30, 1e-30])
    for r in ("nearest", "zero", "up", "down"):
        y = f.round(x, r)
        assert np.signbit(y[1]) and not np.signbit(y[0])
        assert y[2] == np.inf and y[3] == -np.inf and np.isnan(y[4])
        assert np.signbit(y[5])  # a negative value rounding to zero keeps its sign
    assert f.round(1e-30, "up") == f.min_positive
    assert f.round(-1e-30, "down") == -f.min_positive
    assert f.round(70000.0, "zero") == f.max and f.round(70000.0) == np.inf
    assert f.round(-70000.0, "up") == -f.max and f.round(-70000.0, "down") == -np.inf
    sat = Format("h-sat", 11, 15, overflow="saturate")
    assert sat.round(1e10) == sat.max and sat.round(-1e10, "down") == -sat.max
    assert sat.round(np.inf) == np.inf  # an infinity is not an overflow
    assert f.round(np.float64(2.5)) == 2.5 and isinstance(f.round(2.5), float)
    assert f.contains([1.0, 1.0 + 2**-11, np.inf, np.nan, 65504.0, 65505.0]).tolist() == [
        True, False, True, True, True, False]
    a = np.arange(12.0).reshape(3, 4)[:, ::2] * 1.001  # not contiguous: shape kept
    assert f.round(a).shape == (3, 2) and np.array_equal(f.round(a), _cast(a, np.float16))


CUSTOM = [
    custom_format(5, emax=6),
    custom_format(2, emax=3),
    custom_format(1, emax=4),
    custom_format(17, emax=40, emin=-30),
    custom_format(30, emax=200),
    custom_format(40, emax=1023),
    custom_format(52, emax=1023),
    custom_format(53, emax=100, emin=-100),
    custom_format(12, emax=20, subnormals=False),
    Format("sdp23", 23, 127, subnormals=False),
    get_format("sdp47"),
    custom_format(8, emax=10, overflow="saturate"),
]


@pytest.mark.parametrize("fmt", CUSTOM, ids=lambda f: f"t{f.t}_e{f.emin}_{f.emax}_{int(f.subnormals)}_{f.overflow}")
@pytest.mark.parametrize("rounding", ["nearest", "zero", "up", "down"])
def test_against_mpfr(fmt, rounding):
    rng = np.random.default_rng(fmt.t * 1000 + fmt.emax)
    x = np.concatenate([corner_values(fmt), random_values(rng, fmt, 3000)])
    x = x[np.isfinite(x)]  # MPFR handles the specials too, but saturation is ours
    got = fmt.round(x, rounding)
    ref = mpfr_round(fmt, rounding, x)
    if fmt.overflow == "saturate":
        ref = np.clip(ref, -fmt.max, fmt.max)
    ok = same(got, ref)
    assert ok.all(), f"{(~ok).sum()} mismatches: x={x[~ok][:4]}, got={got[~ok][:4]}, mpfr={ref[~ok][:4]}"


def test_round_is_identity_on_format_values_and_monotone():
    rng = np.random.default_rng(5)
    for name in ("binary16", "sdp23", "sdp47", "bfloat16"):
        f = get_format(name)
        for r in ("nearest", "zero", "up", "down"):
            x = np.sort(random_values(rng, f, 20000))
            x = x[np.isfinite(x)]
            y = f.round(x, r)
            assert same(f.round(y, r), y).all()
            assert np.all(y[1:] >= y[:-1])


def test_stochastic_frequencies():
    f = get_format("binary16")
    n = 200_000
    rng = np.random.default_rng(7)
    for base in (1.0, -3.0, 2.0**-20):  # the last in the subnormal range
        ulp = np.ldexp(1.0, max(int(np.floor(np.log2(abs(base)))), f.emin) - f.t + 1)
        for frac in (0.1, 0.25, 0.5, 0.9):
            x = np.full(n, base + np.copysign(frac * ulp, base))
            y = f.round(x, "stochastic", rng=rng)
            away = np.abs(y) > abs(base)
            assert set(np.unique(np.abs(y))) <= {abs(base), abs(base) + ulp}
            p = away.mean()
            assert abs(p - frac) < 5 * np.sqrt(frac * (1 - frac) / n), (base, frac, p)
    # exact values never move; seeds reproduce; stochastic rounding is unbiased
    assert (f.round(np.full(1000, 1.5), "stochastic", rng=1) == 1.5).all()
    x = np.random.default_rng(0).uniform(-4, 4, 5000)
    assert np.array_equal(f.round(x, "stochastic", rng=11), f.round(x, "stochastic", rng=11))
    assert not np.array_equal(f.round(x, "stochastic", rng=11), f.round(x, "stochastic", rng=12))
    y = np.full(400_000, 1.0 + 0.3 * 2**-10)
    assert abs(f.round(y, "stochastic", rng=3).mean() - y[0]) < 5 * 2**-10 * np.sqrt(0.21 / y.size)


def test_registry_and_errors():
    assert {"binary16", "bfloat16", "binary32", "binary64", "sdp23", "sdp47"} <= set(formats())
    assert get_format("binary32").t == 24 and get_format("sdp23").t == 23 and get_format("sdp47").t == 47
    assert get_format("t30").t == 30 and set(roundings()) == {"nearest", "zero", "up", "down", "stochastic"}
    assert get_format("binary32").unit_roundoff("nearest") == 2.0**-24
    assert get_format("binary32").unit_roundoff("chop") == 2.0**-23
    f = get_format("binary32")
    assert f.max == float(np.finfo(np.float32).max) and f.min_positive == float(np.finfo(np.float32).smallest_subnormal)
    with pytest.raises(ValueError, match="valid formats"):
        get_format("binary128")
    with pytest.raises(ValueError, match="valid roundings"):
        f.round(1.0, "banker")
    with pytest.raises(ValueError, match="t .* must be in"):
        Format("x", 54, 10)
    with pytest.raises(ValueError, match="emin"):
        Format("x", 10, 10, emin=-2000)
    with pytest.raises(ValueError, match="overflow"):
        Format("x", 10, 10, overflow="wrap")
    with pytest.raises(ValueError, match="needs rng"):
        f.round([1.0], "stochastic")
    with pytest.raises(ValueError, match="complex"):
        f.round(np.array([1j]))
    with pytest.raises(ValueError, match="real numbers"):
        f.round(["a"])
    with pytest.raises(ValueError, match="Generator"):
        f.round([1.0], "stochastic", rng="seed")
