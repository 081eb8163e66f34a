"""Benchmarks of sdpkit.precision against its peers, side by side, with ratios.

1. Rounding 10**7 float64 values to binary16 and to a custom 23-bit format
   (t = 23, binary32's exponent range, subnormals): sdpkit's Format.round against
   pychop (the classic Chop_, the numpy LightChop_ without dask, and the default
   pychop.Chop front end) and numpy's own float16 cast. Every path's result is checked
   against the correct rounding (numpy's cast for binary16; for t = 23, sdpkit's, whose
   correctness is tested against MPFR, with a sample of disagreements re-checked with
   MPFR here) on the random values plus a set of corner values (binade edges, ties,
   overflow threshold, subnormals). The ratio is against pychop's fastest *correct* path.
2. An emulated 3-state AB-2 simulation of 10**6 steps (eq. 2-14) against the native
   float32 loop: the slowdown of emulation.

Run: python bench/bench_precision.py [--n 10000000] [--steps 1000000] [--skip-slow]
"""
# run_all: quick --n 1000000 --steps 200000 --skip-slow
# run_all: full
# run_all: issue #6, #17


from __future__ import annotations

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import argparse
import os
import time
import warnings

import numpy as np

os.environ.setdefault("chop_backend", "numpy")


def best_time(fn, repeat=3):
    best = float("inf")
    out = None
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def corner_set(t, emin, emax):
    vals = []
    for e in range(emin - t - 2, emax + 2):
        p = np.ldexp(1.0, e)
        ulp = np.ldexp(1.0, max(e, emin) - t + 1)
        for c in (p, p + ulp / 2, p + 1.5 * ulp, p - ulp / 4):
            vals += [c, np.nextafter(c, 0), np.nextafter(c, np.inf)]
    mx = np.ldexp(2.0 - 2.0 ** (1 - t), emax)
    half = np.ldexp(1.0, emax - t)
    vals += [mx, mx + half, np.nextafter(mx + half, 0), np.nextafter(mx + half, np.inf), 0.0]
    v = np.array(vals)
    return np.concatenate([v, -v])


def mismatches(got, ref):
    got = np.asarray(got, dtype=float)
    ok = (got == ref) | (np.isnan(got) & np.isnan(ref))
    return int((~ok).sum())


def rounding_bench(n, skip_slow):
    import pychop
    from pychop.np.float_point import Chop_
    from pychop.np.lightchop import LightChop_

    from sdpkit.precision import Format

    rng = np.random.default_rng(12345)
    x_main = rng.standard_normal(n) * np.exp(rng.uniform(-8, 8, n))
    rows = []
    for label, t, emin, emax, exp_bits in (("binary16", 11, -14, 15, 5), ("custom t=23", 23, -126, 127, 8)):
        fmt = Format(f"t{t}", t, emax, emin)
        corners = corner_set(t, emin, emax)
        x = np.concatenate([x_main, corners])
        fmt.round(x[:10])  # load the compiled kernel
        t_sdp, y_sdp = best_time(lambda: fmt.round(x))
        if t == 11:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                t_np, y_np = best_time(lambda: x.astype(np.float16).astype(np.float64))
            ref = y_np
        else:
            t_np = None
            ref = y_sdp
        paths = []

        def classic():
            c = Chop_(customs=pychop.Customs(t=t, emax=emax), rmode=1, subnormal=True)
            return c(x)

        def light():
            c = LightChop_(exp_bits, t - 1, 1, subnormal=True, chunk_size=10**12)
            return c.quantize(x)

        def front():
            c = pychop.Chop(exp_bits, t - 1, 1, subnormal=True)
            return c(x)

        todo = [("pychop Chop_ (classic)", classic, 2), ("pychop LightChop_ (numpy, no dask)", light, 2)]
        if not skip_slow:
            todo.append(("pychop.Chop (default front end, dask)", front, 1))
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for name, fn, rep in todo:
                tt, y = best_time(fn, rep)
                paths.append((name, tt, mismatches(y, ref), y))
        # re-check a sample of disagreements with MPFR: who is right?
        verdict = {}
        try:
            import gmpy2
        except ImportError:  # the MPFR re-check is optional
            gmpy2 = None
        if t != 11 and gmpy2 is not None:
            ctx = gmpy2.context(precision=t, emax=emax + 1, emin=emin - t + 2, subnormalize=True,
                                round=gmpy2.RoundToNearest)
            for name, tt, bad, y in paths:
                if bad:
                    idx = np.flatnonzero(~((y == ref) | (np.isnan(y) & np.isnan(ref))))[:200]
                    m = np.array([float(ctx.plus(gmpy2.mpfr(float(x[i]), 53))) for i in idx])
                    verdict[name] = (int((m == ref[idx]).sum()), int((m == y[idx]).sum()), idx.size)
        rows.append((label, x.size, t_sdp, t_np, mismatches(y_sdp, ref), paths, verdict))
    return rows


