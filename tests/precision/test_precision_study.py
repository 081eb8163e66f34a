"""The report's Part II: error model (eqs. 2-7 .. 2-13), the study's findings, the CLI."""

import json
import math

import numpy as np
import pytest
from typer.testing import CliRunner

from sdpkit.precision import (
    characteristic_frequency,
    crossing,
    error_measure,
    error_model,
    increment,
    roundoff_error,
    truncation_error,
    wordlength_study,
)

A = np.array([[-0.3236575, 0, 1], [0, 0, 1], [-1.169521, 0, -0.4809339]])
B = np.array([[0.01785196], [0.0], [-1.379406]])


def test_error_model_equations():
    z = np.array([1e-6, 1e-4, 1e-2, 0.3])
    assert np.allclose(truncation_error(z, 1), z / 2, rtol=1e-14)  # eq. 2-7
    assert np.allclose(increment(z, 2), z * (1 + z / 2))  # eq. 2-8
    assert np.allclose(truncation_error(z, 2), z**2 / (6 * np.abs(1 + z / 2)))  # eq. 2-9
    assert np.allclose(roundoff_error(z, 1, nb=23), 2.0**-23 / z)  # eq. 2-12
    assert np.allclose(roundoff_error(z, 2, nb=47), 2.0**-47 / np.abs(z * (1 + z / 2)))  # eq. 2-13
    assert np.allclose(roundoff_error(z, 2, nb=23, statistic="median"), roundoff_error(z, 2, nb=23) / 2)
    # the lines cross where C |z|**(p+1) = 2**-Nb
    assert math.isclose(crossing(2, nb=23), (6 * 2.0**-23) ** (1 / 3))
    assert 0.0085 < crossing(2, nb=23) < 0.0095  # the report: about 0.01
    for p, nb in ((1, 23), (2, 23), (1, 47), (2, 47)):
        zc = crossing(p, nb=nb)
        assert math.isclose(truncation_error(zc, p), roundoff_error(zc, p, nb=nb), rel_tol=1e-12)
    # Fig. 2-1: on the 47-bit machine, first order, truncation >= 100 x round-off on [1e-4, 1e-3]
    zz = np.logspace(-4, -3, 20)
    assert np.all(truncation_error(zz, 1) >= 100 * roundoff_error(zz, 1, nb=47))
    # and below 1e-6 .. 1e-5 round-off dominates for the second-order method
    assert crossing(2, nb=47) < 1e-4 and np.all(roundoff_error(zz / 100, 2, nb=47) > truncation_error(zz / 100, 2))
    with pytest.raises(ValueError, match="exactly one"):
        roundoff_error(0.1, 2)
    with pytest.raises(ValueError, match="order"):
        truncation_error(0.1, 0)


def test_characteristic_frequency_of_eq_2_14():
    w = characteristic_frequency(A)
    assert abs(w.real + 0.4023) < 5e-5 and abs(w.imag - 1.0786) < 5e-5
    assert abs(abs(w) - 1.1512) < 5e-5
    assert abs(0.002 * abs(w) - 0.0023) < 5e-5  # the report's |h w_c| at 2 ms
    m = error_model(2, w, nb=23)
    assert math.isclose(m.T_cross, crossing(2, nb=23) / abs(w))
    assert 0.1 * m.T_cross < m.T_optimum() < m.T_cross
    with pytest.raises(ValueError, match="square"):
        characteristic_frequency([[1, 2, 3]])


def test_error_measure_behaves_at_zero_crossings():
    t = np.linspace(0, 10, 1001)[:, None]
    x = np.sin(t)  # passes through zero
    e = error_measure(x + 1e-6, x, np.array([2.0]))
    assert np.allclose(e, 0.5e-6)
    assert np.isfinite(error_measure(np.zeros((5, 1)) + 1e-9, np.zeros((5, 1)), np.array([0.0]))).all()


@pytest.fixture(scope="module")
def study():
    return wordlength_study(
        A, B, t_final=10.0, T_min=1e-4, T_max=0.1, n_T=13, formats=["binary32", "sdp23", "sdp47"],
        roundings=["nearest", "zero"], methods=["ab2"], state_names=["alpha", "theta", "q"],
    )


def test_study_minimum_for_the_short_word_and_none_for_the_long(study):
    near = study.best("ab2", "binary32", "nearest")
    chop = study.best("ab2", "binary32", "zero")
    assert near.interior and chop.interior  # a minimum inside 0.1 ms .. 100 ms
    assert near.rise > 2 and chop.rise > 2  # and the error rises again below it
    assert chop.T_opt > near.T_opt  # chopping's minimum at the larger step
    assert 2e-4 < near.T_opt < 3e-3 and 1e-3 < chop.T_opt < 2e-2
    s23 = study.best("ab2", "sdp23", "nearest")
    assert s23.interior and s23.T_opt >= near.T_opt  # one bit shorter: a larger optimal step
    for r in ("nearest", "zero"):
        long = study.best("ab2", "sdp47", r)
        assert not long.interior and long.T_opt == study.T.min()
        c = study.curve("ab2", "sdp47", r)
        assert np.all(np.diff(c.error) > 0)  # falls all the way down the range
    # the short word's truncation branch coincides with the long word's
    c32, c47 = study.curve("ab2", "binary32", "nearest"), study.curve("ab2", "sdp47", "nearest")
    assert np.allclose(c32.error[-4:], c47.error[-4:], rtol=0.05)


