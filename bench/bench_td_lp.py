"""The min-max design where the horizon matters: LP against SLSQP at 20,000 and 200,000
samples and 5 to 20 free coefficients, side by side, printing the ratios and both optima.

Problems (poles mapped exactly, ``sdpkit.design.td.linear_problem``): a random stable
system of order n (seeded) with NZ = n - 1 .. 2n - 1 free numerator coefficients, the
response to sin(t) sampled over the horizon. sdpkit's LP (centred at the least-squares
solution, constraints generated from a subset of samples; ``_td_solve.solve_linear``)
against SLSQP on the epigraph form (``_td_solve.epigraph_nlp``, the same data). The
optimum of each is printed: the LP's must be no worse than SLSQP's.

Run: ``python3 bench/bench_td_lp.py`` (quick: 20,000 samples x 5 and 10 coefficients,
200,000 x 5; about a minute of CPU) or ``--full`` (every row: 20,000 and 200,000 samples x
5, 10 and 20 coefficients; SLSQP at 200,000 x 20 takes many minutes). ``--samples N`` and
``--free K`` keep the rows of N samples / K free coefficients; ``--slsqp-cap S`` stops
SLSQP after S CPU seconds (the ratio is then a lower bound, marked ``>=``). CPU time, best
of one or two runs. Prints ``RESULT`` lines for bench/run_all.py.
"""

# run_all: quick
# run_all: full --full
# run_all: issue #4, #17
# run_all: timeout 3600


from __future__ import annotations

import argparse
import signal
import time
import warnings

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import numpy as np

import sdpkit as sd
from sdpkit.design._td_solve import epigraph_nlp, solve_linear
from sdpkit.design.td import linear_problem


def cpu(f, repeat=1):
    best, out = float("inf"), None
    for _ in range(repeat):
        t0 = time.process_time()
        out = f()
        best = min(best, time.process_time() - t0)
    return best, out


class _Capped(Exception):
    pass


def capped(f, cap: float):
    """``(cpu seconds, f() or None)``: None when f ran past ``cap`` CPU seconds (SIGPROF)."""
    def stop(signum, frame):
        raise _Capped

    old = signal.signal(signal.SIGPROF, stop)
    signal.setitimer(signal.ITIMER_PROF, cap)
    t0 = time.process_time()
    try:
        out = f()
    except _Capped:
        out = None
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.signal(signal.SIGPROF, old)
    return time.process_time() - t0, out


def system(n: int, rng) -> sd.LTISystem:
    poles: list[complex] = []
    while len(poles) < n:
        if n - len(poles) >= 2:
            w, z = rng.uniform(0.5, 3), rng.uniform(0.2, 0.8)
            poles += [complex(-z * w, w * np.sqrt(1 - z * z)), complex(-z * w, -w * np.sqrt(1 - z * z))]
        else:
            poles.append(complex(-rng.uniform(0.5, 3)))
    G = sd.zpk(list(-rng.uniform(0.5, 4, max(n - 2, 0))), poles, 1.0)
    return sd.zpk(G.zeros, poles, 1.0 / G.dc_gain())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="every row (20,000 and 200,000 samples x 5, 10, 20 coefficients)")
    ap.add_argument("--samples", type=int, default=None, help="only the rows of this many samples")
    ap.add_argument("--free", type=int, default=None, help="only the rows of this many free coefficients")
    ap.add_argument("--slsqp-cap", type=float, default=3600.0, help="CPU seconds after which SLSQP is stopped")
    args = ap.parse_args()
    from threadpoolctl import threadpool_limits

    threadpool_limits(1)
    rng = np.random.default_rng(7)
    # every row's system is drawn in this order whatever runs, so a row is the same problem
    # in the quick run, the full run and with --samples
    cases = [(20_000, 5), (20_000, 10), (20_000, 20), (200_000, 5), (200_000, 10), (200_000, 20)]
    quick = {(20_000, 5), (20_000, 10), (200_000, 5)}
    print(f"{'samples':>8} {'free':>5} {'LP s':>8} {'SLSQP s':>9} {'ratio':>7} {'LP max|e|':>13} {'SLSQP max|e|':>13}")
    for N, free in cases:
        n = max(2, (free + 1) // 2)
        G = system(n, rng)  # drawn for every row (see above)
        if ((not args.full and (N, free) not in quick) or (args.samples is not None and N != args.samples)
                or (args.free is not None and free != args.free)):
            continue
        T = 100.0 / N
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            prob = linear_problem(G, T, zeros=free - 1, inputs=[sd.sine(1.0, 1.0)], t_final=(N - 1) * T)
        t_lp, lp = cpu(lambda prob=prob: solve_linear(prob.P, prob.r, "minmax", prob.eq), 2)
        t_nl, nl = capped(lambda prob=prob: epigraph_nlp(prob.P, prob.r, prob.eq, maxiter=3000), args.slsqp_cap)
        if nl is None:  # stopped at the cap: SLSQP's time (and the ratio) is a lower bound
            print(f"{N:8d} {prob.P.shape[1]:5d} {t_lp:8.3f} {'>=' + format(t_nl, '.0f'):>9} {'>=' + format(t_nl / t_lp, '.0f'):>7} "
                  f"{lp.value:13.6e} {'(stopped)':>13}")
            result(f"td_lp.{N}_{prob.P.shape[1]}", t_nl / t_lp, peer=f"SLSQP on the epigraph form, {N} samples",
                   target=">= 10", unit="speed-up (CPU), lower bound: SLSQP stopped at the cap", lp_value=lp.value,
                   slsqp_value=None, lower_bound=True)
            continue
        print(f"{N:8d} {prob.P.shape[1]:5d} {t_lp:8.3f} {t_nl:9.3f} {t_nl / t_lp:7.1f} {lp.value:13.6e} {nl.value:13.6e}")
        # no worse than SLSQP, up to rounding of the fit (1e4 eps of the targets)
        ok = lp.value <= nl.value * (1 + 1e-9) + 1e4 * np.finfo(float).eps * float(np.max(np.abs(prob.r)))
        if not ok:
            print(f"   LP optimum WORSE than SLSQP's by {lp.value - nl.value:.3e}")
        result(f"td_lp.{N}_{prob.P.shape[1]}", t_nl / t_lp, peer=f"SLSQP on the epigraph form, {N} samples",
               target=">= 10", unit="speed-up (CPU)", lp_value=lp.value, slsqp_value=nl.value, lp_no_worse=bool(ok))


if __name__ == "__main__":
    main()
