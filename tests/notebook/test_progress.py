"""The one progress mechanism (sdpkit._progress): plain lines, nesting, numba compile
events, the API's progress= and the CLI's --quiet/--json; sdp --version; --json's
coefficient_order."""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import time
from importlib.metadata import version
from pathlib import Path

import numpy as np
import pytest

from sdpkit._progress import COMPILE_STAGE, Progress, progress_scope, resolve_progress

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


def _env():
    env = dict(os.environ)
    env["PYTHONPATH"] = str(ROOT / "src") + os.pathsep + env.get("PYTHONPATH", "")
    env.pop("CI", None)
    return env


def sdp(*args, check=True):
    r = subprocess.run([sys.executable, "-m", "sdpkit.cli", *args], capture_output=True, text=True, env=_env(),
                       timeout=300)
    if check:
        assert r.returncode == 0, r.stderr
    return r


def test_plain_lines_one_per_stage_with_elapsed_time_nested_stages_silent():
    buf = io.StringIO()
    with Progress("plain", stream=buf) as prog:
        adv = prog("sweep", 3)
        inner = prog.stage("FO design")   # opened inside "sweep": drawn on a terminal, no line of its own
        inner()
        inner.end()
        for _ in range(3):
            adv()
        with prog.stage("writing report"):
            pass
        prog.stage("never finished", 5)(2)
    lines = buf.getvalue().splitlines()
    assert len(lines) == 3, lines
    assert lines[0].startswith("sweep: 3/3 in ") and lines[0].endswith(" s")
    assert lines[1].startswith("writing report: done in ")
    assert lines[2].startswith("never finished: 2/5 in ")   # closed with the display
    assert float(lines[0].split(" in ")[1].split()[0]) >= 0


def test_plain_periodic_line_for_a_long_stage():
    buf = io.StringIO()
    with Progress("plain", stream=buf, every=0.1) as prog:
        st = prog("long", 10)
        st(4)
        time.sleep(1.35)   # the ticker wakes every min(every, 1 s)
        st(6)
    lines = buf.getvalue().splitlines()
    assert any(line.startswith("long: 4/10, ") and line.endswith("s so far") for line in lines), lines
    assert lines[-1].startswith("long: 10/10 in ")


def test_off_and_rich_modes(monkeypatch):
    off = resolve_progress(False)
    assert not off and off.mode == "off"
    with off:
        off("x", 2)()
    with pytest.raises(ValueError, match="mode must be"):
        Progress("loud")
    with pytest.raises(TypeError, match="progress must be"):
        resolve_progress(3.5)
    buf = io.StringIO()
    with Progress("rich", stream=buf) as prog:
        st = prog("sweep", 2)
        st()
        st.update(2, "sweep done")
    assert prog._rich is None and st.ended


def test_none_is_silent_when_nobody_watches_and_inherits_an_active_display():
    assert resolve_progress(None).mode == "off"   # pytest captures stderr: not a terminal
    shown = Progress("plain", stream=io.StringIO())
    with progress_scope(shown):
        assert resolve_progress(None) is shown
        with progress_scope(False):
            assert resolve_progress(None).mode == "off"   # progress=False silences nested calls too
    assert resolve_progress(None).mode == "off"


def test_callables_factory_and_tick():
    calls = []

    def factory(description, total):
        calls.append((description, total))
        return lambda: calls.append("advance")

    p = resolve_progress(factory)
    with p:
        st = p("sweep", 2)
        st()
        st()
    assert calls == [("sweep", 2), "advance", "advance"]
    ticks = []
    t = resolve_progress(lambda: ticks.append(1))
    with t:
        t("ARSO runs", 3)(3)
    assert ticks == [1, 1, 1]


def test_numba_compile_events_are_a_stage():
    from numba import njit

    @njit(cache=False)
    def fresh(x):   # defined here: never in numba's cache, compiled on the first call
        return x * 2.0 + 1.0

    buf = io.StringIO()
    with Progress("plain", stream=buf) as prog:
        st = prog("sweep", 1)
        assert fresh(np.float64(1.5)) == 4.0
        st()
    lines = buf.getvalue().splitlines()
    assert lines[0].startswith(COMPILE_STAGE + ": done in "), lines
    assert lines[-1].startswith("sweep: 1/1 in ")
    buf2 = io.StringIO()
    with Progress("plain", stream=buf2):
        fresh(np.float64(2.0))   # compiled already: no stage
    assert buf2.getvalue() == ""


