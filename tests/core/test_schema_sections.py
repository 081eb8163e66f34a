"""Hostile project files: every section is read by the one schema reader (sdpkit._schema).

For each of [system], [study], [design.fo], [design.td] and [export]: an unknown key (with
the did-you-mean hint), a wrong type, a value out of range (the message gives the valid
range) and a missing required key. Each is one line ``FILE: [TABLE.KEY] problem`` from the
library, and ``sdp run`` exits 2 printing ``error: ...`` on one line, no traceback.
"""

import pytest
from typer.testing import CliRunner

from sdpkit.cli import app
from sdpkit.project import ProjectError, run_project

runner = CliRunner()
SYSTEM = '[system]\nnum = [1.0]\nden = [1.0, 1.0]\n'

#: (project text, the message it must give after "FILE: ")
CASES = [
    # [system]
    ('[system]\nnum = [1.0]\nden = [1.0, 1.0]\ndleay = 0.1\n[study]\n',
     r"\[system\] unknown keys \['dleay'\] \(did you mean 'delay'\?\); valid keys: \["),
    ('[system]\nnum = [1.0]\nden = "1 1"\n[study]\n', r"\[system.den\] must be a non-empty list of coefficients, got '1 1'"),
    ('[system]\nnum = [1.0]\nden = [1.0, 1.0]\ndelay = -0.5\n[study]\n', r"\[system.delay\] .*>= 0, got \[-0.5\]"),
    ('[system]\nnum = [1.0]\n[study]\n', r"\[system.den\] missing: the denominator coefficients"),
    ('[system]\nnum = [1.0]\nden = [1.0, 1.0]\npoles = [-1.0]\n[study]\n',
     r"\[system\] give exactly one form of the system"),
    ('[system]\nA = [[0.0]]\nB = [[1.0]]\nC = [[true]]\n[study]\n', r"\[system.C\] must be a matrix of numbers"),
    # [study]
    (SYSTEM + '[study]\nmetods = ["zoh"]\n', r"\[study\] unknown keys \['metods'\] \(did you mean 'methods'\?\)"),
    (SYSTEM + '[study]\nt_final = "10"\n', r"\[study.t_final\] must be a finite number, got '10'"),
    (SYSTEM + '[study]\nperiods = { start = 0.1, stop = 1.0, count = 20000 }\n',
     r"\[study.periods.count\] must be from 1 to 10000, got 20000"),
    (SYSTEM + '[study]\nperiods = { start = 0.1, count = 3 }\n', r"\[study.periods.stop\] missing: the longest period"),
    (SYSTEM + '[study]\nreference = "exakt"\n', r"\[study.reference\] must be one of \['exact', 'rk4'\], got 'exakt' "
                                                r"\(did you mean 'exact'\?\)"),
    (SYSTEM + '[study]\nloop = { feedback = "unity" }\n', r"\[study.loop\] needs a \[study.controller\]"),
    # [design.fo]
    (SYSTEM + '[design.fo]\nT = 0.1\ngird = "0.1:1:5"\n', r"\[design.fo\] unknown keys \['gird'\] \(did you mean 'grid'\?\)"),
    (SYSTEM + '[design.fo]\nT = 0.1\nexact_poles = "yes"\n', r"\[design.fo.exact_poles\] must be true or false, got 'yes'"),
    (SYSTEM + '[design.fo]\nT = 0.1\npole_radius = 1.5\n', r"\[design.fo.pole_radius\] must be in \(0, 1\], got 1.5"),
    (SYSTEM + '[design.fo]\nzeros = 1\n', r"\[design.fo.T\] missing: the design period T"),
    (SYSTEM + '[design.fo]\nT = 0.1\n[[design.fo.cases]]\nlabel = "a"\nzeros = 2.5\n',
     r"\[design.fo.cases\[0\].zeros\] must be an integer, got 2.5"),
    # [design.td]
    (SYSTEM + '[design.td]\nT = 0.1\ncriteron = "l2"\n',
     r"\[design.td\] unknown keys \['criteron'\] \(did you mean 'criterion'\?\)"),
    (SYSTEM + '[design.td]\nT = 0.1\nmax_iter = "many"\n', r"\[design.td.max_iter\] must be an integer, got 'many'"),
    (SYSTEM + '[design.td]\nT = 0.1\npoles = 500\n', r"\[design.td.poles\] must be from 0 to 60, got 500"),
    (SYSTEM + '[design.td]\ncriterion = "l2"\n', r"\[design.td.T\] missing: the sampling period T"),
    (SYSTEM + '[design.td]\nT = 0.1\ncriterion = "l3"\n', r"\[design.td.criterion\] criterion must be one of minmax, l1, l2"),
    # [export]
    (SYSTEM + '[export]\nT = 0.1\nmethdo = "zoh"\n', r"\[export\] unknown keys \['methdo'\] \(did you mean 'method'\?\)"),
    (SYSTEM + '[export]\nT = 0.1\nfmu = "no"\n', r"\[export.fmu\] must be true or false, got 'no'"),
    (SYSTEM + '[export]\nT = 0.1\nverify_steps = 5\n', r"\[export.verify_steps\] must be from 100 to 10000000, got 5"),
    (SYSTEM + '[export]\nmethod = "zoh"\n', r"\[export.T\] missing: the frame time T"),
    (SYSTEM + '[export]\nT = 0.1\n[export.realtime]\nduraton = 1.0\n',
     r"\[export.realtime\] unknown keys \['duraton'\] \(did you mean 'duration'\?\)"),
    # the top level and [design]
    ('[sytem]\nnum = [1.0]\n[study]\n', r"unknown top-level keys \['sytem'\] \(did you mean 'system'\?\)"),
    (SYSTEM + '[design.foo]\nT = 0.1\n', r"\[design\] unknown designs \['foo'\] \(did you mean 'fo'\?\)"),
]


@pytest.mark.parametrize("text,message", CASES, ids=[f"case{i}" for i in range(len(CASES))])
def test_each_section_refuses_a_bad_value_in_one_line(tmp_path, text, message):
    p = tmp_path / "hostile.toml"
    p.write_text(text)
    with pytest.raises(ProjectError, match=message) as ei:
        run_project(p, tmp_path / "out")
    assert str(ei.value).startswith(f"{p}: ") and "\n" not in str(ei.value)
    assert not (tmp_path / "out").exists()  # refused before anything is written


@pytest.mark.parametrize("i", [0, 7, 13, 20, 23])
def test_sdp_run_exits_2_with_one_error_line(tmp_path, i):
    text, message = CASES[i]
    p = tmp_path / "hostile.toml"
    p.write_text(text)
    r = runner.invoke(app, ["run", str(p), "--out", str(tmp_path / "out")])
    assert r.exit_code == 2, r.output
    lines = [ln for ln in r.output.splitlines() if ln.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: ") and "Traceback" not in r.output
    assert __import__("re").search(message, lines[0])


def test_export_cli_reads_the_project_table_with_the_same_reader(tmp_path):
    p = tmp_path / "x.toml"
    p.write_text(SYSTEM + '[export]\nT = 0.1\nform = "soss"\n')
    r = runner.invoke(app, ["export", "c", str(p), "--out", str(tmp_path / "c")])
    assert r.exit_code == 2
    assert f"error: {p}: [export.form] must be one of ['auto', 'sos', 'ss'], got 'soss' (did you mean 'sos'?)" in r.output
