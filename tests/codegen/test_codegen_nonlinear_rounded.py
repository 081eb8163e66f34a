"""Nonlinear model files exported in binary32 and fixed point, compiled and run.

float: bit-identical to sdpkit.precision.simulate_model(format="binary32") of the same
model function (sdpkit.codegen._nlround.ops_function: every operation through ``ops``
in the C's order) over 1e5 steps. What holds where:
- +, -, *, / and sqrt are correctly rounded in IEEE 754 and in the emulation: a model
  made of them only is bit-identical on any conforming platform (the drag model);
- sin, cos, ... are the double libm result rounded once, on both sides: bit-identical
  where both use the same libm (here: the C and numba both call this machine's libm);
  libm's sin is not correctly rounded, so another platform's C may differ in the last bit.
fixed point: bit-identical to the FixedFormat emulation (sdpkit.codegen._nlfixed,
checked here against FixedFormat.quantize), every count included.
"""

import math

import numpy as np
import pytest

import sdpkit as sd
from sdpkit import codegen
from sdpkit.codegen._nlfixed import FixedOps, simulate_fixed
from sdpkit.codegen._nlround import method_record, ops_function
from sdpkit.nonlinear import load_model
from sdpkit.nonlinear import simulate as nl_simulate
from sdpkit.precision import Q, simulate_model

from .test_codegen_nonlinear import _pendulum

DRAG = """
[model]
name = "drag and spring (no libm)"
states = ["v", "h"]
inputs = { thrust = 0.0 }
[model.parameters]
k = 0.02
m = 1.5
[model.equations]
v = "(thrust - k*v*sqrt(v^2 + 1))/m - 9.81*h/(1 + h^2) + 0.3/(2 + v^2)^2"
h = "v"
[model.initial]
v = 1.0
h = 0.5
"""

_F = {}


def _f(model):
    """One ops function per model (simulate_model compiles it once)."""
    if model.name not in _F:
        _F[model.name] = ops_function(model._impl, [float(v) for v in model.parameters.values()], len(model.states))
    return _F[model.name]


def _held(vals, T):
    """u(t) holding vals[k] over [kT, (k+1)T) (simulate_model samples u at its stage times)."""
    def u(t):
        k = np.floor(np.asarray(t, dtype=float) / T + 1e-6).astype(int)
        return vals[np.minimum(k, vals.size - 1)]
    return u


