"""Transport delays: exact hold discretization against closed forms in mpmath, exact references
against an independent ODE solution, MATLAB's documented values, approximations, refusals."""

from __future__ import annotations

import math
import warnings

import mpmath as mp
import numpy as np
import pytest

import sdpkit as sd
from sdpkit.delays import frame_delay_phase, thiran

mp.mp.dps = 40


def _second_order(wn, zeta):
    wd = wn * mp.sqrt(1 - zeta**2)
    s = zeta * wn

    def step(t):
        return 0 if t < 0 else 1 - mp.exp(-s * t) * (mp.cos(wd * t) + s / wd * mp.sin(wd * t))

    def impulse(t):
        return 0 if t < 0 else wn**2 / wd * mp.exp(-s * t) * mp.sin(wd * t)

    def ramp(t):  # the integral of the step response, by quadrature (independent of a closed form)
        return 0 if t <= 0 else mp.quad(step, [0, t])

    return step, impulse, ramp


CASES = [  # (wn, zeta, T, tau): lightly damped, fractions near 0 and 1, delay below one frame, T near Nyquist
    (2.0, 0.05, 0.1, 0.25), (2.0, 0.05, 0.1, 0.0371), (5.0, 0.3, 0.05, 0.4999), (1.0, 0.7, 0.3, 1.0000001),
    (12.0, 0.02, 0.2, 0.37),
]


@pytest.mark.parametrize("wn,zeta,T,tau", CASES)
def test_exact_fractional_delay_against_mpmath(wn, zeta, T, tau):
    G = sd.tf([wn**2], [1.0, 2 * zeta * wn, wn**2], delay=tau)
    step, impulse, ramp = _second_order(mp.mpf(wn), mp.mpf(zeta))
    N = 60
    t = np.arange(N) * T
    # zoh is step invariant: the delayed step response at the samples
    y = sd.discretize(G, T, "zoh").simulate(np.ones(N)).y
    exact = np.array([float(step(mp.mpf(k) * mp.mpf(T) - mp.mpf(tau))) for k in range(N)])
    np.testing.assert_allclose(y, exact, rtol=0, atol=1e-12)
    # the exact reference too
    np.testing.assert_allclose(sd.reference(G, sd.step(), t).y, exact, rtol=0, atol=1e-12)
    # foh is ramp invariant: the delayed ramp response
    y = sd.discretize(G, T, "foh").simulate(t).y
    n_r = 25
    exact_r = np.array([float(ramp(mp.mpf(k) * mp.mpf(T) - mp.mpf(tau))) for k in range(n_r)])
    np.testing.assert_allclose(y[:n_r], exact_r, rtol=0, atol=1e-11)
    # impulse invariance: T h(kT - tau)
    u = np.zeros(N)
    u[0] = 1.0
    y = sd.discretize(G, T, "impulse").simulate(u).y
    exact_i = np.array([float(mp.mpf(T) * impulse(mp.mpf(k) * mp.mpf(T) - mp.mpf(tau))) for k in range(N)])
    k0 = math.floor(tau / T + 1e-9)
    if abs(tau / T - round(tau / T)) > 1e-6:  # at an exact multiple the sample is h(0+) = 0 anyway
        np.testing.assert_allclose(y, exact_i, rtol=0, atol=1e-12)
    assert np.all(y[:k0] == 0)


