"""Run every benchmark in bench/ and regenerate bench/README.md and bench/results.json.

    python bench/run_all.py            # quick variants (minutes)
    python bench/run_all.py --full     # every script with its full defaults
    python bench/run_all.py --only codegen td     # some scripts; the other rows are kept

Every ``bench/bench_*.py`` is run in a fresh interpreter (with this interpreter and its
environment, so ``PYTHONPATH=src`` reaches it), one after the other. A script names its
arguments in comment lines::

    # run_all: quick --n 200000 --repeat 3
    # run_all: full
    # run_all: timeout 900
    # run_all: issue #17

(none: no arguments, timeout 1800 s; ``issue``: the issues whose text sets the targets). Each measured ratio is one line ``RESULT {json}``
(see bench/_result.py) or ``RESULT NAME key=value ... [target<=x]`` (the first numeric
value is the ratio) on the script's standard output. The README's table lists every
RESULT: benchmark, peer, target, the last measured ratio and whether it met the target;
rows of scripts not run this time (``--only``, a failure) keep their last measurement.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import json
import os
import re
import resource
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Any

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
DEFAULT_TIMEOUT = 1800.0


def scripts() -> list[Path]:
    return sorted(HERE.glob("bench_*.py"))


def directives(path: Path) -> dict[str, str]:
    """The ``# run_all: KEY VALUE`` lines of a script."""
    out: dict[str, str] = {}
    for line in path.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^# run_all:\s*(quick|full|timeout|issue)\b\s*(.*)$", line.strip())
        if m:
            out[m.group(1)] = m.group(2).strip()
    return out


def short(path: Path) -> str:
    return path.stem[len("bench_"):]


def _parse_kv(text: str) -> dict | None:
    """``NAME key=value ... [target<=x]``: the first numeric value is the ratio, its key the peer."""
    parts = text.split()
    if not parts or "=" in parts[0]:
        return None
    rec: dict = {"benchmark": parts[0]}
    for tok in parts[1:]:
        m = re.fullmatch(r"target(<=|>=|<|>)([0-9.eE+-]+)", tok)
        if m:
            rec["target"] = f"{m.group(1)} {m.group(2)}"
            continue
        k, eq, v = tok.partition("=")
        if not eq:
            continue
        try:
            val: Any = float(v)
        except ValueError:
            val = v
        if "ratio" not in rec and isinstance(val, float):
            rec["ratio"], rec["peer"] = val, k
        else:
            rec[k] = val
    if "ratio" not in rec:
        return None
    rec.setdefault("target", "informative")
    m = re.fullmatch(r"(<=|>=|<|>) ([0-9.eE+-]+)", rec["target"])
    if m:
        op, t = m.group(1), float(m.group(2))
        r = rec["ratio"]
        rec["met"] = {"<=": r <= t, ">=": r >= t, "<": r < t, ">": r > t}[op]
    else:
        rec["met"] = None
    return rec


def parse_results(lines: list[str]) -> list[dict]:
    """The RESULT lines: ``RESULT {json}`` (bench/_result.py) or ``RESULT NAME key=value ...``."""
    out = []
    for line in lines:
        if not line.startswith("RESULT "):
            continue
        text = line[len("RESULT "):].strip()
        rec = None
        if text.startswith("{"):
            try:
                rec = json.loads(text)
            except json.JSONDecodeError:
                rec = None
        else:
            rec = _parse_kv(text)
        if isinstance(rec, dict) and "benchmark" in rec:
            out.append(rec)
    return out


def _child_cpu() -> float:
    ru = resource.getrusage(resource.RUSAGE_CHILDREN)
    return ru.ru_utime + ru.ru_stime


def run_script(path: Path, args: list[str], timeout: float, quiet: bool) -> tuple[int, float, float, list[str]]:
    """Run one script; returns (return code, wall seconds, CPU seconds, stdout lines); lines
    are echoed. CPU seconds: user + system of the script and its children (on a shared
    machine the wall seconds also count other processes' turns, the CPU seconds do not)."""
    cmd = [sys.executable, str(path), *args]
    c0 = _child_cpu()
    t0 = time.monotonic()
    lines: list[str] = []
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, bufsize=1)
    assert proc.stdout is not None
    try:
        deadline = t0 + timeout
        for line in proc.stdout:
            lines.append(line.rstrip("\n"))
            if not quiet:
                print(f"  | {line.rstrip()}", flush=True)
            if time.monotonic() > deadline:
                raise subprocess.TimeoutExpired(cmd, timeout)
        rc = proc.wait(timeout=max(1.0, deadline - time.monotonic()))
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
        rc = 124
        lines.append(f"(stopped after {timeout:.0f} s)")
    return rc, time.monotonic() - t0, _child_cpu() - c0, lines


