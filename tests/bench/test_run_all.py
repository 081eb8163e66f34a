"""bench/run_all.py: every benchmark script takes part, RESULT lines parse, the README table renders."""

import importlib.util
import json
import sys
from pathlib import Path

BENCH = Path(__file__).resolve().parents[2] / "bench"


def _load(name):
    spec = importlib.util.spec_from_file_location(f"_sdpkit_bench_{name}", BENCH / f"{name}.py")
    mod = importlib.util.module_from_spec(spec)
    sys.path.insert(0, str(BENCH))
    try:
        spec.loader.exec_module(mod)
    finally:
        sys.path.remove(str(BENCH))
    return mod


def test_every_script_reports_a_result_and_names_its_variants():
    ra = _load("run_all")
    scripts = ra.scripts()
    assert len(scripts) >= 8
    for p in scripts:
        text = p.read_text()
        assert "result(" in text or "RESULT " in text, f"{p.name} prints no RESULT line"
        d = ra.directives(p)
        assert "quick" in d and "full" in d, f"{p.name} has no '# run_all: quick/full' lines"
        assert d.get("issue", "").startswith("#"), f"{p.name} names no issue ('# run_all: issue #N')"


def test_result_line_and_target(capsys):
    res = _load("_result")
    rec = res.result("x.y", 1.25, peer="peer", target="<= 1.5", ns=3.0)
    out = capsys.readouterr().out.strip()
    assert out.startswith("RESULT ") and json.loads(out[7:])["ratio"] == 1.25
    assert rec["met"] is True
    assert res.result("x.z", 9.0, peer="p", target=">= 10")["met"] is False
    assert res.result("x.w", 9.0, peer="p", target="reported")["met"] is None
    assert res.result("x.n", float("nan"), peer="p", target="<= 1")["ratio"] is None


def test_parse_and_render(tmp_path):
    ra = _load("run_all")
    lines = ["noise", 'RESULT {"benchmark": "a.b", "ratio": 2.0, "peer": "p|q", "target": ">= 1", "met": true}',
             "RESULT not json", 'RESULT {"no": "benchmark"}',
             "RESULT batch_order4 sdpkit_over_sosfilt=1.430 target<=1.5 loop_over_batch=9.50"]
    recs = ra.parse_results(lines)
    assert [r["benchmark"] for r in recs] == ["a.b", "batch_order4"]
    kv = recs[1]
    assert kv["ratio"] == 1.43 and kv["peer"] == "sdpkit_over_sosfilt" and kv["target"] == "<= 1.5" and kv["met"]
    recs = recs[:1]
    recs[0].update(script="x", measured="today", mode="quick", load=1.0)
    md = ra.render_readme({"results": recs, "scripts": {"x": {"args": [], "rc": 0, "seconds": 1.0, "n_results": 1}}})
    assert "| `a.b` | - | p/q | >= 1 | 2 | yes |" in md


def test_unknown_script_is_an_error(capsys):
    ra = _load("run_all")
    assert ra.main(["--only", "nosuch"]) == 2
    assert "error: unknown benchmark" in capsys.readouterr().err

