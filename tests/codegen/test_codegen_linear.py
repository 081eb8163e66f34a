"""Linear exports compiled with the system compiler and checked against sdpkit's numbers.

double: equal to DiscreteModel.simulate to 1e-13 relative over 1e5 steps (simulate runs
its own compiled kernels: sos_filter for long SISO runs, ss_filter otherwise);
float: bit-identical to the correctly rounded binary32 emulation over 1e5 steps;
fixed point: bit-identical to the FixedFormat emulation, counts included.
"""

from fractions import Fraction

import numpy as np
import pytest

import sdpkit as sd
from sdpkit import codegen
from sdpkit.codegen._linear import zform_reference
from sdpkit.precision import Q
from sdpkit.precision._discrete import fixed_mul, simulate_discrete, step_program

from .cases import AUTOPILOT, random_mimo, random_siso

N = 100_000

# the cases go up to near the Nyquist frequency on purpose
pytestmark = pytest.mark.filterwarnings("ignore::sdpkit.diagnostics.PeriodWarning")


def rel(a, b):
    a = np.asarray(a, float)
    b = np.asarray(b, float)
    assert a.size == b.size
    return float(np.max(np.abs(a.ravel() - b.ravel())) / np.max(np.abs(b)))


def _input(rng, n, m=1):
    # a random walk plus noise: takes every section through sign changes and large swings
    u = np.cumsum(rng.standard_normal((n, m)), axis=0) * 0.05 + rng.standard_normal((n, m))
    return u[:, 0] if m == 1 else u


# one model per method family (and then some), seeded random systems, T from small to near Nyquist
FAMILIES = [
    ("tustin", {}, 3, 0.05),
    ("zoh", {}, 7, 0.2),
    ("foh", {}, 5, 0.01),
    ("matched", {}, 4, 0.1),
    ("impulse", {}, 2, 0.3),
    ("ab2", {}, 3, 0.02),
    ("am4", {}, 4, 0.01),
    ("rk4", {}, 6, 0.05),
    ("sage", {}, 3, 0.05),
    ("boxer-thaler", {}, 5, 0.02),
    ("madwed", {}, 4, 0.04),
    ("tustin", {"prewarp": 2.0}, 12, 0.01),
    ("td", {}, 2, 0.1),
    ("fo", {}, 2, 0.1),
]


def _model(i, method, opts, order, T):
    rng = np.random.default_rng(100 + i)
    for _ in range(20):
        sysc = random_siso(rng, order)
        poles = sysc.eigenvalues
        Tm = min(T, 0.8 * np.pi / np.max(np.abs(poles)))  # below Nyquist of the fastest mode
        m = sd.discretize(sysc, Tm, method, **opts)
        if m.stable:
            return m
    raise AssertionError("no stable case")  # pragma: no cover


@pytest.mark.parametrize("i", range(len(FAMILIES)))
def test_double_equals_simulate(i, build_dir):
    method, opts, order, T = FAMILIES[i]
    m = _model(i, method, opts, order, T)
    rng = np.random.default_rng(i)
    u = _input(rng, N)
    held = sd.DiscreteModel(m.A, m.B, m.C, m.D, m.T, method=m.method) if m.stages else m
    forms = ["sos", "ss"] if step_program(m).form == "sos" else ["ss"]
    for form in forms:
        cm = codegen.load(codegen.export_c(m, "double", name=f"d{i}{form}", form=form), build_dir=build_dir)
        y, counts = cm.run(u)
        ref = zform_reference(held, u, form)  # simulate's SOS / state-space kernels
        if form == "ss" and m.history is not None:  # a multistep model starts as simulate starts it
            ref = m.simulate(u).y.reshape(-1, 1)
        assert rel(y[:, 0], ref) <= 1e-13, (method, form, rel(y[:, 0], ref))
        assert counts["n_saturated"] == 0


