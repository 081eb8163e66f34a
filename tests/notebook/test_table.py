"""sdpkit.Table (a labelled ndarray) and to_pandas() in tidy long format, pandas optional."""

from __future__ import annotations

import pickle
import sys
import tomllib
from pathlib import Path

import numpy as np
import pytest

from sdpkit import Table, sweep, tf
from sdpkit.table import PANDAS_MISSING

pd = pytest.importorskip("pandas")
ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def res():
    s = tf([1.0, 0.5], [1.0, 1.2, 2.0, 0.4])
    return sweep(s, ["zoh", "tustin", {"label": "tustin-pw", "method": "tustin", "prewarp": 1.0}, "ab2"],
                 [0.02, 0.05, 0.3, 1.1], [{"kind": "step"}, {"kind": "sine", "frequency": 1.0}],
                 indices=("mse", "max"), t_final=12.0)


def test_table_is_the_old_array_with_labels(res):
    sine = res.input_labels[1]
    t = res.table(sine, "max")
    old = res._grid(sine, "max", None, lambda r: r.value, np.nan, float)
    assert np.isfinite(old).sum() >= 12
    assert isinstance(t, np.ndarray) and isinstance(t, Table)
    np.testing.assert_array_equal(np.asarray(t), old)
    assert t.rows == ("zoh", "tustin", "tustin-pw", "ab2") and t.columns == res.periods
    assert t.row_name == "method" and t.column_name == "T" and t.value_name == "max"
    # array behaviour: indexing, reductions and ufuncs as before
    assert type(t[1]) is np.ndarray and np.array_equal(t[1], old[1], equal_nan=True)
    assert np.isnan(t).sum() == np.isnan(old).sum()
    assert isinstance(np.nanmax(t), float)
    assert np.array_equal(t * 2, old * 2, equal_nan=True) and (t * 2).rows == t.rows
    assert type(pickle.loads(pickle.dumps(t))) is np.ndarray
    for m in t.rows:
        for T in t.columns:
            v = res.value(m, T, sine, "max")
            assert t.at(m, T) == v or (np.isnan(v) and np.isnan(t.at(m, T)))
    with pytest.raises(KeyError, match="no method 'rk9'"):
        t.at("rk9", 0.02)
    with pytest.raises(KeyError, match="no input 'sine'"):
        res.table("sine")
    with pytest.raises(ValueError, match="needs 2 row and 3 column labels"):
        Table(np.zeros((2, 3)), ["a"], [1, 2, 3])
    assert "method \\ T" in repr(t) and "tustin-pw" in repr(t)
    h = Table(np.ones((1, 1)), ["<b>"], ["&"], title="<i>")._repr_html_()
    assert "&lt;b&gt;" in h and "&amp;" in h and "&lt;i&gt;" in h


def test_tidy_long_frames(res):
    df = res.to_pandas()
    assert len(df) == len(res.records) == 4 * 4 * 2 * 2
    assert list(df.columns[:6]) == ["method", "T", "input", "channel", "index", "value"]
    one = df[(df.method == "tustin") & (df.input == "step") & (df["index"] == "mse")].set_index("T")["value"]
    for T in res.periods:
        assert one[T] == res.value("tustin", T, "step", "mse")
    long = res.table("step", "mse").to_pandas()
    assert list(long.columns) == ["method", "T", "mse"] and len(long) == 16
    wide = res.table("step", "mse").to_pandas(wide=True)
    assert wide.loc["tustin", 0.3] == res.value("tustin", 0.3, "step", "mse")
    rec = res.recommend({"mse": 1e-4, "max": 1e-2})
    rdf = rec.to_pandas()
    assert len(rdf) == len(rec.entries) * 2 and set(rdf["index"]) == {"mse", "max"}
    e = rec.entries[0]
    row = rdf[(rdf.method == e.method) & (rdf.input == e.input) & (rdf["index"] == "mse")].iloc[0]
    assert row["status"] == e.status and row["budget"] == 1e-4


def test_td_cross_table_and_frame():
    from sdpkit.design import td
    from sdpkit.design._td_inputs import ERROR_KEYS

    r = td(tf([1.0], [1.0, 1.4, 1.0]), 0.1, inputs=["step", "ramp"], combined=True)
    x = r.cross("l2")
    assert isinstance(x, Table) and x.rows == ("step", "ramp", "weighted") and x.columns == ("step", "ramp")
    assert x.at("weighted", "ramp") == r.weighted.errors["ramp"]["l2"]
    df = r.to_pandas()
    assert len(df) == 3 * 2 * len(ERROR_KEYS) and set(df.columns) == {"design", "class", "error", "value"}


def test_wordlength_and_parallel_frames():
    from sdpkit.parallel._project import study_from_table
    from sdpkit.precision import wordlength_study
    from sdpkit.project import ProjectContext

    A = [[-0.3236575, 0.0, 1.0], [0.0, 0.0, 1.0], [-1.169521, 0.0, -0.4809339]]
    B = [[0.01785196], [0.0], [-1.379406]]
    w = wordlength_study(A, B, t_final=2.0, T_min=0.01, T_max=0.1, n_T=3, formats=("binary32",),
                         roundings=("nearest",), methods=("euler", "ab2"), claim=False)
    df = w.to_pandas()
    assert len(df) == 2 * 3 * 4 and set(df["state"]) == {"x1", "x2", "x3", "mean"}
    c = w.curves[1]
    got = df[(df.method == c.method) & (df.state == "x2")].sort_values("T")["error"].to_numpy()
    np.testing.assert_array_equal(got, c.state_error[np.argsort(c.T), 1])
    doc = tomllib.loads(f"""
[system]
A = {A}
B = {B}
C = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
[parallel]
methods = ["euler"]
formats = ["binary32"]
P = [1, 3]
schemes = ["synchronous"]
T = [0.03125]
baseline_T = 0.03125
processors = ["am9511-1977", "modern-core"]
measure_threads = 1
[[parallel.case]]
name = "sp"
system = true
t_final = 1.0
u = 1.0
""")
    st = study_from_table(doc["parallel"], ProjectContext(path=ROOT / "x.toml", project=doc))
    pdf = st.to_pandas()
    assert len(pdf) == len(st.configs) * 2 and set(pdf["processor"]) == {"am9511-1977", "modern-core"}
    assert pdf[pdf.P == 3]["error"].iloc[0] == [c for c in st.configs if c.P == 3][0].error


def test_arso_study_frame(pendulum):
    from sdpkit.nonlinear import arso_study

    st = arso_study(pendulum, terms=(1, 2), restarts=1, workers=1, T=0.2, T_compare=0.1, max_trials=300,
                    compare=(), check=("ab-2",))
    df = st.to_pandas()
    lev = st.level(2)
    lam = df[(df.terms == 2) & (df.kind == "lambda")]
    assert list(lam["name"]) == ["lambda_1", "lambda_0"] and np.array_equal(lam["value"], lev.lambdas)
    J = df[(df.terms == 2) & (df.kind == "J")]
    assert list(J["name"]) == list(st.states) and np.array_equal(J["value"], lev.J)


def test_without_pandas_a_clear_error(res, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)   # import pandas -> ImportError
    with pytest.raises(ImportError, match="to_pandas needs pandas"):
        res.to_pandas()
    with pytest.raises(ImportError) as e:
        res.table().to_pandas()
    assert str(e.value) == PANDAS_MISSING
    assert len(res.tidy()) == len(res.records)   # the rows still work