def test_the_reports_claim(study):
    cl = study.claim
    assert (cl.fast.format, cl.fast.T, cl.slow.format, cl.slow.T) == ("binary32", 0.002, "sdp47", 1 / 32)
    assert cl.ratio > 50  # the report: almost two orders of magnitude
    assert all(r > 10 for r in cl.state_ratio)
    d = study.to_dict()
    assert {"optimum", "curves", "claim"} <= set(d)
    assert set(d["optimum"][0]) >= {"method", "format", "rounding", "T_opt", "error"}
    json.dumps(d)


def test_study_is_reproducible_with_stochastic_rounding():
    kw = dict(t_final=2.0, T=[0.001, 0.01], formats=["bfloat16"], roundings=["stochastic"], methods=["euler"],
              claim=None)
    a = wordlength_study(A, B, rng=3, **kw)
    with pytest.warns(DeprecationWarning, match="rng="):
        b = wordlength_study(A, B, seed=3, **kw)
    c = wordlength_study(A, B, rng=np.random.default_rng(4), **kw)
    assert np.array_equal(a.curves[0].state_error, b.curves[0].state_error)
    assert not np.array_equal(a.curves[0].state_error, c.curves[0].state_error)
    with pytest.raises(ValueError, match="T_min < T_max"):
        wordlength_study(A, B, T_min=0.1, T_max=0.01)
    with pytest.raises(ValueError, match="valid formats"):
        wordlength_study(A, B, T=[0.01], formats=["binary8"])
    with pytest.raises(ValueError, match="no default"):
        wordlength_study(A, B)
    with pytest.raises(ValueError, match="claim"):
        wordlength_study(A, B, T=[0.01], claim={"fast": {}})


PROJECT = """
title = "short period, small"
[system]
A = [[-0.3236575, 0.0, 1.0], [0.0, 0.0, 1.0], [-1.169521, 0.0, -0.4809339]]
B = [[0.01785196], [0.0], [-1.379406]]
C = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
[wordlength]
formats = ["binary32", "sdp47"]
roundings = ["nearest"]
methods = ["ab2"]
t_final = 4.0
T = [0.0005, 0.002, 0.01, 0.05]
states = ["alpha", "theta", "q"]
"""


def test_cli_json_and_report(tmp_path):
    from sdpkit.cli import app

    p = tmp_path / "sp.toml"
    p.write_text(PROJECT)
    out = tmp_path / "rep"
    r = CliRunner().invoke(app, ["wordlength", str(p), "--json", "--out", str(out)])
    assert r.exit_code == 0, r.output
    d = json.loads(r.stdout)
    assert [(o["method"], o["format"], o["rounding"]) for o in d["optimum"]] == [
        ("ab2", "binary32", "nearest"), ("ab2", "sdp47", "nearest")]
    assert all(set(o) >= {"method", "format", "rounding", "T_opt", "error"} for o in d["optimum"])
    assert len(d["curves"]) == 2 and len(d["curves"][0]["error"]) == 4 and d["claim"]["ratio"] > 10
    assert (out / "report.html").is_file() and (out / "wordlength_fig2_1.png").is_file()
    assert (out / "wordlength_state_3.png").is_file() and (out / "wordlength_optimum.csv").is_file()
    res = json.loads((out / "results.json").read_text())
    assert "wordlength" in res["sections"] and "report.html" in d["files"]
    r = CliRunner().invoke(app, ["wordlength", str(p)])  # the rich table
    assert r.exit_code == 0 and "ab2" in r.output and "ratio" in r.output
    bad = tmp_path / "bad.toml"
    bad.write_text(PROJECT.replace('formats = ["binary32", "sdp47"]', 'formats = ["binary31"]'))
    r = CliRunner().invoke(app, ["wordlength", str(bad)])
    assert r.exit_code == 2 and "valid formats" in r.output
    bad.write_text(PROJECT + "n_steps = 3\n")
    r = CliRunner().invoke(app, ["wordlength", str(bad)])
    assert r.exit_code == 2 and "unknown keys" in r.output


def test_project_handler_for_sdp_run(tmp_path):
    # `sdp run` = project_sections + write_report (the latter exercised by the CLI test)
    from sdpkit.project import project_sections

    p = tmp_path / "sp.toml"
    p.write_text(PROJECT)
    title, sections = project_sections(p)
    sec = [s for s in sections if s.key == "wordlength"][0]
    assert title == "short period, small" and "ratio" in sec.text
    assert {f.name for f in sec.figures} >= {"wordlength_total", "wordlength_fig2_1", "wordlength_state_1"}
    assert len(sec.records) == 2 * 4 * 3 and sec.data["claim"]["ratio"] > 10


def test_project_reads_the_former_period_names_with_a_warning(tmp_path):
    from sdpkit.precision._project import _renamed

    with pytest.warns(DeprecationWarning, match="h_min is now T_min"):
        t = _renamed({"h_min": 1e-3, "h_max": 0.1, "n_h": 3, "claim": {"fast": {"method": "ab2", "h": 0.002}}})
    assert t == {"T_min": 1e-3, "T_max": 0.1, "n_T": 3, "claim": {"fast": {"method": "ab2", "T": 0.002}}}
    with pytest.raises(ValueError, match="give T_min only"):
        _renamed({"h_min": 1e-3, "T_min": 1e-3})
