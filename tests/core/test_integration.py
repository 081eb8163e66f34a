"""The integration core: validated tables, one name per method everywhere, one start-up,
and the three simulators (linear model, nonlinear loops, emulated arithmetic) agreeing."""

from __future__ import annotations

import math
from fractions import Fraction as Fr

import mpmath as mp
import numpy as np
import pytest

import sdpkit as sd
from sdpkit import integration as integ
from sdpkit.integration import REGISTRY, STARTUPS, Multistep, PredictorCorrector, RungeKutta

# ---- the tables against an independent arbiter ----------------------------------------


def _lte_multistep(ms: Multistep, T: mp.mpf) -> mp.mpf:
    """Local error of the formula on x = exp(t) about t_k = 0 (mpmath)."""
    x = mp.exp
    acc = sum(mp.mpf(Fr(a).numerator) / Fr(a).denominator * x((1 - (i + 1)) * T) for i, a in enumerate(ms.alpha))
    acc += T * sum(mp.mpf(Fr(b).numerator) / Fr(b).denominator * x((1 - i) * T) for i, b in enumerate(ms.beta))
    return x(T) - acc


@pytest.mark.parametrize("name", [n for n, m in REGISTRY.items() if m.kind != "rk"])
def test_multistep_order_and_error_constant_by_mpmath(name):
    """Provenance: the formula applied to exp(t) at 90 digits; tau(T) / T^(p+1) -> C."""
    mp.mp.dps = 90
    m = REGISTRY[name]
    parts = [m] if isinstance(m, Multistep) else [m.predictor, m.corrector]
    for ms in parts:
        T = mp.mpf("1e-8")
        c1 = _lte_multistep(ms, T) / T ** (ms.order + 1)
        c2 = _lte_multistep(ms, 2 * T) / (2 * T) ** (ms.order + 1)
        assert abs(c1 - c2) < 1e-6 * max(1, abs(c1))  # the leading term is T^(p+1): order p exactly
        assert float(c1) == pytest.approx(float(ms.error_constant), rel=1e-6), ms.name
    if isinstance(m, PredictorCorrector):
        assert m.order == 4 and m.error_constant == m.corrector.error_constant


@pytest.mark.parametrize("name", [n for n, m in REGISTRY.items() if m.kind == "rk"])
def test_runge_kutta_order_and_error_constant_by_mpmath(name):
    """The tableau's stages run in mpmath on x' = x: exp(h) - x1 = C h^(p+1) + ..."""
    mp.mp.dps = 50
    tab: RungeKutta = REGISTRY[name]

    def step(h):
        k = []
        for i in range(tab.stages):
            xi = 1 + h * sum(mp.mpf(a.numerator) / a.denominator * k[j] for j, a in enumerate(tab.a[i]))
            k.append(xi)
        return 1 + h * sum(mp.mpf(b.numerator) / b.denominator * ki for b, ki in zip(tab.b, k))

    h = mp.mpf("1e-6")
    c = (mp.exp(h) - step(h)) / h ** (tab.order + 1)
    assert float(c) == pytest.approx(float(tab.error_constant), rel=1e-5)


def test_bad_tables_are_refused():
    with pytest.raises(ValueError, match="order conditions give order 1, not 2"):
        Multistep("bad", (0, 2, -1), 2, "x")
    with pytest.raises(ValueError, match="order 3, not 2"):  # AB-3's table claimed as order 2
        Multistep("bad", (0, Fr(23, 12), Fr(-16, 12), Fr(5, 12)), 2, "x")
    with pytest.raises(ValueError, match="of order 4, more than stated"):
        RungeKutta("bad", ((), (Fr(1, 2),), (0, Fr(1, 2)), (0, 0, 1)), (Fr(1, 6), Fr(1, 3), Fr(1, 3), Fr(1, 6)),
                   (0, Fr(1, 2), Fr(1, 2), 1), 3, "x")


# ---- one spelling, every entry point ---------------------------------------------------

SPELLINGS = {"ab2": ["ab2", "AB2", "ab-2", "AB-2", "ab_2", "adams-bashforth-2", "Adams_Bashforth_2"],
             "rk4": ["rk4", "RK4", "rk-4", "runge-kutta-4"], "euler": ["euler", "forward-difference", "fd"],
             "milne": ["milne", "Milne-Reynolds", "milne_pc"], "am3": ["am3", "AM-3", "adams-moulton-3", "schneider3"]}


