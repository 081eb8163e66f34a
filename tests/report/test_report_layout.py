"""The report page without a browser: answer first, tables split (nothing clipped), orders
as a matrix, interactive figures read back from the matplotlib figures, umask, atomicity,
the PDF's one-line error."""

from __future__ import annotations

import json
import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from matplotlib.figure import Figure

import sdpkit as sd
from sdpkit.report import Answer, FigureItem, Section, Table, write_report
from sdpkit.report._html import page_width_estimate
from sdpkit.report._plotly import figure_spec, plotly_missing
from sdpkit.report._tables import TABLE_PX, fmt_cell, key_columns, split_table

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def _fig(seed=0, log=False, two=False):
    rng = np.random.default_rng(seed)
    fig = Figure(figsize=(7.5, 4.5), layout="constrained")
    axs = fig.subplots(2, 1, sharex=True) if two else [fig.subplots()]
    x = np.linspace(0.01, 1, 50)
    for k in range(3):
        y = np.exp(rng.normal(size=50)) if log else rng.normal(size=50)
        axs[0].plot(x, y, label=f"m{k} (T = 0.1 s)")
        if two:
            axs[1].plot(x, y - 1, label=f"m{k}")
    if log:
        axs[0].set_xscale("log")
        axs[0].set_yscale("log")
    axs[0].set_title("title")
    axs[0].legend()
    return fig


def _wide(n=30):
    rng = np.random.default_rng(1)
    cols = ("method", *[f"T={0.01 * (k + 1):.4g}" for k in range(n)])
    rows = [(f"method-{i}", *[float(v) for v in rng.normal(size=n) * 1e-5]) for i in range(6)]
    return Table(cols, rows, caption="wide")


def test_wide_table_split_repeats_keys_and_keeps_every_column():
    t = _wide()
    text = [[fmt_cell(c) for c in r] for r in t.rows]
    groups = split_table(t.columns, text, key_columns(t.columns, t.rows))
    assert len(groups) > 1
    assert all(g[0] == 0 for g in groups)  # the key column repeats
    assert sorted({j for g in groups for j in g}) == list(range(len(t.columns)))
    assert page_width_estimate(t) <= TABLE_PX
    page = _page([Section("s", tables=(t,))])
    assert page.count("<th>method</th>") == len(groups)
    for c in t.columns[1:]:
        assert f"<th>{c}</th>" in page


def test_key_columns():
    assert key_columns(("method", "", "a"), [("x", "num", 1.0)]) == 2
    assert key_columns(("T", "a"), [(0.1, 1.0)]) == 1


def _page(sections, **kw):
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        write_report(d, "t", sections, **kw)
        with open(os.path.join(d, "report.html"), encoding="utf-8") as fh:
            return fh.read()


def test_summary_first_then_figures_then_tables():
    ans = Answer("which?", "this one.\n\nmore.", table=Table(("a", "b"), [("x", 1.0)]), flagged=("m: unstable",), kind="K")
    secs = [Section("first", text="p"), Section("study", text="t", tables=(Table(("a",), [("1",)]),),
                                                figures=(FigureItem("f1", _fig()),), answer=ans)]
    page = _page(secs)
    i_sum = page.index('<h2>Summary</h2>')
    assert i_sum < page.index("<h2>first</h2>") < page.index("<h2>study</h2>")
    assert "Question: which?" in page and "Answer: this one." in page and "<li>m: unstable</li>" in page
    sec = page[page.index("<h2>study</h2>"):]
    assert sec.index('class="plt"') < sec.index("<table>")


@pytest.mark.skipif(plotly_missing() is not None, reason="plotly not installed")
def test_plotly_embedded_once_and_offline():
    import plotly

    secs = [Section(f"s{i}", figures=(FigureItem(f"f{i}", _fig(i)),)) for i in range(3)]
    page = _page(secs)
    js = open(os.path.join(os.path.dirname(plotly.__file__), "package_data", "plotly.min.js"), encoding="utf-8").read()
    head = js[:200]
    assert page.count(head) == 1
    assert page.count('class="plt"') == 3
    assert "<script src=" not in page and "cdn" not in page.split(head)[0].lower()
    assert "<img alt=" not in page


