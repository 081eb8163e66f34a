"""A 1,000-point envelope sweep: serial against local worker processes (ratio printed).

    PYTHONPATH=src python3 bench/bench_envelope.py --points 1000 --workers 2

The pendulum of examples/pendulum_model.toml trimmed on a grid of angles x lengths, each point
linearized and swept over 4 methods x 4 periods (step input, mse and max). Both runs compute the
same study; the script checks that the records are identical and prints both times and the ratio.
The worker pool is started (and its workers warmed on one point each) before the timed run, as
a long-lived pool or a Dask cluster would be. Report the machine's load with the numbers.
"""
# run_all: quick --points 100
# run_all: full
# run_all: issue #16


from __future__ import annotations

import argparse
import math
import os
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--points", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    warnings.simplefilter("ignore")
    from sdpkit.envelope import envelope_study, grid_points
    from sdpkit.executor import executor_session
    from sdpkit.nonlinear import load_model

    model = load_model(ROOT / "examples" / "pendulum_model.toml")
    n_l = max(1, int(round(math.sqrt(a.points / 1.6))))
    n_th = max(1, a.points // n_l)
    thetas = [-1.2 + 2.4 * i / max(1, n_th - 1) for i in range(n_th)]
    lengths = [0.3 + 1.2 * j / max(1, n_l - 1) for j in range(n_l)]
    pts = grid_points({"theta": thetas, "l": lengths})
    kw = dict(outputs=["theta"], methods=["zoh", "tustin", "ab-2", "rk-4"], periods=[0.01, 0.02, 0.05, 0.1],
              inputs=[{"kind": "step", "amplitude": 0.01}], indices=["mse", "max"], t_final=5.0)
    envelope_study(model, pts[:2], executor="serial", **kw)  # compile and warm this process
    t0 = time.perf_counter()
    serial = envelope_study(model, pts, executor="serial", **kw)
    t_serial = time.perf_counter() - t0
    with executor_session("processes", a.workers) as pool:
        envelope_study(model, pts[:a.workers * 2], executor=pool, **kw)  # start and warm the workers
        t0 = time.perf_counter()
        par = envelope_study(model, pts, executor=pool, **kw)
        t_par = time.perf_counter() - t0
    same = par.records == serial.records and par.worst == serial.worst
    load = os.getloadavg()
    print(f"points: {len(pts)} ({len(serial.records)} records), cores: {os.cpu_count()}, "
          f"load average {load[0]:.1f} {load[1]:.1f} {load[2]:.1f}")
    print(f"serial:            {t_serial:8.2f} s ({1e3 * t_serial / len(pts):.1f} ms/point)")
    print(f"{a.workers} local processes: {t_par:8.2f} s ({1e3 * t_par / len(pts):.1f} ms/point)")
    print(f"ratio serial / processes: {t_serial / t_par:.2f}x; results identical: {same}")
    from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

    # issue #16: "a 1,000-point envelope sweep serial against 2 local workers, ratio reported"
    result("envelope.serial_over_processes", t_serial / t_par, peer=f"the same sweep serial ({len(pts)} points)",
           target="reported", unit=f"speed-up with {a.workers} local processes (wall)", workers=a.workers,
           points=len(pts), identical=bool(same))


if __name__ == "__main__":
    main()
