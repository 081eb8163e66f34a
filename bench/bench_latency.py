"""Latency of sdpkit from a user's shell: every measurement starts a fresh interpreter.

Measured (issue #17, targets in brackets):

- ``import sdpkit`` against ``import numpy`` (the peer: the floor any numpy package pays)
  [sdpkit at most 0.3 s beyond numpy];
- a whole ``sdp discretize --method tustin`` command, warm (bytecode and numba caches
  filled by an untimed first run) [< 0.6 s];
- ``sdp wordlength examples/short_period.toml``, warm [< 2.5 s];
- the first ``sdp run examples/autopilot.toml`` after installing: empty numba and sdpkit
  caches (``NUMBA_CACHE_DIR`` and ``SDPKIT_CACHE_DIR`` pointed at a new folder), then the
  same command warm [< 12 s].

Each is the median of ``--repeat`` runs, as wall-clock seconds and as CPU seconds of the
child (user + system, from ``resource.getrusage``): on a shared machine the wall time
includes waiting for a core, the CPU time does not. Run: ``python bench/bench_latency.py``
(``--quick`` skips the wordlength and run cases).

``--wordlength`` runs only the warm ``sdp wordlength`` case; with ``--baseline REV``, that
revision's warm run interleaved with this tree's (each with its own caches) and the ratio
of the medians (the host's speed drifts by 1.5x over minutes). ``--wordlength-cold`` runs
only the FIRST ``sdp wordlength examples/short_period.toml`` after installing (empty numba
and sdpkit caches, a new pair each run; about 30 s a run, so not in run_all's quick or full
variants), ``--repeat`` times; with ``--baseline REV`` the same command of that git revision
(``git archive`` of its ``src/`` into a temporary folder) runs interleaved with this tree
under the same conditions and the ratio this/baseline is printed (issue #17: the cold run
"not regressed by more than a few seconds" against 0a29548's 31 s). The baseline gets this
tree's ``sdpkit/_jitcache.py``: revisions before session 6 could hand the study's second
thread a half-imported loop module on a cold run (AttributeError); the fix changes no
compiled code.
"""
# run_all: quick --quick --repeat 3
# run_all: full
# run_all: issue #17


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

from _result import result  # bench/_result.py: the RESULT line of bench/run_all.py

ROOT = Path(__file__).resolve().parents[1]
SDP = [sys.executable, "-c", "import sys; from sdpkit.cli import main; sys.exit(main())"]