def _commit() -> str | None:
    try:
        r = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True,
                           timeout=10, check=False)
        return r.stdout.strip() or None
    except OSError:
        return None


def _write_atomic(path: Path, text: str) -> None:
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m


def _fmt_ratio(v) -> str:
    if v is None:
        return "n/a"
    return f"{v:.3g}" if abs(v) < 1000 else f"{v:.0f}"


def render_readme(data: dict) -> str:
    rows = sorted(data.get("results", []), key=lambda r: (r.get("script", ""), r["benchmark"]))
    lines = [
        "# Benchmarks",
        "",
        "Every script here runs sdpkit and its peer side by side in one process and prints the ratio.",
        "This file and `results.json` are written by `python bench/run_all.py` (quick variants;",
        "`--full` for the full ones; `--only NAME ...` for some scripts, keeping the other rows).",
        "Install what the scripts import with `pip install -e \".[bench]\"`.",
        "",
        "Ratios are measured, never copied: each row is the last `RESULT` line its script printed",
        "(`bench/_result.py`). Timings depend on the machine and its load; the load average at",
        "measurement is in `results.json` (a loaded 2-core machine can move a time ratio by 2x).",
        "",
        "The target of each row is the one its issue states (column `issue`); `reported` and",
        "`informative` rows have none.",
        "",
        "| benchmark | issue | peer | target | last measured ratio | met | measured |",
        "|---|---|---|---|---|---|---|",
    ]
    issues = {short(p): directives(p).get("issue", "") for p in scripts()}
    for r in rows:
        met = {True: "yes", False: "**no**", None: "-"}[r.get("met")]
        when = f"{r.get('measured', '?')} ({r.get('mode', '?')}, load {r.get('load', '?')})"
        peer = str(r.get("peer", "")).replace("|", "/")
        iss = issues.get(str(r.get("script", "")), "") or "-"
        lines.append(f"| `{r['benchmark']}` | {iss} | {peer} | {r.get('target', '')} | {_fmt_ratio(r.get('ratio'))} "
                     f"| {met} | {when} |")
    lines += ["", "## Scripts (last run)", "", "Wall seconds count the turns of everything else on the machine; CPU seconds",
              "(the script and its children, user + system) do not.", "",
              "| script | arguments | exit | wall s | CPU s | results |", "|---|---|---|---|---|---|"]
    runs = data.get("scripts", {})
    for name in sorted(set(runs) | {short(p) for p in scripts()}):
        s = runs.get(name)
        if s is None:
            lines.append(f"| `bench_{name}.py` | - | not run yet | - | - | - |")
            continue
        cpu = s.get("cpu_seconds")
        lines.append(f"| `bench_{name}.py` | `{' '.join(s.get('args', [])) or '(none)'}` | {s.get('rc')} | "
                     f"{s.get('seconds', 0):.0f} | {'-' if cpu is None else format(cpu, '.0f')} | {s.get('n_results', 0)} |")
    m = data.get("machine", {})
    tr = data.get("this_run", {})
    took = (f" {tr['scripts']} script(s) in {tr['wall_seconds']:.0f} s wall, {tr['cpu_seconds']:.0f} s CPU;"
            if tr.get("scripts") else "")
    lines += ["", f"Last run: {data.get('generated', '?')} ({data.get('mode', '?')}),{took} commit "
              f"{data.get('commit') or '?'}, {m.get('cpus', '?')} CPUs, load average {m.get('load_before', '?')} "
              f"before / {m.get('load_after', '?')} after, python {m.get('python', '?')}.", ""]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--full", action="store_true", help="the scripts' full variants (default: quick)")
    ap.add_argument("--only", nargs="+", metavar="NAME", help="run only these scripts (bench_NAME.py)")
    ap.add_argument("--list", action="store_true", help="list the scripts and their arguments, run nothing")
    ap.add_argument("--quiet", action="store_true", help="do not echo the scripts' output")
    ap.add_argument("--out-dir", default=str(HERE), help="where README.md and results.json go (default bench/)")
    a = ap.parse_args(argv)
    mode = "full" if a.full else "quick"
    chosen = scripts()
    if a.only:
        known = {short(p): p for p in chosen}
        bad = [n for n in a.only if n not in known]
        if bad:
            print(f"error: unknown benchmark(s) {', '.join(bad)}; valid: {', '.join(known)}", file=sys.stderr)
            return 2
        chosen = [known[n] for n in a.only]
    plan = []
    for p in chosen:
        d = directives(p)
        try:
            timeout = float(d.get("timeout", DEFAULT_TIMEOUT))
        except ValueError:
            timeout = DEFAULT_TIMEOUT
        plan.append((p, shlex.split(d.get(mode, "")), timeout))
    if a.list:
        for p, args, timeout in plan:
            print(f"{short(p):12s} {' '.join(args) or '(no arguments)'}  [timeout {timeout:.0f} s]")
        return 0
    out_dir = Path(a.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    old_path = out_dir / "results.json"
    try:
        old = json.loads(old_path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        old = {}
    today = _dt.datetime.now(_dt.UTC).strftime("%Y-%m-%d %H:%M UTC")
    load_before = round(os.getloadavg()[0], 2)
    ran: dict[str, dict] = {}
    new_results: list[dict] = []
    failed = 0
    def write() -> dict:
        """results.json and README.md as they stand (after every script: a stopped run keeps its rows)."""
        fresh = {r["benchmark"] for r in new_results}
        ok = {n for n, s in ran.items() if s["rc"] == 0}
        kept = [r for r in old.get("results", []) if r.get("benchmark") not in fresh and r.get("script") not in ok]
        scripts_info = dict(old.get("scripts", {}))
        scripts_info.update(ran)
        data = {
            "generated": today,
            "commit": _commit(),
            "mode": mode,
            "machine": {"cpus": os.cpu_count(), "load_before": load_before,
                        "load_after": round(os.getloadavg()[0], 2), "python": sys.version.split()[0]},
            "scripts": scripts_info,
            "results": kept + new_results,
            "this_run": {"scripts": len(ran), "wall_seconds": round(sum(v["seconds"] for v in ran.values()), 1),
                         "cpu_seconds": round(sum(v["cpu_seconds"] for v in ran.values()), 1)},
        }
        _write_atomic(out_dir / "results.json", json.dumps(data, indent=1) + "\n")
        _write_atomic(out_dir / "README.md", render_readme(data))
        return data

    data: dict = {}
    for p, args, timeout in plan:
        name = short(p)
        print(f"== {p.name} {' '.join(args)}", flush=True)
        rc, secs, cpu, lines = run_script(p, args, timeout, a.quiet)
        recs = parse_results(lines)
        for r in recs:
            r.update(script=name, measured=today, mode=mode)
        new_results += recs
        ran[name] = {"args": args, "rc": rc, "seconds": round(secs, 1), "cpu_seconds": round(cpu, 1),
                     "n_results": len(recs), "measured": today}
        status = "ok" if rc == 0 else f"FAILED (exit {rc})"
        failed += rc != 0
        print(f"== {p.name}: {status}, {secs:.0f} s wall, {cpu:.0f} s CPU, {len(recs)} RESULT line(s)", flush=True)
        for r in recs:
            print(f"   {r['benchmark']}: {r.get('ratio')} (target {r.get('target')}, met {r.get('met')})", flush=True)
        if rc != 0 and a.quiet:
            print("\n".join("  | " + ln for ln in lines[-15:]))
        data = write()
    if not plan:
        data = write()
    tr = data.get("this_run", {})
    print(f"wrote {out_dir / 'README.md'} and {out_dir / 'results.json'} ({len(data['results'])} rows; "
          f"{failed} script(s) failed; {tr.get('wall_seconds', 0):.0f} s wall, {tr.get('cpu_seconds', 0):.0f} s CPU)")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
