"""The nonlinear simulator as a state machine: every run returns ``final_state``,
``simulate(state=...)`` continues it exactly, and the frame-by-frame stepper agrees with
``simulate`` sample by sample. Checked for every method of the registry and every
start-up, with split points before, inside and after the start-up frames."""

from __future__ import annotations

import numpy as np
import pytest

from sdpkit import integration as integ
from sdpkit.nonlinear import NonlinearState, model_from_toml, simulate

T = 0.05
LAM = [1.3, -0.2, -0.1]
SPLITS = (1, 2, 3, 5, 37)  # inside the longest start-up (ab5: 4 frames), at its end, far after

MODEL = """\
[model]
name = "wobbly"
states = ["x1", "x2", "x3"]
inputs = ["u", "w"]
[model.equations]
x1 = "x2"
x2 = "-4.0*sin(x1) - 0.4*x2 + u*x3"
x3 = "-x3 + 0.5*cos(x2) + w"
[model.initial]
x1 = 0.1
x2 = 0.0
x3 = 1.0
[maneuvers.m]
t_final = 3.0
inputs.u = { kind = "step", time = 0.3, amplitude = 1.0 }
inputs.w = { kind = "ramp", start = 0.0, slope = 0.2 }
"""


@pytest.fixture(scope="module")
def wobbly():
    return model_from_toml(MODEL, file="wobbly.toml")


def _spec(name):
    return LAM if name == "operator" else name


CASES = [(name, su) for name in integ.names() for su in integ.STARTUPS]


@pytest.mark.parametrize("name,su", CASES)
def test_chunked_equals_whole_and_stepper_equals_simulate(wobbly, name, su):
    spec = _spec(name)
    whole = simulate(wobbly, spec, T, "m", startup=su)
    n = whole.t.size - 1
    assert whole.completed and n == 60
    fs = whole.final_state
    assert isinstance(fs, NonlinearState) and fs.k == n and fs.t == pytest.approx(3.0)
    np.testing.assert_array_equal(fs.x, whole.X[-1])
    # one split, maneuver-driven: frames 0..k then k..n
    for k in SPLITS:
        a = simulate(wobbly, spec, T, "m", startup=su, t_final=k * T)
        assert a.final_state.k == k
        b = simulate(wobbly, spec, T, "m", startup=su, state=a.final_state)
        np.testing.assert_array_equal(np.vstack([a.X, b.X[1:]]), whole.X, err_msg=f"{name} {su} split {k}")
        np.testing.assert_array_equal(b.t, whole.t[k:])
        assert a.evaluations + b.evaluations == whole.evaluations
    # three pieces from explicit input samples (u[j] held over frame j)
    U = whole.U[:-1]
    r, xs = None, [whole.X[:1]]
    for lo, hi in ((0, 2), (2, 9), (9, n)):
        r = simulate(wobbly, spec, T, u=U[lo:hi], startup=su, state=None if r is None else r.final_state)
        xs.append(r.X[1:])
    np.testing.assert_array_equal(np.vstack(xs), whole.X)
    # the stepper: frame by frame, then reset and resume from a simulate state
    st = wobbly.stepper(spec, T, startup=su)
    steps = np.array([st.step(U[j]) for j in range(n)])
    np.testing.assert_array_equal(steps, whole.X[1:])
    assert st.k == n and st.evaluations == whole.evaluations
    np.testing.assert_array_equal(st.state.history, fs.history)
    st.reset()
    assert st.k == 0
    np.testing.assert_array_equal(st.x, whole.X[0])
    st.state = simulate(wobbly, spec, T, "m", startup=su, t_final=4 * T).final_state
    np.testing.assert_array_equal(np.array([st.step(U[j]) for j in range(4, n)]), whole.X[5:])


