"""The sdp command and project files (run in-process through typer's runner)."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

import sdpkit as sd
from sdpkit.cli import app
from sdpkit.project import ProjectError, run_project

runner = CliRunner()


def test_discretize_json():
    r = runner.invoke(app, ["discretize", "--num", "1", "--den", "1 1", "--T", "0.1", "--method", "tustin", "--json"])
    assert r.exit_code == 0, r.output
    out = json.loads(r.stdout)
    assert set(out) >= {"method", "T", "num", "den"}
    assert out["den"][0] == 1.0
    m = sd.discretize(sd.tf([1], [1, 1]), 0.1, "tustin")
    np.testing.assert_allclose(out["num"], m.num)


def test_discretize_ascending_and_errors():
    r = runner.invoke(app, ["discretize", "--num", "1", "--den", "1, 1", "--ascending", "--T", "0.1", "--json"])
    assert r.exit_code == 0
    r = runner.invoke(app, ["discretize", "--num", "1", "--den", "1 1", "--T", "0.1", "--method", "tustn"])
    assert r.exit_code == 2 and "valid methods" in r.output
    r = runner.invoke(app, ["discretize", "--num", "1", "--den", "1 1", "--T", "-1"])
    assert r.exit_code == 2 and "T must be" in r.output
    r = runner.invoke(app, ["discretize", "--num", "1 x", "--den", "1 1", "--T", "0.1"])
    assert r.exit_code == 2 and "--num" in r.output


def test_sweep_json():
    r = runner.invoke(app, ["sweep", "--num", "1", "--den", "1 1", "--methods", "tustin,zoh", "--periods", "0.05,0.1",
                            "--input", "sine", "--amplitude", "1", "--frequency", "2", "--t-final", "5", "--index", "mse", "--json"])
    assert r.exit_code == 0, r.output
    recs = json.loads(r.stdout)["records"]
    assert len(recs) == 4
    assert set(recs[0]) >= {"method", "T", "input", "index", "value", "stable"}


def test_methods_listing():
    r = runner.invoke(app, ["methods", "--json"])
    assert r.exit_code == 0
    names = [m["name"] for m in json.loads(r.stdout)]
    assert "tustin" in names and "sage" in names


def test_tables_are_not_cut_when_the_output_is_not_a_terminal(monkeypatch):
    """Redirected or piped, a table is printed whole (rich's default 80 columns cut cells to
    "binary…", "2.108e…"); $COLUMNS still rules when set."""
    from sdpkit.cli import COLUMNS_OFF_TERMINAL, console

    monkeypatch.delenv("COLUMNS", raising=False)
    assert console().width == COLUMNS_OFF_TERMINAL
    r = runner.invoke(app, ["methods"])
    assert r.exit_code == 0 and "…" not in r.stdout
    assert 80 < max(len(line) for line in r.stdout.splitlines()) <= COLUMNS_OFF_TERMINAL
    monkeypatch.setenv("COLUMNS", "100")
    assert console().width == 100
    for bad in ("0", "-5", "abc", ""):  # not a width: the default off a terminal (rich prints nothing at 0)
        monkeypatch.setenv("COLUMNS", bad)
        assert console().width == COLUMNS_OFF_TERMINAL, bad
        r = runner.invoke(app, ["methods"])
        assert r.exit_code == 0 and "zoh" in r.stdout and "…" not in r.stdout, bad


def test_run_project_writes_report(tmp_path):
    proj = tmp_path / "p.toml"
    proj.write_text("""
title = "test"
[system]
num = [1.0]
den = [1.0, 1.0]
[study]
methods = ["tustin", "zoh", {label = "tpw", method = "tustin", prewarp = 2.0}]
periods = [0.1, 0.2]
inputs = [{kind = "step"}, {kind = "sine", frequency = 2.0}]
indices = ["mse", "max"]
t_final = 4.0
""")
    out = tmp_path / "out"
    r = runner.invoke(app, ["run", str(proj), "--out", str(out)])
    assert r.exit_code == 0, r.output
    for f in ("report.html", "results.csv", "results.json", "error_vs_T_0.png", "bode.png"):
        assert (out / f).is_file()
    data = json.loads((out / "results.json").read_text())
    assert len(data["records"]) == 3 * 2 * 2 * 2
    page = (out / "report.html").read_text()
    assert page.count('class="plt"') == len(list(out.glob("*.png")))  # every figure, interactive


def test_failed_run_leaves_existing_report(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "report.html").write_text("old report")
    (out / "mine.txt").write_text("user file")
    proj = tmp_path / "bad.toml"
    proj.write_text('[system]\nnum=[1.0]\nden=[1.0,1.0]\n[study]\nmethods=["nope"]\n')
    with pytest.raises(ProjectError, match="valid methods"):
        run_project(proj, out)
    assert (out / "report.html").read_text() == "old report"
    assert (out / "mine.txt").read_text() == "user file"
    r = runner.invoke(app, ["run", str(proj), "--out", str(out)])
    assert r.exit_code == 2 and "valid methods" in r.output


def test_project_errors(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text('[systm]\nnum=[1]\n')
    with pytest.raises(ProjectError, match="unknown top-level keys"):
        run_project(p, tmp_path / "o")
    p.write_text('[system]\nnum=[1]\nden=[1,1]\n[study]\nperiod=[0.1]\n')
    with pytest.raises(ProjectError, match="unknown keys"):
        run_project(p, tmp_path / "o")
    with pytest.raises(ProjectError, match="does not exist"):
        run_project(tmp_path / "missing.toml", tmp_path / "o")


def test_discrete_model_interop_roundtrip():
    control = pytest.importorskip("control")
    import scipy.signal as sig

    m = sd.discretize(sd.tf([1.0, 2.0], [1.0, 3.0, 2.5]), 0.1, "tustin")
    w = np.linspace(0.1, 10, 7)
    d = m.to_scipy()
    _, h = sig.dfreqresp(d, w * 0.1)
    np.testing.assert_allclose(h, m.freqresp(w), rtol=1e-10)
    c = m.to_control()
    assert c.dt == 0.1
    np.testing.assert_allclose(np.squeeze(c(np.exp(1j * w * 0.1))), m.freqresp(w), rtol=1e-10)


def test_project_with_csv_input(tmp_path):
    t = np.arange(0, 5.01, 0.05)
    (tmp_path / "u.csv").write_text("t,u\n" + "\n".join(f"{a},{np.sin(a)}" for a in t))
    proj = tmp_path / "p.toml"
    proj.write_text("""
[system]
num = [1.0]
den = [1.0, 1.0]
[study]
methods = ["zoh", "foh"]
periods = [0.05, 0.1]
inputs = [{kind = "csv", path = "u.csv"}]
t_final = 5.0
""")
    files = run_project(proj, tmp_path / "out")
    data = json.loads(files["results.json"].read_text())
    foh = [r for r in data["records"] if r["method"] == "foh"]
    # foh is ramp invariant: exact for a piecewise-linear input whose breakpoints are samples
    assert all(r["value"] < 1e-20 for r in foh if abs(r["T"] - 0.05) < 1e-12)
