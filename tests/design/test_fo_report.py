"""The report's FO results (spec SDP.md, Part I 1.1.1, eqs. 1-7 .. 1-12) and its claims.

Provenance: the coefficients below are the report's printed values as reconstructed in
the spec (H(s) = 1/(s+1), T = pi/10); the grid (20 points, 0.35..7 rad/s) is the one the
spec found to reproduce them by recomputation (the report does not state its grid).
"""

import math

import numpy as np
import pytest

import sdpkit as sd
from sdpkit.design import fo, frequency_error

T = math.pi / 10
GRID = "0.35:7:20"
R0 = math.exp(-T)

# (radius, order) -> (K, numerator coefficients a, denominator factor coefficients)
REPORT = {
    (R0, 1): (0.144102, [0.986629], [[-0.713722]]),                                    # eq. 1-7
    (R0, 2): (0.118823, [2.42315, 0.518598], [[-0.729328], [0.730403]]),               # eq. 1-8
    (0.9, 1): (0.144102, [0.986629], [[-0.713722]]),                                   # eq. 1-9
    (0.9, 2): (0.114034, [2.78393, 0.743926], [[-0.728308], [0.9]]),                   # eq. 1-10
    (0.999, 1): (0.144102, [0.986629], [[-0.713722]]),                                 # eq. 1-11
    (0.999, 2): (0.111105, [3.01207, 0.885306], [[-0.727803], [0.999]]),               # eq. 1-12
}


@pytest.fixture(scope="module")
def lag():
    return sd.tf([1.0], [1.0, 1.0], name="1/(s+1)")


@pytest.fixture(scope="module")
def designs(lag):
    return {key: fo(lag, T, key[1], key[1], pole_radius=key[0], grid=GRID) for key in REPORT}


@pytest.mark.parametrize("key", list(REPORT), ids=[f"r={k[0]:.4g}-order{k[1]}" for k in REPORT])
def test_reproduces_the_reports_table(designs, key):
    K, a, den = REPORT[key]
    res = designs[key]
    assert res.converged
    got = [res.gain, *res.a, *[f[1] for f in res.denominator_factors]]
    want = [K, *a, *[d[0] for d in den]]
    assert len(got) == len(want)
    for g, w in zip(got, want):
        assert g == pytest.approx(w, rel=5e-3), (key, got, want)
    # the DC gain is the continuous one (steady-state rule)
    assert res.model.dc_gain() == pytest.approx(1.0, rel=1e-10)
    # second-order models: the optimizer drives the second pole onto the constraint circle
    if key[1] == 2:
        assert min(res.poles.real) == pytest.approx(-key[0], abs=1e-9)
    assert res.spectral_radius <= key[0] + 1e-12


def test_dfp_reproduces_the_table_too(lag):
    for key in [(R0, 2), (0.999, 2)]:
        res = fo(lag, T, 2, 2, pole_radius=key[0], grid=GRID, optimizer="dfp", starts=4, hops=2)
        K, a, den = REPORT[key]
        assert res.optimizer == "dfp"
        assert res.gain == pytest.approx(K, rel=5e-3)
        assert res.a == pytest.approx(a, rel=5e-3)
        assert [f[1] for f in res.denominator_factors] == pytest.approx([d[0] for d in den], rel=5e-3)


def test_multistart_is_within_one_percent_of_many_random_starts(lag):
    """The default search against the best of 40 purely random single starts."""
    cases = [
        (lag, dict(zeros=2, poles=2, pole_radius=0.9, grid=GRID)),
        (lag, dict(zeros=3, poles=3, pole_radius=0.95, grid=GRID)),
        (sd.tf([2.5, 5.5, 1.0], [2.5, 5.0, 9.5, 5.0, 1.0], ascending=True), dict(zeros=4, poles=4, grid=None)),
    ]
    for sys, kw in cases:
        best_random = min(fo(sys, T, init="random", starts=1, hops=0, max_starts=1, seed=k, **kw).cost
                          for k in range(40))
        default = fo(sys, T, **kw)
        assert default.cost <= 1.01 * best_random, (kw, default.cost, best_random)
        # and does not depend on the seed
        other = fo(sys, T, seed=123, **kw)
        assert other.cost == pytest.approx(default.cost, rel=1e-2)


