"""Derived forms (zeros, poles, gain, sections, frequency response, long simulations)
agree with the state space they came from, or say so (issue #9)."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import sdpkit as sd
from sdpkit import kernels
from sdpkit._derived import MARGIN, response_error, sos_eval
from sdpkit._zeros import ss_eval, zpk_eval
from sdpkit.methods import methods

from .random_systems import random_case

#: the cheap methods of the registry (the optimal/design ones are optimizations, tested
#: on a few systems below); "operator" needs coefficients and is given ARSO-2's
FAST = [m.name for m in methods() if m.family not in ("optimal", "design")]
OPTS = {"operator": {"coefficients": [1.20793, -0.208282]}}
# methods whose DC gain equals H(0) exactly (consistent integrators, hold equivalents)
NOT_DC = {"impulse", "operator"}


def _build(G, T, name):
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        m = sd.discretize(G, T, name, **OPTS.get(name, {}))
        m.derived  # the zpk is derived and checked on first use: its warning comes here
    flagged = [w for w in rec if "DISAGREES with the state space" in str(w.message)]
    return m, flagged


AB2_G = sd.zpk([], [-0.088596 + 0.07458j, -0.088596 - 0.07458j, -115.807626], 2.8090614477891407)
AB2_T = 0.003243442784265122


def test_ab2_reproducer_zeros_gain_and_long_simulation():
    m = sd.discretize(AB2_G, AB2_T, "ab2")
    # AB-2 maps this system to three zeros at 1/3 (the root of sigma(z) = (3z - 1)/2)
    assert len(m.zeros) == 3
    assert np.max(np.abs(m.zeros - 1 / 3)) < 1e-12
    assert m.derived.reliable
    g0 = AB2_G.dc_gain()
    assert abs(m.dc_gain() - g0) < 1e-10 * abs(g0)
    assert abs(zpk_eval(m.zeros, m.poles, m.gain, [1.0])[0].real - g0) < 1e-9 * abs(g0)
    u = np.ones(60_000)
    y1 = m.simulate(u[:19_999], state=sd.SimState.of(m)).y  # the z-form from rest
    y2 = m.simulate(u, state=sd.SimState.of(m)).y
    # (this one is slow, |z| = 0.99971: a probe of ten time constants would be most of the
    # run, so the state space runs it all)
    assert np.max(np.abs(y2[:19_999] - y1)) < 1e-9 * np.max(np.abs(y1))
    assert abs(y2[-1] - g0) < 1e-6 * abs(g0)  # settled (|z| = 0.99971 per step)


def test_ab2_reproducer_every_method_agrees_at_dc():
    g0 = AB2_G.dc_gain()
    for name in FAST:
        if name in NOT_DC:
            continue
        m, flagged = _build(AB2_G, AB2_T, name)
        assert not flagged, name
        assert abs(m.dc_gain() - g0) < 1e-8 * abs(g0), name
        zdc = zpk_eval(m.zeros, m.poles, m.gain, [1.0])[0].real
        assert abs(zdc - g0) < 1e-8 * abs(g0), name


def test_high_order_zoh_with_rhp_zero():
    # an 11th-order plant with a right-half-plane zero, zoh at a short period
    rng = np.random.default_rng(11)
    poles = []
    for _ in range(5):
        a, b = -rng.uniform(0.3, 4), rng.uniform(0.5, 6)
        poles += [complex(a, b), complex(a, -b)]
    poles.append(-rng.uniform(0.5, 3))
    G = sd.zpk([1.5, -3.0], poles, 1.0)
    G = sd.zpk([1.5, -3.0], poles, -1.2401 / G.dc_gain())
    m = sd.discretize(G, 0.004, "zoh")
    assert m.derived.reliable
    assert abs(m.dc_gain() - G.dc_gain()) < 1e-9 * abs(G.dc_gain())
    zdc = zpk_eval(m.zeros, m.poles, m.gain, [1.0])[0].real
    assert abs(zdc + 1.2401) < 1e-8
    # zoh keeps the continuous RHP zero mapped by exp(sT) (plus the sampling zeros)
    assert np.min(np.abs(m.zeros - np.exp(1.5 * 0.004))) < 1e-8


def test_spurious_zero_is_deflated_not_kept():
    # the staircase deflates zeros that rounding would place near infinity
    m = sd.discretize(AB2_G, AB2_T, "rk4")
    assert np.max(np.abs(m.zeros)) < 10
    assert m.derived.reliable


def _grid_error(m):
    w = np.linspace(0.0, 0.999 * np.pi / m.T, 160)
    zz = np.exp(1j * w * m.T)
    h, s = ss_eval(m.A, m.B, m.C, m.D, zz)
    # the relative measure's floor from the true peak: a lightly damped resonance falls
    # between 160 grid points, so the response is also evaluated at the poles' angles
    ang = np.abs(np.angle(np.asarray(m.poles)))
    ang = ang[(ang > 0.0) & (ang < 0.999 * np.pi)]
    hp = ss_eval(m.A, m.B, m.C, m.D, np.exp(1j * ang))[0] if ang.size else np.zeros(0)
    hp = hp[np.isfinite(hp)]
    peak = max(float(np.max(np.abs(h[np.isfinite(h)]), initial=0.0)), float(np.max(np.abs(hp), initial=0.0)))
    # (Runge-Kutta models answer freqresp for an input evaluated inside the step; their
    # held-input state space is what the zpk and sections derive from)
    out = {} if m.stages else {"freqresp": response_error(m.freqresp(w), h, s, peak=peak)}
    if m.derived.reliable:
        out["zpk"] = response_error(zpk_eval(m.zeros, m.poles, m.gain, zz), h, s, peak=peak)
        out["sos"] = response_error(sos_eval(m.sos, zz), h, s, peak=peak)
    return out


def _survey(n_systems, seed, per_system, sim_every):
    """Check every (system, method) pair; returns counts and the worst cases."""
    rng = np.random.default_rng(seed)
    stats = {name: {"models": 0, "flagged": 0, "flagged_le12": 0} for name in FAST}
    failures = []
    k = 0
    for i in range(n_systems):
        G, T, _kind = random_case(rng)
        names = FAST if per_system >= len(FAST) else [FAST[(i * per_system + j) % len(FAST)] for j in range(per_system)]
        for name in names:
            try:
                m, flagged = _build(G, T, name)
            except ValueError:
                continue  # e.g. an implicit method singular at this T (one-line refusal)
            st = stats[name]
            st["models"] += 1
            if not m.derived.reliable:
                # flagged: a warning said so, and every view runs on the state space
                st["flagged"] += 1
                st["flagged_le12"] += G.order <= 12
                if not flagged:
                    failures.append((i, name, "unreliable without a warning"))
                assert not m._fast_path_ok()
            for what, (e, tol) in _grid_error(m).items():
                if e > MARGIN * tol:  # the grid is held to TOL (the check points to TOL / MARGIN)
                    failures.append((i, name, f"{what} off by {e:.2g} (tolerance {tol:.2g})"))
            if name not in NOT_DC and m.stable and G.stable:
                # the state space against the continuous system (an independent arbiter:
                # consistent methods keep H(0) exactly); counted, since the state space
                # is built by the methods, not by the derived forms checked here
                dc, g0 = m.dc_gain(), G.dc_gain()
                st["ss_dc_off"] = st.get("ss_dc_off", 0) + (abs(dc - g0) > 1e-8 * abs(g0))
            if m.stages:
                pass  # stage models run their own kernel (never the sections)
            elif k % sim_every == 0 and m.spectral_radius < 1.0:
                u = np.ones(60_000)
                y = m.simulate(u, state=sd.SimState.of(m)).y  # the z-form from rest (no start-up)
                Y, _, _ = kernels.ss_filter(m.A, m.B, m.C, m.D, u.reshape(-1, 1), np.zeros(m.order))
                ref = Y[:, 0]
                if np.max(np.abs(y - ref)) > 1e-8 * max(np.max(np.abs(ref)), 1e-300):
                    failures.append((i, name, f"60,000-sample run off by {np.max(np.abs(y - ref)) / np.max(np.abs(ref)):.2g}"))
            k += 1
    return stats, failures


def _report(stats):
    total = sum(s["models"] for s in stats.values())
    flagged = sum(s["flagged"] for s in stats.values())
    lines = [f"{name}: {s['flagged']}/{s['models']} flagged" for name, s in stats.items() if s["flagged"]]
    off = sum(s.get("ss_dc_off", 0) for s in stats.values())
    lines.append(f"state-space DC gain off H(0) by > 1e-8: {off}")
    return total, flagged, "; ".join(lines)


def test_600_random_systems_every_method():
    """600 seeded systems, each by 2 methods in rotation (50 systems per method; the
    exhaustive variant runs every method on every system). The grid starts at w = 0, so
    the zpk and section DC gains are checked with the frequency responses."""
    stats, failures = _survey(600, seed=2026, per_system=2, sim_every=8)
    total, flagged, text = _report(stats)
    print(f"\n{total} models, {flagged} flagged unreliable: {text}")
    assert not failures, failures[:10]
    assert all(s["models"] >= 40 for s in stats.values())
    # flagged models are honest (state space used), and none is flagged at orders <= 12:
    # measured 0 of 1200 (28 at the start of session 3, 4 after it: Milne 3, Hamming 1,
    # whose zeros were right but whose gain was fitted from ratios of tiny values)
    assert sum(s["flagged_le12"] for s in stats.values()) == 0, text


@pytest.mark.exhaustive
def test_600_random_systems_all_methods_exhaustive():
    stats, failures = _survey(600, seed=9, per_system=len(FAST), sim_every=3)
    total, flagged, text = _report(stats)
    print(f"\n{total} models, {flagged} flagged unreliable: {text}")
    assert not failures, failures[:10]
    assert flagged <= 0.05 * total, text


def test_simulation_length_does_not_change_the_answer():
    """300 seeded systems: 19,999 samples (state space) against 60,000 (checked fast path)."""
    rng = np.random.default_rng(300)
    fast = 0
    for i in range(300):
        G, T, _ = random_case(rng)
        name = FAST[i % len(FAST)]
        try:
            m, _ = _build(G, T, name)
        except ValueError:
            continue
        if m.spectral_radius >= 1.0 or m.stages:
            continue
        u = np.sin(0.37 * np.arange(60_000)) + 1.0
        y1 = m.simulate(u[:19_999], state=sd.SimState.of(m)).y  # the z-form from rest
        y2 = m.simulate(u, state=sd.SimState.of(m)).y
        fast += m._fast_run(u.reshape(-1, 1)) is not None
        peak = np.max(np.abs(y1))
        assert np.max(np.abs(y2[:19_999] - y1)) <= 1e-8 * peak, (i, name, G.order, T)
    print(f"\n{fast} of the long runs took the checked fast path")
    assert fast >= 60  # many models are shown equal and take the fast path


def _zform_plant(rng, n, dc=-50514.0):
    p = []
    while len(p) < n:
        if n - len(p) >= 2:
            a, b = -rng.uniform(0.3, 3), rng.uniform(0.5, 5)
            p += [complex(a, b), complex(a, -b)]
        else:
            p.append(complex(-rng.uniform(0.5, 4)))
    G = sd.zpk(list(rng.uniform(-3, 3, n // 2)), p, 1.0)
    return sd.zpk(G.zeros, G.poles, dc / G.dc_gain())


@pytest.mark.parametrize("name", ["boxer-thaler", "madwed"])
def test_zforms_dc_gain_and_second_order_convergence(name):
    rng = np.random.default_rng(45)
    w = np.linspace(0.1, 3.0, 25)
    for n in (1, 2, 4, 5, 7, 10):
        G = _zform_plant(rng, n)
        errs = []
        for T in (0.01, 0.005, 0.0025, 0.00125):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = sd.discretize(G, T, name)
            assert abs(m.dc_gain() - G.dc_gain()) < 1e-9 * abs(G.dc_gain()), (n, T)
            assert m.derived.reliable
            errs.append(np.max(np.abs(m.freqresp(w) - G.freqresp(w))) / np.max(np.abs(G.freqresp(w))))
        ratios = np.array(errs[:-1]) / np.array(errs[1:])
        assert np.all((ratios > 3.6) & (ratios < 4.4)), (n, errs)  # error falls at order 2


def test_zform_poles_against_mpmath_at_order_10():
    """Boxer-Thaler's poles at order 10, T = 0.0025, against 50-digit arithmetic."""
    mp = pytest.importorskip("mpmath")
    from fractions import Fraction

    from sdpkit.methods.zforms import boxer_thaler_zform

    mp.mp.dps = 50
    rng = np.random.default_rng(10)
    G = _zform_plant(rng, 10)
    T = 0.0025
    m = sd.discretize(G, T, "boxer-thaler")
    # exact: den(s) from the poles in mpmath, substituted term by term into z, roots in z
    s = mp.mpf(1)
    den = [mp.mpf(1)]
    for p in G.poles:
        den = [a - mp.mpc(p) * b for a, b in zip(den + [0], [0] + den)]
    den = [mp.re(c) for c in den]
    n = 10
    Tm = mp.mpf(T)
    out = [mp.mpf(0)] * (n + 1)  # ascending z
    for i, c in enumerate(den):
        term = [mp.mpf(1)] if i == 0 else [mp.mpf(Fraction(v).numerator) / Fraction(v).denominator * Tm**i
                                          for v in boxer_thaler_zform(i)]
        for _ in range(n - i):
            term = [-a + b for a, b in zip(term + [0], [0] + term)]
        for j, t in enumerate(term):
            out[j] += c * t
    roots = mp.polyroots(out[::-1], maxsteps=400, extraprec=400)
    rho_exact = max(abs(r) for r in roots)
    assert abs(m.spectral_radius - float(rho_exact)) < 1e-12
    assert m.spectral_radius < 1.0
    del s