def test_every_entry_point_accepts_every_spelling():
    from sdpkit.nonlinear import integrator
    from sdpkit.precision import get_integrator

    s = sd.tf([1.0], [1.0, 1.0])
    for canon, names in SPELLINGS.items():
        for n in names:
            assert sd.get_method(n).name == canon, n
            assert sd.discretize(s, 0.1, n).method == canon, n
            assert integrator(n).name == canon, n
            assert get_integrator(n).name == canon, n
    for bad in ("ab-9", "rk5"):
        for f in (sd.get_method, integrator, get_integrator):
            with pytest.raises(ValueError, match=r"unknown .*ab2.*euler|unknown .*euler.*ab2"):
                f(bad)


def test_startup_names_and_errors():
    assert integ.resolve_startup(None) == "rk4"
    assert integ.resolve_startup("Steady") == "repeat" and integ.resolve_startup("z-transform") == "zero"
    s = sd.tf([1.0], [1.0, 1.0])
    with pytest.raises(ValueError, match="startup.*'warm'.*rk4, repeat, euler, zero"):
        sd.discretize(s, 0.1, "ab3", startup="warm")
    with pytest.raises(ValueError, match="unknown startup"):
        sd.discretize(s, 0.1, "ab3").simulate(np.ones(5), startup="warm")


# ---- the three simulators agree -------------------------------------------------------

A = np.array([[0.0, 1.0], [-4.0, -0.4]])
B = np.array([[0.0], [1.0]])
T = 0.1
N = 40
LAM = [1.3, -0.2, -0.1]  # a consistent 3-term operator (the emulated simulator refuses inconsistent ones)

MODEL = """\
[model]
states = ["x1", "x2"]
inputs = ["u"]
[model.equations]
x1 = "x2"
x2 = "-4.0*x1 - 0.4*x2 + u"
[model.initial]
x1 = 0.0
x2 = 0.0
[maneuvers.step]
t_final = 4.0
inputs.u = { kind = "step", time = 0.0, amplitude = 1.0 }
"""


@pytest.fixture(scope="module")
def model_file():
    from sdpkit.nonlinear import model_from_toml

    return model_from_toml(MODEL, file="linear2.toml")


def _linear(method, startup):
    sys = sd.ss(A, B, np.eye(2), np.zeros((2, 1)))
    opts = {"coefficients": LAM} if method == "operator" else {}
    m = sd.discretize(sys, T, method, **opts)
    return np.asarray(m.simulate(np.ones(N + 1), startup=startup).y)


@pytest.mark.parametrize("method", integ.names())
def test_linear_nonlinear_and_emulated_simulators_agree(model_file, method):
    """A linear system written as a nonlinear model file: the same trajectory through the
    operator-substituted DiscreteModel, the nonlinear loops and the binary64 emulated
    (and native float64) simulation, for every method of the registry and every start-up."""
    from sdpkit.nonlinear import simulate
    from sdpkit.precision import simulate_linear, simulate_native

    spec = LAM if method == "operator" else method
    for su in STARTUPS:
        lin = _linear(method, su)
        nl = simulate(model_file, spec, T, "step", startup=su)
        assert nl.completed and nl.X.shape == (N + 1, 2)
        em = simulate_linear(A, B, 1.0, T, N, method=spec, format="binary64", startup=su).x
        na = simulate_native(A, B, 1.0, T, N, method=spec, dtype=np.float64, startup=su).x
        scale = np.max(np.abs(lin))
        assert scale > 0.1
        for other, what in ((nl.X, "nonlinear"), (em, "emulated"), (na, "native")):
            err = np.max(np.abs(other - lin)) / scale
            assert err <= 1e-12, (method, su, what, err)


def test_startups_differ_where_they_should():
    """One-step methods ignore the start-up; multistep ones depend on it exactly as documented."""
    for m in ("rk4", "euler", "trapezoid"):
        runs = [_linear(m, su) for su in STARTUPS]
        for r in runs[1:]:
            np.testing.assert_array_equal(r, runs[0])
    # AB-2 by hand: rk4 start = one RK4 step, then the formula; repeat: f(-1) = f(0); zero: f(-1) = 0
    f = lambda x: A @ x + B[:, 0]  # noqa: E731
    x0 = np.zeros(2)
    k1 = f(x0)
    k2 = f(x0 + T / 2 * k1)
    k3 = f(x0 + T / 2 * k2)
    k4 = f(x0 + T * k3)
    starts = {"rk4": x0 + T / 6 * (k1 + 2 * k2 + 2 * k3 + k4), "euler": x0 + T * k1,
              "repeat": x0 + T * k1, "zero": x0 + T * 1.5 * k1}
    for su, x1 in starts.items():
        xs = [x0, x1]
        fprev = f(x0)
        for _k in range(1, N):
            fk = f(xs[-1])
            xs.append(xs[-1] + T * (1.5 * fk - 0.5 * fprev))
            fprev = fk
        np.testing.assert_allclose(_linear("ab2", su), np.array(xs), rtol=1e-13, atol=1e-15, err_msg=su)