@pytest.mark.parametrize("i", [0, 1, 3, 5, 7, 9, 12, 13])
def test_float_bit_identical_to_emulation(i, build_dir):
    method, opts, order, T = FAMILIES[i]
    m = _model(i, method, opts, order, T)
    u = _input(np.random.default_rng(i), N)
    forms = ["sos", "ss"] if step_program(m).form == "sos" else ["ss"]
    for form in forms:
        cm = codegen.load(codegen.export_c(m, "float", name=f"f{i}{form}", form=form), build_dir=build_dir)
        y, _ = cm.run(u.astype(np.float32))
        emu = simulate_discrete(m, u, "float", form=form)
        assert y.dtype == np.float32
        assert np.array_equal(y.astype(np.float64), emu.y), (method, form)
        # and it is binary32 accuracy, not something else
        ref = zform_reference(m, u, "ss")
        assert rel(y[:, 0], ref) < 1e-2, (method, form)


def test_ill_determined_sections_fall_back_to_state_space():
    """A model whose zeros disagree with its state space (as extracted zeros can, for
    ill-conditioned models): 'auto' takes the state space, an explicit 'sos' is refused."""
    from sdpkit.precision._discrete import sos_mismatch

    good = sd.discretize(AUTOPILOT, 0.05, "tustin")
    assert sos_mismatch(good) < 1e-9 and step_program(good).form == "sos"
    bad = sd.DiscreteModel(good.A, good.B, good.C, good.D, good.T, method="tustin")
    wrong = np.array(good.sos)
    wrong[0, :3] *= 1.01
    bad.__dict__["sos"] = wrong  # sections that do not realize the model (as bad zeros give)
    assert sos_mismatch(bad) > 1e-3
    assert step_program(bad).form == "ss"
    with pytest.raises(ValueError, match="disagree with its state space"):
        codegen.export_c(bad, form="sos")


def _fixed_case(m, u, fmt, build_dir, tag, form):
    cm = codegen.load(codegen.export_c(m, fmt, name=tag, form=form), build_dir=build_dir)
    q = fmt.quantize(u)
    raw = np.ldexp(q.values, fmt.n).astype(np.int32)
    y, counts = cm.run(raw)
    emu = simulate_discrete(m, u, fmt, form=form)
    assert np.array_equal(y.astype(np.int64), emu.raw), (tag, form)
    assert counts == emu.counts, (counts, emu.counts)
    return counts, emu


@pytest.mark.parametrize("form", ["sos", "ss"])
def test_fixed_bit_identical_with_saturation(form, build_dir):
    m = sd.discretize(AUTOPILOT, 0.05, "tustin")
    rng = np.random.default_rng(7)
    u = _input(rng, N)
    counts, emu = _fixed_case(m, u, Q(15, 16), build_dir, f"q{form}", form)
    assert counts["n_inexact"] > 0 and counts["n_saturated"] == 0
    ref = zform_reference(m, u, "ss")
    assert rel(emu.y[:, 0], ref) < 0.05  # 16 fraction bits: a few 1e-3 relative
    # a narrow word and a large input: saturation happens, and is counted the same
    fmt = Q(7, 8)
    big = 60.0 * np.sin(np.arange(20_000) * 0.01)  # the output reaches ~140, past Q7.8's 128
    counts, emu = _fixed_case(m, big, fmt, build_dir, f"qs{form}", form)
    assert counts["n_saturated"] > 0
    # wrap-around instead of saturation
    counts, emu = _fixed_case(m, big, Q(7, 8, overflow="wrap"), build_dir, f"qw{form}", form)
    assert counts["n_wrapped"] > 0 and counts["n_saturated"] == 0


def test_fixed_mimo_state_space(build_dir):
    rng = np.random.default_rng(3)
    sysc = random_mimo(rng, 5, 2, 3)
    m = sd.discretize(sysc, 0.02, "zoh")
    u = _input(rng, 20_000, 2)
    fmt = Q(11, 20)
    _fixed_case(m, u, fmt, build_dir, "qmimo", "ss")


