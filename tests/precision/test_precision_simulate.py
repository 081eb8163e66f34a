"""Simulation in emulated arithmetic: native float32 reproduced bit for bit, the model
path equal to the linear path, the operator family, orders, references."""

import math

import numpy as np
import pytest

import sdpkit
from sdpkit.precision import (
    get_format,
    get_integrator,
    integrators,
    operator_integrator,
    simulate_linear,
    simulate_model,
    simulate_native,
)
from sdpkit.reference import uniform_states as step_states

# eq. 2-14: short-period dynamics (x1 angle of attack, x2 pitch angle, x3 pitch rate)
A = np.array([[-0.3236575, 0, 1], [0, 0, 1], [-1.169521, 0, -0.4809339]])
B = np.array([[0.01785196], [0.0], [-1.379406]])


@pytest.mark.parametrize("method", ["euler", "ab2", "ab3", "delayed-tustin", "rk4"])
@pytest.mark.parametrize("startup", ["rk4", "repeat"])
def test_emulated_binary32_is_native_float32_bit_for_bit(method, startup):
    e = simulate_linear(A, B, 1.0, 0.01, 1500, method=method, format="binary32", startup=startup)
    n = simulate_native(A, B, 1.0, 0.01, 1500, method=method, dtype=np.float32, startup=startup)
    assert np.array_equal(e.x, n.x)
    e64 = simulate_linear(A, B, 1.0, 0.01, 1500, method=method, format="binary64", startup=startup)
    n64 = simulate_native(A, B, 1.0, 0.01, 1500, method=method, dtype=np.float64, startup=startup)
    assert np.array_equal(e64.x, n64.x)
    assert 0 < np.abs(e.x - e64.x).max() < 1e-4  # float32 does differ, a little


def _linear_model(x, u, t, ops):
    # the linear kernel's order: row by row, left to right, B u last (zeros included)
    a = (-0.3236575, 0.0, 1.0, 0.0, 0.0, 1.0, -1.169521, 0.0, -0.4809339)
    b = (0.01785196, 0.0, -1.379406)
    d = np.empty(3)
    for i in range(3):
        acc = ops.mul(ops.store(a[3 * i]), x[0])
        acc = ops.add(acc, ops.mul(ops.store(a[3 * i + 1]), x[1]))
        acc = ops.add(acc, ops.mul(ops.store(a[3 * i + 2]), x[2]))
        d[i] = ops.add(acc, ops.mul(ops.store(b[i]), u[0]))
    return d


@pytest.mark.parametrize("fmt, rounding", [("binary32", "nearest"), ("sdp23", "zero"), ("binary16", "up")])
def test_model_path_equals_linear_path(fmt, rounding):
    for method in ("ab2", "rk4"):
        m = simulate_model(_linear_model, np.zeros(3), 1.0, 0.02, 400, method=method, format=fmt, rounding=rounding)
        s = simulate_linear(A, B, 1.0, 0.02, 400, method=method, format=fmt, rounding=rounding)
        assert np.array_equal(m.x, s.x), (method, fmt, rounding)
    nat = simulate_model(_linear_model, np.zeros(3), 1.0, 0.02, 400, method="ab2", format="native-float32")
    assert np.array_equal(nat.x, simulate_native(A, B, 1.0, 0.02, 400, method="ab2").x)


def _pendulum(x, u, t, ops):
    d = np.empty(2)
    d[0] = x[1]
    d[1] = ops.sub(ops.mul(-9.81, ops.sin(x[0])), ops.add(ops.mul(0.5, x[1]), ops.mul(-1.0, u[0])))
    return d


def test_nonlinear_model_converges_and_rounds():
    from scipy.integrate import solve_ivp

    sol = solve_ivp(lambda t, x: [x[1], -9.81 * np.sin(x[0]) - 0.5 * x[1] + 0.2], (0, 2), [1.0, 0.0],
                    rtol=1e-12, atol=1e-12, dense_output=True)
    ex = sol.sol(2.0)
    errs = []
    for T in (0.02, 0.01):
        s = simulate_model(_pendulum, [1.0, 0.0], 0.2, T, int(round(2 / T)), method="rk4", format="binary64")
        errs.append(np.abs(s.x[-1] - ex).max())
    assert errs[1] < 1e-7 and 12 < errs[0] / errs[1] < 20  # 4th order
    h = simulate_model(_pendulum, [1.0, 0.0], 0.2, 0.01, 200, method="rk4", format="binary16")
    f16 = get_format("binary16")
    assert np.array_equal(f16.round(h.x), h.x) and np.abs(h.x[-1] - ex).max() > 1e-4
    s1 = simulate_model(_pendulum, [1.0, 0.0], 0.2, 0.01, 200, format="bfloat16", rounding="stochastic", rng=3)
    s2 = simulate_model(_pendulum, [1.0, 0.0], 0.2, 0.01, 200, format="bfloat16", rounding="stochastic", rng=3)
    assert np.array_equal(s1.x, s2.x)


