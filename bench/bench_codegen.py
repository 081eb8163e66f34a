"""Generated C against its peers, side by side in one run, with ratios.

1. ns per step, for the report's 7th-order autopilot (Tustin, T = 0.05 s) and a seeded
   20th-order lightly damped system (Tustin, T = 0.01 s), over 10**6 samples of noise:
   - the generated C (sdpkit.codegen, double and float, the default SOS realization),
     its block loop called once through ctypes;
   - sdpkit's compiled ``DiscreteModel.simulate`` (numba, SOS kernel), per sample;
   - a straightforward C loop over the lfilter coefficients (direct form II transposed
     on ``num``/``den``, the coefficients as constant arrays, the same compiler flags);
   - scipy.signal.sosfilt and lfilter, for reference.
   Every C variant is checked against simulate before it is timed. The ratio is
   generated / fastest of (simulate, lfilter C loop) -- the issue's target is <= 1.5.
2. Highest sustainable frame rate (sdpkit.realtime.calibrate, margin 1.0: frame = 2 x
   (p99.9 compute + p99.9 wake-up lateness)) for the autopilot, the nonlinear point-mass
   aircraft integrated by AB-2, and the short-period model (AB-2, T = 2 ms).

Timings on a shared machine vary: each is the best of --repeat runs.

Run: python bench/bench_codegen.py [--n 1000000] [--repeat 5] [--skip-rt]
"""
# run_all: quick --n 200000 --repeat 3 --frames 50000
# run_all: full
# run_all: issue #11


from __future__ import annotations

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import argparse
import ctypes
import platform
import time

import numpy as np
import scipy.signal as sig

import sdpkit as sd
from sdpkit import codegen, realtime
from sdpkit.codegen._compile import run_compiler

AUTOPILOT = sd.tf([11832.9, 17970.9, 11923.2, 3719.74, 358.72, 32.0],
                  [4351.82, 19049.1, 23363.8, 10433.1, 2461.6, 340.468, 26.4889, 1.0], ascending=True)


def order20(seed=20):
    rng = np.random.default_rng(seed)
    poles = []
    for _ in range(10):
        w = np.exp(rng.uniform(np.log(0.5), np.log(30.0)))
        z = np.exp(rng.uniform(np.log(0.02), np.log(0.5)))
        poles += [complex(-z * w, w * np.sqrt(1 - z * z)), complex(-z * w, -w * np.sqrt(1 - z * z))]
    zeros = [-np.exp(rng.uniform(np.log(0.5), np.log(30.0))) for _ in range(6)]
    k = float(np.real(np.prod(-np.array(poles))) / np.prod(-np.array(zeros)))
    return sd.zpk(zeros, poles, k)


def best(fn, repeat):
    t = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter_ns()
        fn()
        t = min(t, time.perf_counter_ns() - t0)
    return t


def lfilter_loop(b, a):
    """A plain DF-II-transposed C loop over the normalized num/den (the obvious code)."""
    n = len(a) - 1
    bs = ", ".join(repr(float(v)) for v in b)
    as_ = ", ".join(repr(float(v)) for v in a)
    src = f"""#include <stddef.h>
void lf_run(long N, const double *u, double *y);
static const double B[{n + 1}] = {{{bs}}};
static const double A[{n + 1}] = {{{as_}}};
void lf_run(long N, const double *u, double *y)
{{
    double z[{n}] = {{0}};
    long k;
    int i;
    for (k = 0; k < N; k++) {{
        const double x = u[k];
        const double out = B[0] * x + z[0];
        for (i = 0; i < {n - 1}; i++) z[i] = B[i + 1] * x + z[i + 1] - A[i + 1] * out;
        z[{n - 1}] = B[{n}] * x - A[{n}] * out;
        y[k] = out;
    }}
}}
"""
    lib = ctypes.CDLL(str(run_compiler({"lf.c": src}, "liblf.so")))
    lib.lf_run.restype = None
    return lib


