"""An mpmath arbiter (40 digits) for the derived forms of discrete models (issue #9).

For a seeded sample of discrete models (one random plant per registry method, so every
method family is covered: mapping, multistep, predictor-corrector, z-forms, SAGE,
Runge-Kutta), the model's own state space (its float matrices, taken as exact numbers)
is evaluated in 40-digit arithmetic and compared with what sdpkit derives from it:
``dc_gain()``, ``freqresp`` at angles up to 0.999 Nyquist (through the zpk where that is
marked reliable), and 60,000-sample simulations of a step and of a sine from rest (the
long run may take the checked second-order-section path). The exact long responses use
``y(N) = C (zI - A)^-1 (z^N I - A^N) B + D z^N`` for an input ``z^k`` (a step: z = 1),
with ``A^N`` by repeated squaring, so no 60,000-step loop runs in mpmath.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import sdpkit as sd
from sdpkit.methods import methods

from .test_derived import FAST, OPTS

mp = pytest.importorskip("mpmath")

DPS = 40
N_LONG = 60_000


def _check_at(rho: float) -> tuple[int, ...]:
    """The samples compared: 19,999 and 59,999 (below and above the length where the
    checked sections may take over); for an unstable model (Milne's parasitic root, an
    explicit method beyond its stability limit) the last samples before the response
    passes 1e100 instead."""
    if rho <= 1.0:
        return (19_999, N_LONG - 1)
    top = int(min(N_LONG - 1, 100 * np.log(10) / np.log(rho)))
    return (max(1, top // 3), top)


def _plant(rng: np.random.Generator):
    """Orders 2-4, lightly damped, stiff or plain, an RHP zero now and then; T up to near
    Nyquist of the fastest pole."""
    n = int(rng.integers(2, 5))
    kind = int(rng.integers(0, 3))
    poles: list[complex] = []
    while len(poles) < n:
        w = 10 ** rng.uniform(-0.5, 0.5) * (10 ** rng.uniform(0, 3) if kind == 1 else 1.0)
        if n - len(poles) >= 2 and rng.random() < 0.6:
            zeta = 10 ** rng.uniform(-3, -1.5) if kind == 0 else rng.uniform(0.1, 0.8)
            poles += [complex(-zeta * w, w * np.sqrt(1 - zeta**2)), complex(-zeta * w, -w * np.sqrt(1 - zeta**2))]
        else:
            poles.append(complex(-w))
    zeros = [float(rng.choice([-1.0, 1.0], p=[0.7, 0.3]) * 10 ** rng.uniform(-0.5, 1))] if rng.random() < 0.7 else []
    G = sd.zpk(zeros, poles, 1.0)
    G = sd.zpk(zeros, poles, 1.0 / abs(G.dc_gain()))
    top = 0.9 * np.pi / max(abs(p) for p in poles)
    T = float(10 ** rng.uniform(np.log10(top) - 2.5, np.log10(top)))
    return G, T


def _mpm(M):
    M = np.atleast_2d(np.asarray(M, float))
    return mp.matrix([[mp.mpf(float(v)) for v in row] for row in M])


def _power(A, N: int):
    out, sq = mp.eye(A.rows), A
    while N:
        if N & 1:
            out = out * sq
        N >>= 1
        if N:
            sq = sq * sq
    return out


class _Exact:
    """The state space of a model in 40-digit arithmetic."""

    def __init__(self, m, ks):
        self.A, self.B, self.C, self.D = _mpm(m.A), _mpm(m.B), _mpm(m.C), _mpm(m.D)
        self.n = m.order
        self._pow: dict[int, object] = {k: _power(self.A, k) for k in ks}

    def H(self, z):
        x = mp.lu_solve(z * mp.eye(self.n) - self.A, self.B)
        return (self.C * x)[0, 0] + self.D[0, 0]

    def forced(self, z, k: int):
        """y(k) for u(j) = z^j from rest: x(k) = (zI - A)^-1 (z^k I - A^k) B, y = C x(k) + D z^k."""
        M = z * mp.eye(self.n) - self.A
        rhs = (z**k) * self.B - self._pow[k] * self.B
        x = mp.lu_solve(M, rhs)
        return (self.C * x)[0, 0] + self.D[0, 0] * z**k


def _rel(a: np.ndarray, b: np.ndarray, floor: float) -> float:
    den = np.maximum(np.abs(b), floor)
    return float(np.max(np.abs(a - b) / den))


def test_every_method_family_is_in_the_sample():
    fams = {m.family for m in methods() if m.name in FAST}
    assert {"mapping", "multistep", "z-form", "runge-kutta"} <= fams, fams


@pytest.mark.parametrize("name", FAST)
def test_discrete_model_against_40_digits(name):
    """dc_gain, freqresp to 0.999 Nyquist and 60,000-sample step and sine runs agree with
    the 40-digit evaluation of the model's state space to 1e-8 relative (to the response,
    floored at 1e-4 of its peak for the frequency response), or the model says its
    derived form is unreliable (then every view runs on the state space: checked too)."""
    mp.mp.dps = DPS
    rng = np.random.default_rng(9000 + FAST.index(name))
    for _ in range(5):  # a plant the method accepts (an implicit method may refuse a T)
        G, T = _plant(rng)
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                m = sd.discretize(G, T, name, **OPTS.get(name, {}))
            break
        except ValueError:
            continue
    else:  # pragma: no cover
        pytest.skip(f"{name}: no plant accepted")
    ks = _check_at(m.spectral_radius)
    ex = _Exact(m, ks)
    assert m.derived is not None
    # DC gain
    dc = complex(ex.H(mp.mpf(1)))
    assert abs(m.dc_gain() - dc.real) <= 1e-8 * abs(dc), (m.dc_gain(), dc)
    # frequency response at angles up to 0.999 pi, at the poles' angles too
    th = np.concatenate([np.pi * np.array([1e-3, 0.05, 0.3, 0.7, 0.95, 0.999]),
                         np.clip(np.abs(np.angle(m.poles[np.abs(m.poles) > 0.5])), 0, 0.999 * np.pi)])
    if not m.stages:  # (a Runge-Kutta model's freqresp samples the input inside the step)
        h = np.array([complex(ex.H(mp.expj(mp.mpf(float(t))))) for t in th])
        got = m.freqresp(th / m.T)
        assert _rel(got, h, 1e-4 * np.max(np.abs(h))) <= 1e-8, (name, got, h)
    # 60,000-sample runs from rest (the z-transform convention): a step and a sine
    om = 0.37 * np.pi
    k = np.arange(N_LONG)
    for u, z in ((np.ones(N_LONG), mp.mpf(1)), (np.cos(om * k), mp.expj(mp.mpf(om)))):
        y = m.simulate(u, state=sd.SimState.of(m)).y
        exact = np.array([complex(ex.forced(z, j)).real for j in ks])
        got = y[list(ks)]
        peak = max(float(np.max(np.abs(y[np.isfinite(y)]))), float(np.max(np.abs(exact))))
        assert np.max(np.abs(got - exact)) <= 1e-8 * peak, (name, got, exact)
