"""The one figure style of sdpkit (matplotlib, no pyplot state).

Every figure module (``sdpkit.plots``, ``design._plots_fo``, ``nonlinear._plots``,
``precision._plots``, ``parallel._plots``, the real-time report) builds its figures here:

- :func:`series_styles` gives colour x marker x line style tuples that stay distinct for up
  to 40 series (:data:`MAX_DISTINCT`); :class:`StyleMap` hands them out by key, so the
  versions of one model (designed at one T, run at another) share colour and marker.
- :func:`new_figure` makes a figure with a *fixed* layout in inches (no constrained layout:
  it re-measures every artist several times per draw); :func:`finish` measures the
  decorations once (tick labels, titles, the legend, the footnotes) and places the axes,
  the legend to the right of the axes (never over the data) and the footnotes under them.
- :func:`fit_limits` fits an axis to the values that carry information (finite, and
  positive on a log axis), padded, so a diverging or exact point does not flatten the rest.

A figure from :func:`finish` saves in one rendering pass: ``savefig`` without
``bbox_inches="tight"`` (which draws the figure twice), see :mod:`sdpkit._figrender`.
"""

from __future__ import annotations

import re
import textwrap
from dataclasses import dataclass
from typing import Any, Hashable, Iterable, Sequence

import numpy as np

__all__ = ["MAX_DISTINCT", "Style", "StyleMap", "series_styles", "new_figure", "finish", "fit_limits", "trace_problem",
           "left_out_note",
           "EXACT", "FONT"]

#: ten well-separated colours (matplotlib's "tab10")
PALETTE = ("#1f77b4", "#ff7f0e", "#2ca02c", "#d62728", "#9467bd", "#8c564b", "#e377c2", "#7f7f7f",
           "#bcbd22", "#17becf")
MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*")
LINESTYLES = ("-", "--", "-.", ":")
#: the style tuples are pairwise distinct up to this many series
MAX_DISTINCT = len(PALETTE) * len(LINESTYLES)
#: the exact / reference trace: black, thick, under the others
EXACT: dict[str, Any] = {"color": "k", "lw": 1.7, "zorder": 1.5}
FONT = {"title": 10.0, "label": 9.0, "tick": 8.0, "legend": 7.5, "foot": 7.5}
#: the resolution figures are laid out at, and rendered at by :func:`sdpkit._figrender.render_png`:
#: text widths do not scale exactly with the resolution (hinting), so measure where you render
DPI = 110.0


@dataclass(frozen=True)
class Style:
    """Colour, marker and line style of one series."""

    color: str
    marker: str
    linestyle: str

    def kw(self, marker: bool = True) -> dict[str, Any]:
        """Keyword arguments for ``Axes.plot``."""
        d: dict[str, Any] = {"color": self.color, "ls": self.linestyle}
        if marker:
            d["marker"] = self.marker
        return d


