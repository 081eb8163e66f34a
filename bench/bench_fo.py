"""FO design of the seventh-order autopilot: sdpkit against scipy.optimize with
finite-difference gradients, side by side in one run.

    python bench/bench_fo.py                 # the timing comparison (ratio printed)
    python bench/bench_fo.py --optimizers    # also: every optimizer on the report's cases

The fit: the autopilot of the report (Figs. 1-11, 1-12) at T = 0.15708 s, a 7th-order
model (NZ = NP = 7, NCP = 4), poles inside r = e^{T Re(s)} of the slowest pole, the
default grid (20 points, 0.035..0.7 of the Nyquist frequency), the steady-state gain.

- ``sdpkit fo``: :func:`sdpkit.design.fo` as a user calls it (multi-start search, analytic
  gradients, compiled error kernel; the default optimizer ``"lbfgsbjit"``, the compiled
  projected L-BFGS, for the search and scipy's L-BFGS-B (then trf) for the polish).
- headline: against ``scipy.optimize.minimize(method="L-BFGS-B", jac="2-point")`` on the
  same compiled E from exactly the starts of that fo run (its random starts and hops,
  recorded), the same bounds and tolerances: time ratio and both best costs.
- ``fo, optimizer="lbfgsb"``: the previous default (scipy L-BFGS-B for every local run).
- ``same starts, analytic``: L-BFGS-B with the analytic gradient from the same N
  starting points as the baseline (the informed one and N-1 random ones).
- ``scipy, finite differences``: ``scipy.optimize.minimize(method="L-BFGS-B")`` with
  ``jac="2-point"`` on the same objective E (the same compiled evaluation, value only),
  the same bounds, the same N starts and the same tolerances; and the same with E
  evaluated in NumPy (what a plain scipy script would do).
- ``fo search with FD gradients``: the whole :func:`fo` search with its analytic gradient
  replaced by scipy's 2-point differences of the same compiled E.

Each configuration runs ``--repeat`` times; the best time is reported. BLAS runs on one
thread throughout (as inside :func:`fo`).
"""
# run_all: quick --repeat 1 --starts 4 --headline-only
# run_all: full
# run_all: issue #3


from __future__ import annotations

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import argparse
import math
import time

import numpy as np
import scipy.optimize as so

import sdpkit as sd
from sdpkit.design import fo
from sdpkit.design.cascade import Cascade, steady_state_target
from sdpkit.design.fo import _fit_numerator, _informed_poles, _Objective, default_pole_radius, frequency_grid

AP_NUM = [11832.9, 17970.9, 11923.2, 3719.74, 358.72, 32.0]
AP_DEN = [4351.82, 19049.1, 23363.8, 10433.1, 2461.6, 340.468, 26.4889, 1.0]
T = 0.15708


def problem():
    s = sd.tf(AP_NUM, AP_DEN, ascending=True)
    m, S, _ = steady_state_target(s, T)
    r = default_pole_radius(s, T)
    c = Cascade(7, 7, 4, radius=r, integrators=m, steady_state=S)
    w = frequency_grid(None, T)
    H = s.freqresp(w)
    obj = _Objective(c, w, H, np.ones_like(w), T)
    return s, c, obj


def starts(s, c, obj, n, seed=0):
    rng = np.random.default_rng(seed)
    x = [_fit_numerator(c, c.from_roots(np.zeros(c.n_free_zeros), _informed_poles(c, s, T, np.zeros(0)),
                                        margin=1e-3), obj, False)]
    while len(x) < n:
        x.append(_fit_numerator(c, c.random(rng), obj, False))
    obj.scale = 1.0 / obj.cost(x[0])
    return x


def multistart(obj, c, x0s, analytic: bool):
    best, nfev, nit = math.inf, 0, 0
    opts = {"maxiter": 1000, "gtol": 1e-10, "ftol": 1e-14, "maxcor": 20}
    for x0 in x0s:
        if analytic:
            res = so.minimize(obj, x0, jac=True, method="L-BFGS-B", bounds=c.bounds, options=opts)
        else:
            res = so.minimize(lambda x: obj.cost(x) * obj.scale, x0, jac="2-point", method="L-BFGS-B",
                              bounds=c.bounds, options=opts)
        E = obj.cost(c.clip(res.x))
        best = min(best, E)
        nfev += res.nfev
        nit += res.nit
    return best, nfev, nit


def numpy_cost(obj, x):
    """E by the NumPy evaluation of the cascade (what a plain scipy user would write)."""
    e = obj.grid.evaluate(x) - obj.H
    E = float(np.sum(obj.v * (e.real**2 + e.imag**2)))
    return E if math.isfinite(E) else math.inf


def multistart_fd_numpy(obj, c, x0s):
    best, nfev, nit = math.inf, 0, 0
    opts = {"maxiter": 1000, "gtol": 1e-10, "ftol": 1e-14, "maxcor": 20}
    for x0 in x0s:
        res = so.minimize(lambda x: numpy_cost(obj, x) * obj.scale, x0, jac="2-point", method="L-BFGS-B",
                          bounds=c.bounds, options=opts)
        best = min(best, obj.cost(c.clip(res.x)))
        nfev += res.nfev
        nit += res.nit
    return best, nfev, nit