def test_mimo_input_and_output_delays_against_an_ode_solution():
    from scipy.integrate import solve_ivp

    rng = np.random.default_rng(11)
    A = np.array([[-0.5, 2.0, 0.0], [-2.0, -0.5, 1.0], [0.0, 0.0, -3.0]])
    B = rng.standard_normal((3, 2))
    C = rng.standard_normal((2, 3))
    D = np.array([[0.0, 0.3], [0.2, 0.0]])
    tin, tout = np.array([0.13, 0.71]), np.array([0.05, 0.0])
    G = sd.ss(A, B, C, D, delay=tin, output_delay=tout)
    sigs = [sd.sine(1.0, 1.7), sd.step(0.5) + sd.ramp(0.2)]

    def u(t):
        return np.array([sigs[0](np.array([t]))[0] if t >= 0 else 0.0, sigs[1](np.array([t]))[0] if t >= 0 else 0.0])

    def f(t, x, i):  # the path of input i alone
        return A @ x + B[:, i] * u(t - tin[i])[i]

    t = np.arange(0, 6.0 + 1e-9, 0.05)
    Y = np.zeros((len(t), 2))
    for i in range(2):
        sol = solve_ivp(f, (0, 6.0), np.zeros(3), args=(i,), rtol=1e-12, atol=1e-14, dense_output=True, max_step=0.01,
                        method="DOP853")
        for o in range(2):
            ts = t - tout[o]
            x = np.array([sol.sol(max(s, 0.0)) if s >= 0 else np.zeros(3) for s in ts])
            uu = np.array([u(s - tin[i])[i] if s >= 0 else 0.0 for s in ts])
            Y[:, o] += x @ C[o] + D[o, i] * uu
    r = sd.reference(G, sigs, t)
    np.testing.assert_allclose(r.y, Y, atol=1e-9)
    # the frequency response carries e^{-s (tau_in_j + tau_out_i)}
    w = np.array([0.7, 3.0])
    H0 = sd.ss(A, B, C, D).freqresp(w)
    for i in range(2):
        for j in range(2):
            np.testing.assert_allclose(G.freqresp(w)[:, i, j], H0[:, i, j] * np.exp(-1j * w * (tin[j] + tout[i])),
                                       rtol=1e-12)
    # zoh with delays is exact for held inputs: against the reference of the held input
    T = 0.1
    m = sd.discretize(G, T, "zoh")
    tk = np.arange(0, 6.0 + 1e-9, T)
    U = np.column_stack([s(tk) for s in sigs])

    def fh(t, x, i):
        k = math.floor(t / T + 1e-12)
        return A @ x + B[:, i] * (U[min(k, len(tk) - 1), i] if t >= 0 else 0.0)

    Yh = np.zeros((len(tk), 2))
    for i in range(2):
        tau = tin[i]
        sol = solve_ivp(lambda s, x, i=i, tau=tau: fh(s - tau, x, i) if s >= tau else np.zeros(3), (0, 6.0),
                        np.zeros(3), rtol=1e-12, atol=1e-14, dense_output=True, max_step=0.005, method="DOP853")
        for o in range(2):
            ts = tk - tout[o]
            x = np.array([sol.sol(s) if s >= 0 else np.zeros(3) for s in ts])
            ks = np.floor((ts - tau) / T + 1e-9).astype(int)
            uu = np.where(ts - tau >= -1e-12, U[np.clip(ks, 0, len(tk) - 1), i], 0.0)
            Yh[:, o] += x @ C[o] + D[o, i] * uu
    np.testing.assert_allclose(m.simulate(U).y, Yh, atol=1e-8)


# ---- MATLAB's documented values ---------------------------------------------------------------------
def test_matlab_c2d_iodelay_example():
    """MATLAB c2d documentation, "Discretize Model with Fractional Delay Absorbed into Coefficients":
    h = tf(10,[1 3 10],'IODelay',0.25); hd = c2d(h,0.1) gives
    z^(-3) (0.01187 z^2 + 0.06408 z + 0.009721)/(z^2 - 1.655 z + 0.7408)."""
    d = sd.discretize(sd.tf([10.0], [1.0, 3.0, 10.0], delay=0.25), 0.1, "zoh")
    assert d.order == 5 and np.sum(np.abs(d.poles) < 1e-12) == 3  # z^-3 as three states at z = 0
    # every printed digit: within half a unit of the last one
    np.testing.assert_allclose(d.den[:3], [1.0, -1.655, 0.7408], atol=5e-4)
    assert abs(d.den[2] - 0.7408) <= 5e-5
    np.testing.assert_allclose(d.num[3:], [0.01187, 0.06408, 0.009721], rtol=5e-4)
    np.testing.assert_array_equal(d.num[:3], 0.0)


