"""Continuation: a run split into pieces equals the whole run bit for bit (every
simulator, stochastic rounding included), and the one exact reference's states."""

import numpy as np
import pytest

import sdpkit
from sdpkit.precision import PrecisionState, simulate_linear, simulate_model, simulate_native
from sdpkit.reference import uniform_states

A = np.array([[-0.3236575, 0, 1], [0, 0, 1], [-1.169521, 0, -0.4809339]])
B = np.array([[0.01785196], [0.0], [-1.379406]])


def _u(t):
    return np.sin(3.0 * np.asarray(t)) + 0.5


def _pieces(run, cuts, N):
    """Run [0, N) in pieces at ``cuts`` (each piece continues the last's final_state)."""
    xs, st = [], None
    edges = [0, *cuts, N]
    for a, b in zip(edges[:-1], edges[1:]):
        s = run(b - a, st)
        xs.append(s.x if st is None else s.x[1:])
        st = s.final_state
    return np.concatenate(xs), st


@pytest.mark.parametrize("method, startup", [("ab2", "rk4"), ("ab3", "repeat"), ("hamming", "rk4"),
                                             ("trapezoid", "rk4"), ("rk4", "rk4"), ("am4", "zero"),
                                             ("ab4", "euler")])
@pytest.mark.parametrize("fmt, rounding", [("binary32", "nearest"), ("sdp23", "zero"), ("binary16", "stochastic")])
def test_linear_split_equals_whole(method, startup, fmt, rounding):
    N = 120
    kw = dict(method=method, format=fmt, rounding=rounding, startup=startup)
    rng = 7 if rounding == "stochastic" else None
    whole = simulate_linear(A, B, _u, 0.05, N, rng=rng, **kw)

    def run(n, st):
        if st is None:
            return simulate_linear(A, B, _u, 0.05, n, rng=rng, **kw)
        return simulate_linear(A, B, _u, 0.05, n, state=st)

    for cuts in ([1], [2, 3], [5, 60], [119]):
        x, st = _pieces(run, cuts, N)
        assert np.array_equal(x, whole.x), (cuts, np.abs(x - whole.x).max())
        assert st.k == N and np.array_equal(st.x, whole.final_state.x)
        assert st.ops_counter == whole.final_state.ops_counter
    assert np.array_equal(whole.t, np.arange(N + 1) * 0.05)


def test_native_and_model_split_equal_whole():
    N = 90
    whole = simulate_native(A, B, _u, 0.02, N, method="ab3")
    x, _ = _pieces(lambda n, st: simulate_native(A, B, _u, 0.02, n, method="ab3", state=st), [1, 40], N)
    assert np.array_equal(x, whole.x)

    def f(x, u, t, ops):
        d = np.empty(2)
        d[0] = x[1]
        d[1] = ops.sub(ops.mul(-4.0, ops.sin(x[0])), ops.mul(ops.store(0.3), x[1]))
        d[1] = ops.add(d[1], ops.mul(u[0], ops.cos(t)))
        return d

    for fmt, rnd, rng in (("binary32", "nearest", None), ("sdp23", "stochastic", 3), ("native-float32", None, None)):
        w = simulate_model(f, [0.4, 0.0], _u, 0.03, N, method="rk4", format=fmt, rounding=rnd, rng=rng)

        def run(n, st, fmt=fmt, rnd=rnd, rng=rng):
            if st is None:
                return simulate_model(f, [0.4, 0.0], _u, 0.03, n, method="rk4", format=fmt, rounding=rnd, rng=rng)
            return simulate_model(f, None, _u, 0.03, n, state=st)

        x, _ = _pieces(run, [3, 50], N)
        assert np.array_equal(x, w.x), fmt


def test_stochastic_runs_depend_on_the_key_only():
    a = simulate_linear(A, B, 1.0, 0.05, 200, format="binary16", rounding="stochastic", rng=11)
    b = simulate_linear(A, B, 1.0, 0.05, 200, format="binary16", rounding="stochastic", rng=np.random.default_rng(11))
    c = simulate_linear(A, B, 1.0, 0.05, 200, format="binary16", rounding="stochastic", rng=12)
    assert np.array_equal(a.x, b.x) and not np.array_equal(a.x, c.x)


def test_continuation_refuses_a_changed_run():
    s = simulate_linear(A, B, 1.0, 0.05, 10, method="ab2")
    st = s.final_state
    assert isinstance(st, PrecisionState) and st.k == 10 and st.t == pytest.approx(0.5)
    with pytest.raises(ValueError, match="T = 0.1 differs"):
        simulate_linear(A, B, 1.0, 0.1, 5, state=st)
    with pytest.raises(ValueError, match="method"):
        simulate_linear(A, B, 1.0, 0.05, 5, method="ab3", state=st)
    with pytest.raises(ValueError, match="format"):
        simulate_linear(A, B, 1.0, 0.05, 5, format="sdp47", state=st)
    with pytest.raises(ValueError, match="x0= or state="):
        simulate_linear(A, B, 1.0, 0.05, 5, x0=[1, 2, 3], state=st)
    with pytest.raises(ValueError, match="simulate_linear"):
        simulate_native(A, B, 1.0, 0.05, 5, state=st)
    with pytest.raises(ValueError, match="too long a trajectory"):
        simulate_linear(A, B, 1.0, 1e-9, 10**9)


def test_uniform_states_is_the_reference_states():
    # the one exact reference: states of sdpkit.reference and uniform_states agree, and
    # against an independent mpmath solution of the step response
    mpmath = pytest.importorskip("mpmath")
    sys = sdpkit.ss(A, B, np.eye(3), np.zeros((3, 1)))
    r = sdpkit.reference(sys, sdpkit.step(), T=0.01, t_final=20.0, states=True)
    X = uniform_states(A, B, 1.0, 0.01, 2000)
    assert r.x.shape == X.shape and np.abs(r.x - X).max() < 1e-13
    assert np.abs(r.y - X).max() < 1e-11
    mpmath.mp.dps = 40
    Am, Bm = mpmath.matrix(A.tolist()), mpmath.matrix(B.tolist())
    M = mpmath.zeros(4, 4)
    for i in range(3):
        for j in range(3):
            M[i, j] = Am[i, j]
        M[i, 3] = Bm[i, 0]
    for k in (1, 777, 2000):
        z = mpmath.expm(M * mpmath.mpf(k) / 100) * mpmath.matrix([0, 0, 0, 1])
        ex = np.array([float(z[i]) for i in range(3)])
        assert np.abs(X[k] - ex).max() <= 1e-13 * max(1.0, np.abs(ex).max())
    x0 = np.array([0.3, -0.2, 0.1])
    X0 = uniform_states(A, B, 0.0, 0.01, 50, x0=x0)
    from scipy.linalg import expm
    assert np.abs(X0[50] - expm(A * 0.5) @ x0).max() < 1e-14
    with pytest.raises(ValueError, match="linear generator"):
        sdpkit.reference(sys, sdpkit.sampled([0, 1], [0, 1]), T=0.1, t_final=1, states=True)
