"""The word-length study's batched runs and the per-mode ops they use.

- the per-mode ops (the rounding mode fixed in the compiled type) against MPFR (gmpy2) and
  against the run-time-mode :class:`EmulatedOps`, in compiled code, on seeded operands
  that include ties, exact results, zeros, subnormals and overflow;
- ``configuration_errors`` (every step of a configuration in one compiled call) against
  ``simulate_linear`` + ``error_measure`` run by run, bit for bit, on seeded systems
  (orders 1-6, lightly damped, stiff, unstable), every method family (explicit multistep,
  predictor-corrector, implicit, Runge-Kutta), start-ups, formats and the four
  deterministic modes; steps from tiny to near the system's fastest time constant;
- the study itself: the same curves as the run-by-run path it replaced.
"""

import numpy as np
import pytest
from numba import njit

gmpy2 = pytest.importorskip("gmpy2")
from precision_helpers import mpfr_op  # noqa: E402

from sdpkit.precision import custom_format, error_measure, get_format, simulate_linear, wordlength_study  # noqa: E402
from sdpkit.precision._formats import rounding_code  # noqa: E402
from sdpkit.precision._ops import EmulatedOps, mode_ops  # noqa: E402
from sdpkit.precision._studyrun import configuration_errors, stacked_references  # noqa: E402
from sdpkit.reference import uniform_states  # noqa: E402

MODES = ["nearest", "zero", "up", "down"]


@njit(error_model="numpy")
def _apply(ops, a, b, out):
    for i in range(a.size):
        out[0, i] = ops.add(a[i], b[i])
        out[1, i] = ops.sub(a[i], b[i])
        out[2, i] = ops.mul(a[i], b[i])
        out[3, i] = ops.div(a[i], b[i])
        out[4, i] = ops.sqrt(abs(a[i]))
        out[5, i] = ops.store(a[i] * 1.0000000000000002 + b[i])


def _operands(rng, fmt, n):
    e = rng.integers(-40, 41, size=n)
    a = fmt.round(np.ldexp(rng.uniform(1, 2, n), e) * rng.choice([-1.0, 1.0], n))
    b = fmt.round(np.ldexp(rng.uniform(1, 2, n), rng.integers(-40, 41, n)) * rng.choice([-1.0, 1.0], n))
    k = n // 8
    # exact results (the slow path of the directed modes), zeros, ties and the range's ends
    b[:k] = 1.0
    a[k:2 * k] = 0.0
    b[2 * k:3 * k] = -a[2 * k:3 * k]
    a[3 * k:4 * k] = fmt.round(rng.uniform(1, 2, k) * 2.0 ** rng.integers(-3, 4, k))
    ulp = np.ldexp(1.0, np.floor(np.log2(np.abs(a[3 * k:4 * k]))).astype(int) - fmt.t + 1)
    b[3 * k:4 * k] = fmt.round(ulp / 2)
    a[4 * k:5 * k] = fmt.round(np.ldexp(rng.uniform(1, 2, k), rng.integers(fmt.emax - 1, fmt.emax + 1, k)))
    a[5 * k:6 * k] = fmt.round(np.ldexp(rng.uniform(1, 2, k), rng.integers(fmt.emin - fmt.t, fmt.emin + 2, k)))
    return a, b


@pytest.mark.exhaustive
@pytest.mark.parametrize("fmt", [get_format("binary16"), get_format("sdp23"), get_format("sdp47"),
                                 get_format("binary64"), custom_format(53, emax=60, emin=-60)],
                         ids=lambda f: f"t{f.t}_{f.emin}_{f.emax}")
