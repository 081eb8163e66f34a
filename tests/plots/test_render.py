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
        axes[1, 0].set_xscale("log")
        axes[1, 0].set_yscale("log")
        axes[1, 0].set_ylabel(r"$\sigma^2$ (mathtext: the fonts a fork must not share)")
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


def _built(k: int):
    """A figure builder's body (seeded: the same figure every call)."""
    rng = np.random.default_rng(k)
    fig, axes = new_figure()
    axes[0, 0].plot(10 ** np.linspace(-3, 1, 40), 10 ** rng.uniform(-9, 1, 40), label=f"series {k}")
    axes[0, 0].set_xscale("log")
    axes[0, 0].set_yscale("log")
    fig.sdp_left_out = (("m", "unstable"),) if k % 2 else ()
    return finish(fig, axes, title=f"built {k}")


@pytest.mark.skipif(not hasattr(os, "fork"), reason="needs fork")
def test_builders_render_where_they_are_built_and_equal_eager_figures():
    from functools import partial

    builders = {f"b{k}": partial(_built, k) for k in range(4)}
    eager = _figrender.render_pngs({k: _built(i) for i, k in enumerate(builders)}, jobs=1)

    def extract(name, fig):
        return name, fig._suptitle.get_text()

    for jobs in (1, 3):
        out = _figrender.render_figures(builders, jobs=jobs, extract=extract)
        assert list(out) == list(builders)
        assert {k: png for k, (png, _) in out.items()} == eager
        assert {k: x for k, (_, x) in out.items()} == {k: (k, f"built {k[1:]}") for k in builders}


@pytest.mark.parametrize("jobs", [1, 2])
def test_builder_warnings_are_raised_here_and_errors_name_the_figure(tmp_path, jobs):
    import warnings

    def warns():
        warnings.warn("said while building", UserWarning, stacklevel=2)
        return _built(0)

    figs = {"a": partial_(_built, 1), "w": warns, "c": partial_(_built, 2)}
    with pytest.warns(UserWarning, match="said while building"):
        out = _figrender.render_figures(figs, jobs=jobs)
    assert set(out) == {"a", "w", "c"}

    def fails():
        raise ValueError("no data for it")

    with pytest.raises(RuntimeError, match="figure 'bad' failed to render: ValueError: no data for it"):
        _figrender.render_figures({"bad": fails, "odd": lambda: 3, "c": figs["c"]}, jobs=jobs)
    with pytest.raises(RuntimeError, match="figure 'odd' failed to render: TypeError: a figure builder returned int"):
        _figrender.render_figures({"odd": lambda: 3, "c": figs["c"], "a": figs["a"]}, jobs=jobs)
    out_dir = tmp_path / "rep"
    with pytest.raises(RuntimeError, match="'bad'"):
        write_report(out_dir, "t", [Section("s", figures=(FigureItem("a", figs["a"]), FigureItem("bad", fails)))],
                     jobs=jobs)
    assert not out_dir.exists()


def partial_(f, *a):
    from functools import partial

    return partial(f, *a)


def test_lazy_figure_item_caption_from_the_built_figure(tmp_path):
    from functools import partial

    def cap(fig):
        return "built figure" + ("; left out: " + fig.sdp_left_out[0][0] if fig.sdp_left_out else "")

    item = FigureItem("b1", partial(_built, 1), cap)
    assert item.build() is item.build()
    assert item.caption_for() == "built figure; left out: m"
    with pytest.raises(TypeError, match="caption must be text or a callable"):
        FigureItem("x", partial(_built, 1), 3)
    files = write_report(tmp_path / "r", "t", [Section("s", figures=(item, FigureItem("b2", partial(_built, 2), cap),
                                                                     FigureItem("b3", partial(_built, 3), "plain")))],
                         jobs=2)
    html = files["report.html"].read_text()
    assert html.count("built figure; left out: m") == 1 and "built figure" in html and "plain" in html
    assert files["b2.png"].read_bytes() == _figrender.render_png(_built(2))


