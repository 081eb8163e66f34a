"""A SISO model's zeros-poles-gain are derived and checked on first use, not when the model
is built (issue #9's check, its warning and the modal retry all run then): a sweep never
pays for them, and what is derived later is what construction derived before."""

from __future__ import annotations

import copy
import dataclasses
import pickle
import threading
import warnings

import numpy as np
import pytest

import sdpkit as sd
import sdpkit.model as model_mod
from sdpkit import kernels
from sdpkit._derived import derive_siso_zpk, ss_poles
from sdpkit._zeros import ss_eval
from sdpkit.methods import methods

from .random_systems import random_case

FAST = [m.name for m in methods() if m.family not in ("optimal", "design")]
OPTS = {"operator": {"coefficients": [1.20793, -0.208282]}}


def _survey_case(seed, index):
    rng = np.random.default_rng(seed)
    for _ in range(index + 1):
        G, T, _ = random_case(rng)
    return G, T


@pytest.fixture
def derivations(monkeypatch):
    """The calls of the derivation (the model module's derive_siso_zpk): the A of each."""
    calls = []
    real = model_mod.derive_siso_zpk

    def counted(*a, **k):
        calls.append(a[0])
        return real(*a, **k)

    monkeypatch.setattr(model_mod, "derive_siso_zpk", counted)
    return calls


def _disagrees(rec):
    return [w for w in rec if "DISAGREES with the state space" in str(w.message)]