def series_styles(n: int) -> list[Style]:
    """``n`` styles; tuples ``(colour, marker, line style)`` are pairwise distinct for
    ``n <= MAX_DISTINCT`` (colour cycles every 10, line style changes every 10, marker
    cycles every 8, so neighbours also differ in marker)."""
    if n < 0:
        raise ValueError(f"number of series must be >= 0, got {n}")
    return [Style(PALETTE[i % len(PALETTE)], MARKERS[i % len(MARKERS)],
                  LINESTYLES[(i // len(PALETTE)) % len(LINESTYLES)]) for i in range(n)]


class StyleMap:
    """Styles handed out by key in first-come order: the same key, the same style."""

    def __init__(self, keys: Iterable[Hashable] = ()) -> None:
        self._map: dict[Hashable, Style] = {}
        for k in keys:
            self[k]

    def __getitem__(self, key: Hashable) -> Style:
        if key not in self._map:
            i = len(self._map)
            self._map[key] = series_styles(i + 1)[i]
        return self._map[key]

    def __len__(self) -> int:
        return len(self._map)


def fit_limits(values: Any, log: bool = False, pad: float = 0.06, floor: float | None = None) -> tuple[float, float] | None:
    """Limits spanning the informative ``values`` (finite; > 0 on a log axis), padded by
    ``pad`` of the span (on a log axis: of the decades, 0.15 to 0.5 decade). ``floor`` (log only) is the smallest
    lower limit. None if nothing carries information."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    if log:
        v = v[v > 0]
    if v.size == 0:
        return None
    lo, hi = float(v.min()), float(v.max())
    if log:
        a, b = np.log10(lo), np.log10(hi)
        span = max(b - a, 0.5)
        d = min(max(pad * span, 0.15), 0.5)  # decades
        a, b = a - d, b + d
        if b - a < 1.0:  # at least one decade, centred
            c = 0.5 * (a + b)
            a, b = c - 0.5, c + 0.5
        lo2, hi2 = 10.0 ** a, 10.0 ** b
        if floor is not None:
            lo2 = max(lo2, floor)
        return lo2, hi2
    span = hi - lo
    if span <= 1e-300 or span < 1e-12 * max(abs(lo), abs(hi)):
        d = max(abs(lo) * 0.05, 1e-12)
        return lo - d, hi + d
    return lo - pad * span, hi + pad * span


def new_figure(rows: int = 1, cols: int = 1, *, width: float = 5.8, height: float = 3.0,
               height_ratios: Sequence[float] | None = None, sharex: bool = False,
               aspect_equal: bool = False) -> tuple[Any, np.ndarray]:
    """A figure with ``rows x cols`` axes of ``width x height`` inches each (``height``
    is the mean panel height when ``height_ratios`` is given). The layout is fixed by
    :func:`finish`; nothing is measured until then."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if rows < 1 or cols < 1:
        raise ValueError(f"a figure needs at least one row and one column, got {rows} x {cols}")
    fig = Figure(figsize=(width * cols + 1.5, height * rows + 1.2), dpi=DPI)
    FigureCanvasAgg(fig)
    ratios = np.ones(rows) if height_ratios is None else np.asarray(height_ratios, float)
    ratios = ratios / ratios.mean()
    axes = np.empty((rows, cols), dtype=object)
    for r in range(rows):
        for c in range(cols):
            share = axes[0, c] if (sharex and r > 0) else None
            ax = fig.add_axes((0.1, 0.1, 0.5, 0.5), sharex=share)
            ax.tick_params(which="both", labelsize=FONT["tick"])
            ax.grid(True, which="major", alpha=0.3, lw=0.6)
            if aspect_equal:
                ax.set_aspect("equal", adjustable="datalim")
            axes[r, c] = ax
    fig._sdp_layout = {"rows": rows, "cols": cols, "w": width, "h": height * ratios, "sharex": sharex}  # type: ignore[attr-defined]
    if sharex:
        for r in range(rows - 1):
            for c in range(cols):
                axes[r, c].tick_params(labelbottom=False)
    return fig, axes


def _wrap(lines: Sequence[str], width_in: float) -> str:
    chars = max(30, int(width_in * 72 / (FONT["foot"] * 0.52)))
    out: list[str] = []
    for ln in lines:
        out.extend(textwrap.wrap(ln, chars) or [""])
    return "\n".join(out)


_SUPERSCRIPT = str.maketrans("0123456789-+", "\u2070\u00b9\u00b2\u00b3\u2074\u2075\u2076\u2077\u2078\u2079\u207b\u207a")
_LOG_FORMATTER: Any = None


def plain_math(s: str) -> str:
    """A log-axis tick label without mathtext: ``$\\mathdefault{2\\times10^{-3}}$`` ->
    ``2\u00d710\u207b\u00b3`` (unicode superscripts, which DejaVu Sans has). Anything else
    (a label this cannot write plainly) is returned unchanged."""
    if len(s) < 2 or not (s.startswith("$") and s.endswith("$")):
        return s
    body = s[1:-1]
    m = re.fullmatch(r"\\mathdefault\{(.*)\}", body)
    if m:
        body = m.group(1)
    body = body.replace(r"\times", "\u00d7")
    body = re.sub(r"\^\{([0-9+-]*)\}", lambda g: g.group(1).translate(_SUPERSCRIPT), body)
    if any(c in body for c in "\\{}^_$"):
        return s
    return body.replace("-", "\u2212")


def _plain_log_ticks(fig: Any) -> None:
    """Log axes' tick labels as plain text: matplotlib writes them as mathtext, whose parser
    costs more than the rest of the figure's text together (and holds fonts of its own)."""
    global _LOG_FORMATTER
    from matplotlib.ticker import LogFormatterSciNotation

    if _LOG_FORMATTER is None:
        class PlainLogFormatter(LogFormatterSciNotation):
            def __call__(self, x: float, pos: Any = None) -> str:
                return plain_math(super().__call__(x, pos))

        _LOG_FORMATTER = PlainLogFormatter
    for ax in fig.axes:
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() != "log":
                continue
            for get, put in ((axis.get_major_formatter, axis.set_major_formatter),
                             (axis.get_minor_formatter, axis.set_minor_formatter)):
                f = get()
                if type(f) is LogFormatterSciNotation:  # the default, not one a caller chose
                    put(_LOG_FORMATTER(base=getattr(f, "_base", 10.0), labelOnlyBase=f.labelOnlyBase,
                                       minor_thresholds=f.minor_thresholds, linthresh=getattr(f, "_linthresh", None)))


def finish(fig: Any, axes: Any, *, title: str = "", legend: bool = True, handles: Sequence[Any] | None = None,
           labels: Sequence[str] | None = None, footnotes: Sequence[str] = (), legend_title: str | None = None) -> Any:
    """Lay out a figure from :func:`new_figure`: measure the decorations once, place the
    axes, a figure legend to the right of them (every axes' labelled artists, each label
    once, unless ``handles``/``labels`` are given), the ``footnotes`` under them and
    ``title`` on top. Returns ``fig``."""
    lay = fig._sdp_layout
    rows, cols = lay["rows"], lay["cols"]
    axs = np.asarray(axes, dtype=object).reshape(rows, cols)
    _plain_log_ticks(fig)
    r = fig.canvas.get_renderer()
    scale = fig.dpi
    for ax in axs.ravel():
        if ax.get_title():
            ax.title.set_fontsize(FONT["label"] + 0.5)
        ax.xaxis.label.set_fontsize(FONT["label"])
        ax.yaxis.label.set_fontsize(FONT["label"])
    if legend:
        if handles is None:
            seen: dict[str, Any] = {}
            for ax in axs.ravel():
                for h, lab in zip(*ax.get_legend_handles_labels()):
                    if lab and not lab.startswith("_") and lab not in seen:
                        seen[lab] = h
            handles, labels = list(seen.values()), list(seen)
        elif labels is None:
            labels = [h.get_label() for h in handles]
    else:
        handles, labels = [], []
    # margins each axes' decorations need (inches), measured once at the provisional layout
    W, H = lay["w"], lay["h"]
    x0, y0 = 1.0, 1.0
    tot_h = float(np.sum(H)) + 0.5 * rows
    fig.set_size_inches(W * cols + 0.9 * cols + 2.0, tot_h + 2.0)
    fw, fh = fig.get_size_inches()
    ytop = y0 + tot_h
    for i in range(rows):
        ytop -= H[i] + 0.5
        for j in range(cols):
            axs[i, j].set_position(((x0 + j * (W + 0.9)) / fw, ytop / fh, W / fw, H[i] / fh))
    left = np.zeros(cols)
    right = np.zeros(cols)
    top = np.zeros(rows)
    bot = np.zeros(rows)
    for i in range(rows):
        for j in range(cols):
            ax = axs[i, j]
            if not ax.get_visible():
                continue
            box = ax.get_window_extent(r)
            tb = ax.get_tightbbox(r, for_layout_only=True)
            if tb is None:
                continue
            left[j] = max(left[j], (box.x0 - tb.x0) / scale)
            right[j] = max(right[j], (tb.x1 - box.x1) / scale)
            top[i] = max(top[i], (tb.y1 - box.y1) / scale)
            bot[i] = max(bot[i], (box.y0 - tb.y0) / scale)
    pad = 0.08
    left += pad
    right += pad
    top += pad
    bot += pad
    if title:
        sup = fig.suptitle(title, fontsize=FONT["title"], ha="center", va="top")  # not in fig.texts (the notes)
        t_h = sup.get_window_extent(r).height / scale + 0.1
    else:
        sup, t_h = None, 0.05
    leg = None
    leg_w = 0.0
    axes_h = float(np.sum(H) + np.sum(top) + np.sum(bot)) - top[0] - bot[-1]
    if handles:
        ncol = 1
        while True:
            leg = fig.legend(handles, labels, loc="upper left", fontsize=FONT["legend"], frameon=False, ncols=ncol,
                             borderaxespad=0.0, handlelength=2.6, title=legend_title,
                             title_fontproperties={"size": FONT["legend"]})
            bb = leg.get_window_extent(r)
            if bb.height / scale <= max(axes_h, 2.0) * 1.05 or ncol >= 4:
                break
            leg.remove()
            ncol += 1
        leg_w = 1.02 * bb.width / scale + 0.15
        leg_h = bb.height / scale
    else:
        leg_h = 0.0
    width = float(np.sum(left + right) + W * cols + leg_w + 0.1)
    foot = None
    f_h = 0.0
    if footnotes:
        foot = fig.text(0, 0, _wrap(list(footnotes), width - 0.3), fontsize=FONT["foot"], color="0.25",
                        ha="left", va="top", linespacing=1.3)
        f_h = foot.get_window_extent(r).height / scale + 0.12
    height = float(t_h + np.sum(top + bot) + np.sum(H) + f_h + 0.05)
    height = max(height, t_h + top[0] + leg_h + f_h + 0.1)
    fig.set_size_inches(width, height)
    # place (bottom-up coordinates in inches)
    y = height - t_h
    for i in range(rows):
        y -= top[i] + H[i]
        x = 0.0
        for j in range(cols):
            x += left[j]
            axs[i, j].set_position((x / width, y / height, W / width, H[i] / height))
            x += W + right[j]
        y -= bot[i]
    ax_right = float(np.sum(left + right) + W * cols)
    if sup is not None:
        sup.set_position((0.5 * ax_right / width, 1.0 - 0.06 / height))
    if leg is not None:
        leg.set_bbox_to_anchor(((ax_right + 0.1) / width, (height - t_h - top[0]) / height), transform=fig.transFigure)
    if foot is not None:
        foot.set_position((0.12 / width, (f_h - 0.06) / height))
    return fig


def trace_problem(y: Any, reference: Any = None, *, diverged: bool = False, stable: bool = True,
                  limit: float = 4.0) -> str | None:
    """Why a time trace must not be drawn as numbers (None if it may): ``"unstable"``
    (the model has a pole outside the unit circle), ``"diverged"`` (the run left the finite
    range or has non-finite samples), ``"grows out of range"`` (it leaves the reference's
    band by more than ``limit`` times the reference's range)."""
    if not stable:
        return "unstable"
    v = np.asarray(y, dtype=float)
    if diverged or not np.all(np.isfinite(v)):
        return "diverged"
    if reference is not None:
        ref = np.asarray(reference, dtype=float)
        ref = ref[np.isfinite(ref)]
        if ref.size and v.size:
            lo, hi = float(ref.min()), float(ref.max())
            R = max(hi - lo, 1e-3 * max(abs(lo), abs(hi)), 1e-300)
            if float(v.max()) > hi + limit * R or float(v.min()) < lo - limit * R:
                return "grows out of range"
    return None


def left_out_note(problems: Sequence[tuple[str, str]], what: str = "traces") -> str:
    """The footnote naming the traces left out: ``[(label, reason), ...]``."""
    if not problems:
        return ""
    n = len(problems)
    what = what[:-1] if n == 1 and what.endswith("s") else what
    return (f"Left out ({n} {what}, not plotted as numbers): "
            + "; ".join(f"{lab} ({why})" for lab, why in problems) + ".")