def test_milne_states_its_parasitic_root():
    from sdpkit.methods import get_method

    assert "WEAKLY UNSTABLE" in get_method("milne").summary
    for lam, T in ((-1.0, 0.01), (-1.0, 0.001), (-5.0, 0.001)):
        m = sd.discretize(sd.zpk([], [lam], -lam), T, "milne")
        par = m.poles[np.argmin(np.abs(m.poles + 1.0))]
        assert abs(par.imag) < 1e-9 and par.real < -1.0  # outside the unit circle
        assert abs(-par.real - (1 + abs(lam) * T / 3)) < 0.05 * abs(lam) * T / 3  # ~ -(1 + |lambda| T / 3)
        assert not m.stable


@pytest.mark.parametrize("method", ["matched", "zoh", "tustin", "ab2"])
def test_pole_at_a_check_point_is_not_a_disagreement(method):
    """A continuous pole at 3.7e-16 (an integrator up to rounding) puts a discrete pole on
    z = 1 to the last bit in one form and 1 + 1e-16 in the other: the response there is inf in
    one and 1e15 in the other, which says nothing about the form. Such points are left out of
    the check, and the form is judged on the others (here against the state space directly)."""
    G = sd.zpk([-58.82541977, -4.33491509, 0.0998879 + 0.18060201j, 0.0998879 - 0.18060201j],
               [-59.0944041, 3.68869015e-16, -1.32083107e-02 + 0.16115222j, -1.32083107e-02 - 0.16115222j], 2.0)
    T = 0.012163602044858151
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        m = sd.discretize(G, T, method)
        assert m.derived.reliable  # (derived on first use: any warning would come here)
    w = np.array([0.05, 0.3, 1.0, 2.5]) / T
    z = np.exp(1j * w * T)
    h_ss, _ = ss_eval(m.A, m.B, m.C, m.D, z)
    np.testing.assert_allclose(zpk_eval(m.zeros, m.poles, m.gain, z), h_ss, rtol=1e-9)
