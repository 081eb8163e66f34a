"""An independent MPFR (gmpy2) replay of the emulated simulation's documented operation
order (docs/precision.md, sdpkit.precision._simulate): every stored value and every
operation rounded by MPFR in the format, compared with simulate_linear bit for bit."""

from fractions import Fraction

import numpy as np
import pytest

gmpy2 = pytest.importorskip("gmpy2")
from precision_helpers import mpfr_context  # noqa: E402

from sdpkit.precision import get_format, simulate_linear  # noqa: E402

A = np.array([[-0.3236575, 0.0, 1.0], [0.0, 0.0, 1.0], [-1.169521, 0.0, -0.4809339]])
B = np.array([[0.01785196], [0.0], [-1.379406]])


def _u(t):
    return 0.7 + np.sin(2.3 * np.asarray(t, dtype=float))


class Replay:
    def __init__(self, fmt, rounding):
        self.ctx = mpfr_context(fmt, rounding)

    def s(self, v):  # store a double
        return self.ctx.plus(gmpy2.mpfr(float(v), 53))

    def add(self, a, b):
        return self.ctx.add(a, b)

    def mul(self, a, b):
        return self.ctx.mul(a, b)

    def deriv(self, As, Bs, x, u):
        out = []
        for i in range(3):
            acc = self.mul(As[i][0], x[0])
            for j in (1, 2):
                acc = self.add(acc, self.mul(As[i][j], x[j]))
            out.append(self.add(acc, self.mul(Bs[i][0], u)))
        return out


def replay(method, fmt, rounding, T, N):
    R = Replay(fmt, rounding)
    As = [[R.s(v) for v in row] for row in A]
    Bs = [[R.s(v) for v in row] for row in B]
    tk = np.arange(N + 1) * T
    U = [R.s(v) for v in _u(tk)]
    Uh = [R.s(v) for v in _u(tk + 0.5 * T)]  # RK4's middle stages
    half, full, sixth = R.s(T * 0.5), R.s(T * 1.0), R.s(T * float(Fraction(1, 6)))
    c1, c2 = R.s(T * 1.5), R.s(T * -0.5)  # AB-2: T*beta_1, T*beta_2
    Ts = R.s(T)
    x = [R.s(0.0)] * 3
    out = [[float(v) for v in x]]
    f_prev = None
    for k in range(N):
        f = R.deriv(As, Bs, x, U[k])
        if method == "rk4" or (method == "ab2" and k < 1):  # AB-2's default start-up: one RK4 step
            k2 = R.deriv(As, Bs, [R.add(x[i], R.mul(half, f[i])) for i in range(3)], Uh[k])
            k3 = R.deriv(As, Bs, [R.add(x[i], R.mul(half, k2[i])) for i in range(3)], Uh[k])
            k4 = R.deriv(As, Bs, [R.add(x[i], R.mul(full, k3[i])) for i in range(3)], U[k + 1])
            new = []
            for i in range(3):
                acc = R.add(f[i], R.add(k2[i], k2[i]))
                acc = R.add(acc, R.add(k3[i], k3[i]))
                acc = R.add(acc, k4[i])
                new.append(R.add(x[i], R.mul(sixth, acc)))
        elif method == "euler":
            new = [R.add(x[i], R.mul(Ts, f[i])) for i in range(3)]
        else:  # ab2: x + (c1 f(k) + c2 f(k-1))
            new = [R.add(x[i], R.add(R.mul(c1, f[i]), R.mul(c2, f_prev[i]))) for i in range(3)]
        f_prev = f
        x = new
        out.append([float(v) for v in x])
    return np.array(out)


@pytest.mark.parametrize("method", ["euler", "ab2", "rk4"])
@pytest.mark.parametrize("fmt, rounding", [("binary16", "nearest"), ("sdp23", "zero"), ("binary32", "up"),
                                           ("sdp47", "down"), ("bfloat16", "nearest"),
                                           ("binary32", "nearest")])  # the hardware path (NativeOps)
def test_simulation_is_the_mpfr_replay(method, fmt, rounding):
    T, N = 0.037, 150
    got = simulate_linear(A, B, _u, T, N, method=method, format=fmt, rounding=rounding).x
    ref = replay(method, get_format(fmt), rounding, T, N)
    assert np.array_equal(got, ref), (np.flatnonzero((got != ref).any(axis=1))[:5], np.abs(got - ref).max())


@pytest.mark.parametrize("method", ["euler", "ab2", "rk4"])
def test_native_float32_simulation_is_the_mpfr_replay(method):
    """simulate_native's compiled type for both dtypes (NativeOps, float32 by a field) against
    MPFR at 24 bits. (Not at 53 bits: the replay's constants, T * (1/6) for T / 6 and the like,
    are the loop's only when the format is shorter than a double.)"""
    from sdpkit.precision import simulate_native

    T, N = 0.037, 150
    got = simulate_native(A, B, _u, T, N, method=method, dtype=np.float32).x
    ref = replay(method, get_format("binary32"), "nearest", T, N)
    assert np.array_equal(got, ref), (np.flatnonzero((got != ref).any(axis=1))[:5], np.abs(got - ref).max())
