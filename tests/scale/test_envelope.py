"""The envelope study against closed forms: the pendulum's trim and Jacobian, worst cases as
the maximum of independent sweeps, the envelope's T, serial == Dask, resuming."""

from __future__ import annotations

import json
import math
import warnings
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import sdpkit as sk
from sdpkit.cli import app
from sdpkit.envelope import envelope_study, grid_points, operating_point
from sdpkit.nonlinear import load_model
from sdpkit.study import sweep

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
G, M, C = 9.80665, 0.2, 0.4
METHODS = ["tustin", "ab-2", "rk-4"]
PERIODS = [0.01, 0.03, 0.08]
INPUTS = [{"kind": "step", "amplitude": 0.01}]


def _closed_form(theta, l):
    """The pendulum trimmed at theta: tau = m g l sin(theta); A, B in closed form."""
    A = np.array([[0.0, 1.0], [-(G / l) * math.cos(theta), -C]])
    B = np.array([[0.0], [1.0 / (M * l * l)]])
    return M * G * l * math.sin(theta), A, B


@pytest.fixture(scope="module")
def model():
    return load_model(EXAMPLES / "pendulum_model.toml")


def test_trim_and_jacobian_match_the_closed_form(model):
    rng = np.random.default_rng(1616)
    for theta, l in zip(rng.uniform(-1.5, 1.5, 12), rng.uniform(0.1, 3.0, 12)):
        op = operating_point(model, {"theta": float(theta), "l": float(l)})
        tau, A, B = _closed_form(theta, l)
        assert abs(op.u[0] - tau) <= 1e-13 * max(1.0, abs(tau))
        assert np.max(np.abs(op.A - A)) <= 1e-13 * np.max(np.abs(A))
        assert np.max(np.abs(op.B - B)) <= 1e-13 * np.max(np.abs(B))
        assert op.residual <= 1e-13 and op.x[0] == theta
    with pytest.raises(ValueError, match="solved by the model's trim"):
        operating_point(model, {"tau": 1.0})
    with pytest.raises(ValueError, match="not a state, input or parameter"):
        operating_point(model, {"nosuch": 1.0})


def _independent(theta, l, T, index="max"):
    """The pendulum's error at one point by a sweep of the closed-form linearization."""
    _, A, B = _closed_form(theta, l)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        res = sweep(sk.ss(A, B, [[1.0, 0.0]], [[0.0]]), METHODS, [T], INPUTS, indices=[index], t_final=10.0)
    return {r.method: (math.inf if r.flag else r.value) for r in res.records}


@pytest.fixture(scope="module")
def study(model):
    pts = grid_points({"theta": [0.0, 0.6, 1.2], "l": [0.4, 0.7]})
    return envelope_study(model, pts, outputs=["theta"], methods=METHODS, periods=PERIODS, inputs=INPUTS,
                          indices=["max"], budget={"max": 2e-5}, executor="serial")


def test_worst_case_is_the_max_of_independent_sweeps(study):
    by_T = {T: [_independent(p.values["theta"], p.values["l"], T) for p in study.points] for T in PERIODS}
    for w in study.worst:
        vals = [d[w.method] for d in by_T[w.T]]
        k = int(np.argmax(vals))
        assert w.point == k
        assert w.value == pytest.approx(vals[k], rel=1e-9)


def test_envelope_T_meets_the_budget_everywhere_and_5_percent_more_fails(study):
    assert {b.method for b in study.budgets} == set(METHODS)
    for b in study.budgets:
        assert b.status == "met" and b.T is not None
        at_T = [_independent(p.values["theta"], p.values["l"], b.T)[b.method] for p in study.points]
        assert max(at_T) <= 2e-5
        lim = study.points[b.limiting].values
        assert _independent(lim["theta"], lim["l"], 1.05 * b.T)[b.method] > 2e-5
        assert b.T_above == pytest.approx(1.05 * b.T) and b.ratio_above > 1.0 >= b.ratio


def test_envelope_serial_equals_local_cluster(model, study, dask_client):
    pts = [dict(p.values) for p in study.points]
    again = envelope_study(model, pts, outputs=["theta"], methods=METHODS, periods=PERIODS, inputs=INPUTS,
                           indices=["max"], executor=dask_client)
    assert again.records == study.records
    assert again.worst == study.worst
    assert [p.A.tolist() for p in again.points] == [p.A.tolist() for p in study.points]