def test_every_value_is_in_the_format_and_stochastic_is_seeded():
    for fmt in ("binary16", "sdp23", "bfloat16"):
        f = get_format(fmt)
        for r in ("nearest", "zero", "stochastic"):
            s = simulate_linear(A, B, 1.0, 0.01, 300, method="rk4", format=fmt, rounding=r, rng=1)
            assert np.array_equal(f.round(s.x, "zero"), s.x)
    a = simulate_linear(A, B, 1.0, 0.001, 3000, format="binary32", rounding="stochastic", rng=7)
    b = simulate_linear(A, B, 1.0, 0.001, 3000, format="binary32", rounding="stochastic", rng=7)
    c = simulate_linear(A, B, 1.0, 0.001, 3000, format="binary32", rounding="stochastic", rng=8)
    assert np.array_equal(a.x, b.x) and not np.array_equal(a.x, c.x)


def test_operator_family_orders_and_constants():
    ints = integrators()
    assert {"euler", "ab2", "ab3", "ab4", "delayed-tustin", "rk4"} <= set(ints)
    assert (ints["euler"].order, ints["euler"].error_constant) == (1, 0.5)
    assert ints["ab2"].order == 2 and math.isclose(ints["ab2"].error_constant, 5 / 12)
    assert ints["ab3"].order == 3 and math.isclose(ints["ab3"].error_constant, 3 / 8)
    assert ints["ab4"].order == 4 and math.isclose(ints["ab4"].error_constant, 251 / 720)
    assert ints["delayed-tustin"].order == 1
    assert get_integrator("AB-2") is ints["ab2"]
    op = operator_integrator([1.5, -0.5])
    assert op.order == 2
    s1 = simulate_linear(A, B, 1.0, 0.01, 500, method=[1.5, -0.5], format="sdp23")
    s2 = simulate_linear(A, B, 1.0, 0.01, 500, method="ab2", format="sdp23")
    assert np.array_equal(s1.x, s2.x)
    with pytest.raises(ValueError, match="sum to 1"):
        operator_integrator([1.0, 0.5])
    assert get_integrator("milne-reynolds").name == "milne"  # the shared registry
    with pytest.raises(ValueError, match="valid: euler, ab2"):
        get_integrator("milne-bashforth")


# one method of each kind of the loop (its own compiled copy, sim_0 .. sim_3): explicit
# multistep, PECE (milne, hamming), implicit (trapezoid, am3), Runge-Kutta
@pytest.mark.parametrize("method, order", [("euler", 1), ("ab2", 2), ("ab3", 3), ("rk4", 4), ("milne", 4),
                                           ("hamming", 4), ("trapezoid", 2), ("am3", 3), ("rk3", 3)])
def test_observed_order_in_binary64(method, order):
    errs = []
    for T in (0.02, 0.01):
        N = int(round(4 / T))
        s = simulate_linear(A, B, 1.0, T, N, method=method, format="binary64")
        errs.append(np.abs(s.x - step_states(A, B, 1.0, T, N)).max())
    assert abs(math.log2(errs[0] / errs[1]) - order) < 0.25


def test_reference_against_mpmath_and_sdpkit_reference():
    import mpmath

    mpmath.mp.dps = 30
    M = mpmath.matrix(4, 4)
    for i in range(3):
        for j in range(3):
            M[i, j] = mpmath.mpf(A[i, j])
        M[i, 3] = mpmath.mpf(B[i, 0])
    T, N = 1e-4, 100_000  # past the second level of anchors (256**2 steps)
    Z = step_states(A, B, 1.0, T, N)
    for k in (1, 255, 256, 4097, 65535, 65536, 70001, 100_000):
        e = mpmath.expm(M * (mpmath.mpf(k) * mpmath.mpf(T))) * mpmath.matrix([0, 0, 0, 1])
        ex = np.array([float(e[i]) for i in range(3)])
        assert np.abs(Z[k] - ex).max() < 2e-14 * max(1.0, np.abs(ex).max())
    ref = sdpkit.reference(sdpkit.ss(A, B, np.eye(3)), sdpkit.step(1.0), T=0.01, t_final=10.0).y
    assert np.abs(step_states(A, B, 1.0, 0.01, 1000) - ref).max() < 1e-11


def test_inputs_and_errors():
    u = lambda t: np.where(t >= 0.5, 1.0, 0.0)  # noqa: E731
    s = simulate_linear(A, B, u, 0.01, 100, method="euler", format="binary64")
    assert np.all(s.x[:51] == 0) and s.x[52, 0] != 0
    with pytest.raises(ValueError, match="square"):
        simulate_linear(np.ones((2, 3)), B, 1.0, 0.1, 10)
    with pytest.raises(ValueError, match="3 rows"):
        simulate_linear(A, [1.0, 2.0], 1.0, 0.1, 10)
    with pytest.raises(ValueError, match="T must be a positive"):
        simulate_linear(A, B, 1.0, -0.1, 10)
    with pytest.raises(ValueError, match="n_steps"):
        simulate_linear(A, B, 1.0, 0.1, 0)
    with pytest.raises(ValueError, match="needs rng"):
        simulate_linear(A, B, 1.0, 0.1, 10, rounding="stochastic")
    with pytest.raises(ValueError, match="startup"):
        simulate_linear(A, B, 1.0, 0.1, 10, startup="exact")
    with pytest.raises(ValueError, match="valid formats"):
        simulate_linear(A, B, 1.0, 0.1, 10, format="float8")
    with pytest.raises(ValueError, match="1 value"):
        simulate_linear(A, B, [1.0, 2.0], 0.1, 10)
    assert simulate_linear(A, B, 1.0, 0.1, t_final=1.0).n_steps == 10