def test_a_sweep_does_not_derive_the_zpk(derivations):
    """The sweep of a 7th-order plant over every family (mapping, multistep, predictor-
    corrector, z-form, SAGE, Runge-Kutta; the retry families among them) builds, simulates
    and judges its models without deriving a zpk; reading one derives it once."""
    G = sd.tf([32.0, 358.72, 3719.74, 11923.2, 17970.9, 11832.9],
              [1.0, 26.4889, 340.468, 2461.6, 10433.1, 23363.8, 19049.1, 4351.82])
    names = ["zoh", "foh", "impulse", "tustin", "matched", "ab2", "milne", "boxer-thaler", "sage", "rk4"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = sd.sweep(G, names, [0.01, 0.05], [sd.step(), sd.sine(1.0, 1.0)], t_final=5.0)
        assert len(res.records) == len(names) * 2 * 2
        m = sd.discretize(G, 0.05, "tustin")
        assert m.stable and 0 < m.spectral_radius < 1
        m.simulate(sd.step(), 5.0)
        m.dc_gain()
    assert not derivations
    assert "_zpk" not in m.__dict__
    z = m.zeros
    assert len(derivations) == 1
    assert m.poles is m.poles and m.zeros is z and m.gain == m.gain and m.derived.reliable
    m.sos, m.num, m.den, m.freqresp([1.0]), m.sos_check
    assert len(derivations) == 1


def _eager(m):
    """What construction computed before the derivation became lazy: the derivation called
    on the model's state space and its method's own zpk, at once."""
    z, p, k, chk, probe = derive_siso_zpk(m.A, m.B, m.C, m.D, given=m.__dict__["_given"])
    return z, p, k, chk


def _same(a, b):
    a, b = np.asarray(a), np.asarray(b)
    return a.dtype == b.dtype and a.shape == b.shape and a.tobytes() == b.tobytes()


def _views(m, w):
    out = {"zeros": m.zeros, "poles": m.poles, "gain": np.float64(np.nan if m.gain is None else m.gain),
           "dc": np.float64(m.dc_gain()), "fr": m.freqresp(w), "stable": np.bool_(m.stable),
           "rho": np.float64(m.spectral_radius), "check": np.bool_(m.derived.reliable)}
    if m.zeros is not None:
        out["sos"], out["num"], out["den"] = m.sos, m.num, m.den
    if not m.stages and m.spectral_radius < 1.0:
        out["long"] = m.simulate(np.ones(25_000), state=sd.SimState.of(m)).y  # the sections' fast path where checked
    return out


def test_lazy_forms_equal_the_eager_ones_bit_for_bit():
    """45 seeded systems (orders 1-12, a third lightly damped, a third stiff, RHP zeros, T
    from 1e-3 s to 0.95 of Nyquist), three methods each in rotation over the registry: a
    model used first for what a sweep does (stability, a short run, the DC gain), pickled
    and copied before its zpk exists, then read, gives the same bits as a model whose zpk
    is read at once; both equal the derivation called directly (the former construction),
    and a long run equals the state space's own (kernels.ss_filter) to 1e-8 of its peak."""
    rng = np.random.default_rng(4242)
    n_models = orders = 0
    for i in range(45):
        G, T, _ = random_case(rng)
        w = np.linspace(0.0, 0.999 * np.pi / T, 40)
        for name in (FAST[(3 * i + j) % len(FAST)] for j in range(3)):
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                try:
                    eager = sd.discretize(G, T, name, **OPTS.get(name, {}))
                except ValueError:
                    continue
                eager.derived  # the zpk right after construction
                lazy = sd.discretize(G, T, name, **OPTS.get(name, {}))
                lazy.stable, lazy.simulate(sd.step(), 20 * T), lazy.dc_gain()
                lazy = copy.deepcopy(pickle.loads(pickle.dumps(lazy)))
                assert "_zpk" not in lazy.__dict__
                a, b = _views(eager, w), _views(lazy, w)
            assert a.keys() == b.keys()
            for key in a:
                assert _same(a[key], b[key]), (i, name, key)
            assert eager.derived == lazy.derived
            z, p, k, chk = _eager(lazy)
            if not lazy.derived.route.startswith("modal retry"):  # (the retry's zpk is the modal model's)
                assert _same(z, lazy.zeros) and _same(p, lazy.poles) and k == lazy.gain and chk == lazy.derived
                assert lazy.spectral_radius == float(np.max(np.abs(lazy.poles), initial=0.0))
            if "long" in b:
                Y, _, _ = kernels.ss_filter(lazy.A, lazy.B, lazy.C, lazy.D, np.ones((25_000, 1)), np.zeros(lazy.order))
                assert np.max(np.abs(b["long"] - Y[:, 0])) <= 1e-8 * max(np.max(np.abs(Y)), 1e-300), (i, name)
            n_models += 1
            orders = max(orders, G.order)
    assert n_models >= 120 and orders >= 10


def test_the_warning_comes_at_first_use_for_a_model_whose_check_fails(derivations):
    """Hamming on an 11th-order stiff plant (exhaustive survey seed 9, system 22): no route
    (the method's zpk, the staircase, A - I, the modal retry) agrees. Building it warns of
    nothing; the first read of a derived form runs the check and the retry and warns once;
    the model then runs on its state space (the arbiter: ss_eval, the plain ss run)."""
    G, T = _survey_case(9, 22)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        m = sd.discretize(G, T, "hamming")
        m.stable, m.simulate(sd.step(), 30 * T)
        assert not _disagrees(rec) and not derivations
        m.zeros
        mine = [a for a in derivations if a is m.A]  # (the retry derives its modal model's too)
        assert len(_disagrees(rec)) == 1 and len(mine) == 1
        m.sos, m.derived, m.freqresp([1.0])
        assert len(_disagrees(rec)) == 1 and len([a for a in derivations if a is m.A]) == 1
    msg = str(_disagrees(rec)[0].message)
    assert msg.startswith(f"hamming at T = {T:g}: the zeros-poles-gain") and "(tolerance" in msg
    assert not m.derived.reliable
    w = np.array([0.3, 3.0, 30.0])
    np.testing.assert_array_equal(m.freqresp(w), ss_eval(m.A, m.B, m.C, m.D, np.exp(1j * w * T))[0])
    assert not m._fast_path_ok()
    # silenced when it was built: silent at first use too (as the construction's warning was)
    # (also in a pickled copy: a forked sweep's models come back pickled, underived)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        q = sd.discretize(G, T, "hamming")
    q2 = pickle.loads(pickle.dumps(q))
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        assert not q.derived.reliable and not q2.derived.reliable
    assert not _disagrees(rec)


def test_the_modal_retry_runs_at_first_use():
    """Survey case 6 (seed 2026), Hamming: its own staircase disagrees and the modal retry
    rescues it, now at first use: no warning, the retry's route, and the forms agree with
    the state space on a grid of their own."""
    G, T = _survey_case(2026, 6)
    with warnings.catch_warnings(record=True) as rec:
        warnings.simplefilter("always")
        m = sd.discretize(G, T, "hamming")
        assert "_retry" in m.__dict__
        chk = m.derived
    assert not _disagrees(rec)
    assert chk.reliable and chk.route.startswith("modal retry")
    z = np.exp(1j * np.linspace(0.001, 0.999 * np.pi, 300))
    h, _ = ss_eval(m.A, m.B, m.C, m.D, z)
    from sdpkit._zeros import zpk_eval

    assert np.max(np.abs(zpk_eval(m.zeros, m.poles, m.gain, z) - h)) < 1e-6 * np.max(np.abs(h))
    # the retry travels with a pickled model (by the method's name)
    m2 = pickle.loads(pickle.dumps(sd.discretize(G, T, "hamming")))
    assert m2.derived == chk and np.array_equal(m2.zeros, m.zeros)


def test_one_derivation_under_threads(derivations):
    """Eight threads read the zeros of one fresh model at once: derived once, one answer."""
    G, T = _survey_case(2026, 3)
    m = sd.discretize(G, T, "zoh")
    got, start = [], threading.Barrier(8)

    def read():
        start.wait()
        got.append(m.zeros)

    ts = [threading.Thread(target=read) for _ in range(8)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    assert len(derivations) == 1 and all(g is got[0] for g in got)


def test_the_model_stays_frozen_and_its_fields_keep_their_meaning():
    G = sd.zpk([-2.0], [-1.0 + 3j, -1.0 - 3j, -0.5], 3.0)
    m = sd.discretize(G, 0.05, "matched")
    with pytest.raises(dataclasses.FrozenInstanceError):
        m.zeros = np.zeros(1)  # type: ignore[misc]
    with pytest.raises(AttributeError):
        object.__setattr__(m, "poles", np.zeros(3))
    assert m.zeros.flags.writeable is False and m.poles.flags.writeable is False
    assert m.state_poles.flags.writeable is False
    # the method's own poles before the check; the checked ones after (here the same bits)
    assert np.array_equal(m.state_poles, m.poles)
    r = dataclasses.replace(m, method="copy")
    assert np.array_equal(r.zeros, m.zeros) and r.gain == m.gain and r.derived.route == "method"
    assert repr(m) == "<DiscreteModel matched T=0.05 order=3 stable=True>"
    # a MIMO model has no zpk to derive: its poles are the eigenvalues of A at once
    M = sd.DiscreteModel(np.diag([0.5, 0.2]), np.eye(2), np.eye(2), np.zeros((2, 2)), 0.1)
    assert M.derived is None and M.zeros is None and sorted(M.poles.real) == [0.2, 0.5]
    # a non-finite state space is refused when built, as before
    with pytest.raises(ValueError):
        sd.DiscreteModel(np.array([[np.nan]]), np.ones((1, 1)), np.ones((1, 1)), np.zeros((1, 1)), 0.1)
    # the cheap poles are those the check starts from (eig(A), conjugates paired)
    s = sd.discretize(G, 0.05, "zoh")
    assert np.array_equal(s.state_poles, ss_poles(s.A)) and np.array_equal(s.state_poles, s.poles)
