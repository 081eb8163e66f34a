"""Partitioned simulation: exactness against the serial simulators, coupling errors, threads.

Arbiters: :func:`sdpkit.precision.simulate_linear` (an independent serial loop, the
word-length study's), the closed-form one-step matrices of RK2 on a linear system, the exact
matrix-exponential response, and :func:`sdpkit.nonlinear.simulate` for the model file.
"""

from __future__ import annotations

import numpy as np
import pytest

from sdpkit.parallel import auto_partition, linear_system, simulate
from sdpkit.precision import simulate_linear

A_SP = [[-0.3236575, 0.0, 1.0], [0.0, 0.0, 1.0], [-1.169521, 0.0, -0.4809339]]
B_SP = [0.01785196, 0.0, -1.379406]


@pytest.fixture(scope="module")
def short_period():
    return linear_system(A_SP, B_SP, t_final=1.0, states=["alpha", "theta", "q"], name="short-period")


def _random_system(rng, n):
    """A random stable, lightly damped system with a coupled structure."""
    M = rng.standard_normal((n, n))
    A = M - M.T - 0.05 * np.eye(n) + 0.3 * rng.standard_normal((n, n)) * (rng.random((n, n)) < 0.4)
    ev = np.linalg.eigvals(A)
    A = A - (max(ev.real.max(), 0.0) + 0.02) * np.eye(n)
    return A, rng.standard_normal((n, 2))


@pytest.mark.parametrize("method", ["euler", "ab2", "ab3", "rk4"])
@pytest.mark.parametrize("fmt", ["binary32", "sdp23", "binary64"])
def test_P1_and_synchronous_equal_the_serial_simulator_bit_for_bit(short_period, method, fmt):
    ser = simulate_linear(A_SP, np.reshape(B_SP, (3, 1)), 1.0, 0.01, t_final=1.0, method=method, format=fmt)
    for part in (None, [[0, 2], [1]], [[0], [1], [2]], [["q"], ["alpha", "theta"]]):
        run = simulate(short_period, part, method, 0.01, format=fmt)
        assert np.array_equal(run.X, ser.x), (method, fmt, part)
        assert run.X.tobytes() == ser.x.tobytes()


def test_random_systems_synchronous_equals_serial_and_repeat_startup():
    rng = np.random.default_rng(12)
    for n in (1, 2, 5, 9, 12):
        A, B = _random_system(rng, n)
        u = rng.standard_normal(2)
        s = linear_system(A, B, u=u, t_final=0.3)
        for method in ("ab2", "ab3", "rk4"):
            for startup in ("rk4", "repeat"):
                ser = simulate_linear(A, B, u, 0.003, t_final=0.3, method=method, format="sdp23", startup=startup)
                for P in sorted({1, min(3, n), n}):
                    run = simulate(s, P, method, 0.003, format="sdp23", startup=startup)
                    assert run.X.tobytes() == ser.x.tobytes(), (n, method, startup, P)


def test_rk2_matches_its_closed_form_one_step_matrix(short_period):
    T = 0.02
    A = np.array(A_SP)
    b = np.array(B_SP)
    M = np.eye(3) + T * A + (T * A) @ (T * A) / 2
    g = (T * np.eye(3) + T * T * A / 2) @ b
    x = np.zeros(3)
    X = [x]
    for _ in range(50):
        x = M @ x + g
        X.append(x)
    run = simulate(short_period, [[0], [1, 2]], "rk2", T, format="binary64")
    np.testing.assert_allclose(run.X, np.array(X), rtol=1e-13, atol=1e-15)


def test_methods_converge_at_their_order_against_the_exact_response(short_period):
    for method, order in (("euler", 1), ("ab2", 2), ("rk2", 2), ("ab3", 3), ("rk4", 4)):
        errs = []
        for T in (0.02, 0.01):
            N = round(1.0 / T)
            ref = short_period.reference(T, N)
            run = simulate(short_period, 2, method, T, format="binary64")
            errs.append(np.abs(run.X - ref).max())
        slope = np.log2(errs[0] / errs[1])
        assert abs(slope - order) < 0.35, (method, slope)


def test_pipelined_extra_error_is_first_order_in_T_for_ab2():
    s = linear_system(A_SP, B_SP, t_final=4.0, states=["alpha", "theta", "q"])
    Ts = [0.02, 0.01, 0.005]
    extra, extra_x = [], []
    for T in Ts:
        sync = simulate(s, [[0, 1], [2]], "ab2", T)
        pipe = simulate(s, [[0, 1], [2]], "ab2", T, scheme="pipelined")
        pipx = simulate(s, [[0, 1], [2]], "ab2", T, scheme="pipelined", extrapolate=True)
        extra.append(np.abs(pipe.X - sync.X).max())
        extra_x.append(np.abs(pipx.X - sync.X).max())
    slopes = np.diff(np.log(extra)) / np.diff(np.log(Ts))
    assert np.all(np.abs(slopes - 1.0) < 0.1), slopes
    # the extra error is the stale coupling's, far above AB-2's own O(T^2) error
    ref = s.reference(Ts[-1], round(4.0 / Ts[-1]))
    sync = simulate(s, [[0, 1], [2]], "ab2", Ts[-1])
    assert extra[-1] > 50 * np.abs(sync.X - ref).max()
    # linear extrapolation of the stale values makes it second order
    slopes_x = np.diff(np.log(extra_x)) / np.diff(np.log(Ts))
    assert np.all(np.abs(slopes_x - 2.0) < 0.15), slopes_x