def test_static_fallback_embeds_pngs():
    page = _page([Section("s", figures=(FigureItem("f", _fig()),))], interactive=False)
    assert page.count("data:image/png;base64,") == 1 and "Plotly.newPlot" not in page


def test_figure_spec_reads_the_data_back():
    fig = _fig(3, log=True, two=True)
    spec = figure_spec(fig)
    lines = fig.axes[0].get_lines()
    assert len(spec["data"]) == 6
    for ln, tr in zip(lines, spec["data"][:3]):
        np.testing.assert_allclose(tr["x"], ln.get_xdata(), rtol=1e-6)
        np.testing.assert_allclose(tr["y"], ln.get_ydata(), rtol=1e-6)
    lay = spec["layout"]
    assert lay["xaxis"]["type"] == "log" and lay["yaxis"]["type"] == "log"
    lo, hi = fig.axes[0].get_ylim()
    np.testing.assert_allclose(lay["yaxis"]["range"], [math.log10(lo), math.log10(hi)], rtol=1e-9)
    # the lower panel's "m0" joins the upper panel's "m0 (T = 0.1 s)": one legend entry toggles both
    top, bottom = spec["data"][0], spec["data"][3]
    assert top["legendgroup"] == bottom["legendgroup"] and top["showlegend"] and not bottom["showlegend"]
    assert lay["yaxis2"]["domain"][1] <= lay["yaxis"]["domain"][0]


def test_figure_spec_title_and_footnotes():
    fig = _fig(4)
    fig.suptitle("the title")
    fig.text(0.01, 0.01, "a footnote")
    spec = figure_spec(fig)
    assert spec["layout"]["title"]["text"] == "the title"
    texts = [a["text"] for a in spec["layout"]["annotations"]]
    assert "a footnote" in texts and not any("the title" in t for t in texts)


def test_figure_spec_proxy_legend_and_scatter_markers():
    from matplotlib.lines import Line2D

    fig = Figure()
    ax = fig.subplots()
    ax.plot([0.5], [0.5], "x", color="C0")
    ax.plot([0.2], [0.1], "o", mfc="none", color="C0")
    ax.scatter([1, 2], [1, 2], marker="s", color="C1", label="sq")
    fig.legend([Line2D([], [], color="C0", marker="x", ls="none")], ["model A"])
    spec = figure_spec(fig)
    poles, zeros, sq = spec["data"]
    assert poles["name"] == zeros["name"] == "model A" and poles["legendgroup"] == zeros["legendgroup"]
    assert poles["showlegend"] and not zeros["showlegend"]
    assert poles["marker"]["symbol"] == "x" and zeros["marker"]["symbol"] == "circle-open"
    assert sq["marker"]["symbol"] == "square" and sq["name"] == "sq"
    # an unlabelled panel under a labelled one joins its entry by colour
    fig = Figure()
    a1, a2 = fig.subplots(2, 1)
    a1.plot([0, 1], [0, 1], color="C2", label="m")
    a2.plot([0, 1], [0, -1], color="C2")
    fig.legend(*a1.get_legend_handles_labels())
    top, bottom = figure_spec(fig)["data"]
    assert top["legendgroup"] == bottom["legendgroup"] and not bottom["showlegend"]


