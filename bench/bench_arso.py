"""ARSO against CMA-ES on the aircraft objective: evaluations and seconds to reach the same J.

    python bench/bench_arso.py [--terms 2 3] [--seeds 3] [--max-trials 60000]

For each number of coefficients and seed, on maneuver one at T = 0.5 s, from forward
difference ([1, 0, ...]):

1. ARSO with the report's vector criterion runs to its stop; "to reach" = its last
   success (its final J). CMA-ES (the ``cma`` package, same start, sigma0 = 0.1) is
   then asked for the same J in two senses:
   - "dominate": a point at least as good in every element (CMA-ES minimizes
     max_i J_i / J_arso_i until it is <= 1);
   - "sum": the same value of sum_i J_i / range_i.
2. ARSO with the scalarized criterion (sum_i J_i / range_i) and CMA-ES on that sum,
   each to the larger of the two final values (a value both reach).

Ratios are ARSO / CMA-ES (above 1: CMA-ES needs fewer). Seconds are wall time of the
searches alone (the objective is compiled before timing); all runs share this machine.

3. Trials per second (issue #5, target at least 50x): one ARSO trial (the operator loop
   over the whole maneuver and the RMS error vector J) as sdpkit runs it, against a
   straightforward per-step numpy implementation of the same trial (the model's right-hand
   side per step, the history as an array, ``x(k+1) = x(k) + T lam . F``), side by side;
   both J vectors are printed and must agree (1e-9 relative). CPU time, best of a few.
"""
# run_all: quick --terms 2 --seeds 1 --max-trials 5000 --max-evals 5000
# run_all: full
# run_all: issue #5, #17
# run_all: timeout 3600


from __future__ import annotations

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import argparse
import os
import platform
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def numpy_trial(model, U, R, T, lam, lo, hi):
    """The ARSO trial, per step in numpy: the "steady" (repeat) start-up, ``x(k+1) = x(k) +
    T sum_j lam_j f(k - j)``, stopped (J = inf) when a state leaves [lo, hi]; J = RMS error
    of each state over frames 1..n against the reference R."""
    lam = np.asarray(lam, dtype=float)
    n = R.shape[0] - 1
    X = np.empty_like(R)
    X[0] = model.initial
    F = np.tile(model.rhs(X[0], U[0]), (lam.size, 1))  # f(-j) = f(x(0), u(0))
    for k in range(n):
        if k:
            F[1:] = F[:-1].copy()
            F[0] = model.rhs(X[k], U[k])
        X[k + 1] = X[k] + T * (lam @ F)
        if not np.all((X[k + 1] >= lo) & (X[k + 1] <= hi)):
            return np.full(R.shape[1], np.inf)
    return np.sqrt(np.mean((X[1:] - R[1:]) ** 2, axis=0))


def trials_vs_numpy(obj, model) -> None:
    import time

    lam = np.array([1.5, -0.5])  # AB-2, a typical trial point
    U, R, T = obj._U, obj.reference.X, obj.T
    lo, hi = np.asarray(model.lower, float), np.asarray(model.upper, float)
    assert obj.start == "repeat", obj.start

    def best(f, reps, runs=3):
        t = float("inf")
        for _ in range(runs):
            t0 = time.process_time()
            for _ in range(reps):
                out = f()
            t = min(t, (time.process_time() - t0) / reps)
        return t, out

    t_sdp, J_sdp = best(lambda: obj(lam), 200)
    t_np, J_np = best(lambda: numpy_trial(model, U, R, T, lam, lo, hi), 2)
    agree = float(np.max(np.abs(J_sdp - J_np) / np.maximum(np.abs(J_np), 1e-300)))
    print(f"# one ARSO trial ({R.shape[0] - 1} frames, lambdas {lam.tolist()}): sdpkit {t_sdp * 1e6:.1f} us "
          f"({1 / t_sdp:.0f} trials/s), per-step numpy {t_np * 1e3:.2f} ms ({1 / t_np:.1f} trials/s), "
          f"ratio {t_np / t_sdp:.0f}x; J agree to {agree:.1e} relative")
    print(f"  J sdpkit {np.array2string(J_sdp, precision=6)}\n  J numpy  {np.array2string(J_np, precision=6)}")
    assert agree <= 1e-9, "the two trials disagree"
    result("arso.trials_per_second_vs_numpy", t_np / t_sdp, peer="a per-step numpy implementation of the same trial",
           target=">= 50", unit="trials per second, sdpkit / numpy (CPU)", sdpkit_us=t_sdp * 1e6, numpy_ms=t_np * 1e3,
           frames=int(R.shape[0] - 1), J_agree=agree)