def test_pipelined_coupling_of_uncoupled_blocks_adds_nothing():
    rng = np.random.default_rng(3)
    A1, B1 = _random_system(rng, 3)
    A2, B2 = _random_system(rng, 2)
    A = np.zeros((5, 5))
    A[:3, :3], A[3:, 3:] = A1, A2
    B = np.vstack([B1, B2])
    s = linear_system(A, B, u=[1.0, -0.5], t_final=0.5)
    part = auto_partition(s, 2)
    assert part.blocks == ((0, 1, 2), (3, 4))
    for method in ("euler", "ab2", "ab3", "rk2", "rk4"):
        for fmt in ("binary32", "binary64"):
            sync = simulate(s, part, method, 0.01, format=fmt)
            pipe = simulate(s, part, method, 0.01, format=fmt, scheme="pipelined")
            assert pipe.X.tobytes() == sync.X.tobytes(), (method, fmt)


def test_multirate_with_unit_rates_is_synchronous_and_slow_blocks_converge(short_period):
    a = simulate(short_period, [[0, 2], [1]], "ab2", 0.01)
    b = simulate(short_period, [[0, 2], [1]], "ab2", 0.01, scheme="multirate", rates=[1, 1])
    assert a.X.tobytes() == b.X.tobytes()
    errs = []
    for T in (0.01, 0.005):
        N = round(1.0 / T)
        ref = short_period.reference(T, N)
        r = simulate(short_period, [[0, 2], [1]], "ab2", T, scheme="multirate", rates=[1, 2], extrapolate=True)
        errs.append(np.abs(r.X - ref).max())
        # the slow block's states only change on its own frames when held
        h = simulate(short_period, [[0, 2], [1]], "ab2", T, scheme="multirate", rates=[1, 2])
        assert np.all(h.X[1::2, 1] == h.X[0:-1:2, 1])
    assert errs[1] < errs[0] / 3


def test_threads_equal_one_thread_to_the_last_bit(short_period):
    s = linear_system(A_SP, B_SP, t_final=2.0)
    for method in ("ab2", "rk4"):
        for scheme, kw in (("synchronous", {}), ("pipelined", {"extrapolate": True}),
                           ("multirate", {"rates": [1, 2]})):
            one = simulate(s, [[0, 2], [1]], method, 0.01, scheme=scheme, format="native-float64", **kw)
            two = simulate(s, [[0, 2], [1]], method, 0.01, scheme=scheme, format="native-float64", threads=2, **kw)
            assert two.X.tobytes() == one.X.tobytes(), (method, scheme)
            assert two.threads == 2 and two.frame_s > 0
    # native float64 is binary64 emulated exactly
    e = simulate(s, 2, "rk4", 0.01, format="binary64")
    n = simulate(s, 2, "rk4", 0.01, format="native-float64")
    assert e.X.tobytes() == n.X.tobytes()


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"T": 0.0}, "T must be"),
        ({"T": float("nan")}, "T must be"),
        ({"scheme": "async"}, "unknown scheme"),
        ({"method": "rk5"}, "unknown method"),
        ({"partition": 4}, "P must be an integer from 1 to the number of states"),
        ({"partition": [[0, 1]]}, "exactly one block"),
        ({"partition": [[0, 1], [1, 2]]}, "exactly one block"),
        ({"partition": [["alpha"], ["bogus"]]}, "unknown state"),
        ({"scheme": "multirate"}, "needs rates"),
        ({"scheme": "multirate", "rates": [1, 0], "partition": 2}, "rates must be"),
        ({"scheme": "multirate", "rates": [1, 3], "partition": 2}, "multiple of every rate"),
        ({"rates": [1, 2], "partition": 2}, "only used with scheme='multirate'"),
        ({"threads": -1}, "threads must be"),
        ({"t_final": 1e9, "T": 1e-3}, "at most"),
        ({"format": "float128"}, "unknown format"),
        ({"startup": "euler"}, "startup must be"),
    ],
)
def test_bad_input_is_one_line_value_error(short_period, kwargs, match):
    kw = {"partition": None, "method": "ab2", "T": 0.01, **kwargs}
    part, method, T = kw.pop("partition"), kw.pop("method"), kw.pop("T")
    with pytest.raises(ValueError, match=match) as ei:
        simulate(short_period, part, method, T, **kw)
    assert "\n" not in str(ei.value)


def test_every_registry_method_the_partitioned_loops_run_agrees_with_the_serial_simulator(short_period):
    """parallel reads the one integration registry: every explicit Adams / Runge-Kutta record
    (ab5, rk3, rk2-midpoint included), by any spelling, agrees with the serial binary64 loop;
    the others are refused naming the valid ones."""
    from sdpkit import integration as integ
    from sdpkit.parallel import METHOD_NAMES, method

    assert set(METHOD_NAMES) == {"euler", "ab2", "ab3", "ab4", "ab5", "delayed-tustin", "rk2", "rk2-midpoint", "rk3",
                                 "rk4"}
    for name in METHOD_NAMES:
        rec = integ.get(name)
        assert method(name.upper()).order == rec.order
        ser = simulate_linear(A_SP, np.reshape(B_SP, (3, 1)), 1.0, 0.01, t_final=1.0, method=name, format="binary64")
        for part in (None, [[0], [1], [2]]):
            run = simulate(short_period, part, name, 0.01, format="binary64")
            scale = np.max(np.abs(ser.x))
            assert np.max(np.abs(run.X - ser.x)) <= 1e-12 * scale, (name, part)
    for bad in ("milne", "trapezoid", "hamming", "am4"):
        with pytest.raises(ValueError, match="valid methods: .*'rk3'"):
            method(bad)
    with pytest.raises(ValueError, match="unknown method 'ab9'"):
        method("ab9")
