"""``sdp arso`` and the ``[nonlinear]`` table of a project file."""

from __future__ import annotations

import csv
import json

import pytest
from typer.testing import CliRunner

from sdpkit.cli import app

from .conftest import EXAMPLES

runner = CliRunner()


def test_sdp_arso_json():
    res = runner.invoke(app, ["arso", str(EXAMPLES / "aircraft.toml"), "--terms", "2", "--T", "0.5", "--seed", "0",
                              "--json", "--max-trials", "1500"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert {"lambdas", "J", "trials", "successes"} <= set(out)
    assert "newest derivative first" in out["coefficient_order"]["lambdas"]
    assert len(out["lambdas"]) == 2 and len(out["J"]) == 6
    assert out["trials"] <= 1500 and 0 <= out["successes"] <= out["trials"]
    assert abs(sum(out["lambdas"]) - 1) < 0.05
    again = json.loads(runner.invoke(app, ["arso", str(EXAMPLES / "aircraft.toml"), "--terms", "2", "--seed", "0",
                                           "--json", "--max-trials", "1500"]).stdout)
    assert again["lambdas"] == out["lambdas"]  # seeded
    # nested: ARSO-1 from forward difference, ARSO-2 from ARSO-1 padded with a zero
    assert out["nested"] and [lev["terms"] for lev in out["levels"]] == [1, 2]
    assert out["start"] == out["levels"][0]["lambdas"] + [0.0]
    assert out["convention"] == "held" and out["mean_rule"] == "scan"
    assert out["label"].startswith("ARSO-2")


def test_sdp_arso_keeps_its_output_keys_at_the_documented_command():
    # the command, unchanged: sdp arso examples/aircraft.toml --terms 2 --T 0.5 --seed 0 --json
    res = runner.invoke(app, ["arso", str(EXAMPLES / "aircraft.toml"), "--terms", "2", "--T", "0.5", "--seed", "0",
                              "--json"])
    assert res.exit_code == 0, res.output
    out = json.loads(res.stdout)
    assert set(out) >= {"lambdas", "J", "trials", "successes", "states", "units", "J_percent_of_range", "sum",
                        "maneuver", "T", "seed", "criterion", "stop_reason", "restarts"}
    assert abs(out["lambdas"][0] - 1.208) < 0.03 and abs(out["lambdas"][1] + 0.208) < 0.03
    assert out["successes"] > 0 and out["stop_reason"] == "stalled"
    flat = json.loads(runner.invoke(app, ["arso", str(EXAMPLES / "aircraft.toml"), "--terms", "2", "--seed", "0",
                                          "--json", "--flat", "--max-trials", "300", "--convention", "continuous",
                                          "--mean-rule", "reversed"]).stdout)
    assert not flat["nested"] and flat["levels"] == [] and flat["start"] == [1.0, 0.0]
    assert flat["convention"] == "continuous" and flat["mean_rule"] == "reversed"
    bad = runner.invoke(app, ["arso", str(EXAMPLES / "aircraft.toml"), "--convention", "smooth"])
    assert bad.exit_code == 2 and "--convention must be one of ['held', 'continuous']" in bad.output
    light = runner.invoke(app, ["arso", str(EXAMPLES / "light_aircraft.toml"), "--terms", "2", "--max-trials", "300",
                                "--json"])
    assert light.exit_code == 0, light.output
    assert json.loads(light.stdout)["J"] and "light aircraft" in runner.invoke(
        app, ["arso", str(EXAMPLES / "light_aircraft.toml"), "--terms", "1", "--max-trials", "50"]).output


def test_sdp_arso_table_and_errors(tmp_path):
    res = runner.invoke(app, ["arso", str(EXAMPLES / "aircraft_model.toml"), "--terms", "1", "--max-trials", "50",
                              "--maneuver", "two", "--T", "0.5"])
    assert res.exit_code == 0, res.output
    assert "lambdas" in res.output and "J6" in res.output
    bad = tmp_path / "bad.toml"
    bad.write_text('[model]\nstates = ["x"]\n[model.equations]\nx = "y"\n[model.initial]\nx = 0\n')
    res = runner.invoke(app, ["arso", str(bad), "--json"])
    assert res.exit_code == 2
    assert "error:" in res.output and "unknown symbol 'y'" in res.output and "Traceback" not in res.output
    res = runner.invoke(app, ["arso", str(EXAMPLES / "aircraft.toml"), "--maneuver", "three"])
    assert res.exit_code == 2 and "unknown maneuver 'three'" in res.output
    res = runner.invoke(app, ["arso", str(EXAMPLES / "aircraft.toml"), "--start", "1 0 0", "--terms", "2"])
    assert res.exit_code == 2 and "--start has 3 coefficients" in res.output


def test_project_writes_the_tables(tmp_path):
    from sdpkit.project import run_project

    proj = tmp_path / "p.toml"
    proj.write_text(
        f"""title = "small ARSO study"
[nonlinear]
model = "{(EXAMPLES / 'aircraft_model.toml').as_posix()}"
T = 0.5
terms = [1, 2]
restarts = 1
seed = 3
start = "steady"
max_trials = 3000
n_stop = 1000
compare = ["hamming"]
check = ["forward-difference", "milne-reynolds"]
"""
    )
    files = run_project(proj, tmp_path / "out")
    out = tmp_path / "out"
    for name in ("table_1_1", "table_1_2", "table_1_3", "table_1_4", "table_1_5", "arso_coefficients",
                 "arso_stability", "arso_vs_cmaes", "report_vs_ours", "arso_conclusions"):
        assert (out / f"{name}.csv").is_file(), name
    assert "arso_history.png" in files and "arso_trajectories_one.png" in files
    rows = list(csv.reader((out / "table_1_1.csv").open()))
    assert rows[0][:3] == ["J", "state", "unit"] and len(rows) == 7
    assert rows[0][3].startswith("ARSO-1") and rows[0][4].startswith("ARSO-2")
    cma = list(csv.DictReader((out / "arso_vs_cmaes.csv").open()))
    assert cma and float(cma[0]["ARSO evaluations"]) > 0
    data = json.loads((out / "results.json").read_text())["sections"]["nonlinear"]
    assert set(data["levels"]) == {"ARSO-1@one", "ARSO-2@one", "ARSO-2@two"}


def test_project_errors(tmp_path):
    from sdpkit.project import ProjectError, run_project

    proj = tmp_path / "p.toml"
    proj.write_text(f'[nonlinear]\nmodel = "{(EXAMPLES / "aircraft_model.toml").as_posix()}"\nterm = [1]\n')
    with pytest.raises(ProjectError, match=r"\[nonlinear\] unknown keys \['term'\]"):
        run_project(proj, tmp_path / "out")
    proj.write_text('[nonlinear]\nmodel = "nope.toml"\n')
    with pytest.raises(ProjectError, match=r"\[nonlinear.model\] .*does not exist"):
        run_project(proj, tmp_path / "out")
    proj.write_text(f'[nonlinear]\nmodel = "{(EXAMPLES / "aircraft_model.toml").as_posix()}"\nconvention = "smooth"\n')
    with pytest.raises(ProjectError, match=r"\[nonlinear.convention\] must be one of \['held', 'continuous'\]"):
        run_project(proj, tmp_path / "out")
    proj.write_text(f'[nonlinear]\nmodel = "{(EXAMPLES / "aircraft_model.toml").as_posix()}"\nT = -1\n')
    with pytest.raises(ProjectError, match=r"\[nonlinear.T\] must be >= "):
        run_project(proj, tmp_path / "out")
    assert not (tmp_path / "out").exists()
