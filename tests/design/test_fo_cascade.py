"""The eq. 1-2 cascade: parameterization, gain rule, bounds and analytic gradients
(checked against central finite differences)."""

import math

import numpy as np
import pytest

import sdpkit as sd
from sdpkit.design.cascade import Cascade, steady_state_target
from sdpkit.design.fo import _Objective, _PoleObjective

T = 0.2
W = np.linspace(0.3, 12.0, 25)
X = np.exp(-1j * W * T)

CONFIGS = {
    "quad+lin / pair+real": dict(n_zeros=3, n_poles=3, n_complex_poles=2, radius=0.95),
    "two quads / two pairs": dict(n_zeros=4, n_poles=4, n_complex_poles=4, radius=0.9),
    "min-phase": dict(n_zeros=3, n_poles=2, n_complex_poles=0, radius=0.8, min_phase=True),
    "fixed poles": dict(n_zeros=2, n_poles=3, n_complex_poles=2, radius=0.9,
                        fixed_poles=[0.5 + 0.3j, 0.5 - 0.3j]),
    "integrator": dict(n_zeros=2, n_poles=2, integrators=1, steady_state=0.37, radius=0.9),
    "differentiator": dict(n_zeros=2, n_poles=2, integrators=-1, steady_state=2.0, radius=0.9),
    "free gain": dict(n_zeros=2, n_poles=3, n_complex_poles=2, gain="free", radius=0.9),
    "more zeros than poles": dict(n_zeros=4, n_poles=1, radius=0.7),
}