def _inputs(N, const):
    rng = np.random.default_rng(7)
    v = np.repeat(rng.uniform(-0.5, 0.5, N // 50 + 2), 50)[: N + 1]
    v[:10] = v[10]  # constant over the start-up frames (their RK4 stages sample u(t + T/2), u(t + T))
    if const:
        v[:] = 0.2
    return v.astype(np.float32).astype(float)


def _float_case(model, method, startup, T, N, const, build_dir):
    vals = _inputs(N, const)
    sim = simulate_model(_f(model), model.initial, _held(vals, T), T, N, method=method, format="binary32",
                         n_inputs=1, startup=startup)
    code = codegen.export_c(model, "float", T=T, method=method, startup=startup, name="nf")
    y, _ = codegen.load(code, build_dir=build_dir).run(vals[:N].astype(np.float32).reshape(-1, 1))
    assert y.dtype == np.float32 and np.all(np.isfinite(y))
    return code, y.astype(np.float64), sim.x[:N]


# explicit multistep with a varying input; RK stages and PECE correctors with a constant one
FLOAT_CASES = [("ab2", "rk4", False), ("rk4", "rk4", True), ("hamming", "rk4", True), ([1.9, -1.25, 0.35], "steady", False),
               ("milne-reynolds", "euler", True), ("ab3", "zero", False)]


@pytest.mark.parametrize("method,startup,const", FLOAT_CASES)
def test_float_pendulum_bit_identical_to_simulate_model_1e5(method, startup, const, tmp_path, build_dir):
    nl = _pendulum(tmp_path)
    code, y, X = _float_case(nl, method, startup, 0.01, 100_000, const, build_dir)
    assert np.array_equal(y, X), (method, int(np.argmax(np.any(y != X, axis=1))))
    assert code.info["libm"] == ["COS", "SIN"]  # bit-identity of these rests on this machine's libm
    # and it is binary32 accuracy, not double: the double export on the same input differs by ~1e-6
    vals = _inputs(100_000, const)[:2000]
    yd, _ = codegen.load(codegen.export_c(nl, T=0.01, method=method, startup=startup, name="nd"),
                         build_dir=build_dir).run(vals.reshape(-1, 1))
    e = np.max(np.abs(X[:2000] - yd) / np.max(np.abs(yd), axis=0))
    assert 1e-9 < e < 1e-3, e


def test_float_without_libm_is_bit_identical(tmp_path, build_dir):
    p = tmp_path / "drag.toml"
    p.write_text(DRAG)
    nl = load_model(p)
    for method, startup, const in (("ab2", "rk4", False), ("rk4", "rk4", True)):
        code, y, X = _float_case(nl, method, startup, 0.005, 100_000, const, build_dir)
        assert code.info["libm"] == [] and "sqrtf(" in code.source
        assert np.array_equal(y, X), method


def test_aircraft_arso_lambdas_double_and_float(build_dir):
    """Lambdas found by an ARSO run, exported: double == the nonlinear simulator, float ==
    simulate_model, both on the report's maneuver."""
    from sdpkit.nonlinear import OperatorObjective, arso

    nl = load_model("examples/aircraft_model.toml")
    obj = OperatorObjective(nl, "one", 0.5, start="steady")
    run = arso(obj, [1.0, 0.0], rng=0, criterion="scalar", max_trials=300)
    lam = [float(v) for v in run.x]
    assert lam != [1.0, 0.0]  # the search moved
    tr = nl_simulate(nl, lam, 0.5, start="steady")
    code = codegen.export_c(nl, T=0.5, method=lam, startup="steady", name="ac")
    y, _ = codegen.load(code, build_dir=build_dir).run(tr.U[:-1])
    assert np.max(np.abs(y - tr.X[:-1]) / np.max(np.abs(tr.X), axis=0)) <= 1e-13
    N = tr.U.shape[0] - 1
    vals = tr.U[:, 0].astype(np.float32).astype(float)
    rec = method_record(lam)  # an operator record: ARSO's lambdas need not sum to 1
    sim = simulate_model(_f(nl), nl.initial, _held(vals, 0.5), 0.5, N, method=rec, format="binary32", n_inputs=1,
                         startup="steady")
    cf = codegen.export_c(nl, "float", T=0.5, method=lam, startup="steady", name="acf")
    yf, _ = codegen.load(cf, build_dir=build_dir).run(vals[:N].astype(np.float32).reshape(-1, 1))
    assert np.array_equal(yf.astype(np.float64), sim.x[:N])


# (format, method, startup, overflows): short words that overflow, saturating and wrapping
FIXED_CASES = [(Q(7, 24), "ab2", "rk4", False), (Q(4, 11), "rk4", "rk4", True), (Q(4, 11), "hamming", "rk4", True),
               (Q(7, 24), [1.9, -1.25, 0.35], "steady", False), (Q(4, 11, overflow="wrap"), "rk4", "zero", True),
               (Q(15, 16), "milne-reynolds", "euler", False)]


@pytest.mark.parametrize("k", range(len(FIXED_CASES)))
def test_fixed_pendulum_bit_identical_with_counts(k, tmp_path, build_dir, request):
    fmt, method, startup, overflows = FIXED_CASES[k]
    N = 100_000 if "exhaustive" in (request.config.getoption("-m") or "") else 12_000
    nl = _pendulum(tmp_path)
    amp = 2.0 if overflows else 0.5  # a strong torque makes the short words overflow
    vals = np.repeat(np.random.default_rng(k).uniform(-amp, amp, N // 50 + 2), 50)[:N]
    uw = np.round(vals * 2.0 ** fmt.n).astype(np.int64).reshape(-1, 1)
    X, counts = simulate_fixed(nl, fmt, uw, 0.01, N, method=method, startup=startup)
    code = codegen.export_c(nl, fmt, T=0.01, method=method, startup=startup, name="nq")
    y, c = codegen.load(code, build_dir=build_dir).run(uw.astype(np.int32))
    assert np.array_equal(y, X[:N]) and c == counts, (fmt.name, c, counts)
    assert counts["n_inexact"] > 0
    assert (counts["n_saturated"] + counts["n_wrapped"] > 0) == overflows, counts
    assert counts["n_wrapped" if fmt.overflow == "saturate" else "n_saturated"] == 0 or fmt.overflow == "wrap"


def test_fixed_ops_agree_with_fixedformat_quantize():
    """The emulation's operations against FixedFormat.quantize of the exact result (16-bit
    words: every product, quotient and square root is exact or correctly rounded in
    float64, so quantize sees the true value)."""
    rng = np.random.default_rng(3)
    for fmt in (Q(4, 11), Q(2, 13, overflow="wrap"), Q(7, 8)):
        ops = FixedOps(fmt)
        lim = 1 << (fmt.m + fmt.n)
        a = rng.integers(-lim, lim, 3000)
        b = rng.integers(-lim, lim, 3000)
        b[:50] = rng.integers(-8, 8, 50)  # small divisors: overflowing quotients
        b[b == 0] = 1
        for name, exact in (("mul", lambda x, y: x * y * 2.0 ** (-2 * fmt.n)), ("add", lambda x, y: (x + y) * 2.0 ** -fmt.n),
                            ("div", lambda x, y: x / y), ("sqrt", lambda x, y: math.sqrt(abs(x) * 2.0 ** -fmt.n))):
            for x, y in zip(a.tolist(), b.tolist()):
                before = ops.counts()
                xx = abs(x) if name == "sqrt" else x
                got = getattr(ops, name)(xx, y) if name != "sqrt" else ops.sqrt(xx)
                r = fmt.quantize(exact(xx, y))
                assert got * 2.0 ** -fmt.n == float(r.values), (fmt.name, name, x, y)
                after = ops.counts()
                assert after["n_inexact"] - before["n_inexact"] == r.n_inexact
                assert after["n_underflow"] - before["n_underflow"] == r.n_underflow
                assert after["n_saturated"] - before["n_saturated"] == r.n_saturated
                assert after["n_wrapped"] - before["n_wrapped"] == r.n_wrapped


def test_designed_models_every_arith(build_dir):
    """FO, TD and Sage models: double == simulate, float == the binary32 emulation, fixed
    == the FixedFormat emulation (counts included)."""
    from sdpkit.precision._discrete import simulate_discrete

    sysc = sd.tf([1.0, 3.0], [1.0, 1.2, 4.0, 2.0])
    u = np.cumsum(np.random.default_rng(5).standard_normal(100_000)) * 0.01
    for method in ("fo", "td", "sage"):
        m = sd.discretize(sysc, 0.05, method)
        y, _ = codegen.load(codegen.export_c(m, name=f"d_{method}"), build_dir=build_dir).run(u)
        ref = m.simulate(u).y
        assert np.max(np.abs(y[:, 0] - ref)) <= 1e-13 * np.max(np.abs(ref)), method
        yf, _ = codegen.load(codegen.export_c(m, "float", name=f"f_{method}"), build_dir=build_dir).run(u.astype(np.float32))
        assert np.array_equal(yf[:, 0].astype(np.float64), simulate_discrete(m, u, "float").y[:, 0]), method
        fmt = Q(7, 20)
        q = fmt.quantize(u)
        yq, c = codegen.load(codegen.export_c(m, fmt, name=f"q_{method}"), build_dir=build_dir).run(
            np.ldexp(q.values, fmt.n).astype(np.int32))
        emu = simulate_discrete(m, u, fmt)
        assert np.array_equal(yq.astype(np.int64), emu.raw) and c == emu.counts, method


def test_rounded_export_refusals(tmp_path):
    nl = _pendulum(tmp_path)
    with pytest.raises(ValueError, match="implicit"):
        codegen.export_c(nl, "float", T=0.01, method="trapezoid")
    with pytest.raises(ValueError, match="outside the range of Q2.9"):
        codegen.export_c(nl, Q(2, 9), T=0.01)  # g = 9.81 needs 4 integer bits
    with pytest.raises(ValueError, match="rounds to 0 in Q4.5"):  # the cubic term's -0.01 < 2^-6
        codegen.export_c(nl, Q(4, 5), T=0.01)