PROJECT = """
title = "tiny envelope"
[envelope]
model = "{model}"
grid = {{ theta = [0.0, 0.3, 0.6, 0.9, 1.2, 1.5] }}
outputs = ["theta"]
methods = ["tustin", "ab-2"]
periods = [0.02, 0.05]
inputs = [{{ kind = "step", amplitude = 0.01 }}]
indices = ["max"]
"""


class _Stop(Exception):
    pass


def test_resume_after_an_interruption_computes_only_the_missing_points(tmp_path, monkeypatch):
    import sdpkit.envelope._study as es
    from sdpkit.project import journal_path, run_project

    proj = tmp_path / "env.toml"
    proj.write_text(PROJECT.format(model=(EXAMPLES / "pendulum_model.toml").as_posix()))
    out = tmp_path / "report"
    done: list[float] = []
    real = es._point_task

    def counting(task):
        if len(done) == 4 and not resumed:
            raise _Stop
        done.append(task[1]["theta"])
        return real(task)

    monkeypatch.setattr(es, "_point_task", counting)
    resumed = False
    with pytest.raises(_Stop):
        run_project(proj, out, executor="serial", journal=True)
    assert done == [0.0, 0.3, 0.6, 0.9] and journal_path(out).exists() and not out.exists()
    resumed = True
    done.clear()
    run_project(proj, out, executor="serial", resume=True)
    assert done == [1.2, 1.5]
    assert not journal_path(out).exists()
    fresh = tmp_path / "fresh"
    run_project(proj, fresh, executor="serial")
    a = json.loads((out / "results.json").read_text())["sections"]["envelope"]
    b = json.loads((fresh / "results.json").read_text())["sections"]["envelope"]
    assert a["worst"] == b["worst"] and a["points"] == b["points"]


def test_cli_envelope(tmp_path):
    proj = tmp_path / "env.toml"
    proj.write_text(PROJECT.format(model=(EXAMPLES / "pendulum_model.toml").as_posix()))
    runner = CliRunner()
    res = runner.invoke(app, ["envelope", str(proj), "--serial", "--json"])
    assert res.exit_code == 0, res.output
    d = json.loads(res.stdout)
    assert len(d["points"]) == 6 and len(d["worst"]) == 4
    bad = runner.invoke(app, ["envelope", str(proj), "--resume"])
    assert bad.exit_code == 2 and "--resume needs --out" in bad.output
    both = runner.invoke(app, ["envelope", str(proj), "--serial", "--scheduler", "tcp://127.0.0.1:9"])
    assert both.exit_code == 2 and "at most one of" in both.output
    proj.write_text(PROJECT.format(model=(EXAMPLES / "pendulum_model.toml").as_posix()).replace("outputs", "outputz"))
    typo = runner.invoke(app, ["envelope", str(proj), "--serial"])
    assert typo.exit_code == 2 and "unknown keys ['outputz']" in typo.output and "Traceback" not in typo.output


def test_word_length_is_an_envelope_dimension(model):
    from sdpkit.precision import error_measure, simulate_linear
    from sdpkit.reference import uniform_states as step_states

    pts = grid_points({"theta": [0.0, 1.0], "l": [0.3, 0.9]})
    wl = {"formats": ["binary16", "sdp23"], "methods": ["ab2"], "amplitude": 0.01}
    st = envelope_study(model, pts, outputs=["theta"], methods=["tustin"], periods=[0.02, 0.1], inputs=INPUTS,
                        indices=["max"], executor="serial", wordlength=wl)
    assert "ab2 @ binary16" in st.methods and "ab2 @ sdp23" in st.methods
    for fmt in wl["formats"]:
        for T in (0.02, 0.1):
            vals = []
            for p in pts:
                _, A, B = _closed_form(p["theta"], p["l"])
                N = int(round(10.0 / T))
                fine = step_states(A, B, 0.01, 10.0 / 4000, 4000)
                sim = simulate_linear(A, B, 0.01, T, N, method="ab2", format=fmt)
                vals.append(error_measure(sim.x, step_states(A, B, 0.01, T, N), np.ptp(fine, axis=0))[0])
            w = st.worst_case(f"ab2 @ {fmt}", T)
            assert w.index == "wordlength" and w.point == int(np.argmax(vals))
            assert w.value == pytest.approx(max(vals), rel=1e-6)
    with pytest.raises(ValueError, match="unknown keys"):
        envelope_study(model, pts, outputs=["theta"], executor="serial", wordlength={"formats": ["sdp23"], "bits": 3})