@pytest.mark.parametrize("Td", [T, 0.5])
def test_fo_beats_tustin_zoh_matched_on_the_frequency_error(lag, Td):
    for order in (1, 2):
        res = fo(lag, Td, order, order)
        for m in ("tustin", "zoh", "matched"):
            E = frequency_error(sd.discretize(lag, Td, m), lag, res.grid, res.weights)
            assert res.cost < E, (Td, order, m, res.cost, E)


def _time_errors(sys, model, inputs, t_final=10.0):
    out = {}
    for s in inputs:
        ref = sd.reference(sys, s, T=model.T, t_final=t_final)
        r = model.simulate(s, t_final)
        out[s.label] = sd.error_index(r.y, ref.y, ref.t, "mse")
    return out


def test_one_order_higher_beats_same_order_in_time_domain(lag, designs):
    """Second-order models against first-order ones on step, ramp and sine (MSE against
    the exact response at the samples, 0..10 s). They win everywhere except the step at
    r = 0.999, where the report's warning shows: the second pole sits on the constraint
    circle at z = -0.999, and its alternating, barely decaying mode dominates the step
    error."""
    inputs = [sd.step(), sd.ramp(), sd.sine(1.0, 1.0)]
    for r in (R0, 0.9, 0.999):
        e1 = _time_errors(lag, designs[(r, 1)].model, inputs)
        e2 = _time_errors(lag, designs[(r, 2)].model, inputs)
        for s in inputs:
            if r == 0.999 and s.label == "step":
                assert e2[s.label] > e1[s.label]
            else:
                assert e2[s.label] < e1[s.label], (r, s.label, e1, e2)
    # why: the step error of the r = 0.999 model is its z = -0.999 mode, alternating in sign
    m = designs[(0.999, 2)].model
    ref = sd.reference(lag, sd.step(), T=T, t_final=10.0)
    e = m.simulate(sd.step(), 10.0).y - ref.y
    tail = e[-12:]
    assert np.all(np.sign(tail[1:]) != np.sign(tail[:-1]))        # alternates every sample
    assert np.allclose(tail[1:] / tail[:-1], -1.0, atol=0.03)     # and barely decays
    z, p, k = m.zeros, m.poles, m.gain
    p2 = p[np.argmin(p.real)]
    others = p[p != p2]
    resid = k * np.prod(p2 - z) / np.prod(p2 - others) / (p2 - 1)   # y_k = ... + resid * p2^k
    mode = np.real(resid * p2 ** np.arange(len(e)))
    late = ref.t > 5
    assert np.mean(e[late] ** 2) == pytest.approx(np.mean(mode[late] ** 2), rel=0.1)
    # the same mode in the r = e^-T design decays as 0.73^k and is gone
    e_r0 = designs[(R0, 2)].model.simulate(sd.step(), 10.0).y - ref.y
    assert abs(e_r0[-1]) < 1e-3 * abs(e_r0[1])


def test_designed_at_one_period_run_at_another(lag, designs):
    """Fig. 1-6: the coefficients designed at T = pi/10 run at T' = 0.1 are a different
    system; against the exact response at the 0.1 s instants they lose to a model
    designed at 0.1 s (and to Tustin at 0.1 s)."""
    res = designs[(0.9, 2)]
    off = res.at_period(0.1)
    assert off.T == 0.1 and off.info["designed_for_T"] == pytest.approx(T)
    assert np.array_equal(off.num, res.num) and np.array_equal(off.den, res.den)
    redesign = fo(lag, 0.1, 2, 2, pole_radius=0.9 ** (0.1 / T))
    s = sd.step()
    e_off = _time_errors(lag, off, [s])["step"]
    e_new = _time_errors(lag, redesign.model, [s])["step"]
    e_tus = _time_errors(lag, sd.discretize(lag, 0.1, "tustin"), [s])["step"]
    assert e_off > 3 * e_new
    assert e_off > 3 * e_tus
    # run at another T, the DC gain (coefficients only) is unchanged: the steady state holds
    ref = sd.reference(lag, s, T=0.1, t_final=30.0)
    y = off.simulate(s, 30.0).y
    assert y[-1] == pytest.approx(ref.y[-1], abs=1e-6)
