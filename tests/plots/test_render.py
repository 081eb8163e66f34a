"""PNG rendering: one pass, serial == parallel byte for byte, a failing figure writes nothing."""

from __future__ import annotations

import os

import numpy as np
import pytest

from sdpkit import _figrender
from sdpkit._figstyle import finish, new_figure
from sdpkit.report import FigureItem, Section, write_report


def _figs(n=4):
    out = {}
    rng = np.random.default_rng(11)
    for k in range(n):
        fig, axes = new_figure(2, 1, sharex=True)
        for j in range(5):
            axes[0, 0].plot(np.arange(50), rng.normal(size=50).cumsum(), label=f"series {j}")
        axes[1, 0].plot(10 ** np.linspace(-3, 1, 50), 10 ** rng.uniform(-9, 1, 50))
        axes[1, 0].set_xscale("log")   # mathtext tick labels: the fonts a fork must not share
        axes[1, 0].set_yscale("log")
        out[f"f{k}"] = finish(fig, axes, title=f"figure {k}", footnotes=["a note under the axes"])
    return out


def _broken():
    """A real figure whose one artist fails when drawn (as a bad artist would)."""
    fig, axes = new_figure()
    (ln,) = axes[0, 0].plot([0, 1], [0, 1], label="x")

    def draw(renderer):
        raise ValueError("bad artist")

    ln.draw = draw
    return finish(fig, axes)


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_parallel_equals_serial_bytes():
    figs = _figs()
    serial = _figrender.render_pngs(figs, jobs=1)
    par = _figrender.render_pngs(figs, jobs=2)
    assert list(par) == list(serial) == list(figs)
    assert all(par[k] == serial[k] for k in figs)
    assert all(b.startswith(b"\x89PNG") for b in serial.values())
    again = _figrender.render_pngs(figs, jobs=1)   # deterministic: no time stamps
    assert again == serial


def test_render_jobs_from_environment(monkeypatch):
    monkeypatch.setenv("SDPKIT_RENDER_JOBS", "3")
    assert _figrender.render_jobs() == 3
    monkeypatch.setenv("SDPKIT_RENDER_JOBS", "0")
    assert _figrender.render_jobs() >= 1
    monkeypatch.setenv("SDPKIT_RENDER_JOBS", "many")
    with pytest.raises(ValueError, match="SDPKIT_RENDER_JOBS must be an integer >= 0"):
        _figrender.render_jobs()
    monkeypatch.delenv("SDPKIT_RENDER_JOBS")
    assert _figrender.render_jobs() == 1
    with pytest.raises(ValueError, match="render jobs must be an integer >= 0"):
        _figrender.render_jobs(-2)


@pytest.mark.parametrize("jobs", [1, 3])
def test_failing_figure_writes_nothing(tmp_path, jobs):
    if jobs > 1 and not hasattr(os, "fork"):
        pytest.skip("needs fork")
    figs = _figs(3)
    items = [FigureItem(k, f) for k, f in figs.items()]
    items.insert(2, FigureItem("broken", _broken()))
    out = tmp_path / "rep"
    with pytest.raises(RuntimeError, match="figure 'broken' failed to render: ValueError: bad artist"):
        write_report(out, "t", [Section("s", figures=tuple(items))], jobs=jobs)
    assert not out.exists() and list(tmp_path.iterdir()) == []
    # an existing report stays as it was
    write_report(out, "t", [Section("s", figures=tuple(FigureItem(k, f) for k, f in figs.items()))])
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    with pytest.raises(RuntimeError, match="broken"):
        write_report(out, "t", [Section("s", figures=tuple(items))], jobs=jobs)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before


def test_report_parallel_pngs_identical(tmp_path):
    figs = _figs(3)
    secs = [Section("s", figures=tuple(FigureItem(k, f) for k, f in figs.items()))]
    a = write_report(tmp_path / "a", "t", secs, jobs=1)
    b = write_report(tmp_path / "b", "t", secs, jobs=2)
    for k in figs:
        assert a[f"{k}.png"].read_bytes() == b[f"{k}.png"].read_bytes()
