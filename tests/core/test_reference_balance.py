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


def _errors(rng, n_systems: int, n_points: int) -> list[float]:
    """Relative errors of ramp and sine references against the 40-digit closed form."""
    errs = []
    for _ in range(n_systems):
        G = _case(rng)
        wmin = min(abs(p) for p in G.poles)
        tf = 20.0 / wmin
        for kind in ("ramp", "sine"):
            w0 = float(wmin * rng.uniform(0.5, 2.0))
            r = sd.reference(G, sd.ramp() if kind == "ramp" else sd.sine(1.0, w0), T=tf / 2000, t_final=tf)
            idx = np.linspace(0, len(r.t) - 1, n_points).astype(int)
            ex = _exact(G, kind, w0, r.t[idx])
            errs.append(float(np.max(np.abs(r.y[idx] - ex)) / np.max(np.abs(ex))))
    return errs


def test_ramp_and_sine_references_on_stiff_lightly_damped_systems():
    errs = np.array(_errors(np.random.default_rng(2027), 16, 12))
    # before the realization was balanced the worst of these reached 4e-6; the closed form
    # (partial fractions, nothing propagated): median 6e-16, max 5.5e-14
    assert np.max(errs) < 1e-12, np.sort(errs)[-5:]


@pytest.mark.parametrize("seed", [0, 5])
def test_closed_form_references_on_further_seeds(seed):
    """Seeds where the propagated exponential missed 1e-11 (up to 8e-8, seed 5)."""
    worst = max(_errors(np.random.default_rng(seed), 8, 6))
    assert worst < 1e-11, worst  # measured 4.7e-15 (seed 0), 5.7e-14 (seed 5)


def _ss_arbiter_error(S, sig, r, ks) -> float:
    """Largest error of the reference ``r`` of ``S`` to ``sig`` at the samples ``ks``,
    relative to its peak, against a 40-digit expm of the augmented matrix
    ``[[A, B H], [0, F]]`` of that same ss and the sine's generator ``(F, H, w0)``."""
    mp.mp.dps = 40
    F, H, w0 = sig.generator()
    n = S.order
    M = np.zeros((n + 2, n + 2))
    M[:n, :n], M[:n, n:], M[n:, n:] = S.A, S.B @ H, F
    Cz = np.hstack([S.C, S.D @ H])[0]
    z0 = mp.matrix(np.concatenate([np.zeros(n), w0]).tolist())
    Mm = mp.matrix(M.tolist())
    worst = 0.0
    for k in ks:
        z = mp.expm(Mm * mp.mpf(float(r.t[k]))) * z0
        ex = float(sum(mp.mpf(Cz[j]) * z[j] for j in range(n + 2)))
        worst = max(worst, abs(r.y[k] - ex) / np.max(np.abs(r.y)))
    return worst


def test_user_state_space_reference_through_its_eigenvectors():
    """A user's ss (here the cascade copied into ss()) takes the modal closed form where
    its eigenvectors are well conditioned and the eigensolver's errors (eps |A| kappa_i
    per pole, times t and the mode's amplitude) stay below 1e-12 of the peak, else the
    augmented exponential; arbiter: 40-digit expm of the augmented matrix of that same ss
    (a user's realization is its own truth)."""
    import warnings

    rng = np.random.default_rng(2027)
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
        worst = max(worst, _ss_arbiter_error(S, sig, r, np.linspace(0, len(r.t) - 1, 3).astype(int)))
    assert used >= 1  # measured 1 of 4 (3 of 4 before the eigenvalue-error bound)
    assert worst < 1e-11, worst  # measured 3.2e-13


def _hard_user_ss(rng, kind):
    """A user's ss (a random similarity of real blocks): a Jordan pair of lightly damped
    modes and a double real pole ("repeated"), two lightly damped pairs 1e-4 apart in
    frequency ("close": well-conditioned eigenvectors, but a stiff A puts eps |A| into
    their eigenvalues), or an almost undamped pair ("resonant"); stiff poles with each."""
    import scipy.linalg as sla

    w = 10 ** rng.uniform(-0.5, 0.5)
    if kind == "repeated":
        z = 10 ** rng.uniform(-3, -1.5)
        a, b = -z * w, w
        bl = [np.array([[a, b, 1, 0], [-b, a, 0, 1], [0, 0, a, b], [0, 0, -b, a]]),
              np.array([[-w, 1.0], [0, -w]]), np.array([[-300 * w]])]
    elif kind == "close":
        bl = [np.array([[-z * w, w + dw], [-(w + dw), -z * w]])
              for z, dw in ((10 ** rng.uniform(-3, -2), 0.0), (10 ** rng.uniform(-3, -2), 1e-4 * w))]
        bl += [np.array([[-30 * w]]), np.array([[-300 * w, 0], [0, -900 * w]])]
    else:
        bl = [np.array([[-1e-9 * w, w], [-w, -1e-9 * w]]), np.array([[-500 * w]])]
    A0 = sla.block_diag(*bl)
    n = A0.shape[0]
    S = np.eye(n) + 0.3 * rng.standard_normal((n, n))
    return np.linalg.solve(S, A0 @ S), rng.standard_normal((n, 1)), rng.standard_normal((1, n)), w


@pytest.mark.parametrize("kind", ["repeated", "close", "resonant"])
def test_user_state_space_with_repeated_close_or_resonant_poles(kind):
    """Repeated (defective) poles, eigenvalues 1e-4 apart driven near resonance, and an
    undamped pair driven at its frequency, in a user's ss with stiff poles: the sine
    reference agrees with the 40-digit expm of the augmented matrix of that ss to 1e-11 of
    its peak (before the modal route bounded the eigensolver's errors, "close" reached
    3.8e-9 through it on this seed)."""
    import warnings

    rng = np.random.default_rng({"repeated": 11, "close": 3, "resonant": 13}[kind])
    A, B, C, w = _hard_user_ss(rng, kind)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        S = sd.ss(A, B, C, np.zeros((1, 1)))
    tf = 20.0 / w
    sig = sd.sine(1.0, w if kind == "resonant" else 1.0068 * w)
    r = sd.reference(S, sig, T=tf / 2000, t_final=tf)
    worst = _ss_arbiter_error(S, sig, r, (len(r.t) // 2, len(r.t) - 1))
    assert worst < 1e-11, worst
