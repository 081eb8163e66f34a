import json

import pytest
from typer.testing import CliRunner

from sdpkit.cli import app
from sdpkit.project import ProjectError, project_sections

PROJECT = """
title = "export"
[system]
num = [2.0, 1.0]
den = [1.0, 0.7, 4.0]
[export]
method = "tustin"
T = 0.002
arith = ["double", "float", "Q7.12"]
name = "osc"
verify_steps = 5000
fmu = true
[export.realtime]
duration = 0.05
input = { kind = "step" }
rt = false
"""


def test_export_table_verifies_every_arithmetic(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text(PROJECT)
    _title, sections = project_sections(p)
    by = {s.title: s for s in sections}
    ex = by["Export to C"].data["exports"]
    assert [e["arith"] for e in ex] == ["double", "float", "Q7.12"] and all(e["passed"] for e in ex)
    if "FMU (FMI 2.0 co-simulation)" in by:
        d = by["FMU (FMI 2.0 co-simulation)"].data
        assert d["problems"] == [] and d["simulate_error"] <= 1e-12
    assert by["Real-time run"].data["frames"] == 25
    # the CLI export reads the project's method and T
    r = CliRunner().invoke(app, ["export", "c", str(p), "--out", str(tmp_path / "c"), "--json"])
    assert r.exit_code == 0, r.output
    info = json.loads(r.stdout)
    assert info["method"] == "tustin" and info["T"] == 0.002


def test_export_table_errors(tmp_path):
    p = tmp_path / "p.toml"
    p.write_text(PROJECT.replace("T = 0.002\n", ""))
    with pytest.raises(ProjectError, match=r"\[export.T\] missing: the frame time T"):
        project_sections(p)
    p.write_text(PROJECT.replace("fmu = true", "fmu = true\ncolour = 1"))
    with pytest.raises(ProjectError, match="unknown keys"):
        project_sections(p)