def test_continuation_refuses_another_run(wobbly):
    a = simulate(wobbly, "ab3", T, "m", t_final=0.5)
    with pytest.raises(ValueError, match="run of 'ab3', not 'ab2'"):
        simulate(wobbly, "ab2", T, "m", state=a.final_state)
    with pytest.raises(ValueError, match="startup 'rk4', not 'zero'"):
        simulate(wobbly, "ab3", T, "m", state=a.final_state, startup="zero")
    with pytest.raises(ValueError, match="T = 0.05 s, not T = 0.1 s"):
        simulate(wobbly, "ab3", 0.1, "m", state=a.final_state)
    with pytest.raises(ValueError, match="before the state's time"):
        simulate(wobbly, "ab3", T, "m", state=a.final_state, t_final=0.2)
    with pytest.raises(ValueError, match="x0= or state="):
        simulate(wobbly, "ab3", T, "m", state=a.final_state, x0=[0, 0, 0])
    with pytest.raises(ValueError, match=r"shape \(samples, 2\)"):
        simulate(wobbly, "ab3", T, u=np.ones(5))
    with pytest.raises(ValueError, match="u= .* or a maneuver"):
        simulate(wobbly, "ab3", T, "m", u=np.ones((5, 2)))
    with pytest.raises(TypeError, match="NonlinearState"):
        simulate(wobbly, "ab3", T, "m", state=a)
    st = wobbly.stepper("rk4", T)
    with pytest.raises(ValueError, match="u must have 2 values"):
        st.step([1.0])
    with pytest.raises(ValueError, match="give the frame time T"):
        wobbly.stepper("rk4", None)


def test_aborted_run_has_no_final_state_and_the_stepper_stops():
    m = model_from_toml(MODEL.replace('x1 = "x2"', 'x1 = "x2 + x1*x1*8"') + '[model.limits]\nx1 = [-5.0, 5.0]\n',
                        file="blowup.toml")
    r = simulate(m, "ab2", 0.05, "m")
    assert not r.completed and r.final_state is None
    st = m.stepper("ab2", 0.05)
    U = r.U
    with pytest.raises(ValueError, match="aborted: x1"):
        for j in range(U.shape[0]):
            st.step(U[j])
    assert st.k == r.last_good
    with pytest.raises(ValueError, match="reset"):
        st.step(U[0])
    st.reset(x0=[0.0, 0.0, 1.0])
    assert st.k == 0


def test_x0_and_model_method_shortcuts(wobbly):
    x0 = [0.3, -0.1, 0.5]
    r = wobbly.simulate("hamming", T, "m", x0=x0, startup="repeat")
    np.testing.assert_array_equal(r.X[0], x0)
    st = wobbly.stepper("hamming", T, startup="repeat", x0=x0)
    np.testing.assert_array_equal(np.array([st.step(u) for u in r.U[:-1]]), r.X[1:])



def _pend(x, u, p):
    return np.array([x[1], -p[0] * np.sin(x[0]) - 0.3 * x[1] + u[0] + 0.1 * u[1]])


@pytest.mark.parametrize("method", ["rk4", "ab3", "hamming", "am3", "operator"])
def test_the_stepper_takes_any_input_form_and_runs_uncompiled_too(wobbly, method):
    """A frame is one compiled call on packed buffers (_loops._k_step_*); inputs as a float64
    row, a list, an int array, a strided view or a (1, nu) array give the same frames, the
    returned state is a copy, and the same templates run as plain Python (jit=False)."""
    from sdpkit.nonlinear import model_from_function

    spec = _spec(method)
    rng = np.random.default_rng(5)
    n = 40
    U = np.ascontiguousarray(rng.uniform(-1, 1, (n, 2)))
    wide = np.repeat(U, 3, axis=1)  # wide[k, ::3] == U[k], a strided view
    plain = model_from_function(_pend, states=["th", "w"], inputs=["tau", "d"], parameters={"g": 9.81},
                                initial=[1.0, 0.0], jit=False)
    for m, forms in ((wobbly, (lambda k: U[k], lambda k: [float(v) for v in U[k]], lambda k: wide[k, ::3],
                               lambda k: U[k:k + 1])),
                     (plain, (lambda k: U[k], lambda k: wide[k, ::3]))):
        ref = simulate(m, spec, T, u=U)
        for form in forms:
            st = m.stepper(spec, T)
            xs = []
            for k in range(n):
                x = st.step(form(k))
                xs.append(x.copy())
                x[0] = 99.0  # a copy: the stepper's buffers are untouched
            np.testing.assert_array_equal(np.array(xs), ref.X[1:])
            np.testing.assert_array_equal(st.x, ref.X[-1])
            assert st.evaluations == ref.evaluations and st.k == n
        st.step(np.ones(2, dtype=np.int64))  # converted, not refused
        with pytest.raises(ValueError, match="u must have 2 values"):
            st.step(np.zeros(3))
        # the evaluations count survives a state assignment; the state round-trips
        before = st.evaluations
        st.state = ref.final_state
        assert st.evaluations == before and st.k == n
        np.testing.assert_array_equal(st.state.history, ref.final_state.history)
        np.testing.assert_array_equal(st.state.past, ref.final_state.past)
