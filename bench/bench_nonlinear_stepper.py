"""The nonlinear frame-by-frame stepper against the ways to get the same frames otherwise.

    python bench/bench_nonlinear_stepper.py [--frames 2000] [--method ab3]

On the report's aircraft (examples/aircraft_model.toml, maneuver one, T = 0.05 s) the same
frames three ways, each checked equal bit for bit:

- ``stepper``: ``model.stepper(method, T).step(u)`` once per frame (the compiled loop
  advanced one frame at a time);
- ``simulate per frame``: ``simulate(..., u=u[k:k+1], state=...)`` once per frame (the
  per-frame continuation a stepper built on ``simulate`` would make);
- ``simulate whole``: one ``simulate`` over all frames (the floor).

Prints microseconds per frame and the ratios. Timings share a loaded 2-core machine.
"""
# run_all: quick
# run_all: full
# run_all: issue #10


from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from sdpkit.nonlinear import load_model, simulate

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=2000)
    ap.add_argument("--method", default="ab3")
    args = ap.parse_args()
    model = load_model(ROOT / "examples" / "aircraft_model.toml")
    T = 0.05
    whole = simulate(model, args.method, T, "one")
    U = whole.U[:-1][: args.frames]
    n = U.shape[0]
    ref = simulate(model, args.method, T, u=U)  # compile
    st = model.stepper(args.method, T)
    st.step(U[0])
    st.reset()

    t0 = time.perf_counter()
    xs = [st.step(U[k]) for k in range(n)]
    t_step = time.perf_counter() - t0

    t0 = time.perf_counter()
    s, ys = None, []
    for k in range(n):
        r = simulate(model, args.method, T, u=U[k:k + 1], state=s)
        s = r.final_state
        ys.append(r.X[-1])
    t_sim1 = time.perf_counter() - t0

    t0 = time.perf_counter()
    ref = simulate(model, args.method, T, u=U)
    t_whole = time.perf_counter() - t0

    assert np.array_equal(np.array(xs), ref.X[1:]) and np.array_equal(np.array(ys), ref.X[1:])
    us = 1e6 / n
    print(f"aircraft, {args.method}, {n} frames (machine shared by other work)")
    print(f"stepper            {t_step * us:9.2f} us/frame")
    print(f"simulate per frame {t_sim1 * us:9.2f} us/frame")
    print(f"simulate whole     {t_whole * us:9.2f} us/frame")
    from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

    result("nonlinear.stepper_vs_simulate_per_frame", t_sim1 / t_step, peer="nonlinear simulate called once per frame",
           target="reported", unit="speed-up per frame (wall)", stepper_over_whole_run=t_step / t_whole, frames=n)


if __name__ == "__main__":
    main()