def timed(cmd: list[str], env: dict[str, str] | None = None, cwd: str | None = None) -> tuple[float, float]:
    """(wall s, child CPU s) of one run of ``cmd``; raises if it fails."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    r = subprocess.run(cmd, env=env, cwd=cwd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed ({r.returncode}): {r.stderr[-2000:]}")
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu


def median_of(cmd: list[str], repeat: int, env=None, cwd=None, warmup: bool = True) -> tuple[float, float]:
    if warmup:
        timed(cmd, env, cwd)
    runs = [timed(cmd, env, cwd) for _ in range(repeat)]
    return statistics.median(w for w, _ in runs), statistics.median(c for _, c in runs)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--quick", action="store_true", help="only the import and discretize cases")
    ap.add_argument("--wordlength", action="store_true",
                    help="only the warm sdp wordlength case, --repeat fresh processes (min/median/max printed)")
    ap.add_argument("--wordlength-cold", action="store_true",
                    help="only the first sdp wordlength with empty caches, --repeat runs (about 30 s each)")
    ap.add_argument("--baseline", default=None, metavar="REV",
                    help="with --wordlength or --wordlength-cold: a git revision run side by side (e.g. 0a29548)")
    args = ap.parse_args()
    if not 1 <= args.repeat <= 100:
        ap.error(f"--repeat must be 1..100 fresh processes, got {args.repeat}")
    if args.baseline is not None:
        if not (args.wordlength_cold or args.wordlength):
            ap.error("--baseline goes with --wordlength or --wordlength-cold")
        ok = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--verify", "--quiet", f"{args.baseline}^{{commit}}"],
                            capture_output=True).returncode == 0
        if not ok:
            ap.error(f"--baseline {args.baseline!r} is not a commit of this repository (e.g. 0a29548)")
    if args.wordlength_cold:
        wordlength_cold(args.repeat, args.baseline)
        return
    if args.wordlength:
        if args.baseline:
            wordlength_warm_vs(args.repeat, args.baseline)
        else:
            wordlength_only(args.repeat)
        return
    env = dict(os.environ)
    rows: list[tuple[str, float, float, str]] = []

    py = [sys.executable, "-c"]
    np_wall, np_cpu = median_of(py + ["import numpy"], args.repeat)
    sd_wall, sd_cpu = median_of(py + ["import sdpkit"], args.repeat)
    core_wall, core_cpu = median_of(py + ["import sdpkit; sdpkit.tf, sdpkit.discretize, sdpkit.reference"],
                                    args.repeat)
    rows.append(("import numpy (peer)", np_wall, np_cpu, ""))
    rows.append(("import sdpkit", sd_wall, sd_cpu, f"+{sd_wall - np_wall:.3f} s over numpy (target <= 0.3)"))
    rows.append(("import sdpkit + core names", core_wall, core_cpu, f"+{core_wall - np_wall:.3f} s over numpy"))

    disc = SDP + ["discretize", "--num", "1", "--den", "1 1.4 1", "--T", "0.1", "--method", "tustin"]
    w, c = median_of(disc, args.repeat, env)
    rows.append(("sdp discretize --method tustin (warm)", w, c, f"target < 0.6 s: {'met' if w < 0.6 else 'missed'}"))

    if not args.quick:
        wl = SDP + ["wordlength", str(ROOT / "examples" / "short_period.toml")]
        w, c = median_of(wl, max(1, args.repeat // 2), env)
        rows.append(("sdp wordlength short_period.toml (warm)", w, c,
                     f"target < 2.5 s: {'met' if w < 2.5 else 'missed'}"))
        with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as out:
            # a first run after installing: numba's cache and sdpkit's generated-module cache empty
            cold = dict(env, NUMBA_CACHE_DIR=cache, SDPKIT_CACHE_DIR=os.path.join(cache, "sdpkit"))
            run = SDP + ["run", str(ROOT / "examples" / "autopilot.toml"), "--out", out]
            w, c = timed(run, cold)
            rows.append(("sdp run autopilot.toml, first (empty numba cache)", w, c,
                         f"target < 12 s: {'met' if w < 12 else 'missed'}"))
            w, c = median_of(run, 1, cold, warmup=False)
            rows.append(("sdp run autopilot.toml, again (cache filled)", w, c, ""))

    result("latency.import_over_numpy", sd_wall - np_wall, peer="import numpy (seconds beyond it)", target="<= 0.3",
           unit="seconds", cpu_s=sd_cpu - np_cpu)
    for name, w, _c, _note in rows:
        for key, label, tgt in (("discretize", "sdp discretize", "< 0.6"), ("wordlength", "sdp wordlength", "< 2.5"),
                                ("first_run", "first (empty numba cache)", "< 12")):
            if label in name:
                result(f"latency.{key}", w, peer="target in seconds (wall)", target=tgt, unit="seconds", cpu_s=_c)
    width = max(len(r[0]) for r in rows)
    print(f"{'case':<{width}}  {'wall s':>8}  {'cpu s':>8}  note")
    for name, w, c, note in rows:
        print(f"{name:<{width}}  {w:8.3f}  {c:8.3f}  {note}")
    print(f"(median of {args.repeat} fresh processes each; cpu = user + system of the child; "
          f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} cores)")


def wordlength_only(repeat: int) -> None:
    """The warm ``sdp wordlength`` case alone: ``repeat`` fresh processes after one untimed run."""
    wl = SDP + ["wordlength", str(ROOT / "examples" / "short_period.toml")]
    timed(wl)
    runs = [timed(wl) for _ in range(repeat)]
    walls, cpus = sorted(w for w, _ in runs), sorted(c for _, c in runs)
    w, c = statistics.median(walls), statistics.median(cpus)
    result("latency.wordlength", w, peer="target in seconds (wall)", target="< 2.5", unit="seconds", cpu_s=c)
    print(f"sdp wordlength short_period.toml (warm), {repeat} fresh processes: wall min {walls[0]:.3f} "
          f"median {w:.3f} max {walls[-1]:.3f} s; cpu min {cpus[0]:.3f} median {c:.3f} max {cpus[-1]:.3f} s; "
          f"target < 2.5 s: {'met' if w < 2.5 else 'missed'} (load average {os.getloadavg()[0]:.1f} on "
          f"{os.cpu_count()} cores)")


def wordlength_warm_vs(repeat: int, baseline: str) -> None:
    """The warm ``sdp wordlength`` of this tree and of ``baseline``, interleaved (the order
    alternating run by run), each tree with its own numba and sdpkit caches filled by one
    untimed run: the host's speed drifts over minutes, the ratio of the medians does not."""
    wl = SDP + ["wordlength", str(ROOT / "examples" / "short_period.toml"), "--quiet"]
    with tempfile.TemporaryDirectory() as tmp:
        trees = [("this tree", str(ROOT / "src")), (baseline, _baseline_tree(baseline, tmp))]
        envs = [dict(os.environ, PYTHONPATH=src, NUMBA_CACHE_DIR=os.path.join(tmp, f"numba{j}"),
                     SDPKIT_CACHE_DIR=os.path.join(tmp, f"sdpkit{j}")) for j, (_, src) in enumerate(trees)]
        for env in envs:
            timed(wl, env)
        runs: list[list[tuple[float, float]]] = [[], []]
        loads = []
        for i in range(repeat):
            for j in ((0, 1) if i % 2 == 0 else (1, 0)):
                loads.append(os.getloadavg()[0])
                runs[j].append(timed(wl, envs[j]))
    med = []
    for (label, _), rs in zip(trees, runs):
        walls, cpus = sorted(w for w, _ in rs), sorted(c for _, c in rs)
        med.append((statistics.median(walls), statistics.median(cpus)))
        print(f"sdp wordlength short_period.toml (warm), {label}, {repeat} fresh processes: wall min {walls[0]:.3f} "
              f"median {med[-1][0]:.3f} max {walls[-1]:.3f} s; cpu median {med[-1][1]:.3f} s")
    (w, c), (bw, bc) = med
    print(f"ratio this/{baseline}: wall {w / bw:.3f}, cpu {c / bc:.3f}; this tree {w:.3f} s against the target "
          f"< 2.5 s: {'met' if w < 2.5 else 'missed'} (load average {min(loads):.1f}-{max(loads):.1f} on "
          f"{os.cpu_count()} cores)")
    result("latency.wordlength_warm_vs_baseline", w / bw, peer=f"the same warm run at {baseline}", target="< 1",
           unit="time ratio", wall_s=w, cpu_s=c, baseline=baseline, baseline_wall_s=bw, baseline_cpu_s=bc,
           cpu_ratio=c / bc)


