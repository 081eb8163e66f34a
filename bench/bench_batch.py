"""Batched simulation (a Monte Carlo run), side by side with scipy, printing the ratios.

A thousand 1,000-sample input signals through one discrete model of order 2, 4, 6 and 10:
sdpkit's batched ``simulate`` (one compiled call, bit-identical to the runs one by one)
against one batched ``scipy.signal.sosfilt`` call over the same samples (target: within
1.5x per sample) and against a Python loop over ``simulate`` (what a user wrote before).
Also a sweep's models (one method over 50 periods) through ``simulate_batch``.

Run: ``python3 bench/bench_batch.py`` (``--lanes``, ``--samples``, ``--repeat``). Each
timing is the best CPU time of a few repeats after a warm-up (BLAS on one thread); ratios
are taken in the same process.
Prints one ``RESULT`` line per case for bench/run_all.py.
"""

# run_all: quick --repeat 2
# run_all: full
# run_all: issue #17


from __future__ import annotations

import argparse
import time

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import numpy as np
import scipy.signal as sig

import sdpkit as sd
from sdpkit.batch import simulate_batch


def best(f, repeat=5):
    """Best CPU time of ``repeat`` calls after a warm-up (CPU time, not wall time: on a
    shared machine the wall clock also counts other processes' turns; every call timed here
    runs on one thread)."""
    f()
    ts = []
    for _ in range(repeat):
        t0 = time.process_time()
        f()
        ts.append(time.process_time() - t0)
    return min(ts)


def plant(order: int, rng) -> sd.LTISystem:
    poles = []
    for _ in range(order // 2):
        a, b = -rng.uniform(0.2, 3), rng.uniform(0.5, 5)
        poles += [complex(a, b), complex(a, -b)]
    if order % 2:
        poles.append(-rng.uniform(0.5, 3))
    zeros = list(-rng.uniform(0.5, 5, max(order - 2, 0)))
    G = sd.zpk(zeros, poles, 1.0)
    return sd.zpk(zeros, poles, 1.0 / G.dc_gain())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--lanes", type=int, default=1000)
    ap.add_argument("--samples", type=int, default=1000)
    ap.add_argument("--repeat", type=int, default=5)
    args = ap.parse_args()
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    rng = np.random.default_rng(0)
    b, N = args.lanes, args.samples
    print(f"{b} input signals x {N} samples through one model (ns per sample = time / (b N))")
    print(f"{'order':>5} {'sdpkit batch':>13} {'sosfilt batch':>14} {'ratio':>6} {'loop of simulate':>17} {'speed-up':>9}")
    for order in (2, 4, 6, 10):
        m = sd.discretize(plant(order, rng), 0.01, "zoh")
        U = rng.standard_normal((N, b))
        sos = m.sos
        Ut = np.ascontiguousarray(U.T)  # sosfilt's fastest layout: samples along the last axis
        yb = m.simulate(U).y
        ys = sig.sosfilt(sos, Ut, axis=-1).T
        assert np.allclose(yb, ys, rtol=1e-9, atol=1e-9 * np.max(np.abs(ys)))
        one = m.simulate(U[:, 7]).y
        assert np.array_equal(one, yb[:, 7])  # bit-identical to one by one
        t_b = best(lambda m=m, U=U: m.simulate(U), args.repeat)
        t_s = best(lambda sos=sos, Ut=Ut: sig.sosfilt(sos, Ut, axis=-1), args.repeat)
        t_l = best(lambda m=m, U=U: [m.simulate(U[:, i]) for i in range(b)], max(1, args.repeat // 3))
        ns = 1e9 / (b * N)
        print(f"{order:5d} {t_b * ns:10.1f} ns {t_s * ns:11.1f} ns {t_b / t_s:6.2f} {t_l * ns:14.1f} ns {t_l / t_b:8.1f}x")
        result(f"batch.order{order}_vs_sosfilt", t_b / t_s, peer="one batched scipy.signal.sosfilt, 1000 x 1000 samples",
               target="<= 1.5", unit="time ratio (CPU)", loop_over_batch=t_l / t_b, ns_per_sample=t_b * ns)
    # a sweep's models: one method over 50 periods, one batched call
    G = plant(6, rng)
    Ts = np.geomspace(0.002, 0.05, 50)
    models = [sd.discretize(G, T, "ab2") for T in Ts]
    u = np.ones(20_000)
    rb = simulate_batch(models, u)
    for i in (0, 25, 49):
        assert np.array_equal(rb.y[:, i], models[i].simulate(u).y)
    t_mb = best(lambda: simulate_batch(models, u), args.repeat)
    t_ml = best(lambda: [md.simulate(u) for md in models], max(1, args.repeat // 3))
    print(f"\n50 ab2 models (order 6, T = 2..50 ms) x 20,000 samples: simulate_batch {t_mb * 1e3:.1f} ms, "
          f"loop of simulate {t_ml * 1e3:.1f} ms, speed-up {t_ml / t_mb:.1f}x")
    result("batch.models_vs_loop", t_ml / t_mb, peer="a Python loop of simulate over 50 ab2 models",
           target="reported", unit="speed-up (CPU)")


if __name__ == "__main__":
    main()
