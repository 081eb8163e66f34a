"""Batched simulation (issue #17): many inputs through one model, many models of one
structure in one call. Each lane equals its one-by-one run to the last bit (consistency),
and the batch agrees with scipy.signal on well-conditioned models (an independent peer)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.signal as sig

import sdpkit as sd
from sdpkit.batch import BatchResponse, simulate_batch
from sdpkit.methods import methods

from .random_systems import random_case

FAST = [m.name for m in methods() if m.family not in ("optimal", "design")]
OPTS = {"operator": {"coefficients": [1.20793, -0.208282]}}


def _model(G, T, name):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return sd.discretize(G, T, name, **OPTS.get(name, {}))


def _same(a, b):
    """Bit for bit, NaN where NaN."""
    return a.shape == b.shape and np.array_equal(a, b, equal_nan=True)


def test_every_method_on_random_systems_equals_one_by_one():
    rng = np.random.default_rng(1701)
    checked = 0
    for i in range(2 * len(FAST)):
        G, T, _ = random_case(rng)
        name = FAST[i % len(FAST)]
        try:
            m = _model(G, T, name)
        except ValueError:
            continue
        U = rng.standard_normal((300, 4))
        r = m.simulate(U, states=True)
        assert isinstance(r, BatchResponse) and r.y.shape == (300, 4) and r.x.shape == (300, m.order, 4)
        for lane in range(4):
            one = m.simulate(U[:, lane], states=True)
            assert _same(r.y[:, lane], one.y), (i, name, lane)
            assert _same(r.x[:, :, lane], one.x), (i, name, lane)
            assert (r.diverged_at[lane] >= 0) == one.diverged
            if one.diverged:
                assert r.diverged_at[lane] == one.diverged_at
            else:
                assert _same(np.asarray(r.final_states[lane].x), np.asarray(one.final_state.x))
        checked += 1
    assert checked >= len(FAST)


@pytest.mark.parametrize("startup", ["rk4", "zero", "repeat", "euler"])
def test_multistep_startups_and_x0(startup):
    G = sd.zpk([-2.0], [-1 + 3j, -1 - 3j, -0.5], 4.0)
    rng = np.random.default_rng(3)
    for name in ("ab2", "ab4", "am3", "hamming", "trapezoid"):
        m = _model(G, 0.02, name)
        U = rng.standard_normal((500, 3))
        for x0 in (None, [0.3, -0.2, 0.1]):
            r = m.simulate(U, startup=startup, x0=x0, states=True)
            for lane in range(3):
                one = m.simulate(U[:, lane], startup=startup, x0=x0, states=True)
                assert _same(r.y[:, lane], one.y), (name, x0, lane)
                assert _same(r.x[:, :, lane], one.x), (name, x0, lane)
                assert _same(np.asarray(r.final_states[lane].x), np.asarray(one.final_state.x))
        # shorter than the start-up: every lane stays in it, and continues from there
        H = m.history.startup_steps
        if H > 1 and startup in ("rk4", "euler"):
            a = m.simulate(U[:1], startup=startup)
            c = m.simulate(U[1:], state=a.final_states)
            for lane in range(3):
                one = m.simulate(U[:1, lane], startup=startup)
                assert _same(c.y[:, lane], m.simulate(U[1:, lane], state=one.final_state).y), (name, lane)


def test_long_runs_take_each_lanes_own_path_and_continue():
    """25,000 samples: lanes from rest may run on the checked sections, exactly as one by
    one; a continuation of the batch equals the whole (1e-12 of the peak on this random-walk input: the sections and the state space round differently)."""
    G = sd.zpk([-3.0], [-0.4 + 2j, -0.4 - 2j, -1.5, -6.0], 10.0)
    rng = np.random.default_rng(5)
    for name in ("zoh", "tustin", "ab2", "rk4"):
        m = _model(G, 0.01, name)
        U = np.cumsum(rng.standard_normal((25_000, 3)), axis=0) * 1e-2
        r = m.simulate(U)
        for lane in range(3):
            assert _same(r.y[:, lane], m.simulate(U[:, lane]).y), (name, lane)
        k = 9_000
        a = m.simulate(U[:k])
        b = m.simulate(U[k:], state=a.final_states)
        whole = np.vstack([a.y, b.y])
        assert np.max(np.abs(whole - r.y)) <= 1e-12 * np.max(np.abs(r.y)), name
        # and lane by lane the continuation is the one-by-one continuation, bit for bit
        one_b = m.simulate(U[k:, 1], state=m.simulate(U[:k, 1]).final_state).y
        assert _same(b.y[:, 1], one_b)


def test_mimo_batch_layout():
    A = [[-1.0, 0.5, 0.0], [0.0, -2.0, 1.0], [0.2, 0.0, -0.7]]
    B = [[1.0, 0.0], [0.0, 1.0], [0.5, -0.5]]
    C = [[1.0, 0.0, 0.0], [0.0, 1.0, 1.0]]
    G = sd.ss(A, B, C, np.zeros((2, 2)))
    rng = np.random.default_rng(8)
    for name in ("zoh", "tustin", "rk4", "ab3"):
        m = _model(G, 0.05, name)
        U = rng.standard_normal((400, 2, 5))
        r = m.simulate(U)
        assert r.y.shape == (400, 2, 5)
        for lane in range(5):
            assert _same(r.y[:, :, lane], m.simulate(U[:, :, lane]).y), (name, lane)
        assert _same(m.simulate(U[:, :, :1]).y[:, :, 0], m.simulate(U[:, :, 0]).y)
        # (N, m) stays one run for a model with m inputs
        assert m.simulate(U[:, :, 0]).y.shape == (400, 2)


def test_diverging_lanes_are_marked_like_one_by_one():
    G = sd.zpk([], [-50.0, -1 + 1j, -1 - 1j], 100.0)
    m = _model(G, 0.06, "ab4")  # unstable at this period
    assert not m.stable
    U = np.ones((3000, 3))
    U[:, 1] = 0.0  # from rest with no input: stays at zero
    r = m.simulate(U)
    for lane in range(3):
        one = m.simulate(U[:, lane])
        assert _same(r.y[:, lane], one.y)
        assert r.diverged_at[lane] == (-1 if one.diverged_at is None else one.diverged_at)
    assert r.diverged.tolist() == [True, False, True]
    with pytest.raises(ValueError, match="diverged"):
        m.simulate(U, state=r.final_states)


def test_models_of_one_structure_at_their_own_periods():
    G = sd.zpk([-1.0], [-0.3 + 1.5j, -0.3 - 1.5j, -4.0], 3.0)
    Ts = [0.004, 0.01, 0.03, 0.07, 0.1]
    u = np.sin(0.01 * np.arange(4000)) + 1.0
    rng = np.random.default_rng(2)
    for name in ("zoh", "ab2", "rk4", "trapezoid"):
        models = [_model(G, T, name) for T in Ts]
        rb = simulate_batch(models, u)
        assert rb.t.shape == (4000, 5)
        U = rng.standard_normal((4000, 5))
        rb2 = simulate_batch(models, U)
        for i, md in enumerate(models):
            assert _same(rb.y[:, i], md.simulate(u).y), (name, i)
            assert _same(rb2.y[:, i], md.simulate(U[:, i]).y), (name, i)
            ln = rb.lane(i)
            assert ln.T == md.T and np.allclose(ln.t, np.arange(4000) * md.T)
    with pytest.raises(ValueError, match="one structure"):
        simulate_batch([_model(G, 0.01, "zoh"), _model(sd.zpk([], [-1.0], 1.0), 0.01, "zoh")], u)
    with pytest.raises(ValueError, match="one method"):
        simulate_batch([_model(G, 0.01, "zoh"), _model(G, 0.01, "tustin")], u)


def test_batch_agrees_with_scipy_sosfilt():
    """An independent peer: scipy.signal.sosfilt over the model's checked sections."""
    rng = np.random.default_rng(11)
    for order in (2, 5, 8):
        poles = []
        for _ in range(order // 2):
            a, b = -rng.uniform(0.3, 2), rng.uniform(0.5, 4)
            poles += [complex(a, b), complex(a, -b)]
        if order % 2:
            poles.append(-1.0)
        G = sd.zpk(list(-rng.uniform(0.5, 4, order - 2)), poles, 1.0)
        m = _model(G, 0.02, "tustin")
        U = rng.standard_normal((3000, 6))
        y = m.simulate(U).y
        ref = sig.sosfilt(m.sos, U, axis=0)
        assert np.max(np.abs(y - ref)) <= 1e-10 * np.max(np.abs(ref)), order


def test_bad_batches_are_one_line_errors():
    m = _model(sd.zpk([], [-1.0, -2.0], 2.0), 0.1, "zoh")
    with pytest.raises(ValueError, match="non-finite"):
        m.simulate(np.array([[1.0, np.nan], [0.0, 0.0]]))
    with pytest.raises(ValueError, match=r"shape \(N, b\)"):
        m.simulate(np.ones((10, 2, 3)))
    with pytest.raises(ValueError, match="t_final is for signals"):
        m.simulate(np.ones((10, 3)), t_final=1.0)
    with pytest.raises(ValueError, match="at most"):
        m.simulate(np.broadcast_to(np.zeros((1, 1)), (200_000_000 // 4, 6)))
    with pytest.raises(ValueError, match="final_states"):
        m.simulate(np.ones((10, 3)), state=m.simulate(np.ones((10, 2))).final_states)
    with pytest.raises(ValueError, match="at least one lane"):
        m.simulate(np.ones((5, 0)))
    with pytest.raises(ValueError, match="at least one model"):
        simulate_batch([], np.ones(5))


def test_wide_batch_crosses_chunks_and_continues():
    """More lanes than one compiled chunk holds, a continuation taken from the batch's
    final states directly (no state per lane), and finite inputs whose sum overflows."""
    from sdpkit._batch_kernels import chunk_for

    rng = np.random.default_rng(21)
    G, T, _ = random_case(rng)
    m = _model(G, T, "zoh")
    b = chunk_for(m.order, 1, 1, 10**6) + 37
    U = rng.standard_normal((120, b))
    a = m.simulate(U[:70])
    c = m.simulate(U[70:], state=a.final_states)
    for lane in (0, 1, b // 2, b - 38, b - 1):
        one = m.simulate(U[:70, lane])
        assert _same(a.y[:, lane], one.y), lane
        assert _same(c.y[:, lane], m.simulate(U[70:, lane], state=one.final_state).y), lane
    assert np.allclose(c.t, np.arange(70, 120) * m.T)
    with pytest.raises(ValueError, match="not this"):
        _model(G, 2 * T, "zoh").simulate(U[70:], state=a.final_states)
    big = np.full((5, 3), 1e308)
    assert m.simulate(big).y.shape == (5, 3)