def _baseline_tree(rev: str, folder: str) -> str:
    """``src/`` of git revision ``rev`` in ``folder`` (with this tree's _jitcache.py, see the docstring)."""
    import shutil
    import tarfile

    tar = os.path.join(folder, "src.tar")
    with open(tar, "wb") as fh:
        subprocess.run(["git", "-C", str(ROOT), "archive", rev, "src"], stdout=fh, check=True)
    with tarfile.open(tar) as tf:
        tf.extractall(folder, filter="data")
    shutil.copy(ROOT / "src" / "sdpkit" / "_jitcache.py", os.path.join(folder, "src", "sdpkit", "_jitcache.py"))
    return os.path.join(folder, "src")


def wordlength_cold(repeat: int, baseline: str | None) -> None:
    """The first ``sdp wordlength`` after installing, ``repeat`` times (and the baseline's)."""
    wl = SDP + ["wordlength", str(ROOT / "examples" / "short_period.toml"), "--quiet"]
    with tempfile.TemporaryDirectory() as tmp:
        trees = [("this tree", str(ROOT / "src"))]
        if baseline:
            trees.append((baseline, _baseline_tree(baseline, tmp)))
        runs: dict[str, list[tuple[float, float]]] = {label: [] for label, _ in trees}
        loads = []
        for i in range(repeat):
            for j, (label, src) in enumerate(trees):
                cache = os.path.join(tmp, f"cache{i}_{j}")
                env = dict(os.environ, PYTHONPATH=src, NUMBA_CACHE_DIR=os.path.join(cache, "numba"),
                           SDPKIT_CACHE_DIR=os.path.join(cache, "sdpkit"))
                loads.append(os.getloadavg()[0])
                runs[label].append(timed(wl, env))
        med = {}
        for label, _ in trees:
            walls, cpus = sorted(w for w, _ in runs[label]), sorted(c for _, c in runs[label])
            med[label] = (statistics.median(walls), statistics.median(cpus))
            print(f"sdp wordlength short_period.toml, first run (empty caches), {label}, {repeat} runs: wall min "
                  f"{walls[0]:.2f} median {med[label][0]:.2f} max {walls[-1]:.2f} s; cpu min {cpus[0]:.2f} median "
                  f"{med[label][1]:.2f} s")
        w, c = med["this tree"]
        extra = {"wall_s": w, "cpu_s": c}
        if baseline:
            bw, bc = med[baseline]
            extra |= {"baseline": baseline, "baseline_wall_s": bw, "baseline_cpu_s": bc, "cpu_ratio": c / bc}
            print(f"ratio this/{baseline}: wall {w / bw:.3f}, cpu {c / bc:.3f}")
            result("latency.wordlength_cold_vs_baseline", w / bw, peer=f"the same first run at {baseline}",
                   target="<= 1.1", unit="time ratio", **extra)
        else:
            result("latency.wordlength_cold", w, peer="0a29548's 31 s (seconds, wall)", target="<= 31",
                   unit="seconds", **extra)
        print(f"(load average {min(loads):.1f}-{max(loads):.1f} on {os.cpu_count()} cores during the runs)")


if __name__ == "__main__":
    main()