def test_default_startup_shows_the_nominal_order_on_a_step(autopilot):
    """The issue's check: on the autopilot's step the workbench sweep fits AB-2 at order
    2 +- 0.2 with the default start-up (the z-transform convention gives about 1.3)."""
    per = list(np.geomspace(0.01, 0.15708, 10))
    r = sd.sweep(autopilot, ["ab2", {"label": "ab2-zero", "method": "ab2", "startup": "zero"}], per, [sd.step()],
                 t_final=15.708, indices=["mse"])
    orders = {o.method: o.order for o in r.orders}
    assert abs(orders["ab2"] - 2.0) <= 0.2, orders
    assert orders["ab2-zero"] < 1.5
    assert math.isfinite(orders["ab2-zero"])


def _random_lightly_damped(seed: int, n: int):
    """A seeded stable system of order n with lightly damped modes (damping 0.02..0.3) and a
    faster real mode, in a random basis, and two inputs. (With a mode outside a method's
    stability region, e.g. AB-5 at T s = -0.8, the three simulators still agree but the
    growing parasitic mode amplifies their different roundings past 1e-12 of the peak.)"""
    rng = np.random.default_rng(seed)
    blocks = []
    while sum(b.shape[0] for b in blocks) < n - 1:
        wn, z = rng.uniform(0.5, 4.0), rng.uniform(0.02, 0.3)
        blocks.append(np.array([[-z * wn, wn * np.sqrt(1 - z * z)], [-wn * np.sqrt(1 - z * z), -z * wn]]))
    if sum(b.shape[0] for b in blocks) < n:
        blocks.append(np.array([[-rng.uniform(2.0, 3.0)]]))  # fast, inside every method's stability at T
    D = np.zeros((n, n))
    k = 0
    for b in blocks:
        D[k:k + b.shape[0], k:k + b.shape[0]] = b
        k += b.shape[0]
    V = rng.standard_normal((n, n)) + 2 * np.eye(n)
    return V @ D @ np.linalg.inv(V), rng.standard_normal((n, 2))


@pytest.mark.parametrize("seed,n", [(11, 5)])
def test_simulators_agree_on_seeded_lightly_damped_systems(seed, n):
    """The cross-simulator check on seeded, lightly damped systems with a stiff mode and two
    inputs: the linear DiscreteModel, the nonlinear loops on the same system written as a
    model file, and the binary64 emulated simulation, for every registry entry and start-up."""
    from sdpkit.nonlinear import model_from_toml, simulate
    from sdpkit.precision import simulate_linear

    A_, B_ = _random_lightly_damped(seed, n)
    Tn, Nn = 0.04, 60
    states = [f"x{i}" for i in range(n)]
    eqs = "\n".join(f'{s} = "' + " + ".join(f"({float(A_[i, j])!r})*{states[j]}" for j in range(n))
                    + f' + ({float(B_[i, 0])!r})*u1 + ({float(B_[i, 1])!r})*u2"' for i, s in enumerate(states))
    text = (f"[model]\nstates = {states}\ninputs = ['u1', 'u2']\n[model.equations]\n{eqs}\n[model.initial]\n"
            + "\n".join(f"{s} = 0.0" for s in states)
            + "\n[maneuvers.step]\nt_final = 2.4\ninputs.u1 = { kind = \"step\", time = 0.0, amplitude = 1.0 }\n"
            + "inputs.u2 = { kind = \"step\", time = 0.0, amplitude = -0.5 }\n")
    model = model_from_toml(text, file=f"random{seed}.toml")
    uvec = np.array([1.0, -0.5])
    sys = sd.ss(A_, B_, np.eye(n), np.zeros((n, 2)))
    for method in integ.names():
        spec = LAM if method == "operator" else method
        opts = {"coefficients": LAM} if method == "operator" else {}
        m = sd.discretize(sys, Tn, method, **opts)
        for su in STARTUPS:
            lin = np.asarray(m.simulate(np.tile(uvec, (Nn + 1, 1)), startup=su).y)
            nl = simulate(model, spec, Tn, "step", startup=su)
            em = simulate_linear(A_, B_, uvec, Tn, Nn, method=spec, format="binary64", startup=su).x
            scale = np.max(np.abs(lin))
            for other, what in ((nl.X, "nonlinear"), (em, "emulated")):
                err = np.max(np.abs(other - lin)) / scale
                assert err <= 1e-12, (seed, method, su, what, err)
