"""Exact references for ramp and sine inputs on stiff, lightly damped systems, against
50-digit partial fractions from the zeros and poles (issue #9)."""

from __future__ import annotations

import numpy as np
import pytest

import sdpkit as sd

mp = pytest.importorskip("mpmath")


def _case(rng):
    n = int(rng.integers(2, 13))
    poles = []
    while len(poles) < n:
        w = 10 ** rng.uniform(-0.5, 2.5)  # pole spread about 1e3
        if n - len(poles) >= 2 and rng.random() < 0.7:
            z = 10 ** rng.uniform(-3, -1.3)  # lightly damped
            poles += [complex(-z * w, w * np.sqrt(1 - z * z)), complex(-z * w, -w * np.sqrt(1 - z * z))]
        else:
            poles.append(complex(-w))
    nz = int(rng.integers(0, n))
    zeros = list(-(10 ** rng.uniform(-0.5, 2.5, nz)) * np.where(rng.random(nz) < 0.3, -1, 1))
    G = sd.zpk(zeros, poles, 1.0)
    return sd.zpk(zeros, poles, 1.0 / abs(G.dc_gain()))


def _exact(G, kind, w0, ts):
    mp.mp.dps = 50
    k = mp.mpf(G.gain)
    zs = [mp.mpc(z) for z in G.zeros]
    ps = [mp.mpc(p) for p in G.poles]

    def H(s):
        return k * mp.fprod([s - z for z in zs]) / mp.fprod([s - p for p in ps])

    res = [k * mp.fprod([p - z for z in zs]) / mp.fprod([p - q for j, q in enumerate(ps) if j != i]) for i, p in enumerate(ps)]
    out = []
    for t in ts:
        t = mp.mpf(float(t))
        if kind == "ramp":  # Y = H(s) / s^2: H(0) t + H'(0) + sum r_i e^(p_i t) / p_i^2
            H0 = H(0)
            y = H0 * t + H0 * (sum(1 / p for p in ps) - sum(1 / z for z in zs)) + sum(r / p**2 * mp.exp(p * t) for r, p in zip(res, ps))
        else:  # Y = H(s) w / (s^2 + w^2)
            w = mp.mpf(w0)
            y = mp.im(H(1j * w) * mp.exp(1j * w * t)) + sum(r * w / (p**2 + w**2) * mp.exp(p * t) for r, p in zip(res, ps))
        out.append(float(mp.re(y)))
    return np.array(out)


def test_ramp_and_sine_references_on_stiff_lightly_damped_systems():
    rng = np.random.default_rng(2027)
    errs = []
    for _ in range(16):
        G = _case(rng)
        wmin = min(abs(p) for p in G.poles)
        tf = 20.0 / wmin
        for kind in ("ramp", "sine"):
            w0 = float(wmin * rng.uniform(0.5, 2.0))
            r = sd.reference(G, sd.ramp() if kind == "ramp" else sd.sine(1.0, w0), T=tf / 2000, t_final=tf)
            idx = np.linspace(0, len(r.t) - 1, 12).astype(int)
            ex = _exact(G, kind, w0, r.t[idx])
            errs.append(np.max(np.abs(r.y[idx] - ex)) / np.max(np.abs(ex)))
    errs = np.array(errs)
    # before the realization was balanced the worst of these reached 4e-6; the closed form
    # (partial fractions, nothing propagated): median 6e-16, max 5.5e-14
    assert np.max(errs) < 1e-12, np.sort(errs)[-5:]


@pytest.mark.parametrize("seed", [0, 5])
def test_closed_form_references_on_further_seeds(seed):
    """Seeds where the propagated exponential missed 1e-11 (up to 8e-8, seed 5)."""
    rng = np.random.default_rng(seed)
    worst = 0.0
    for _ in range(8):
        G = _case(rng)
        wmin = min(abs(p) for p in G.poles)
        tf = 20.0 / wmin
        for kind in ("ramp", "sine"):
            w0 = float(wmin * rng.uniform(0.5, 2.0))
            r = sd.reference(G, sd.ramp() if kind == "ramp" else sd.sine(1.0, w0), T=tf / 2000, t_final=tf)
            idx = np.linspace(0, len(r.t) - 1, 6).astype(int)
            ex = _exact(G, kind, w0, r.t[idx])
            worst = max(worst, float(np.max(np.abs(r.y[idx] - ex)) / np.max(np.abs(ex))))
    assert worst < 1e-11, worst  # measured 4.7e-15 (seed 0), 5.7e-14 (seed 5)


def test_user_state_space_reference_through_its_eigenvectors():
    """A user's ss (here the cascade copied into ss()) takes the modal closed form where
    its eigenvectors are well conditioned; arbiter: 40-digit expm of the augmented matrix
    of that same ss (a user's realization is its own truth)."""
    import warnings

    rng = np.random.default_rng(2027)
    mp.mp.dps = 40
    worst, used = 0.0, 0
    ref_mod = __import__("importlib").import_module("sdpkit.reference")
    for _ in range(4):
        G = _case(rng)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            S = sd.ss(G.A, G.B, G.C, G.D)
        wmin = min(abs(p) for p in G.poles)
        tf = 20.0 / wmin
        sig = sd.sine(1.0, float(wmin * rng.uniform(0.5, 2.0)))
        r = sd.reference(S, sig, T=tf / 2000, t_final=tf)
        used += ref_mod._closed_form(S, [sig], r.t) is not None
        F, H, w0 = sig.generator()
        n = S.order
        M = np.zeros((n + 2, n + 2))
        M[:n, :n], M[:n, n:], M[n:, n:] = S.A, S.B @ H, F
        Cz = np.hstack([S.C, S.D @ H])[0]
        z0 = np.concatenate([np.zeros(n), w0])
        Mm = mp.matrix(M.tolist())
        for k in np.linspace(0, len(r.t) - 1, 3).astype(int):
            z = mp.expm(Mm * mp.mpf(float(r.t[k]))) * mp.matrix(z0.tolist())
            ex = float(sum(mp.mpf(Cz[j]) * z[j] for j in range(n + 2)))
            worst = max(worst, abs(r.y[k] - ex) / np.max(np.abs(r.y)))
    assert used >= 3
    assert worst < 1e-11, worst