def _last_success(res):
    s = np.nonzero(res.history.success)[0]
    i = int(s[-1]) if s.size else 0
    return i + 1, float(res.history.seconds[i])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--terms", type=int, nargs="+", default=[2, 3])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--max-trials", type=int, default=60000)
    ap.add_argument("--max-evals", type=int, default=20000, help="CMA-ES evaluation budget")
    args = ap.parse_args(argv)

    from sdpkit.nonlinear import (
        DEFAULT_ARSO_OPTIONS,
        OperatorObjective,
        arso,
        cmaes,
        evaluations_to_reach,
        load_model,
    )

    model = load_model(ROOT / "examples" / "light_aircraft_model.toml")  # the numbers in docs/nonlinear.md
    obj = OperatorObjective(model, "one", 0.5, start="steady")
    obj([1.0, 0.0])  # compile outside the timings
    trials_vs_numpy(obj, model)
    w = obj.weights
    opts = dict(DEFAULT_ARSO_OPTIONS, max_trials=args.max_trials)
    print(f"# ARSO vs CMA-ES, light aircraft maneuver 'one', T = 0.5 s; python {platform.python_version()}, "
          f"{os.cpu_count()} CPUs, ARSO {opts}")
    hdr = (f"{'k':>2} {'seed':>4} | {'ARSO evals':>10} {'s':>7} | {'CMA dominate':>12} {'s':>6} {'ratio':>7} | "
           f"{'CMA sum':>12} {'s':>6} {'ratio':>7} || {'ARSO-sc evals':>13} {'s':>6} | {'CMA evals':>12} {'s':>6} {'ratio':>7}")
    print(hdr)
    print("-" * len(hdr))
    ratios = {"dominate": [], "sum": [], "scalar": []}
    tratios = {"dominate": [], "sum": [], "scalar": []}
    for k in args.terms:
        x0 = np.zeros(k)
        x0[0] = 1.0
        for seed in range(args.seeds):
            a = arso(obj, x0, rng=seed, **opts)
            ae, at = _last_success(a)
            Jt = np.where(a.J > 0, a.J, np.inf)
            cd = cmaes(obj, x0, sigma0=0.1, rng=seed, weights=1.0 / Jt, scalarization="max", target=1.0,
                       max_evals=args.max_evals)
            de, dt = evaluations_to_reach(cd.best_f, cd.seconds, 1.0)
            cs = cmaes(obj, x0, sigma0=0.1, rng=seed, weights=w, max_evals=args.max_evals)
            se, st = evaluations_to_reach(cs.best_f, cs.seconds, float(np.sum(w * a.J)))
            # scalarized ARSO against CMA-ES on the same sum
            sa = arso(obj, x0, rng=seed, criterion="scalar", weights=w, **opts)
            target = max(sa.scalar, cs.f)
            sae, sat = evaluations_to_reach(sa.best_scalar_history(), sa.history.seconds, target)
            ce, ct = evaluations_to_reach(cs.best_f, cs.seconds, target)

            def fmt(e, t, base_e, base_t, key):
                if e is None:
                    return f"{'not reached':>12} {'':>6} {'':>7}"
                ratios[key].append(base_e / e)
                tratios[key].append(base_t / t if t > 0 else np.nan)
                return f"{e:>12d} {t:>6.3f} {base_e / e:>7.1f}"

            row = (f"{k:>2} {seed:>4} | {ae:>10d} {at:>7.3f} | {fmt(de, dt, ae, at, 'dominate')} | "
                   f"{fmt(se, st, ae, at, 'sum')} || {sae:>13d} {sat:>6.3f} | {fmt(ce, ct, sae, sat, 'scalar')}")
            print(row)
            print(f"      ARSO lambdas {np.round(a.x, 5).tolist()} ({a.successes} successes, {a.stop_reason}); "
                  f"CMA-ES dominating {np.round(cd.x, 5).tolist()}; CMA-ES sum optimum {np.round(cs.x, 5).tolist()} "
                  f"(sum {np.sum(cs.x):.5f}, J1 {cs.J[0]:.3g} ft)")
            sys.stdout.flush()
    print()
    for key, label in (("dominate", "vector ARSO vs CMA-ES reaching a dominating J"),
                       ("sum", "vector ARSO vs CMA-ES reaching the same sum(J/range)"),
                       ("scalar", "scalar ARSO vs CMA-ES on sum(J/range)")):
        r, t = np.array(ratios[key]), np.array(tratios[key])
        if r.size:
            print(f"median ratio ARSO/CMA-ES, {label}: evaluations {np.median(r):.1f}, time {np.nanmedian(t):.1f} "
                  f"({r.size} cases)")
            result(f"arso.vs_cmaes_{key}", float(np.median(r)), peer=f"CMA-ES (cma), {label}",
                   target="informative", unit="evaluations ARSO / CMA-ES (above 1: CMA-ES needs fewer)",
                   time_ratio=float(np.nanmedian(t)), cases=int(r.size))
    return 0


if __name__ == "__main__":
    sys.exit(main())