def test_log_tick_labels_are_plain_text():
    from sdpkit._figstyle import plain_math

    assert plain_math(r"$\mathdefault{10^{-3}}$") == "10\u207b\u00b3"
    assert plain_math(r"$\mathdefault{2\times10^{4}}$") == "2\u00d710\u2074"
    assert plain_math(r"$\mathdefault{0.5}$") == "0.5"
    assert plain_math(r"$\mathdefault{10^{0.50}}$") == r"$\mathdefault{10^{0.50}}$"  # no plain form: kept
    assert plain_math("") == "" and plain_math("$") == "$"
    fig = _built(1)
    ax = fig.axes[0]
    fig.canvas.draw()
    labels = [t.get_text() for t in ax.get_xticklabels() + ax.get_yticklabels()
              + ax.get_xticklabels(minor=True) + ax.get_yticklabels(minor=True)]
    assert any(lab for lab in labels) and not any("$" in lab for lab in labels)
    assert "10\u207b\u00b9" in labels or "10\u207b\u00b2" in labels
    # a formatter the caller chose is kept
    from matplotlib.ticker import FormatStrFormatter

    fig2, axes = new_figure()
    axes[0, 0].plot([1, 100], [1, 2])
    axes[0, 0].set_xscale("log")
    axes[0, 0].xaxis.set_major_formatter(FormatStrFormatter("%g"))
    finish(fig2, axes)
    assert isinstance(axes[0, 0].xaxis.get_major_formatter(), FormatStrFormatter)


def test_png_has_savefigs_pixels_as_rgb_with_the_resolution():
    """The PNG of a laid-out figure: exactly savefig's pixels, without the (opaque) alpha."""
    import io

    from PIL import Image

    for fig in _figs(2).values():
        png = _figrender.render_png(fig)
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=fig.dpi)
        ours, theirs = Image.open(io.BytesIO(png)), Image.open(buf)
        assert ours.mode == "RGB" and theirs.mode == "RGBA"
        assert np.array_equal(np.asarray(ours.convert("RGBA")), np.asarray(theirs))
        assert ours.info["dpi"] == pytest.approx((fig.dpi, fig.dpi), abs=0.01)
    fig = _figs(1)["f0"]
    fig.patch.set_alpha(0.5)  # not opaque: the alpha channel stays
    assert Image.open(io.BytesIO(_figrender.render_png(fig))).mode == "RGBA"


def _builders(n=4):
    """Builders of figures with mathtext, log ticks, legends, footnotes and a second font size."""
    def build(k):
        rng = np.random.default_rng(100 + k)
        fig, axes = new_figure(2, 1, sharex=k % 2 == 0)
        for j in range(4 + k):
            axes[0, 0].plot(np.arange(40), rng.normal(size=40).cumsum(), label=f"series {j} ({k})")
        axes[1, 0].loglog(10 ** np.linspace(-3, 1, 40), 10 ** rng.uniform(-12 + k, 1, 40), marker="o")
        axes[1, 0].set_ylabel(r"$\sigma^2$ (math)" if k % 2 else "plain label")
        axes[0, 0].text(0.5, 0.5, f"note {k}", fontsize=6 + k, transform=axes[0, 0].transAxes)
        return finish(fig, axes, title=f"figure {k}", footnotes=[f"footnote of figure {k}"])

    return {f"g{k}": (lambda k=k: build(k)) for k in range(n)}


def test_shared_text_metrics_give_the_same_pngs_and_measure_each_text_once(monkeypatch):
    """Text metrics shared across Agg canvases (the figure measured at one size, drawn at
    another; the same tick labels in every figure): byte-identical PNGs, fewer measurements,
    matplotlib's own hook restored after, and a change of the font settings is a new key."""
    import matplotlib as mpl
    import matplotlib.text as mtext
    from matplotlib.backends.backend_agg import RendererAgg

    calls = []
    measure = RendererAgg.get_text_width_height_descent

    def counted(self, s, prop, ismath):
        calls.append(s)
        return measure(self, s, prop, ismath)

    monkeypatch.setattr(RendererAgg, "get_text_width_height_descent", counted)
    hook = mtext._get_text_metrics_with_cache
    builders = _builders()
    plain = {}
    for name, b in builders.items():
        plain[name] = _figrender.render_png(b())
    n_plain = len(calls)
    calls.clear()
    _figrender._METRICS.clear()
    shared = {name: _figrender._render_one(name, b, None, None)[0] for name, b in builders.items()}
    assert shared == plain
    assert mtext._get_text_metrics_with_cache is hook
    assert len(calls) < 0.6 * n_plain
    # other font settings, the same font properties: a new key (measured again), not the cache's sizes
    with mpl.rc_context({"font.sans-serif": ["DejaVu Serif"]}):
        calls.clear()
        serif = _figrender._render_one("g1", builders["g1"], None, None)[0]
        assert calls
        assert serif == _figrender.render_png(builders["g1"]()) != plain["g1"]