def simulation_bench(steps):
    from sdpkit.precision import simulate_linear, simulate_native

    A = [[-0.3236575, 0, 1], [0, 0, 1], [-1.169521, 0, -0.4809339]]
    B = [0.01785196, 0, -1.379406]
    T = 10.0 / steps
    simulate_linear(A, B, 1.0, T, 10, method="ab2", format="binary32")
    simulate_native(A, B, 1.0, T, 10, method="ab2")
    t_nat, nat = best_time(lambda: simulate_native(A, B, 1.0, T, steps, method="ab2"))
    out = [("native float32 loop", t_nat, None)]
    for fmt, r in (("binary32", "nearest"), ("binary32", "zero"), ("sdp47", "nearest"), ("binary32", "stochastic")):
        tt, sim = best_time(lambda: simulate_linear(A, B, 1.0, T, steps, method="ab2", format=fmt, rounding=r,
                                                    rng=0), 2)
        same = bool(np.array_equal(sim.x, nat.x)) if (fmt, r) == ("binary32", "nearest") else None
        out.append((f"emulated {fmt} / {r}", tt, same))
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=10_000_000, help="values to round")
    ap.add_argument("--steps", type=int, default=1_000_000, help="AB-2 steps")
    ap.add_argument("--skip-slow", action="store_true", help="skip pychop's default (dask) front end")
    ap.add_argument("--only", choices=("round", "sim"), help="run only the rounding or only the simulation part")
    a = ap.parse_args()
    if a.only != "sim":
        rounding_part(a)
    if a.only != "round":
        simulation_part(a)


def rounding_part(a):
    import pychop

    print(f"pychop {pychop.__version__}, numpy {np.__version__}, cores {os.cpu_count()}")
    print(f"\n1. rounding {a.n:,} float64 values (+ corner values), round to nearest even, best of runs")
    for label, n, t_sdp, t_np, bad_sdp, paths, verdict in rounding_bench(a.n, a.skip_slow):
        print(f"\n  {label} ({n:,} values)")
        print(f"  {'path':42s} {'time (s)':>9s} {'ns/value':>9s} {'wrong':>8s} {'vs sdpkit':>10s}")
        print(f"  {'sdpkit Format.round':42s} {t_sdp:9.3f} {t_sdp / n * 1e9:9.2f} {bad_sdp:8d} {1.0:10.2f}x")
        if t_np is not None:
            print(f"  {'numpy astype(float16) (hardware cast)':42s} {t_np:9.3f} {t_np / n * 1e9:9.2f} {0:8d} "
                  f"{t_np / t_sdp:10.2f}x")
        for name, tt, bad, _ in paths:
            print(f"  {name:42s} {tt:9.3f} {tt / n * 1e9:9.2f} {bad:8d} {tt / t_sdp:10.2f}x")
        for name, (sdp_right, their_right, k) in verdict.items():
            print(f"    MPFR on {k} of {name}'s disagreements: sdpkit right {sdp_right}, pychop right {their_right}")
        correct = [(tt, name) for name, tt, bad, _ in paths if bad == 0]
        if correct:
            tt, name = min(correct)
            print(f"  => sdpkit is {tt / t_sdp:.1f}x faster than pychop's fastest correct path ({name})")
            result(f"precision.round_{label.split()[0].lower()}", tt / t_sdp, peer=f"pychop, fastest correct path ({name})",
                   target=">= 5", unit="speed-up", n=n)
        else:
            tt, name = min((tt, name) for name, tt, bad, _ in paths)
            print(f"  => no pychop path was correct on these values; sdpkit is {tt / t_sdp:.1f}x faster "
                  f"than its fastest ({name})")
            result(f"precision.round_{label.split()[0].lower()}", tt / t_sdp,
                   peer=f"pychop, fastest path ({name}; none was correct)", target=">= 5", unit="speed-up", n=n)


def simulation_part(a):
    print(f"\n2. AB-2, 3 states (eq. 2-14), {a.steps:,} steps")
    rows = simulation_bench(a.steps)
    t_nat = rows[0][1]
    print(f"  {'loop':36s} {'time (s)':>9s} {'ns/step':>9s} {'slowdown':>9s}")
    for name, tt, same in rows:
        extra = "" if same is None else ("  (bit-identical to native float32)" if same else "  (DIFFERS from native)")
        print(f"  {name:36s} {tt:9.3f} {tt / a.steps * 1e9:9.1f} {tt / t_nat:8.1f}x{extra}")
    # the headline is the emulator's own arithmetic: binary32 / nearest runs on the hardware
    # (bit-identical by design), so the slowest deterministic emulated row is the one held to
    # the target; stochastic rounding (one random draw per operation) is reported beside it
    emulated = {name: tt for name, tt, _ in rows if name.startswith("emulated") and name != "emulated binary32 / nearest"}
    det = {n: tt for n, tt in emulated.items() if "stochastic" not in n}
    if det:
        worst = max(det, key=det.__getitem__)
        result("precision.emulated_ab2_slowdown", det[worst] / t_nat, peer="native float32 AB-2 loop",
               target="<= 10", unit="time ratio emulated/native", case=worst,
               ns_per_step=det[worst] / a.steps * 1e9, steps=a.steps)
    for n, tt in emulated.items():
        if "stochastic" in n:
            result("precision.emulated_ab2_stochastic_slowdown", tt / t_nat, peer="native float32 AB-2 loop",
                   target="reported", unit="time ratio emulated/native", case=n,
                   ns_per_step=tt / a.steps * 1e9, steps=a.steps)

if __name__ == "__main__":
    main()