def test_matlab_answers_input_delay_example():
    """MATLAB Answers 9203 (printed session): sys = tf(1,[1 1],'InputDelay',0.4); c2d(sys,0.3) gives
    z^(-2) (0.1813 z + 0.07791)/(z - 0.7408)."""
    d = sd.discretize(sd.tf([1.0], [1.0, 1.0], delay=0.4), 0.3, "zoh")
    np.testing.assert_allclose(d.den[:2], [1.0, -0.7408], atol=5e-5)
    np.testing.assert_allclose(d.num[2:], [0.1813, 0.07791], rtol=5e-4)


def test_matlab_thiran_example():
    """MATLAB thiran documentation: thiran(2.4, 1) = (0.004159 z^3 - 0.04813 z^2 + 0.5294 z + 1) /
    (z^3 + 0.5294 z^2 - 0.04813 z + 0.004159)."""
    num, den = thiran(2.4, 3)
    np.testing.assert_allclose(den, [1.0, 0.5294, -0.04813, 0.004159], rtol=1e-3)
    np.testing.assert_allclose(num, den[::-1], rtol=0)
    # maximally flat group delay: 2.4 samples at DC
    w = 1e-4
    h = np.polyval(num, np.exp(1j * w)) / np.polyval(den, np.exp(1j * w))
    assert -np.angle(h) / w == pytest.approx(2.4, rel=1e-6)
    with pytest.raises(ValueError, match="above 2 samples"):
        thiran(1.5, 3)


