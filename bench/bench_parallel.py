"""Partitioned simulation of the 12-state 6-DOF aircraft: measured P = 2 speedup against P = 1,
against the serial simulator, and against the cost model's prediction.

    PYTHONPATH=src python3 bench/bench_parallel.py [--frames 20000] [--repeats 5]

For each method and coupling scheme, in one run: the serial loop of
:func:`sdpkit.nonlinear.simulate` (the peer: the model file's own compiled integrator), the
partitioned simulation on 1 worker thread (P = 1) and on 2 worker threads (P = 2, the automatic
partition), all native float64, best of ``--repeats``. The cost model is calibrated on this
machine (:func:`sdpkit.parallel._cost.calibrate`: time per weighted operation from the P = 1 run,
and the measured latency of one two-thread barrier) and its P = 2 prediction is printed beside
the measurement. The trajectories of the threaded runs are checked equal to the one-thread run.

On a machine shared with other jobs the threads wait for a core at every barrier: the measured
speedup then falls far below the prediction made with an idle-machine barrier latency, and the
calibrated latency shows it.
"""
# run_all: quick --frames 5000 --repeats 2
# run_all: full
# run_all: issue #12


from __future__ import annotations

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import argparse
import os
import time
from pathlib import Path

import numpy as np

from sdpkit.nonlinear import load_model
from sdpkit.nonlinear import simulate as nl_simulate
from sdpkit.nonlinear._inputs import Maneuver
from sdpkit.parallel import auto_partition, model_system, simulate
from sdpkit.parallel._cost import PROCESSORS, calibrate, predict

ROOT = Path(__file__).resolve().parents[1]


def best(f, repeats):
    out = None
    t = np.inf
    for _ in range(repeats):
        r, dt = f()
        if dt < t:
            t, out = dt, r
    return out, t


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--frames", type=int, default=20000)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--T", type=float, default=0.002)
    a = ap.parse_args()
    model = load_model(ROOT / "examples" / "aircraft6dof_model.toml")
    tf = a.frames * a.T
    system = model_system(model, "step", t_final=tf)
    man = model.maneuver("step")
    long_man = Maneuver("bench", tf, man.schedules)
    part2 = auto_partition(system, 2)
    print(f"machine: {os.cpu_count()} cores, load average {os.getloadavg()[0]:.2f}")
    print(f"system: {system.name}, {system.n} states, P = 2 blocks {part2.named(system.states)}")
    proc = calibrate(system, T=a.T, frames=a.frames, repeats=a.repeats)
    print(f"calibration: {proc.source}")
    print(f"{'method':6} {'scheme':12} {'serial us':>10} {'P=1 us':>8} {'P=2 us':>8} {'speedup':>8} "
          f"{'pred P=2 us':>11} {'pred speedup':>12} {'P=1/serial':>10} {'modern-core speedup':>19}")
    for meth, nl in (("ab2", "ab-2"), ("rk4", "rk-4")):
        nl_simulate(model, nl, a.T, long_man)

        def serial(nl=nl):
            t0 = time.perf_counter()
            nl_simulate(model, nl, a.T, long_man)
            return None, (time.perf_counter() - t0) / a.frames

        _, ts = best(serial, a.repeats)
        for scheme in ("synchronous", "pipelined"):
            def threaded(part, n, meth=meth, scheme=scheme):
                r = simulate(system, part, meth, a.T, scheme=scheme, format="native-float64", threads=n)
                return r, r.frame_s

            _, t1 = best(lambda: threaded(None, 1), a.repeats)
            r2, t2 = best(lambda: threaded(part2, 2), a.repeats)
            one = simulate(system, part2, meth, a.T, scheme=scheme, format="native-float64")
            assert r2.X.tobytes() == one.X.tobytes(), "threads differ from one thread"
            p1 = predict(system, auto_partition(system, 1), meth, scheme, proc, format="native-float64").frame_s
            p2 = predict(system, part2, meth, scheme, proc, format="native-float64").frame_s
            m1 = predict(system, auto_partition(system, 1), meth, scheme, PROCESSORS["modern-core"],
                         format="native-float64").frame_s
            m2 = predict(system, part2, meth, scheme, PROCESSORS["modern-core"], format="native-float64").frame_s
            result(f"parallel.{meth}.{scheme}.speedup_p2", t1 / t2, peer="P = 1 (one worker thread)", target="reported",
                   unit="speed-up", predicted=p1 / p2, serial_us=ts * 1e6, p1_us=t1 * 1e6, p2_us=t2 * 1e6)
            print(f"{meth:6} {scheme:12} {ts * 1e6:10.3f} {t1 * 1e6:8.3f} {t2 * 1e6:8.3f} {t1 / t2:8.3f} "
                  f"{p2 * 1e6:11.3f} {p1 / p2:12.3f} {t1 / ts:10.3f} {m1 / m2:19.3f}")


if __name__ == "__main__":
    main()
