"""PNG rendering of figures: one Agg pass each, optionally over forked processes.

:func:`render_pngs` turns ``name -> Figure`` into ``name -> PNG bytes``. Each figure is
drawn once (no ``bbox_inches="tight"``, which draws twice; figures from
:func:`sdpkit._figstyle.finish` are already laid out). With ``jobs > 1`` on a platform that
forks, the figures are split over forked worker processes (the figures are inherited by the
fork, never pickled; each worker opens its own fonts); each worker returns its PNG bytes. The PNGs carry no time stamp or
software tag that varies, so serial and parallel rendering give byte-identical files.

``jobs``: None reads ``SDPKIT_RENDER_JOBS`` (default 1: serial); 0 means one per CPU.
A figure that fails to render raises (naming it) and no PNG of the batch is returned, so a
caller that writes files writes nothing.
"""

from __future__ import annotations

import io
import os
from typing import Any, Mapping

__all__ = ["render_png", "render_pngs", "render_jobs", "DPI"]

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
    fig.savefig(buf, format="png", dpi=dpi, metadata=_META, **kw)
    return buf.getvalue()


def _render_many(figs: list[tuple[str, Any]], dpi: float | None) -> dict[str, bytes]:
    out = {}
    for name, f in figs:
        try:
            out[name] = render_png(f, dpi)
        except Exception as exc:
            raise RuntimeError(f"figure {name!r} failed to render: {type(exc).__name__}: {exc}") from exc
    return out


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


def _worker(chunk: list[tuple[str, Any]], dpi: float | None, fd: int) -> None:  # pragma: no cover - in the child
    import pickle

    _fresh_fonts()

    try:
        res: Any = ("ok", _render_many(chunk, dpi))
    except BaseException as exc:  # noqa: BLE001 - reported to the parent
        res = ("error", str(exc))
    data = pickle.dumps(res, protocol=pickle.HIGHEST_PROTOCOL)
    with os.fdopen(fd, "wb") as f:
        f.write(data)


def render_pngs(figures: Mapping[str, Any], jobs: int | None = None, dpi: float | None = None) -> dict[str, bytes]:
    """Render ``name -> Figure`` to ``name -> PNG bytes`` (in the order given; ``dpi`` as
    in :func:`render_png`), over
    ``jobs`` forked processes (see the module text). Raises ``RuntimeError`` naming the
    first figure that fails; nothing is returned then."""
    items = list(figures.items())
    n = min(render_jobs(jobs), len(items))
    if n <= 1 or len(items) < _MIN_PARALLEL or not hasattr(os, "fork"):
        return _render_many(items, dpi)
    import pickle

    # balance by a cost estimate: number of artists' data points is unknown cheaply, so
    # deal round-robin over the list (figures of one kind tend to sit together)
    chunks = [items[k::n] for k in range(n)]
    procs = []
    for chunk in chunks[1:]:
        rfd, wfd = os.pipe()
        pid = os.fork()
        if pid == 0:  # pragma: no cover - child
            code = 0
            try:
                os.close(rfd)
                _worker(chunk, dpi, wfd)
            except BaseException:  # noqa: BLE001
                code = 1
            finally:
                os._exit(code)
        os.close(wfd)
        procs.append((pid, rfd))
    results: dict[str, bytes] = {}
    error: str | None = None
    try:
        results.update(_render_many(chunks[0], dpi))
    except RuntimeError as exc:
        error = str(exc)
    for pid, rfd in procs:
        with os.fdopen(rfd, "rb") as f:
            data = f.read()
        os.waitpid(pid, 0)
        if error is not None:
            continue
        if not data:
            error = "a render process died without an answer"
            continue
        status, payload = pickle.loads(data)
        if status != "ok":
            error = payload
        else:
            results.update(payload)
    if error is not None:
        raise RuntimeError(error)
    return {name: results[name] for name, _ in items}