def test_figure_spec_axvline_and_markevery():
    fig = Figure()
    ax = fig.subplots()
    ax.semilogy([1, 2, 3, 4, 5, 6], [1, 10, 100, 1000, 1e4, 1e5], "o-", markevery=2, label="a")
    ax.set_ylim(1e-1, 1e6)
    ax.axvline(2.5, ls=":")
    a, v = figure_spec(fig)["data"]
    assert a["marker"]["size"][0] > 0 and a["marker"]["size"][1] == 0 and a["marker"]["size"][2] > 0
    assert v["x"] == [2.5, 2.5]
    np.testing.assert_allclose(v["y"], [1e-1, 1e6], rtol=1e-6)


def test_figure_spec_gaps_twins_and_steps():
    fig = Figure()
    ax = fig.subplots()
    ax.step([0, 1, 2], [1.0, np.nan, np.inf], where="post", label="a")
    ax.twinx().plot([0, 1], [5, 6], "o", label="b")
    spec = figure_spec(fig)
    a, b = spec["data"]
    assert a["y"] == [1.0, None, None] and a["line"]["shape"] == "hv"
    assert b["mode"] == "markers" and spec["layout"]["yaxis2"]["overlaying"] == "y"
    json.dumps(spec, allow_nan=False)


def test_files_respect_the_umask_and_stay_atomic(tmp_path):
    out = tmp_path / "r"
    old = os.umask(0o022)
    try:
        write_report(out, "t", [Section("s", figures=(FigureItem("f", _fig()),))])
    finally:
        os.umask(old)
    modes = {p.name: p.stat().st_mode & 0o777 for p in out.iterdir() if not p.name.startswith(".")}
    assert modes and set(modes.values()) == {0o644}, modes
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    class Bad(Figure):
        def savefig(self, *a, **k):
            raise RuntimeError("boom")

    with pytest.raises(RuntimeError, match="boom"):
        write_report(out, "t2", [Section("s", figures=(FigureItem("g", Bad()),))])
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    old = os.umask(0o077)
    try:
        write_report(tmp_path / "p", "t", [Section("s")])
    finally:
        os.umask(old)
    assert {p.stat().st_mode & 0o777 for p in (tmp_path / "p").iterdir()} == {0o600}


def test_pdf_without_a_browser_is_one_line_and_writes_nothing(tmp_path):
    env = {**os.environ, "SDPKIT_CHROMIUM": str(tmp_path / "no-such-browser")}
    out = tmp_path / "out"
    p = subprocess.run([sys.executable, "-m", "sdpkit.cli", "run", "examples/first_order.toml", "--out", str(out), "--pdf"],
                       capture_output=True, text=True, env=env, cwd=os.path.dirname(os.path.dirname(os.path.dirname(__file__))),
                       timeout=120)
    assert p.returncode == 2, p.stderr
    err = [ln for ln in p.stderr.splitlines() if ln.strip()]
    assert len(err) == 1 and err[0].startswith("error: --pdf needs a headless Chromium") and "apt-get install chromium" in err[0]
    assert not out.exists()


@pytest.fixture(scope="module")
def small_sweep():
    s = sd.tf([1.0], [1.0, 1.2, 1.0])
    return sd.sweep(s, ["zoh", "tustin", "ab2", "rk4"], [0.05, 0.1, 0.2, 0.8, 1.6], [sd.step(), sd.sine(1.0, 1.0)],
                    indices=["mse", "max"], t_final=10.0)