def _theta(c: Cascade, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    th = c.random(rng, margin=0.1)
    if c.gain == "free":
        th[-1] = 0.7
    return th


def _fd_jacobian(fun, th, h=1e-6):
    cols = []
    for j in range(len(th)):
        e = np.zeros_like(th)
        e[j] = h
        cols.append((fun(th + e) - fun(th - e)) / (2 * h))
    return np.array(cols)


@pytest.mark.parametrize("name", list(CONFIGS))
def test_response_gradient_matches_finite_differences(name):
    c = Cascade(**CONFIGS[name])
    g = c.prepare(X)
    for seed in range(3):
        th = _theta(c, seed)
        H, J = g.evaluate(th, grad=True)
        Jfd = _fd_jacobian(lambda t: g.evaluate(t), th)
        assert J.shape == (c.n_params, len(W))
        scale = np.max(np.abs(J)) + 1e-12
        assert np.max(np.abs(J - Jfd)) <= 1e-6 * scale, name


@pytest.mark.parametrize("name", list(CONFIGS))
def test_polynomial_gradient_and_consistency(name):
    c = Cascade(**CONFIGS[name])
    th = _theta(c, 1)
    b, a, db, da = c.polynomials(th, grad=True)
    assert len(b) == c.n_zeros + 1 and len(a) == c.n_poles + 1 and a[0] == 1.0
    assert b[0] == pytest.approx(c.gain_of(th))
    dbf = _fd_jacobian(lambda t: c.polynomials(t)[0], th)
    daf = _fd_jacobian(lambda t: c.polynomials(t)[1], th)
    assert np.allclose(db, dbf, atol=1e-6 * (1 + np.abs(db).max()))
    assert np.allclose(da, daf, atol=1e-6 * (1 + np.abs(da).max()))
    # the polynomials, the factor form and the z-plane model agree
    Hp = np.polyval(b[::-1], X) / np.polyval(a[::-1], X)
    Hc = c.response(th, X)
    model = c.model(th, T)
    Hm = model.freqresp(W)
    assert np.allclose(Hp, Hc, rtol=1e-9, atol=1e-12)
    assert np.allclose(Hm, Hc, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("name", list(CONFIGS))
def test_error_gradient_numpy_and_compiled(name):
    c = Cascade(**CONFIGS[name])
    H = 1.0 / (1j * W + 1.0) * np.exp(-0.05j * W)
    v = np.linspace(0.5, 2.0, len(W))
    o_c = _Objective(c, W, H, v, T, compiled=True)
    o_n = _Objective(c, W, H, v, T, compiled=False)
    for seed in range(2):
        th = _theta(c, seed)
        f1, g1 = o_c(th)
        f2, g2 = o_n(th)
        assert f1 == pytest.approx(f2, rel=1e-12)
        assert np.allclose(g1, g2, rtol=1e-9, atol=1e-12 * (1 + np.abs(g2).max()))
        gfd = np.array([(o_n.cost(th + e) - o_n.cost(th - e)) / 2e-6 for e in np.eye(len(th)) * 1e-6])
        assert np.allclose(g1, gfd, rtol=1e-5, atol=1e-7 * (1 + np.abs(g1).max()))


def test_projected_objective_gradient(autopilot_like=None):
    """The pole-only (variable projection) objective: its gradient is the pole part of the
    full gradient at the least-squares numerator (Danskin), checked by differences."""
    s = sd.zpk([-2.0], [-1.0, -3 + 2j, -3 - 2j], 5.0)
    m, S, _ = steady_state_target(s, T)
    c = Cascade(3, 3, 2, radius=0.95, steady_state=S)
    o = _Objective(c, W, s.freqresp(W), np.ones(len(W)), T)
    red = _PoleObjective(o, c)
    tp = _theta(c, 3)[c.n_free_zeros:]
    f, g = red(tp)
    gfd = np.array([(red(tp + e)[0] - red(tp - e)[0]) / 2e-6 for e in np.eye(len(tp)) * 1e-6])
    assert np.allclose(g, gfd, rtol=1e-5, atol=1e-8)
    full = red.full(tp)
    f_full, g_full = o(full)
    assert f_full == pytest.approx(f, rel=1e-8)
    assert np.allclose(g_full[: c.n_free_zeros], 0.0, atol=1e-6 * (1 + abs(f)))


def test_steady_state_gain_rule():
    c = Cascade(2, 2, 0, radius=0.9, steady_state=1.7)
    th = np.array([0.3, -0.2, 0.5, -0.4])
    b, a = c.polynomials(th)
    assert b.sum() / a.sum() == pytest.approx(1.7)         # Hd(1) = S
    # integrator: lim (z-1)/T Hd(z) = S / T
    s = sd.tf([2.0], [1.0, 3.0, 0.0])                       # 2/(s(s+3)): lim s H = 2/3
    m, S, what = steady_state_target(s, 0.1)
    assert m == 1 and S == pytest.approx(2 / 3 * 0.1) and "velocity" in what
    ci = Cascade(2, 2, 0, radius=0.9, integrators=m, steady_state=S)
    th = np.array([0.2, 0.1, 0.6])
    z = 1 + 1e-7
    Hd = ci.response(th, np.array([1 / z]))[0]
    assert ((z - 1) / 0.1 * Hd).real == pytest.approx(2 / 3, rel=1e-5)
    m2, S2, what2 = steady_state_target(sd.tf([1.0, 0.0], [1.0, 1.0]), 0.1)
    assert m2 == -1 and S2 == pytest.approx(1 / 0.1) and "zero" in what2


def test_layout_bounds_and_report_convention():
    c = Cascade(3, 3, 2, radius=0.8)
    assert c.names == ("a1", "a2", "a3", "rho1", "phi1", "p1")
    assert c.bounds[:3] == [(None, None)] * 3
    assert c.bounds[3:] == [(0.0, 0.8), (0.0, math.pi), (-0.8, 0.8)]
    th = np.array([1.0, 0.5, 0.3, 0.6, 1.0, -0.4])
    rc = c.report_coefficients(th)
    # report: 1 + 2 b2 cos(b1) z^-1 + b2^2 z^-2 with b1 = pi - phi, b2 = rho; 1 + b3 z^-1 with b3 = -p
    b1, b2, b3 = rc["b"]
    assert rc["denominator_factors"][0] == pytest.approx([1.0, 2 * b2 * math.cos(b1), b2**2])
    assert b3 == pytest.approx(0.4)
    zs, ps = c.roots(th)
    assert np.allclose(np.sort(np.abs(ps)), [0.4, 0.6, 0.6])
    mp = Cascade(2, 1, radius=0.9, min_phase=True)
    assert mp.bounds[:2] == [(-1.0, 1.0), (-1.0, 1.0)]
    for k1, k2 in [(0.99, 0.99), (-1.0, 0.3), (0.5, -1.0), (1.0, 1.0)]:
        zs, _ = mp.roots(np.array([k1, k2, 0.2]))
        assert np.all(np.abs(zs) <= 1 + 1e-9)
    # canonical order: real poles descending
    c2 = Cascade(1, 3, 0, radius=0.9)
    assert list(c2.canonical([0.1, -0.5, 0.7, 0.2])[1:]) == [0.7, 0.2, -0.5]


@pytest.mark.parametrize("kw, match", [
    (dict(n_zeros=2, n_poles=2, n_complex_poles=4), "complex_poles"),
    (dict(n_zeros=2, n_poles=3, n_complex_poles=1), "even"),
    (dict(n_zeros=2, n_poles=2, radius=0.0), "pole_radius"),
    (dict(n_zeros=2, n_poles=2, radius=1.5), "pole_radius"),
    (dict(n_zeros=-1, n_poles=2), "zeros"),
    (dict(n_zeros=1.5, n_poles=2), "zeros"),
    (dict(n_zeros=1, n_poles=1, integrators=2), "poles \\(NP\\)"),
    (dict(n_zeros=1, n_poles=1, gain="fixed"), "gain"),
])
def test_cascade_rejects_bad_structure(kw, match):
    with pytest.raises(ValueError, match=match):
        Cascade(**kw)