# ---- approximations --------------------------------------------------------------------------------
def test_tustin_rounding_and_thiran():
    G = sd.tf([1.0], [1.0, 1.0], delay=0.37)
    T = 0.1
    with pytest.warns(UserWarning, match="3.7 samples rounded to 4"):
        r = sd.discretize(G, T, "tustin")
    free = sd.discretize(sd.tf([1.0], [1.0, 1.0]), T, "tustin")
    w = np.array([0.2, 1.0, 5.0])
    z = np.exp(1j * w * T)
    np.testing.assert_allclose(r.freqresp(w), free.freqresp(w) * z**-4, rtol=1e-12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        th = sd.discretize(G, T, "tustin", thiran_order=2)
        th.derived  # (its zpk is derived and checked on first use)
    num, den = thiran(3.7 - 2, 2)
    filt = np.polyval(num, z) / np.polyval(den, z) * z**-2
    np.testing.assert_allclose(th.freqresp(w), free.freqresp(w) * filt, rtol=1e-12)
    assert "Thiran all-pass of order 2" in th.info["delays"]
    # the Thiran phase is closer to e^{-jw tau} than the rounding at low frequency
    ex = np.exp(-1j * w[:2] * 0.37)
    assert np.all(np.abs(np.angle(filt[:2] / ex)) < np.abs(np.angle(z[:2] ** -4 / ex)))
    # an integer delay is exact for every z-form method, no warning
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for m in ("tustin", "matched", "ab2", "sage"):
            d = sd.discretize(sd.tf([1.0], [1.0, 1.0], delay=0.3), T, m)
            f = sd.discretize(sd.tf([1.0], [1.0, 1.0]), T, m)
            np.testing.assert_allclose(d.freqresp(w), f.freqresp(w) * z**-3, rtol=1e-10)


def test_delay_errors():
    with pytest.raises(ValueError, match="input delay must be finite"):
        sd.tf([1.0], [1.0, 1.0], delay=-0.1)
    with pytest.raises(ValueError, match="one delay per channel"):
        sd.ss(np.eye(2) * -1, np.eye(2), np.eye(2), delay=[0.1, 0.2, 0.3])
    G = sd.tf([1.0], [1.0, 1.0], delay=0.15)
    with pytest.raises(ValueError, match="inside the step"):
        sd.discretize(G, 0.1, "rk4")
    with pytest.raises(ValueError, match="thiran_order"):
        sd.discretize(G, 0.1, "tustin", thiran_order=-1)
    assert sd.tf([1.0], [1.0, 1.0], delay=0.0).has_delay is False


def test_sweep_and_frame_delay_phase():
    G = sd.tf([4.0], [1.0, 0.8, 4.0], delay=0.033)
    res = sd.sweep(G, ["zoh", "tustin"], [0.01, 0.02], [sd.step()], t_final=5.0)
    assert res.value("zoh", 0.02) < 1e-25  # step invariance holds with the fractional delay
    m = sd.discretize(G, 1 / 32, "zoh")
    ph = frame_delay_phase(m, 2.0, frames=1)
    assert ph["frame_phase_deg"] == pytest.approx(math.degrees(2.0 / 32))
    # zoh lags by about T/2; one more frame adds T
    assert ph["phase_delay_s"] == pytest.approx(1.5 / 32, rel=0.02)
    with pytest.raises(ValueError, match="frequency of interest"):
        frame_delay_phase(m, 200.0)


def test_frame_delay_in_models_and_sweeps():
    G = sd.tf([4.0], [1.0, 0.8, 4.0])
    T = 1 / 32
    for method in ("zoh", "tustin", "rk4"):
        m0 = sd.discretize(G, T, method)
        m1 = sd.discretize(G, T, method, frame_delay=2, phase_at=2.0)
        y0 = m0.simulate(sd.sine(1.0, 2.0), 3.0).y
        y1 = m1.simulate(sd.sine(1.0, 2.0), 3.0).y
        np.testing.assert_allclose(y1[2:], y0[:-2], atol=1e-14)
        assert np.all(y1[:2] == 0)
        fd = m1.info["frame_delay"]
        # two frames add exactly 2 w T rad of phase lag to the model's own
        own = frame_delay_phase(m0, 2.0, frames=0)
        assert fd["phase_error_deg"] == pytest.approx(own["phase_error_deg"] - math.degrees(2 * 2.0 * T), abs=1e-9)
    res = sd.sweep(G, ["rk4"], [T], [sd.sine(1.0, 2.0)], t_final=10.0, frame_delay=1, phase_at=2.0)
    rec = res.records[0]
    assert "1 frame(s) late" in rec.note and "at 2 rad/s" in rec.note
    # the error is the frame's (RK4 alone is 5e-13 here): the exact response one frame late
    yr = sd.reference(G, sd.sine(1.0, 2.0), T=T, t_final=10.0).y
    late = np.concatenate([[0.0], yr[:-1]])
    assert rec.value == pytest.approx(float(np.mean((late - yr) ** 2)), rel=1e-4)  # cross term with RK4 error
    with pytest.raises(ValueError, match="whole number of frames"):
        sd.discretize(G, T, "zoh", frame_delay=0.5)
    with pytest.raises(ValueError, match="phase_at"):
        sd.discretize(G, T, "zoh", frame_delay=1, phase_at=1000.0)


def test_project_tables_take_delays():
    from sdpkit.project import ProjectError, system_from_table

    sys = system_from_table({"num": [1.0], "den": [1.0, 1.0], "delay": 0.25})
    assert sys.input_delay.tolist() == [0.25]
    with pytest.raises(ProjectError, match="input delay must be finite"):
        system_from_table({"num": [1.0], "den": [1.0, 1.0], "delay": -1})


def test_mimo_sweep_keeps_each_channels_delay():
    A = np.array([[-1.0, 0.5], [0.0, -2.0]])
    G = sd.ss(A, np.eye(2), np.eye(2), delay=[0.05, 0.12], output_delay=[0.0, 0.03])
    res = sd.sweep(G, ["zoh"], [0.02], [sd.step()], t_final=3.0)
    # zoh is step invariant with fractional delays: every channel exact
    vals = [r.value for r in res.records]
    assert len(vals) >= 4 and max(vals) < 1e-25