def test_mimo_double_and_float(build_dir):
    rng = np.random.default_rng(4)
    for k, (n, mi, p, method) in enumerate([(6, 2, 3, "zoh"), (4, 3, 1, "tustin"), (8, 1, 2, "rk4")]):
        sysc = random_mimo(rng, n, mi, p)
        m = sd.discretize(sysc, 0.01, method)
        u = _input(rng, N, mi)
        y, _ = codegen.load(codegen.export_c(m, "double", name=f"mimo{k}"), build_dir=build_dir).run(u)
        held = sd.DiscreteModel(m.A, m.B, m.C, m.D, m.T) if m.stages else m
        ref = held.simulate(u).y
        assert rel(y, ref) <= 1e-13
        yf, _ = codegen.load(codegen.export_c(m, "float", name=f"mimof{k}"), build_dir=build_dir).run(u.astype(np.float32))
        assert np.array_equal(yf.astype(float), simulate_discrete(m, u, "float").y.reshape(yf.shape))


def test_fixed_literal_fixedformat_reference():
    """The step in Q(3, 12), done with FixedFormat.quantize on every product and sum
    (exact in float64 for a 16-bit word), equals the integer emulation (and so the C)."""
    m = sd.discretize(random_siso(np.random.default_rng(11), 3), 0.1, "tustin")
    fmt = Q(3, 12)
    prog = step_program(m, "sos")
    u = 3.0 * np.sin(np.arange(1500) * 0.3) + np.random.default_rng(1).standard_normal(1500)
    c = fmt.quantize(np.where(prog.unit, 0.0, prog.coef)).values
    v = np.zeros(prog.n_vars)
    tot = {"n_inexact": 0, "n_underflow": 0, "n_saturated": 0}
    uq = fmt.quantize(u).values
    ys = []

    def q(x):
        r = fmt.quantize(x)
        for k in tot:
            tot[k] += getattr(r, k)
        return float(r.values)

    stmts = list(prog.statements())
    offs = [int(prog.start[s]) for s in range(len(stmts))]
    v[:] = 0.0
    for k in range(u.size):
        v[0] = uq[k]
        for (tgt, terms), off in zip(stmts, offs):
            acc = None
            for t, (_, j, unit) in enumerate(terms):
                term = v[j] if unit else q(c[off + t] * v[j])
                acc = term if acc is None else q(acc + term)
            v[tgt] = 0.0 if acc is None else acc
        ys.append(v[-1])
    emu = simulate_discrete(m, u, fmt, form="sos")
    assert np.array_equal(np.array(ys), emu.y[:, 0])
    assert emu.counts["n_inexact"] == tot["n_inexact"]
    assert emu.counts["n_saturated"] == tot["n_saturated"]
    assert emu.counts["n_underflow"] == tot["n_underflow"]


def test_fixed_product_rounding_exact():
    """Products of 32-bit words rounded to nearest-even, against exact rationals."""
    rng = np.random.default_rng(5)
    fmt = Q(15, 16)
    a = rng.integers(-(2**31), 2**31, 20_000)
    b = rng.integers(-(2**31), 2**31, 20_000)
    a[:8] = [3, -3, 5, -5, 2**31 - 1, -(2**31), 1, -1]  # ties (3*2**15...) below
    b[:8] = [2**15, 2**15, 2**15, 2**15, 2**31 - 1, -(2**31), 1, -1]
    out, counts = fixed_mul(a, b, fmt)
    kmax = 2**31 - 1
    sat = 0
    for x, y, r in zip(a.tolist(), b.tolist(), out.tolist()):
        e = Fraction(x * y, 2**16)
        k = round(e)  # Python rounds half to even
        if k > kmax or k < -kmax - 1:
            sat += 1
            k = max(min(k, kmax), -kmax - 1)
        assert r == k
    assert counts[2] == sat > 0


