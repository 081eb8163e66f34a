"""PNG rendering of figures: one Agg pass each, optionally over forked processes.

:func:`render_figures` turns ``name -> Figure`` (or ``name -> builder``, a zero-argument
callable returning the Figure) into ``name -> (PNG bytes, extra)``; :func:`render_pngs`
keeps the bytes only. Each figure is drawn once (no ``bbox_inches="tight"``, which draws
twice; figures from :func:`sdpkit._figstyle.finish` are already laid out). With ``jobs > 1``
on Linux the figures are shared over forked processes (:func:`sdpkit._forkmap.fork_map`:
each process, this one too, takes the next figure until none is left). A builder runs in
the process that renders its figure: figure construction and layout are parallel too,
and nothing is pickled but the results (each worker opens its own fonts).
``extract(name, figure)``, run there after the PNG, returns what else the caller needs of
a figure (an interactive spec, a caption); warnings raised while building are raised
again here, in figure order. The PNGs carry no time stamp or
software tag that varies, so serial and parallel rendering give byte-identical files.

``jobs``: None reads ``SDPKIT_RENDER_JOBS`` (default 1: serial); 0 means one per CPU.
A figure that fails to build or render raises (naming it) and no PNG of the batch is
returned, so a caller that writes files writes nothing.
"""

from __future__ import annotations

import io
import os
from contextlib import contextmanager
from typing import Any, Callable, Iterator, Mapping

__all__ = ["render_png", "render_pngs", "render_figures", "render_jobs", "build_figure", "DPI"]

#: resolution of the PNGs of figures not laid out by sdpkit._figstyle (its own DPI is the same)
DPI = 110
_META = {"Software": None}
#: below this many figures the fork costs more than it saves
_MIN_PARALLEL = 3


def render_jobs(jobs: int | None = None) -> int:
    """The number of render processes: ``jobs``, else ``SDPKIT_RENDER_JOBS``, else 1;
    0 means one per CPU."""
    if jobs is None:
        raw = os.environ.get("SDPKIT_RENDER_JOBS", "").strip()
        if not raw:
            return 1
        try:
            jobs = int(raw)
        except ValueError:
            raise ValueError(f"SDPKIT_RENDER_JOBS must be an integer >= 0, got {raw!r}") from None
    if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 0:
        raise ValueError(f"render jobs must be an integer >= 0 (0: one per CPU), got {jobs!r}")
    if jobs == 0:
        jobs = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    return max(1, jobs)


def _laid_out(fig: Any) -> bool:
    return hasattr(fig, "_sdp_layout") or fig.get_layout_engine() is not None


def render_png(fig: Any, dpi: float | None = None) -> bytes:
    """One figure as PNG bytes, drawn once with Agg. A figure laid out by
    :func:`sdpkit._figstyle.finish` renders at the resolution it was measured at (``dpi``
    None); any other figure at ``DPI``, cropped with ``bbox_inches='tight'`` unless a
    layout engine places it."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    buf = io.BytesIO()
    styled = hasattr(fig, "_sdp_layout")
    kw: dict[str, Any] = {} if _laid_out(fig) else {"bbox_inches": "tight"}
    if dpi is None:
        dpi = fig.dpi if styled else DPI
    if styled and dpi == fig.dpi and _plain_savefig():
        return _opaque_png(fig)
    fig.savefig(buf, format="png", dpi=dpi, metadata=_META, **kw)
    return buf.getvalue()


def _plain_savefig() -> bool:
    """Whether savefig would draw what the canvas draws (no transparency or colours of its own)."""
    import matplotlib as mpl

    rc = mpl.rcParams
    return not rc["savefig.transparent"] and rc["savefig.facecolor"] == "auto" and rc["savefig.edgecolor"] == "auto"


def _opaque_png(fig: Any) -> bytes:
    """The figure drawn once at its own resolution, the same pixels as ``savefig``; written
    as RGB when every pixel is opaque (a quarter less to compress) at zlib level 3: about
    half savefig's encoding time (RGBA, level 6) for files a few per cent smaller."""
    import numpy as np
    from PIL import Image

    fig.canvas.draw()
    rgba = np.asarray(fig.canvas.buffer_rgba())
    img = Image.fromarray(rgba[..., :3]) if bool((rgba[..., 3] == 255).all()) else Image.fromarray(rgba)
    buf = io.BytesIO()
    img.save(buf, format="png", compress_level=3, dpi=(fig.dpi, fig.dpi))
    return buf.getvalue()


def build_figure(obj: Any) -> Any:
    """The figure itself, or what a builder (a zero-argument callable) returns."""
    if hasattr(obj, "savefig") or not callable(obj):
        return obj
    fig = obj()
    if not hasattr(fig, "savefig"):
        raise TypeError(f"a figure builder returned {type(fig).__name__}, not a matplotlib Figure")
    return fig


