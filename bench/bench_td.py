"""Time-domain design benchmark: the min-max design as a linear program against the same
design as a general nonlinear program, side by side, printing the ratio.

The problem: the spec's fourth-order system (num ascending 2.5, 5.5, 1; den ascending
2.5, 5, 9.5, 5, 1), poles mapped exactly (z = exp(sT), NZ = NP = 4), the min-max error
of the response to sin(t) over a 2000-sample horizon (T = 0.05 s, 0..99.95 s). Both
solvers get the identical data (:func:`sdpkit.design.td.linear_problem`): HiGHS on the
LP ``min eta s.t. -eta <= P g - r <= eta, gain rule`` against SLSQP on the same epigraph
form (eqs. 1-16, 1-17) as a general nonlinear program (analytic constraint Jacobian).

Run: ``python3 bench/bench_td.py``. Each timing is the best of a few repeats after a
warm-up.
"""
# run_all: quick
# run_all: full
# run_all: issue #4


from __future__ import annotations

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import time

import sdpkit as sd
from sdpkit.design._td_solve import epigraph_nlp, solve_linear
from sdpkit.design.td import linear_problem, td_model


def best(f, repeat=3):
    out = f()
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return min(ts), out


def main() -> None:
    system = sd.tf([2.5, 5.5, 1.0], [2.5, 5.0, 9.5, 5.0, 1.0], ascending=True)
    T, N = 0.05, 2000
    t_final = (N - 1) * T
    s = sd.sine(1.0, 1.0)
    prob = linear_problem(system, T, inputs=[s], t_final=t_final)
    M, p = prob.P.shape
    print(f"min-max design, fourth-order system, poles mapped, input {s.label}: {M} samples, {p} free coefficients")
    t_lp, lp = best(lambda: solve_linear(prob.P, prob.r, "minmax", prob.eq))
    t_nl, nl = best(lambda: epigraph_nlp(prob.P, prob.r, prob.eq, maxiter=2000), repeat=1)
    t_all, d = best(lambda: td_model(system, T, inputs=[s], exact_poles=True, t_final=t_final))
    print(f"  LP  (HiGHS)              : {t_lp * 1e3:9.1f} ms   max |e| (scaled) = {lp.value:.10e}")
    print(f"  NLP (SLSQP, epigraph)    : {t_nl * 1e3:9.1f} ms   max |e| (scaled) = {nl.value:.10e}   [{nl.solver}]")
    print(f"  ratio NLP / LP           : {t_nl / t_lp:9.1f} x")
    print(f"  NLP objective / LP       : {nl.value / lp.value:.9f}")
    # issue #4 asks for this ratio printed and reported; issue #17 moves the 10x target to
    # where the horizon matters (bench_td_lp.py: 20,000 and 200,000 samples)
    result("td.lp_vs_slsqp_2000", t_nl / t_lp, peer="SLSQP on the epigraph form, 2000 samples", target="reported",
           unit="speed-up", sdpkit_s=t_lp, peer_s=t_nl, objective_ratio=nl.value / lp.value)
    print(f"  whole td_model (references, LP, model, evaluation): {t_all * 1e3:.1f} ms; "
          f"max error of the model, simulated: {d.max_error:.6e}")


if __name__ == "__main__":
    main()
