"""End-to-end report speed: `sdp run examples/autopilot.toml` with the previous commit's
code path against this tree, side by side, and the ratio.

The previous code path is commit 7d2e6ee (the end of session 1), extracted with
``git archive`` into a temporary folder. Both sides run in fresh processes
(``python -m sdpkit.cli run <project> --out <tmp>``) with ``PYTHONPATH`` pointing at their
own ``src``; after one warm-up run each (numba's on-disk cache filled for both trees) the
runs are interleaved old, new, old, new, ... so a change in the machine's load hits both.
Printed: the median wall time and the median CPU time (user + system of the child and its
children, e.g. forked render processes) of each side, and old / new.

Run: ``python3 bench/bench_report.py [--repeats 5] [--project examples/autopilot.toml]
[--base 7d2e6ee]``. On a shared machine say what else was running next to the numbers.
"""
# run_all: quick --repeats 1
# run_all: full
# run_all: issue #15
# run_all: timeout 3600


from __future__ import annotations

import argparse
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _extract(base: str, dest: Path) -> Path:
    arch = subprocess.run(["git", "-C", str(ROOT), "archive", base, "src"], check=True, capture_output=True).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=arch, check=True)
    return dest / "src"


def _run(src: Path, project: Path, out: Path) -> tuple[float, float]:
    env = {**os.environ, "PYTHONPATH": str(src)}
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    p = subprocess.run([sys.executable, "-m", "sdpkit.cli", "run", str(project), "--out", str(out)],
                       cwd=str(ROOT), env=env, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if p.returncode != 0:
        raise SystemExit(f"run failed ({src}): {p.stderr.strip().splitlines()[-1:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--project", default="examples/autopilot.toml")
    ap.add_argument("--base", default="7d2e6ee", help="the previous commit (default: the end of session 1)")
    a = ap.parse_args(argv)
    if a.repeats < 1:
        ap.error("--repeats must be >= 1")
    project = (ROOT / a.project).resolve()
    with tempfile.TemporaryDirectory(prefix="sdpkit-bench-report-") as tmp:
        tmp_p = Path(tmp)
        old_src = _extract(a.base, tmp_p)
        new_src = ROOT / "src"
        sides = {"old": old_src, "new": new_src}
        for name, src in sides.items():  # warm-up: numba caches, imports
            _run(src, project, tmp_p / f"warm-{name}")
        res: dict[str, list[tuple[float, float]]] = {"old": [], "new": []}
        for k in range(a.repeats):
            for name, src in sides.items():
                res[name].append(_run(src, project, tmp_p / f"{name}-{k}"))
                print(f"  run {k + 1} {name}: wall {res[name][-1][0]:.2f} s, cpu {res[name][-1][1]:.2f} s", flush=True)
        med = {n: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v)) for n, v in res.items()}
        size = {n: (tmp_p / f"{n}-0" / "report.html").stat().st_size for n in sides}
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    print(f"project {a.project}, {a.repeats} interleaved runs each, load average {load:.1f}, {os.cpu_count()} CPUs")
    print(f"old ({a.base}): median wall {med['old'][0]:.2f} s, cpu {med['old'][1]:.2f} s, report.html {size['old']} bytes")
    print(f"new (this tree): median wall {med['new'][0]:.2f} s, cpu {med['new'][1]:.2f} s, report.html {size['new']} bytes")
    from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

    # issue #15: "the autopilot example, warm, at least 2x faster end to end than today"
    result("report.end_to_end", med["old"][0] / med["new"][0], peer=f"the same report from {a.base}'s code path",
           target=">= 2", unit="speed-up, wall (median of interleaved runs)", cpu_ratio=med["old"][1] / med["new"][1],
           project=str(a.project), repeats=a.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