def test_orders_matrix_and_answer_against_the_records(small_sweep):
    from sdpkit._workbench import orders_matrix, sweep_answer

    res = small_sweep
    m = orders_matrix(res)
    assert len(m.rows) == len(res.methods) and len(m.columns) == 1 + len(res.input_labels) * len(res.indices)
    for o in res.orders:
        j = m.columns.index(f"{o.input} {o.index.upper()}")
        i = [r[0] for r in m.rows].index(o.method)
        cell = m.rows[i][j]
        assert cell == (o.describe() if o.label else (o.order if math.isfinite(o.order) else "n/a"))
    a = sweep_answer(res)
    # the best method per (input, T), found independently from the records
    for r_i, T in enumerate(res.periods):
        for k, inp in enumerate(res.input_labels):
            cand = [(r.value, r.method) for r in res.records
                    if r.T == T and r.input == inp and r.index == "mse" and r.stable and not r.flag and math.isfinite(r.value)]
            cell = a.table.rows[r_i][2 + k]
            if cand:
                named = cell.split(" (")[0].split(", ")
                assert min(cand)[1] in named
                if len(named) > 1:  # ties only at the reference's accuracy
                    assert all(r.level for r in res.records if r.T == T and r.input == inp and r.index == "mse"
                               and r.method in named)
            else:
                assert cell == "none usable"
    flagged = {r.method for r in res.records if r.flag}
    assert {f.split(" at T")[0] for f in a.flagged} == flagged
    for line in a.flagged:  # each reason once, each period's own detail named
        meth = line.split(" at T")[0]
        pairs = {(r.flag, r.note) for r in res.records if r.method == meth and r.flag}
        flags = {f for f, _ in pairs}
        if len(flags) <= 2:
            assert all(line.count(f) == 1 for f in flags), line
            assert all(n in line for _, n in pairs if n), line
    assert re.match(r"Best MSE per input: ", a.answer)


def test_flagged_line_names_each_reason_once_with_each_periods_detail():
    from types import SimpleNamespace as NS

    from sdpkit._workbench import _flagged

    rec = [NS(method="ab2", T=T, channel="", flag="unstable model", note=f"model spectral radius {rho}")
           for T, rho in ((0.1157, 1.037), (0.1571, 1.56258))]
    rec += [NS(method="ab2", T=0.1571, channel="", flag="unstable model", note="again, ignored"),
            NS(method="rk2", T=0.1571, channel="", flag="diverged", note=""),
            NS(method="sage", T=0.05, channel="", flag="pole moved", note="by 0.1"),
            NS(method="sage", T=0.1, channel="", flag="pole moved", note="by 0.1")]
    res = NS(records=rec, periods=(0.05, 0.1, 0.1157, 0.1571), methods=[NS(label=m) for m in ("sage", "ab2", "rk2", "rk4")])
    assert _flagged(res, "") == [
        "sage at T = 0.05, 0.1 s: pole moved (by 0.1)",
        "ab2 at T = 0.1157, 0.1571 s: unstable model (model spectral radius 1.037 at T = 0.1157 s; "
        "model spectral radius 1.56258 at T = 0.1571 s)",
        "rk2 at T = 0.1571 s: diverged"]


def test_arso_answer_names_the_frame_time_of_a_winner_run_at_another_one():
    from types import SimpleNamespace as NS

    from sdpkit.nonlinear._project import arso_answer

    cols = ("J", "state", "unit", "ARSO-2 (3 successes / 50 trials)", "AB-2", "hamming (T = 0.25)")
    rows = [("J1", "x", "ft", 1.5, 1.8, 0.18), ("J2", "h", "ft", 1.5, 3.3, 0.15), ("J3", "v", "ft/s", 0.14, 0.17, "unstable")]
    study = NS(maneuvers=("one",), table_1_1=lambda: (cols, rows), stability=(), model_name="m", T=0.5)
    a = arso_answer(study).answer
    assert a.startswith("hamming at T = 0.25 s has the lowest RMS error on 2 of 3 states (x: hamming; h: hamming; "
                        "v: ARSO-2).")
    assert a.endswith("At T = 0.5 s itself (the comparison methods run at a shorter frame time, with more derivative "
                      "evaluations per second): ARSO-2 on 3 of 3 states.")
    rows2 = [("J1", "x", "ft", 1.5, 1.8, 2.0)]
    a2 = arso_answer(NS(maneuvers=("one",), table_1_1=lambda: (cols, rows2), stability=(), model_name="m", T=0.5)).answer
    assert a2 == "ARSO-2 has the lowest RMS error on 1 of 1 states (x: ARSO-2)."
