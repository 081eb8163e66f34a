"""The nonlinear frame-by-frame stepper against the ways to get the same frames otherwise.

    python bench/bench_nonlinear_stepper.py [--frames 2000] [--method ab3]

On the report's aircraft (examples/aircraft_model.toml, maneuver one, T = 0.05 s) the same
frames three ways, each checked equal bit for bit:

- ``stepper``: ``model.stepper(method, T).step(u)`` once per frame (the compiled loop
  advanced one frame at a time);
- ``simulate per frame``: ``simulate(..., u=u[k:k+1], state=...)`` once per frame (the
  per-frame continuation a stepper built on ``simulate`` would make);
- ``simulate whole``: one ``simulate`` over all frames (the floor).

Then the stepper's per-frame cost against a peer: the same frames by RK4 in a plain
numpy loop, one frame per iteration, calling the model's compiled right-hand side
(``model.kernels.k_eval``, the cheapest call of it there is) with the tableau's
operations in the stepper's order (checked equal to 1e-12 relative): what a user
writes without the stepper. Prints microseconds per frame and the ratio (peer over
stepper). Timings share a loaded 2-core machine.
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

    t_rk, t_np, err = rk4_vs_numpy(model, T, U)
    print(f"rk4: stepper {t_rk * us:9.2f} us/frame, numpy per-step loop {t_np * us:9.2f} us/frame "
          f"(ratio {t_np / t_rk:.1f}; max relative difference {err:.1e})")
    result("nonlinear.stepper_vs_numpy_rk4_per_frame", t_np / t_rk, peer="a plain numpy RK4 loop, one frame per step",
           target="reported", unit="speed-up per frame (wall)", stepper_us_per_frame=t_rk * 1e6 / n,
           numpy_us_per_frame=t_np * 1e6 / n, frames=n)

    result("nonlinear.stepper_vs_simulate_per_frame", t_sim1 / t_step, peer="nonlinear simulate called once per frame",
           target="reported", unit="speed-up per frame (wall)", stepper_over_whole_run=t_step / t_whole, frames=n)


def rk4_vs_numpy(model, T: float, U: np.ndarray) -> tuple[float, float, float]:
    """Seconds for the frames of ``U`` by the RK4 stepper and by a numpy RK4 loop (best of 3)."""
    f = model.kernels.k_eval
    P = np.ascontiguousarray(model.parameter_vector, dtype=float)
    x0 = np.array(model.initial, dtype=float)
    st = model.stepper("rk4", T)
    st.step(U[0])
    f(x0, U[0], P)
    t_st = t_np = np.inf
    for _ in range(3):
        st.reset()
        t0 = time.perf_counter()
        xs = [st.step(U[k]) for k in range(U.shape[0])]
        t_st = min(t_st, time.perf_counter() - t0)
        t0 = time.perf_counter()
        x, ys = x0, []
        for k in range(U.shape[0]):
            u = U[k]
            k1 = f(x, u, P)
            k2 = f(x + T * (0.5 * k1), u, P)
            k3 = f(x + T * (0.5 * k2), u, P)
            k4 = f(x + T * (1.0 * k3), u, P)
            x = x + T * (1.0 * k1 + 2.0 * k2 + 2.0 * k3 + 1.0 * k4) / 6.0
            ys.append(x)
        t_np = min(t_np, time.perf_counter() - t0)
    a, b = np.array(xs), np.array(ys)
    err = float(np.max(np.abs(a - b) / np.maximum(np.abs(b), 1e-300)))
    assert np.allclose(a, b, rtol=1e-12, atol=0.0), err
    return t_st, t_np, err


if __name__ == "__main__":
    main()