class _FDGradient:
    """Swap the analytic gradient of fo's objective for scipy's 2-point finite differences
    (``scipy.optimize.approx_derivative``, the rule behind ``jac="2-point"``) on the same
    compiled value: the whole fo search, with FD gradients."""

    def __enter__(self):
        from scipy.optimize._numdiff import approx_derivative

        self.orig = _Objective.__call__

        def call(obj, theta):
            obj.nfev += 1
            f0 = obj.cost(theta) * obj.scale
            if not math.isfinite(f0):
                return math.inf, np.zeros(len(theta))
            lo = np.where(np.isfinite(obj.cascade.lower), obj.cascade.lower, -np.inf)
            hi = np.where(np.isfinite(obj.cascade.upper), obj.cascade.upper, np.inf)
            g = approx_derivative(lambda x: obj.cost(x) * obj.scale, theta, method="2-point", f0=f0,
                                  bounds=(lo, hi))
            obj.nfev += len(theta)
            return f0, g

        _Objective.__call__ = call
        return self

    def __exit__(self, *exc):
        _Objective.__call__ = self.orig


def fo_fd(s):
    # the scipy optimizer, so that the gradient goes through the (patched) Python call
    with _FDGradient():
        return fo(s, T, 7, 7, 4, optimizer="lbfgsb")


def fo_starts(s):
    """The starting points of the local runs of ``fo(s, T, 7, 7, 4)`` (defaults: starts,
    hops and the continued search, in order), recorded from one run; the polish left out."""
    import importlib

    fo_mod = importlib.import_module("sdpkit.design.fo")
    orig = fo_mod.minimize
    seen = []

    def recording(fun, x0, *a, **k):
        seen.append(np.array(x0, float))
        return orig(fun, x0, *a, **k)

    fo_mod.minimize = recording
    try:
        res = fo(s, T, 7, 7, 4)
    finally:
        fo_mod.minimize = orig
    return seen[: len(res.start_costs)], res


def timed(fn, repeat):
    out, best = None, math.inf
    for _ in range(repeat):
        t0 = time.perf_counter()
        out = fn()
        best = min(best, time.perf_counter() - t0)
    return best, out