def test_coefficient_out_of_range_and_bad_input():
    m = sd.discretize(AUTOPILOT, 0.05, "tustin")
    with pytest.raises(ValueError, match="outside the range of Q0.15"):
        codegen.export_c(m, "Q0.15", form="ss")
    with pytest.raises(ValueError, match="up to 32 bits"):
        codegen.export_c(m, "Q20.20")
    with pytest.raises(ValueError, match="arith must be"):
        codegen.export_c(m, "half")
    with pytest.raises(ValueError, match="C identifier"):
        codegen.export_c(m, name="2bad")
    with pytest.raises(ValueError, match="C identifier"):
        codegen.export_c(m, name="int")
    mimo = sd.discretize(random_mimo(np.random.default_rng(0), 3, 2, 2), 0.1, "zoh")
    with pytest.raises(ValueError, match="form 'sos' needs a SISO"):
        codegen.export_c(mimo, form="sos")


def test_missing_compiler_is_a_clear_error(monkeypatch, tmp_path):
    m = sd.discretize(sd.tf([1.0], [1.0, 1.0]), 0.1, "zoh")
    monkeypatch.setenv("CC", "no-such-compiler-xyz")
    with pytest.raises(codegen.CompilerNotFound, match="apt-get install gcc"):
        codegen.load(codegen.export_c(m, name="nocc"), build_dir=tmp_path)
    monkeypatch.delenv("CC")
    monkeypatch.setenv("PATH", str(tmp_path))
    with pytest.raises(codegen.CompilerNotFound, match="no C compiler found"):
        codegen.find_compiler()


def test_header_records_provenance_and_api():
    m = sd.discretize(AUTOPILOT, 0.15708, "tustin", prewarp=1.0)
    c = codegen.export_c(m, "double", name="autopilot")
    h = c.header
    assert f"generated by sdpkit {sd.__version__}" in h
    assert "method: tustin" in h and "'prewarp': 1.0" in h and "num = " in h
    assert "#define AUTOPILOT_T 0.15708" in h and '#define AUTOPILOT_METHOD "tustin"' in h
    for fn in ("void autopilot_init(autopilot_state *s);", "void autopilot_reset(autopilot_state *s, const autopilot_real *x0);"):
        assert fn in h
    assert "autopilot_step(" in h
    assert "#include <math.h>" not in c.source and "malloc" not in c.source
    # state reset from a given state reproduces simulate from x0
    cm = codegen.load(c)
    x0 = np.random.default_rng(0).standard_normal(m.order)
    u = np.ones(500)
    mss = codegen.load(codegen.export_c(m, "double", name="apss", form="ss"))
    y, _ = mss.run(u, x0=x0)
    assert rel(y[:, 0], m.simulate(u, x0=x0).y) <= 1e-13
    assert cm.code.info["form"] == "sos"


def test_write_is_atomic_files(tmp_path):
    m = sd.discretize(AUTOPILOT, 0.05, "zoh")
    paths = codegen.export_c(m, "float", name="ap").write(tmp_path / "out")
    assert sorted(p.name for p in paths) == ["ap.c", "ap.h"]
    assert not [p for p in (tmp_path / "out").iterdir() if p.name not in ("ap.c", "ap.h")]


@pytest.mark.parametrize("form", ["sos", "ss"])
def test_static_gain_and_first_order_every_arith(form, build_dir):
    """Degenerate sizes compile under -Werror (unused helpers left out) and match."""
    u = np.sin(np.arange(3000) * 0.1) * 3.0
    for k, sysc in enumerate((sd.tf([2.0], [1.0]), sd.tf([1.0], [1.0, 2.0]))):
        m = sd.discretize(sysc, 0.1, "zoh")
        for a in ("double", "float", Q(3, 12)):
            cm = codegen.load(codegen.export_c(m, a, form=form, name=f"deg{k}{form}"), build_dir=build_dir)
            if a == "double":
                y, _ = cm.run(u)
                assert rel(y[:, 0], m.simulate(u).y) <= 1e-13
            elif a == "float":
                y, _ = cm.run(u.astype(np.float32))
                assert np.array_equal(y.astype(float), simulate_discrete(m, u, "float", form=form).y)
            else:
                y, counts = cm.run(np.ldexp(a.quantize(u).values, a.n).astype(np.int32))
                emu = simulate_discrete(m, u, a, form=form)
                assert np.array_equal(y.astype(np.int64), emu.raw) and counts == emu.counts