def test_api_progress_on_sweep_and_run_project(tmp_path):
    from sdpkit import sweep, tf
    from sdpkit.project import run_project

    calls = []
    res = sweep(tf([1.0], [1.0, 1.0]), ["zoh", "tustin"], [0.1, 0.2], [{"kind": "step"}], t_final=2.0,
                progress=lambda d, n: (calls.append((d, n)), lambda: calls.append(1))[1])
    assert calls[0] == ("sweep", 2) and calls.count(1) == 2 and len(res.records) == 4
    buf = io.StringIO()
    files = run_project(EXAMPLES / "first_order.toml", tmp_path / "out", progress=Progress("plain", stream=buf))
    lines = buf.getvalue().splitlines()
    assert "report.html" in files
    assert any(line.startswith("sweep: ") for line in lines), lines
    assert lines[-1].startswith("writing report: done in ")


def test_api_progress_on_designs_and_studies():
    from sdpkit import tf
    from sdpkit.design import fo, td

    buf = io.StringIO()
    with Progress("plain", stream=buf) as prog:
        fo(tf([1.0], [1.0, 1.4, 1.0]), 0.1, starts=2, progress=prog)
        td(tf([1.0], [1.0, 1.4, 1.0]), 0.1, inputs=["step", "ramp"], combined=True, progress=prog)
    lines = buf.getvalue().splitlines()
    assert any(line.startswith("FO design: ") for line in lines), lines
    assert any(line.startswith("time-domain design: 3/3 in ") for line in lines), lines


def test_cli_plain_lines_when_piped_and_silent_with_quiet_or_json():
    args = ["sweep", "--num", "1", "--den", "1 1", "--periods", "0.1,0.2", "--t-final", "2"]
    r = sdp(*args)
    assert "sweep: 2/2 in " in r.stderr and "Traceback" not in r.stderr
    assert "sweep: " not in sdp(*args, "--quiet").stderr
    q = sdp(*args, "--json")
    assert "sweep: " not in q.stderr
    json.loads(q.stdout)


def test_version():
    r = sdp("--version")
    assert r.stdout.strip() == f"sdp (sdpkit) {version('sdpkit')}"


def test_json_says_which_coefficient_order():
    d = json.loads(sdp("discretize", "--num", "1", "--den", "1 3 2", "--T", "0.1", "--method", "tustin",
                       "--json").stdout)
    assert d["coefficient_order"]["num"].startswith("descending powers of z")
    assert d["coefficient_order"]["listing"].startswith("ascending powers of z")
    assert d["den"][0] == 1.0 and d["listing"]["den"][-1] != 0
    fo_ = json.loads(sdp("design", "fo", "--num", "1", "--den", "1 1", "--T", "0.1", "--starts", "1", "--json").stdout)
    assert set(fo_["coefficient_order"]) == {"num", "den", "a", "b"}
    td_ = json.loads(sdp("design", "td", "--num", "1", "--den", "1 1", "--T", "0.1", "--json").stdout)
    assert set(td_["coefficient_order"]) == {"num", "den"} and td_["den"][0] == 1.0


def test_sdp_arso_progress_quiet_and_clean_json():
    args = ["arso", str(EXAMPLES / "aircraft.toml"), "--terms", "2", "--T", "0.5", "--seed", "0", "--max-trials", "50"]
    r = sdp(*args)
    assert "ARSO-1 .. ARSO-2 runs: 2/2 in " in r.stderr and "Traceback" not in r.stderr
    assert "lambdas (newest derivative first)" in r.stdout
    assert "ARSO" not in sdp(*args, "--quiet").stderr
    q = sdp(*args, "--json")
    assert "ARSO" not in q.stderr
    d = json.loads(q.stdout)
    assert d["coefficient_order"]["lambdas"].startswith("newest derivative first")
    assert len(d["lambdas"]) == 2


def test_tune_operator_takes_progress():
    from sdpkit.nonlinear import tune_operator
    from sdpkit.nonlinear._modelfile import load_model

    buf = io.StringIO()
    tune_operator(load_model(EXAMPLES / "aircraft.toml"), 0.5, terms=1, rng=0, max_trials=20,
                  progress=Progress("plain", stream=buf))
    assert buf.getvalue().startswith("ARSO-1 .. ARSO-1 runs: 1/1 in "), buf.getvalue()
    silent = io.StringIO()
    with progress_scope(Progress("plain", stream=silent)):
        tune_operator(load_model(EXAMPLES / "aircraft.toml"), 0.5, terms=1, rng=0, max_trials=20, progress=False)
    assert silent.getvalue() == ""