def ns_per_step(label, m, n, repeat, key):
    rng = np.random.default_rng(1)
    u = rng.standard_normal(n)
    ref = m.simulate(u).y
    rows = []
    # sdpkit simulate (numba SOS kernel for SISO runs this long)
    m.simulate(u[:30000])
    rows.append(("sdpkit simulate (numba)", best(lambda: m.simulate(u), repeat) / n))
    # lfilter C loop (checked; high orders lose accuracy in num/den -- that is the point of SOS)
    lib = lfilter_loop(m.num, m.den)
    y = np.empty(n)
    cu = u.ctypes.data_as(ctypes.c_void_p)
    cy = y.ctypes.data_as(ctypes.c_void_p)
    lib.lf_run(ctypes.c_long(n), cu, cy)
    lf_err = float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))
    rows.append(("lfilter-coefficient C loop", best(lambda: lib.lf_run(ctypes.c_long(n), cu, cy), repeat) / n))
    gen = {}
    for arith in ("double", "float"):
        code = codegen.export_c(m, arith, name=f"b{arith}")
        cm = codegen.load(code)
        uu = u.astype(np.float64 if arith == "double" else np.float32)
        yy, _ = cm.run(uu)
        e = float(np.max(np.abs(yy[:, 0] - ref)) / np.max(np.abs(ref)))
        if arith == "double":
            assert e <= 1e-13, e
        Y = np.empty((n, 1), dtype=uu.dtype)
        st = ctypes.create_string_buffer(int(cm.lib.sdpkit_state_size()))
        cm.lib.sdpkit_init(st)
        pu = uu.ctypes.data_as(ctypes.c_void_p)
        py = Y.ctypes.data_as(ctypes.c_void_p)
        t = best(lambda cm=cm, st=st, pu=pu, py=py: cm.lib.sdpkit_run(st, ctypes.c_long(n), pu, py), repeat) / n
        gen[arith] = t
        rows.append((f"generated C, {arith} ({code.info['form']})", t))
    rows.append(("scipy.signal.sosfilt", best(lambda: sig.sosfilt(m.sos, u), repeat) / n))
    rows.append(("scipy.signal.lfilter", best(lambda: sig.lfilter(m.num, m.den, u), repeat) / n))
    fastest_peer = min(rows[0][1], rows[1][1])
    print(f"\n{label}: order {m.order}, {n} samples (lfilter-coefficient loop error vs simulate: {lf_err:.2e})")
    for name, t in rows:
        print(f"  {name:34s} {t:8.2f} ns/step")
    for arith, t in gen.items():
        print(f"  ratio generated {arith} / fastest of (simulate, lfilter loop) = {t / fastest_peer:.2f}"
              f"  (target <= 1.5: {'met' if t / fastest_peer <= 1.5 else 'NOT met'})")
        result(f"codegen.{key}.{arith}_ns_per_step", t / fastest_peer,
               peer="fastest of simulate (per sample) and an lfilter-coefficient C loop", target="<= 1.5",
               unit="time ratio generated/peer", ns_per_step=t, simulate_ns=rows[0][1], lfilter_loop_ns=rows[1][1])


def frame_rates(skip, frames=200_000):
    if skip:
        return
    from sdpkit.nonlinear import load_model

    print("\nhighest sustainable frame rate (calibrate, margin 1.0; SCHED_FIFO if permitted):")
    sp = sd.ss([[-0.3236575, 0.0, 1.0], [0.0, 0.0, 1.0], [-1.169521, 0.0, -0.4809339]],
               [[0.01785196], [0.0], [-1.379406]], np.eye(3))
    cases = [
        ("autopilot (Tustin, T = 0.05 s)", sd.discretize(AUTOPILOT, 0.05, "tustin"), {}),
        ("nonlinear aircraft (AB-2, T = 0.5 s)", load_model("examples/aircraft_model.toml"), {"T": 0.5, "method": "ab2"}),
        ("short-period (AB-2, T = 2 ms)", sd.discretize(sp, 0.002, "ab2"), {}),
    ]
    for (label, model, opts), key in zip(cases, ("autopilot", "aircraft_ab2", "short_period_ab2")):
        c = realtime.calibrate(model, frames=frames, **opts)
        s = c.stats
        print(f"  {label:40s} {c.rate_hz:12.6g} Hz  (compute p99.9 {max(s['compute_p999_us'], s['cold_compute_p999_us']):.3f} us, "
              f"lateness p99.9 {s['lateness_p999_us']:.1f} us, SCHED_FIFO {'yes' if c.sched_fifo else 'no'}, "
              f"check run: {c.check['overruns']} overruns in {c.check['frames']} frames)")
        result(f"codegen.rate.{key}", c.rate_hz, peer="highest sustainable frame rate, Hz (calibrate, margin 1.0)",
               target="reported", unit="Hz", compute_p999_us=max(s['compute_p999_us'], s['cold_compute_p999_us']),
               lateness_p999_us=s['lateness_p999_us'], sched_fifo=bool(c.sched_fifo), overruns=c.check['overruns'])
        print(f"  {'':40s} compute-only bound 1/(2 x p99.9 compute): {1 / (2 * s['compute_p999_us'] * 1e-6):.4g} Hz")


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=1_000_000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--skip-rt", action="store_true")
    ap.add_argument("--frames", type=int, default=200_000, help="frames of each calibration run")
    a = ap.parse_args()
    print(f"sdpkit {sd.__version__}, {platform.processor() or platform.machine()}, compiler {codegen.find_compiler()}, "
          f"flags {' '.join(codegen.CFLAGS)}")
    ns_per_step("autopilot", sd.discretize(AUTOPILOT, 0.05, "tustin"), a.n, a.repeat, "autopilot")
    ns_per_step("20th-order system", sd.discretize(order20(), 0.01, "tustin"), a.n, a.repeat, "order20")
    frame_rates(a.skip_rt, a.frames)


if __name__ == "__main__":
    main()
