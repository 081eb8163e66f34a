"""PNG rendering cost of an example report: this tree against a previous commit's code path.

    PYTHONPATH=src python3 bench/bench_figures.py [--example autopilot] [--base a7018f8] [--repeats 3]

The previous commit is unpacked with ``git archive`` into a temporary folder; every
measurement runs in a fresh interpreter (old and new interleaved, after one warm-up run of
each that fills the numba caches). Each run builds the report's sections
(``project_sections``) and renders every figure to PNG; it reports

- ``png_cpu``: CPU seconds inside PNG rendering (old: ``report._png``, i.e. savefig with
  constrained layout and ``bbox_inches="tight"``; new: ``_figrender.render_pngs`` serial);
- ``layout_cpu`` (new only): CPU seconds in ``_figstyle.finish`` (the one measurement pass,
  done while the sections are built), so ``png_cpu + layout_cpu`` is the new figure cost;
- ``total_cpu``: CPU seconds of sections + rendering;
- ``par_wall`` (new only): wall seconds of ``render_pngs(jobs=2)`` on the same figures.

Timings on a shared machine: the medians and the ratio are what to read.
"""
# run_all: quick --repeats 1
# run_all: full
# run_all: issue #15


from __future__ import annotations

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

CHILD = r"""
import json, sys, time
t0 = time.process_time()
from pathlib import Path
new = Path(sys.argv[2], "sdpkit", "_figrender.py").exists()
acc = {"png_cpu": 0.0, "layout_cpu": 0.0}
if new:
    import sdpkit._figstyle as fs
    _fin = fs.finish
    def finish(*a, **k):
        t = time.process_time(); r = _fin(*a, **k); acc["layout_cpu"] += time.process_time() - t; return r
    fs.finish = finish
from sdpkit.project import project_sections
title, secs = project_sections(sys.argv[1])
figs = {f.name: (f.build() if hasattr(f, "build") else f.figure) for s in secs for f in s.figures}  # the base has no builders
t = time.process_time()
if new:
    from sdpkit._figrender import render_pngs
    pngs = render_pngs(figs, jobs=1)
else:
    from sdpkit.report import _png
    pngs = {n: _png(f) for n, f in figs.items()}
acc["png_cpu"] = time.process_time() - t
acc["total_cpu"] = time.process_time() - t0
acc["figures"] = len(figs)
if new:
    w = time.perf_counter(); par = render_pngs(figs, jobs=2); acc["par_wall"] = time.perf_counter() - w
    acc["par_identical"] = par == pngs
print(json.dumps(acc))
"""


def run(src: Path, example: Path) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), MPLBACKEND="Agg")
    out = subprocess.run([sys.executable, "-c", CHILD, str(example), str(src)], env=env,
                         capture_output=True, text=True)
    if out.returncode:
        raise SystemExit(f"error: the run on {src} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--example", default="autopilot")
    ap.add_argument("--base", default="a7018f8", help="the previous commit (default: the end of session 2's base)")
    ap.add_argument("--repeats", type=int, default=3)
    a = ap.parse_args()
    if a.repeats < 1:
        print("error: --repeats must be >= 1", file=sys.stderr)
        return 2
    example = ROOT / "examples" / f"{a.example}.toml"
    if not example.exists():
        print(f"error: no example {example}", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory() as tmp:
        arc = subprocess.run(["git", "-C", str(ROOT), "archive", a.base, "src"], check=True, capture_output=True)
        subprocess.run(["tar", "-x", "-C", tmp], input=arc.stdout, check=True)
        old_src, new_src = Path(tmp) / "src", ROOT / "src"
        run(old_src, example), run(new_src, example)          # warm-up: numba caches
        res: dict[str, list[dict]] = {"old": [], "new": []}
        for _ in range(a.repeats):
            res["old"].append(run(old_src, example))
            res["new"].append(run(new_src, example))
    med = {k: {q: statistics.median(r[q] for r in v) for q in v[0] if isinstance(v[0][q], float)} for k, v in res.items()}
    o, n = med["old"], med["new"]
    print(f"{a.example}: {res['new'][0]['figures']} figures, {a.repeats} interleaved runs each, medians (CPU s)")
    print(f"  old {a.base}: png {o['png_cpu']:.2f}  total {o['total_cpu']:.2f}")
    print(f"  new tree : png {n['png_cpu']:.2f} + layout {n['layout_cpu']:.2f}  total {n['total_cpu']:.2f}"
          f"  (jobs=2 render wall {n['par_wall']:.2f} s, identical bytes: "
          f"{all(r['par_identical'] for r in res['new'])})")
    print(f"  ratio png old/new: {o['png_cpu'] / n['png_cpu']:.2f}x; figure cost old/(new png+layout): "
          f"{o['png_cpu'] / (n['png_cpu'] + n['layout_cpu']):.2f}x; total old/new {o['total_cpu'] / n['total_cpu']:.2f}x")
    result("figures.png_cpu_vs_base", o["png_cpu"] / (n["png_cpu"] + n["layout_cpu"]),
           peer=f"the figure path of {a.base} ({a.example} report)", target=">= 2", unit="speed-up (figure CPU)",
           total_ratio=o["total_cpu"] / n["total_cpu"], repeats=a.repeats)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