def test_mode_ops_against_mpfr_and_the_run_time_mode(fmt, request):
    # five compilations of _apply (~10 s each): opt-in; the default suite checks the same
    # ops inside the simulation loop against MPFR (test_precision_mpfr_replay.py)
    if "exhaustive" not in (request.config.getoption("-m") or ""):
        pytest.skip("exhaustive variant: run with -m exhaustive")
    rng = np.random.default_rng(fmt.t * 11 + fmt.emax)
    a, b = _operands(rng, fmt, 400)
    for rounding in MODES:
        code = rounding_code(rounding)
        ops = mode_ops(fmt.params, code, np.zeros(1, dtype=np.uint64))
        assert type(ops) is not EmulatedOps and isinstance(ops, EmulatedOps)
        generic = EmulatedOps(*(int(v) for v in fmt.params), code, np.zeros(1, dtype=np.uint64))
        got, ref = np.empty((6, a.size)), np.empty((6, a.size))
        _apply(ops, a, b, got)
        _apply(generic, a, b, ref)
        assert np.array_equal(got.view(np.int64), ref.view(np.int64)), rounding
        with np.errstate(all="ignore"):
            expect = [mpfr_op(fmt, rounding, "add", a, b), mpfr_op(fmt, rounding, "sub", a, b),
                      mpfr_op(fmt, rounding, "mul", a, b), mpfr_op(fmt, rounding, "div", a, b),
                      mpfr_op(fmt, rounding, "sqrt", np.abs(a))]
        for row, want in enumerate(expect):
            g, w = got[row], want
            same = (g.view(np.int64) == w.view(np.int64)) | (np.isnan(g) & np.isnan(w))
            assert same.all(), (rounding, row, a[~same][:3], b[~same][:3], g[~same][:3], w[~same][:3])
        # the Python-level methods of the class give the same
        i = int(rng.integers(0, a.size))
        assert ops.add(a[i], b[i]) == got[0, i] or np.isnan(got[0, i])


def _system(rng, n, kind):
    if kind == "damped":  # lightly damped pairs (and a real pole for odd n)
        poles = []
        while len(poles) < n - 1:
            w = rng.uniform(0.5, 20)
            poles += [complex(-0.02 * w, w), complex(-0.02 * w, -w)]
        if len(poles) < n:
            poles.append(-rng.uniform(0.1, 5))
        lam = np.array(poles[:n])
    elif kind == "stiff":
        lam = -np.logspace(-1, 3, n)
    else:  # one unstable pole
        lam = -rng.uniform(0.1, 5, n)
        lam[0] = 0.3
    D = np.zeros((n, n))
    i = 0
    while i < n:
        if abs(lam[i].imag) > 0 and i + 1 < n:
            D[i:i + 2, i:i + 2] = [[lam[i].real, lam[i].imag], [-lam[i].imag, lam[i].real]]
            i += 2
        else:
            D[i, i] = lam[i].real
            i += 1
    V = rng.normal(size=(n, n)) + 3 * np.eye(n)
    A = V @ D @ np.linalg.inv(V)
    B = rng.normal(size=(n, 1))
    return A, B


CASES = [  # (order, kind, method, format, startup)
    (1, "stiff", "euler", "binary16", "rk4"),
    (2, "damped", "ab2", "sdp23", "rk4"),
    (3, "damped", "ab3", "binary32", "euler"),
    (3, "unstable", "milne", "sdp47", "rk4"),
    (4, "stiff", "trapezoid", "binary64", "repeat"),
    (5, "damped", "rk4", "bfloat16", "rk4"),
    (6, "damped", "hamming", custom_format(40, emax=200), "zero"),
    (2, "unstable", "am3", "sdp23", "rk4"),
]


@pytest.mark.parametrize("case", CASES, ids=lambda c: f"n{c[0]}-{c[1]}-{c[2]}")
def test_batched_runs_equal_run_by_run(case):
    n, kind, method, fmt, startup = case
    rng = np.random.default_rng(abs(hash((n, kind, method))) % 2**32)
    A, B = _system(rng, n, kind)
    fast = float(np.max(np.abs(np.linalg.eigvals(A))))
    Ts = sorted({float(T) for T in np.geomspace(1e-5, 0.5 / fast, 4)})
    Ns = [int(rng.integers(1, 400)) if j else 1 for j in range(len(Ts))]  # N = 1: one step
    refs = [uniform_states(A, B, 0.7, T, N) for T, N in zip(Ts, Ns)]
    ranges = np.ptp(np.concatenate(refs), axis=0)
    ranges[0] = 0.0  # a zero range: absolute error
    REF, OFF = stacked_references(refs)
    for rounding in MODES:
        if method in ("trapezoid", "am3") and rounding != "nearest" and fmt == "binary64":
            continue
        try:
            E = configuration_errors(A, B, 0.7, method, fmt, rounding, startup, Ts, Ns, REF, OFF, ranges)
        except ValueError as exc:  # an implicit step that does not converge: the same error one by one
            with pytest.raises(ValueError, match=str(exc).split(" (")[0]):
                for T, N in zip(Ts, Ns):
                    simulate_linear(A, B, 0.7, T, N, method=method, format=fmt, rounding=rounding, startup=startup)
            continue
        for j, (T, N) in enumerate(zip(Ts, Ns)):
            sim = simulate_linear(A, B, 0.7, T, N, method=method, format=fmt, rounding=rounding, startup=startup)
            with np.errstate(all="ignore"):
                e = error_measure(sim.x, refs[j], ranges)
            assert np.array_equal(E[j].view(np.int64), e.view(np.int64)), (rounding, T, N, E[j], e)