def bench_autopilot(n_starts: int, repeat: int, headline_only: bool = False) -> None:
    s, c, obj = problem()
    fo(s, T, 7, 7, 4, starts=1, hops=0, max_starts=1)   # compile and warm up
    fo(s, T, 7, 7, 4, starts=1, hops=0, max_starts=1, optimizer="lbfgsb")
    x0s = starts(s, c, obj, n_starts)
    fo_x0s, res0 = fo_starts(s)
    t_fo, res = timed(lambda: fo(s, T, 7, 7, 4), repeat)
    assert res.cost == res0.cost
    obj.scale = 1.0 / obj.cost(fo_x0s[0])
    t_fos, (E_fos, nf_fos, it_fos) = timed(lambda: multistart(obj, c, fo_x0s, False), repeat)
    nrun = len(fo_x0s)
    print(f"autopilot, 7th-order FO model (NZ = NP = 7, NCP = 4, {c.n_params} parameters), T = {T} s, "
          f"r = {c.radius:.6f}, {obj.H.size}-point grid; best of {repeat} runs")
    print(f"\nheadline: the default fo (optimizer={res.optimizer!r}) against scipy.optimize L-BFGS-B with "
          f"2-point FD gradients\non the same compiled E from the same {nrun} starts (fo's starts and hops, "
          "recorded), same bounds and tolerances")
    print(f"{'configuration':40s} {'time (s)':>9s} {'best E':>16s} {'evaluations':>12s}")
    print(f"{'sdpkit fo, default (lbfgsbjit)':40s} {t_fo:9.3f} {res.cost:16.10e} {res.evaluations:12d}"
          f"  ({nrun} local runs + polish)")
    print(f"{'scipy L-BFGS-B 2-point FD, same starts':40s} {t_fos:9.3f} {E_fos:16.10e} {nf_fos:12d}"
          f"  ({nrun} local runs)")
    result("fo.vs_scipy_fd", t_fos / t_fo, peer="scipy L-BFGS-B, 2-point FD gradients, same starts", target=">= 10",
           unit="speed-up", sdpkit_s=t_fo, peer_s=t_fos, cost_ratio=res.cost / E_fos)
    print(f"  ratio: {t_fos / t_fo:.1f}x faster; E(fo) / E(scipy FD) = {res.cost / E_fos:.6f} "
          f"({'equal or lower' if res.cost <= E_fos else 'HIGHER'})")
    if headline_only:
        return
    t_old, res_old = timed(lambda: fo(s, T, 7, 7, 4, optimizer="lbfgsb"), repeat)
    obj.scale = 1.0 / obj.cost(x0s[0])
    t_an, (E_an, nf_an, it_an) = timed(lambda: multistart(obj, c, x0s, True), repeat)
    t_fd, (E_fd, nf_fd, it_fd) = timed(lambda: multistart(obj, c, x0s, False), repeat)
    t_np, (E_np, nf_np, it_np) = timed(lambda: multistart_fd_numpy(obj, c, x0s), repeat)
    t_fofd, res_fd = timed(lambda: fo_fd(s), repeat)
    print(f"{'sdpkit fo, optimizer=lbfgsb (previous)':40s} {t_old:9.3f} {res_old.cost:16.10e} "
          f"{res_old.evaluations:12d}  ({len(res_old.start_costs)} local runs + polish)")
    print(f"  default vs lbfgsb: {t_old / t_fo:.1f}x faster; E(default) / E(lbfgsb) - 1 = "
          f"{res.cost / res_old.cost - 1:.2e}")
    print(f"\n{'configuration':34s} {'time (s)':>9s} {'best E':>13s} {'evaluations':>12s} {'iterations':>11s}")
    print(f"{'sdpkit fo (default search)':34s} {t_fo:9.3f} {res.cost:13.6e} {res.evaluations:12d} "
          f"{res.iterations:11d}  ({len(res.start_costs)} local runs)")
    print(f"{'same %d starts, analytic gradient' % n_starts:34s} {t_an:9.3f} {E_an:13.6e} {nf_an:12d} {it_an:11d}")
    print(f"{'same %d starts, scipy 2-point FD' % n_starts:34s} {t_fd:9.3f} {E_fd:13.6e} {nf_fd:12d} {it_fd:11d}")
    print(f"{'same %d starts, 2-point FD, NumPy E' % n_starts:34s} {t_np:9.3f} {E_np:13.6e} {nf_np:12d} {it_np:11d}")
    print(f"{'fo search (lbfgsb), 2-point FD grads':34s} {t_fofd:9.3f} {res_fd.cost:13.6e} {res_fd.evaluations:12d} "
          f"{res_fd.iterations:11d}  ({len(res_fd.start_costs)} local runs)")
    print("ratios (time of the FD configuration / time of the analytic one; cost ratio analytic/FD):")
    print(f"  same {n_starts} starts, scipy analytic vs FD: {t_fd / t_an:6.1f}x   E ratio {E_an / E_fd:.4f}")
    print(f"  same {n_starts} starts, NumPy E FD:           {t_np / t_an:6.1f}x   E ratio {E_an / E_np:.4f}")
    print(f"  default fo vs fo search with FD grads: {t_fofd / t_fo:6.1f}x   E ratio {res.cost / res_fd.cost:.4f}")


def bench_optimizers(repeat: int) -> None:
    lag = sd.tf([1.0], [1.0, 1.0])
    ap = sd.tf(AP_NUM, AP_DEN, ascending=True)
    cases = [("1/(s+1), order 2, r=0.9", lag, math.pi / 10, dict(zeros=2, poles=2, pole_radius=0.9, grid="0.35:7:20")),
             ("1/(s+1), order 2, r=0.999", lag, math.pi / 10,
              dict(zeros=2, poles=2, pole_radius=0.999, grid="0.35:7:20")),
             ("autopilot, order 7", ap, T, dict(zeros=7, poles=7, complex_poles=4))]
    print("\noptimizer comparison: fo(...) with the same search (seed 0), per optimizer; best time of "
          f"{repeat}")
    print(f"{'case':28s} {'optimizer':10s} {'time (s)':>9s} {'E':>14s} {'evaluations':>12s} {'iterations':>11s} "
          f"{'local runs':>10s} converged")
    for label, sys_, Td, kw in cases:
        for opt in ("lbfgsbjit", "lbfgsb", "dfp", "bfgs", "slsqp", "trf"):
            t, r = timed(lambda: fo(sys_, Td, optimizer=opt, **kw), repeat)
            print(f"{label:28s} {opt:10s} {t:9.3f} {r.cost:14.8e} {r.evaluations:12d} {r.iterations:11d} "
                  f"{len(r.start_costs):10d} {r.converged}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--starts", type=int, default=8, help="starts of the side-by-side multi-start (default 8)")
    ap.add_argument("--repeat", type=int, default=3, help="repetitions, best time kept (default 3)")
    ap.add_argument("--optimizers", action="store_true", help="also compare the optimizers on the report's cases")
    ap.add_argument("--headline-only", action="store_true",
                    help="only the headline (default fo against scipy FD from the same starts: the #3 target)")
    a = ap.parse_args()
    from threadpoolctl import threadpool_limits

    # one BLAS thread for every configuration (fo does this itself; the scipy loops make
    # thousands of tiny BLAS calls that multithreaded OpenBLAS slows down several times)
    threadpool_limits(1, user_api="blas")
    bench_autopilot(a.starts, a.repeat, a.headline_only)
    if a.optimizers:
        bench_optimizers(max(1, a.repeat - 2))


if __name__ == "__main__":
    main()