Extract = Callable[[str, Any], Any]
Result = tuple[bytes, Any]


def _render_one(name: str, obj: Any, dpi: float | None, extract: Extract | None) -> Result:
    try:
        with shared_text_metrics():
            fig = build_figure(obj)
            png = render_png(fig, dpi)
            extra = extract(name, fig) if extract is not None else None
    except Exception as exc:
        raise RuntimeError(f"figure {name!r} failed to render: {type(exc).__name__}: {exc}") from exc
    return png, extra


#: text metrics of Agg renderers: rc settings -> (text, font, math, dpi) -> (width, height, descent)
_METRICS: dict[tuple, dict[tuple, tuple]] = {}
_METRICS_MAX = 50_000


@contextmanager
def shared_text_metrics() -> Iterator[None]:
    """Inside: the size of a text on an Agg canvas is measured once per process, not once per
    canvas. matplotlib caches text metrics per renderer; a figure from
    :func:`sdpkit._figstyle.finish` is measured at one size and drawn at another (a new
    renderer), so every label was measured twice, and the same tick labels again in every
    figure. The metrics of RendererAgg depend only on the text, the font properties, math
    or not, the resolution and the font/text/mathtext settings, which key the cache (the
    settings read once, here), so the figures are the same to the pixel. Other renderers,
    and matplotlib without the private hook, are left as they are."""
    import matplotlib as mpl
    import matplotlib.text as mtext
    from matplotlib.backends.backend_agg import RendererAgg

    original = getattr(mtext, "_get_text_metrics_with_cache", None)
    if original is None or getattr(original, "_sdp_shared", False):  # not this matplotlib, or already inside
        yield
        return
    rc = tuple((k, repr(v)) for k, v in sorted(mpl.rcParams.items()) if k.startswith(("font.", "text.", "mathtext.")))
    if sum(len(c) for c in _METRICS.values()) > _METRICS_MAX:
        _METRICS.clear()
    cache = _METRICS.setdefault(rc, {})

    def metrics(renderer: Any, text: str, fontprop: Any, ismath: Any, dpi: float) -> Any:
        if type(renderer) is not RendererAgg:
            return original(renderer, text, fontprop, ismath, dpi)
        prop = fontprop.copy()  # FontProperties is mutable: the key keeps a copy (as matplotlib's cache does)
        key = (text, prop, ismath, dpi, renderer.dpi)
        got = cache.get(key)
        if got is None:
            got = cache[key] = renderer.get_text_width_height_descent(text, prop, ismath)
        return got

    metrics._sdp_shared = True  # type: ignore[attr-defined]
    setattr(mtext, "_get_text_metrics_with_cache", metrics)  # noqa: B010 - a private hook of matplotlib.text
    try:
        yield
    finally:
        setattr(mtext, "_get_text_metrics_with_cache", original)  # noqa: B010


def _fresh_fonts() -> None:  # pragma: no cover - in the child
    """Drop every cached FreeType font the fork inherited. An inherited FT2Font shares its
    file offset with the parent's: both reading glyphs at once corrupts the reads ("too many
    hints", "invalid outline"). matplotlib clears its own font cache at fork; the mathtext
    parse cache (log-axis tick labels) holds font sets of its own."""
    import matplotlib.font_manager as fm
    from matplotlib import mathtext

    fm._get_font.cache_clear()  # type: ignore[attr-defined]  # private; matplotlib clears it at fork too
    cached = getattr(mathtext.MathTextParser, "_parse_cached", None)
    if cached is not None and hasattr(cached, "cache_clear"):
        cached.cache_clear()


def render_pngs(figures: Mapping[str, Any], jobs: int | None = None, dpi: float | None = None) -> dict[str, bytes]:
    """Render ``name -> Figure`` (or builder) to ``name -> PNG bytes``; see
    :func:`render_figures`."""
    return {k: v[0] for k, v in render_figures(figures, jobs=jobs, dpi=dpi).items()}


def render_figures(figures: Mapping[str, Any], jobs: int | None = None, dpi: float | None = None,
                   extract: Extract | None = None) -> dict[str, Result]:
    """Build (a builder is called) and render ``name -> Figure or builder`` to ``name ->
    (PNG bytes, extract(name, figure) or None)``, in the order given (``dpi`` as in
    :func:`render_png`), over ``jobs`` processes (see the module text). Raises
    ``RuntimeError`` naming the first figure that fails; nothing is returned then."""
    from ._forkmap import fork_map

    items = list(figures.items())
    n = render_jobs(jobs) if len(items) >= _MIN_PARALLEL else 1
    out = fork_map(lambda k: _render_one(items[k][0], items[k][1], dpi, extract), len(items), n, init=_fresh_fonts)
    return {name: r for (name, _), r in zip(items, out)}