def test_error_measure_sum_order_on_long_runs():
    # the compiled sum must be numpy's axis-0 mean bit for bit: long runs, values of mixed size
    rng = np.random.default_rng(7)
    A = np.array([[-0.3236575, 0.0, 1.0], [0.0, 0.0, 1.0], [-1.169521, 0.0, -0.4809339]])
    B = np.array([[0.01785196], [0.0], [-1.379406]])
    Ts, Ns = [1e-4, 3.3e-3], [30000, 3000]
    refs = [uniform_states(A, B, 1.0, T, N) + rng.normal(scale=1e-3, size=(N + 1, 3)) for T, N in zip(Ts, Ns)]
    ranges = np.array([0.5, 2.0, 0.0])
    REF, OFF = stacked_references(refs)
    for fmt, rounding in (("binary32", "nearest"), ("sdp23", "zero"), ("binary64", "up")):
        E = configuration_errors(A, B, 1.0, "ab2", fmt, rounding, "rk4", Ts, Ns, REF, OFF, ranges)
        for j, (T, N) in enumerate(zip(Ts, Ns)):
            sim = simulate_linear(A, B, 1.0, T, N, method="ab2", format=fmt, rounding=rounding)
            assert np.array_equal(E[j], error_measure(sim.x, refs[j], ranges))
    # one state: numpy sums the single column pairwise (blocks of 128), over every length
    A1, B1 = np.array([[-0.7]]), np.array([[1.3]])
    Ns1 = [1, 7, 8, 9, 127, 128, 129, 136, 1000, 4097, 30001]
    Ts1 = [1e-4 * (1 + j / 100) for j in range(len(Ns1))]
    refs1 = [uniform_states(A1, B1, 1.0, T, N) + rng.normal(scale=1e-3, size=(N + 1, 1)) for T, N in zip(Ts1, Ns1)]
    REF1, OFF1 = stacked_references(refs1)
    E1 = configuration_errors(A1, B1, 1.0, "euler", "sdp23", "nearest", "rk4", Ts1, Ns1, REF1, OFF1, np.array([0.9]))
    for j, (T, N) in enumerate(zip(Ts1, Ns1)):
        sim = simulate_linear(A1, B1, 1.0, T, N, method="euler", format="sdp23")
        assert np.array_equal(E1[j], error_measure(sim.x, refs1[j], np.array([0.9]))), N


def test_study_equals_the_run_by_run_study():
    A = np.array([[-0.3236575, 0.0, 1.0], [0.0, 0.0, 1.0], [-1.169521, 0.0, -0.4809339]])
    B = np.array([[0.01785196], [0.0], [-1.379406]])
    kw = dict(t_final=2.0, T=[1e-3, 4e-3, 0.02], formats=["sdp23", "binary32"], roundings=["nearest", "down"],
              methods=["euler", "ab2"], claim={"fast": {"method": "ab2", "format": "binary32", "T": 0.004},
                                               "slow": {"method": "ab2", "format": "sdp23", "T": 1 / 32}})
    st = wordlength_study(A, B, workers=2, **kw)
    st1 = wordlength_study(A, B, workers=1, **kw)
    fine = uniform_states(A, B, 1.0, 2.0 / 4000, 4000)
    ranges = fine.max(axis=0) - fine.min(axis=0)
    assert np.array_equal(st.ranges, ranges)
    for c, c1 in zip(st.curves, st1.curves):
        assert np.array_equal(c.state_error, c1.state_error)
        for j, T in enumerate(c.T):
            N = int(round(2.0 / T))
            sim = simulate_linear(A, B, 1.0, T, N, method=c.method, format=c.format, rounding=c.rounding)
            e = error_measure(sim.x, uniform_states(A, B, 1.0, T, N), ranges)
            assert np.array_equal(c.state_error[j], e)
            assert c.error[j] == e.mean()
    sim = simulate_linear(A, B, 1.0, 1 / 32, 64, method="ab2", format="sdp23")
    e_s = error_measure(sim.x, uniform_states(A, B, 1.0, 1 / 32, 64), ranges)
    assert st.claim is not None and st.claim.slow_error == e_s.mean()
