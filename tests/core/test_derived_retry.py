"""The routes behind the derived-form check (issue #9): the realization of a zpk, the
checked zeros of a continuous ss, the staircase on A - I, the deflation of a model's
z = 0 part and the modal retry; each against an independent arbiter."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import sdpkit as sd
from sdpkit._derived import _Dense, _weight, near_points, response_error, staircase_zpk
from sdpkit._modal import deflate_zero_part, dense_points, modal_system, zero_cluster_radii
from sdpkit._zeros import ss_eval, zpk_eval

from .random_systems import random_case


def _survey_case(seed, index):
    rng = np.random.default_rng(seed)
    for _ in range(index + 1):
        G, T, _ = random_case(rng)
    return G, T


def _stiff_light(rng, n):
    poles = []
    while len(poles) < n:
        w = 10 ** rng.uniform(-0.5, 2.5)
        if n - len(poles) >= 2:
            z = 10 ** rng.uniform(-3, -1.5)
            poles += [complex(-z * w, w * np.sqrt(1 - z * z)), complex(-z * w, -w * np.sqrt(1 - z * z))]
        else:
            poles.append(complex(-w))
    zeros = list(10 ** rng.uniform(-0.5, 2.5, n // 2) * np.where(rng.random(n // 2) < 0.3, 1, -1))
    return zeros, poles


def test_realization_keeps_the_response_of_stiff_lightly_damped_systems():
    """The cascade pairs each pole group with the zeros nearest in frequency and distributes
    the gain: its state space, evaluated in 40-digit arithmetic, reproduces the zpk (the
    arbiter: the zpk's own products, also in 40 digits) at s = 0, j and 30j, for 12 seeded
    stiff lightly damped systems of orders 8-12."""
    mp = pytest.importorskip("mpmath")
    mp.mp.dps = 40
    rng = np.random.default_rng(91)
    worst = 0.0
    for _ in range(12):
        zeros, poles = _stiff_light(rng, int(rng.integers(8, 13)))
        G = sd.zpk(zeros, poles, 1.0)
        n = G.order
        for w in (0.0, 1.0, 30.0):
            s = mp.mpc(0, w)
            M = mp.matrix([[(s if i == j else 0) - mp.mpf(G.A[i, j]) for j in range(n)] for i in range(n)])
            x = mp.lu_solve(M, mp.matrix([mp.mpf(v) for v in G.B[:, 0]]))
            h_ss = sum(mp.mpf(G.C[0, i]) * x[i] for i in range(n)) + mp.mpf(G.D[0, 0])
            h_zpk = mp.mpf(G.gain) * mp.fprod([s - mp.mpc(z) for z in G.zeros]) / mp.fprod([s - mp.mpc(p) for p in G.poles])
            worst = max(worst, float(abs(h_ss - h_zpk) / abs(h_zpk)))
    assert worst < 1e-12, worst  # measured 1.2e-14 (pairing by distance relative to |p|: 5e-9)


def test_continuous_ss_zeros_by_the_checked_extraction():
    """60 seeded dense state spaces (a random similarity of a known zpk, RHP zeros among
    them): the zeros that ss() finds are the known ones, and the zpk agrees with the
    state space on the axis."""
    rng = np.random.default_rng(60)
    worst = 0.0
    for _ in range(60):
        n = int(rng.integers(2, 9))
        zeros, poles = _stiff_light(rng, n)
        zeros = [z * 1e-2 for z in zeros]  # zeros nearer the poles' scale
        G = sd.zpk(zeros, [p * 1e-2 for p in poles], 1.0)
        S = rng.standard_normal((n, n)) + 3 * np.eye(n)
        Si = np.linalg.inv(S)
        with warnings.catch_warnings():
            warnings.simplefilter("error", UserWarning)  # no "DISAGREES" warning
            warnings.simplefilter("ignore", sd.StabilityWarning)
            H = sd.ss(Si @ G.A @ S, Si @ G.B, G.C @ S, G.D)
        assert len(H.zeros) == len(G.zeros)
        assert H.gain != 0
        for z in G.zeros:
            worst = max(worst, float(np.min(np.abs(H.zeros - z)) / abs(z)))
        w = np.geomspace(1e-3, 10.0, 50)
        h, sc = ss_eval(H.A, H.B, H.C, H.D, 1j * w)
        e, tol = response_error(zpk_eval(H.zeros, H.poles, H.gain, 1j * w), h, sc)
        assert e <= 4 * tol, (e, tol)
    assert worst < 1e-5, worst  # measured 1.2e-6 (lightly damped zeros near lightly damped poles)


def test_staircase_on_a_minus_i_for_poles_clustered_at_one():
    """Survey case 23 (seed 2026): rk2 of a lightly damped 12th-order plant with all poles
    within 0.04 of z = 1; the zeros are found on A - I (the eigensolver's error then
    relative to |A - I|), and agree with the state space on a dense grid."""
    G, T = _survey_case(2026, 23)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        m = sd.discretize(G, T, "rk2")
        assert m.derived.reliable and m.derived.route.startswith("staircase")
    # the A - I variant on its own (since the gain is fitted in the check's measure, the
    # plain staircase agrees here too, and is tried first)
    pts, h, s = m._probe
    found = staircase_zpk(m.A, m.B, m.C, m.D, m.poles, pts, h, s, _weight(h, s), "z",
                          _Dense(m.A, m.B, m.C, m.D, m.poles, "z"), shifts=(1.0,))
    assert found is not None and found[2].reliable and "A - I" in found[2].route
    z = np.exp(1j * np.linspace(0, 0.999 * np.pi, 500))
    h, s = ss_eval(m.A, m.B, m.C, m.D, z)
    e, tol = response_error(zpk_eval(m.zeros, m.poles, m.gain, z), h, s)
    assert e <= 4 * tol, (e, tol)


def test_deflating_the_z0_part_keeps_the_transfer_function():
    """A Milne model of a 4th-order plant holds past states and derivatives: 4 x 6 = 24
    states, a cluster at z = 0 among them. The deflated system (Schur + Sylvester + one
    delay line) has fewer states and the same response (to 1e-12 of its peak) at 500
    points on the circle, where the arbiter is the full state space."""
    G = sd.zpk([-2.0], [-1.0 + 3j, -1.0 - 3j, -0.5, -4.0], 3.0)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = sd.discretize(G, 0.01, "milne")
    radii = zero_cluster_radii(m.A)
    assert radii
    red = deflate_zero_part(m.A, m.B, m.C, m.D, radii[0])
    assert red is not None and red[0].shape[0] < m.order
    z = np.exp(1j * np.linspace(0, 0.999 * np.pi, 500))
    h, _ = ss_eval(m.A, m.B, m.C, m.D, z)
    hr, _ = ss_eval(*red, z)
    assert np.max(np.abs(hr - h)) < 1e-12 * np.max(np.abs(h))


def test_modal_system_is_the_same_system():
    rng = np.random.default_rng(5)
    zeros, poles = _stiff_light(rng, 9)
    G = sd.zpk(zeros, poles, 2.0)
    M = modal_system(G)
    w = np.geomspace(0.01, 1e3, 80)
    h, _ = ss_eval(M.A, M.B, M.C, M.D, 1j * w)
    g = G.freqresp(w)
    assert np.max(np.abs(h - g)) < 1e-11 * np.max(np.abs(g))
    off = M.A - np.diag(np.diag(M.A)) - np.diag(np.diag(M.A, 1), 1) - np.diag(np.diag(M.A, -1), -1)
    assert np.all(off == 0)  # 1x1 and 2x2 blocks only


@pytest.mark.parametrize("index, name", [(116, "milne"), (427, "hamming")])
def test_modal_retry_rescues_a_predictor_corrector_model(index, name):
    """Survey cases (seed 2026) whose own staircase zeros disagreed in session 3 (Milne/
    Hamming: past states and derivatives, clusters at 0 and near -1; now their own
    staircase agrees, since the gain is fitted in the check's measure): the same method
    applied to the modal form of the plant gives a zpk that agrees with the ORIGINAL
    model's state space at the check points and on the dense grid (the retry, called
    directly), and the model itself is reliable without a warning."""
    from sdpkit.methods import get_method
    from sdpkit.methods._retry import _modal_retry

    G, T = _survey_case(2026, index)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UserWarning)
        m = sd.discretize(G, T, name)
        assert m.derived.reliable  # (derived on first use: any warning would come here)
    meth = get_method(name)
    got = _modal_retry(meth, G, T, meth.resolve_options(T, {}), m)
    assert got is not None and got[3].reliable and got[3].route.startswith("modal retry")
    z = np.exp(1j * np.linspace(0.0005, 0.999 * np.pi, 700))  # a grid of its own
    h, s = ss_eval(m.A, m.B, m.C, m.D, z)
    for zeros, poles, gain in ((m.zeros, m.poles, m.gain), got[:3]):
        e, tol = response_error(zpk_eval(zeros, poles, gain, z), h, s)
        assert e <= 4 * tol, (e, tol)


def test_acceptance_looks_next_to_zeros_near_the_circle():
    """A zero 1e-6 inside the unit circle, moved along the circle by the largest angle the
    400 dense angles alone accept (2.3e-12 rad): the error peaks over a width of about
    1e-6 rad around its angle, between the grid's points; the acceptance also evaluates
    points next to such zeros, finds 7.5e-7 there (tolerance 2.5e-9) and refuses it. The
    state space is the arbiter."""
    G = sd.zpk([-1e-4 + 0.7j, -1e-4 - 0.7j], [-0.3 + 2j, -0.3 - 2j, -1.0], 2.0)
    m = sd.discretize(G, 0.01, "tustin")
    i = int(np.argmax(m.zeros.imag))
    zc = m.zeros[i]
    assert abs(abs(zc) - 1) < 1e-5
    dense = _Dense(m.A, m.B, m.C, m.D, m.poles, "z")
    assert dense.agrees(m.zeros, m.poles, m.gain)
    grid = dense_points("z")
    h, s = ss_eval(m.A, m.B, m.C, m.D, grid)
    # the largest shift the 400 angles alone accept
    lo, hi = 1e-16, 1e-3
    for _ in range(60):
        mid = np.sqrt(lo * hi)
        zz = m.zeros.copy()
        zz[i] = zc * np.exp(1j * mid)
        zz[np.argmin(m.zeros.imag)] = np.conj(zz[i])
        e, tol = response_error(zpk_eval(zz, m.poles, m.gain, grid), h, s)
        lo, hi = (mid, hi) if e <= tol else (lo, mid)
    zz = m.zeros.copy()
    zz[i] = zc * np.exp(1j * lo)
    zz[np.argmin(m.zeros.imag)] = np.conj(zz[i])
    e, tol = response_error(zpk_eval(zz, m.poles, m.gain, grid), h, s)
    assert e <= tol  # the grid alone passes it
    assert not dense.agrees(zz, m.poles, m.gain)  # the points next to the zero do not
    near = near_points(zz)
    assert len(near) and np.min(np.abs(np.angle(near) - np.angle(zz[i]))) == 0.0
