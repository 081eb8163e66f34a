"""Interactive figures: a matplotlib Figure read back as a plotly figure specification.

:func:`figure_spec` walks a figure's axes without drawing it (lines, scatter and line
collections, filled areas, scales, limits, labels, titles, texts) and returns the plotly
``{"data": [...], "layout": {...}}`` dict the report embeds; the page draws it with the
plotly.js bundled in the installed ``plotly`` package (:func:`plotly_js`), read at report
time and embedded once per report, so the page works offline. Traces with the same
legend label share a legend group: clicking a method in the legend hides or shows it in
every panel of the figure. Twin axes (``twinx``) become overlaying y axes.

Numbers are written with 7 significant digits (the figure's own precision is the screen's);
non-finite values become gaps (``null``).
"""

from __future__ import annotations

import json
import math
import os
from typing import Any

import numpy as np

__all__ = ["figure_spec", "spec_json", "plotly_js", "plotly_missing"]

_DASH = {"-": "solid", "--": "dash", ":": "dot", "-.": "dashdot", "solid": "solid", "dashed": "dash",
         "dotted": "dot", "dashdot": "dashdot"}
_SYMBOL = {"o": "circle", "s": "square", "d": "diamond", "D": "diamond", "^": "triangle-up",
           "v": "triangle-down", "<": "triangle-left", ">": "triangle-right", "p": "pentagon",
           "P": "cross", "h": "hexagon", "H": "hexagon2", "X": "x", "x": "x", "+": "cross",
           "*": "star", ".": "circle", ",": "circle", "|": "line-ns", "_": "line-ew", "8": "octagon"}
_OPEN_OK = {"circle", "square", "diamond", "triangle-up", "triangle-down", "triangle-left", "triangle-right",
            "pentagon", "hexagon", "hexagon2", "star", "octagon", "cross", "x"}


def _nums(a: Any) -> list:
    v = np.asarray(a, dtype=float).ravel()
    return [None if not math.isfinite(x) else float(f"{x:.7g}") for x in v.tolist()]


def _hex(c: Any) -> str | None:
    from matplotlib.colors import to_hex, to_rgba

    try:
        r = to_rgba(c)
    except (ValueError, TypeError):
        return None
    if r[3] == 0:
        return None
    return to_hex(r, keep_alpha=False)


def _alpha(c: Any) -> float:
    from matplotlib.colors import to_rgba

    try:
        return float(to_rgba(c)[3])
    except (ValueError, TypeError):
        return 1.0


def _plain_label(lab: Any) -> str | None:
    s = str(lab) if lab is not None else ""
    return None if not s or s.startswith("_") else s


def _tex(s: str) -> str:
    """Matplotlib mathtext ``$...$`` written as plain text (plotly does not typeset it)."""
    if "$" not in s:
        return s
    out = s.replace("$", "").replace("\\,", " ").replace("\\omega", "w").replace("\\pi", "pi")
    return out.replace("^{", "^").replace("_{", "_").replace("{", "").replace("}", "").replace("\\", "")


def _frac(v: np.ndarray, ax: Any, which: str) -> np.ndarray:
    """Axes fractions (0..1) as data coordinates at the axes' current limits."""
    lo, hi = ax.get_xlim() if which == "x" else ax.get_ylim()
    if (ax.get_xscale() if which == "x" else ax.get_yscale()) == "log" and lo > 0 and hi > 0:
        return 10.0 ** (math.log10(lo) + v * (math.log10(hi) - math.log10(lo)))
    return lo + v * (hi - lo)


def _every(me: Any, n: int) -> np.ndarray | None:
    """The indices a ``markevery`` marks (floats: an even spacing of that share of the points)."""
    if me is None or n == 0:
        return None
    if isinstance(me, (int, np.integer)) and not isinstance(me, bool):
        return np.arange(0, n, max(1, int(me)))
    if isinstance(me, tuple) and len(me) == 2:
        a, b = me
        if isinstance(b, float):
            return np.arange(0, n, max(1, int(round(b * n)))) + (int(round(a * n)) if isinstance(a, float) else int(a))
        return np.arange(int(a), n, max(1, int(b)))
    if isinstance(me, float):
        return np.arange(0, n, max(1, int(round(me * n))))
    try:
        idx = np.asarray(me)
        return np.flatnonzero(idx) if idx.dtype == bool else idx.astype(int)
    except (TypeError, ValueError):
        return None


def _line_trace(ln: Any) -> dict | None:
    if not ln.get_visible():
        return None
    x, y = ln.get_xdata(orig=False), ln.get_ydata(orig=False)
    try:
        x = np.asarray(x, dtype=float)
        y = np.asarray(y, dtype=float)
    except (TypeError, ValueError):
        return None
    if x.size == 0:
        return None
    ax = ln.axes
    if ax is not None:  # axvline / axhline / text-like lines in axes fractions
        tf = ln.get_transform()
        if tf == ax.get_xaxis_transform(which="grid"):
            y = _frac(y, ax, "y")
        elif tf == ax.get_yaxis_transform(which="grid"):
            x = _frac(x, ax, "x")
        elif tf == ax.transAxes:
            x, y = _frac(x, ax, "x"), _frac(y, ax, "y")
    ls = ln.get_linestyle()
    mk = ln.get_marker()
    has_line = ls not in ("None", "none", " ", "") and ln.get_linewidth() > 0
    has_mk = mk not in (None, "None", "none", " ", "")
    color = _hex(ln.get_color()) or "#444444"
    tr: dict[str, Any] = {"type": "scatter", "x": _nums(x), "y": _nums(y)}
    modes = (["lines"] if has_line else []) + (["markers"] if has_mk else [])
    tr["mode"] = "+".join(modes) or "lines"
    if has_line:
        tr["line"] = {"color": color, "width": round(max(0.5, float(ln.get_linewidth())) * 1.2, 2),
                      "dash": _DASH.get(str(ls), "solid")}
        ds = ln.get_drawstyle()
        if ds in ("steps-post", "steps"):
            tr["line"]["shape"] = "hv"
        elif ds == "steps-pre":
            tr["line"]["shape"] = "vh"
        elif ds == "steps-mid":
            tr["line"]["shape"] = "hvh"
    if has_mk:
        sym = _SYMBOL.get(str(mk), "circle")
        face = ln.get_markerfacecolor()
        open_ = _hex(face) is None and sym in _OPEN_OK
        size = max(3.0, float(ln.get_markersize()) * (0.7 if str(mk) in ".," else 1.1))
        tr["marker"] = {"symbol": sym + ("-open" if open_ else ""), "size": round(size, 1),
                        "color": _hex(ln.get_markeredgecolor()) if open_ else (_hex(face) or color)}
        idx = _every(ln.get_markevery(), x.size)
        if idx is not None and has_line:
            sizes = np.zeros(x.size)
            sizes[idx[(idx >= 0) & (idx < x.size)]] = round(size, 1)
            tr["marker"]["size"] = sizes.tolist()
    a = ln.get_alpha()
    if a is not None and a < 1:
        tr["opacity"] = round(float(a), 3)
    return tr


def _path_symbol(col: Any) -> str:
    """The plotly symbol of a scatter's marker path (compared with matplotlib's marker paths)."""
    from matplotlib.markers import MarkerStyle

    paths = col.get_paths()
    if not len(paths):
        return "circle"
    v = np.asarray(paths[0].vertices)
    for m in ("o", "x", "+", "s", "D", "d", "^", "v", "<", ">", "*", "p", "h", "P", "X"):
        ms = MarkerStyle(m)
        ref = np.asarray(ms.get_path().transformed(ms.get_transform()).vertices)
        if ref.shape == v.shape and np.allclose(ref, v, atol=1e-6):
            return _SYMBOL.get(m, "circle")
    return "circle"


def _collection_traces(obj: Any) -> list[dict]:
    from matplotlib.collections import LineCollection, PathCollection, PolyCollection

    col: Any = obj  # matplotlib's stubs miss the collections' getters
    if not col.get_visible():
        return []
    out: list[dict] = []
    if isinstance(obj, PathCollection):
        off = np.asarray(col.get_offsets(), dtype=float)
        if off.size == 0:
            return []
        fc = col.get_facecolors()
        ec = col.get_edgecolors()
        color = _hex(fc[0]) if len(fc) else None
        sizes = col.get_sizes()
        size = float(np.sqrt(sizes[0])) if len(sizes) else 6.0
        sym = _path_symbol(col)
        marker: dict[str, Any] = {"size": round(max(3.0, size), 1), "symbol": sym}
        if color is None and len(ec):
            marker.update(symbol=sym + ("-open" if sym in _OPEN_OK and sym not in ("x", "cross") else ""),
                          color=_hex(ec[0]) or "#444444")
        elif len(fc) > 1 and len({tuple(c) for c in np.round(fc, 3)}) > 1:
            marker["color"] = [_hex(c) or "#444444" for c in fc[: off.shape[0]]]
        else:
            marker["color"] = color or "#444444"
        out.append({"type": "scatter", "mode": "markers", "x": _nums(off[:, 0]), "y": _nums(off[:, 1]), "marker": marker})
    elif isinstance(obj, LineCollection):
        xs: list = []
        ys: list = []
        for seg in col.get_segments():
            seg = np.asarray(seg, dtype=float)
            if seg.size == 0:
                continue
            xs += _nums(seg[:, 0]) + [None]
            ys += _nums(seg[:, 1]) + [None]
        if not xs:
            return []
        cs = col.get_colors()
        ls: Any = col.get_linestyle()
        dash = "dash" if ls and isinstance(ls[0], tuple) and ls[0][1] is not None else "solid"
        lw = col.get_linewidths()
        out.append({"type": "scatter", "mode": "lines", "x": xs, "y": ys,
                    "line": {"color": _hex(cs[0]) if len(cs) else "#444444",
                             "width": round(float(lw[0]) * 1.2 if len(lw) else 1.0, 2), "dash": dash}})
    elif isinstance(obj, PolyCollection):
        fc = col.get_facecolors()
        for k, p in enumerate(col.get_paths()):
            v = np.asarray(p.vertices, dtype=float)
            if v.size == 0:
                continue
            c = fc[min(k, len(fc) - 1)] if len(fc) else (0.5, 0.5, 0.5, 0.3)
            out.append({"type": "scatter", "mode": "lines", "x": _nums(v[:, 0]), "y": _nums(v[:, 1]),
                        "fill": "toself", "line": {"width": 0}, "fillcolor": _hex(c) or "#999999",
                        "opacity": round(min(1.0, max(0.1, _alpha(c))), 3), "hoverinfo": "skip"})
    lab = _plain_label(col.get_label())
    for tr in out:
        tr["_label"] = lab
    return out


def _bar_traces(ax: Any) -> list[dict]:
    from matplotlib.patches import Rectangle

    xs, ys, ws, bs, cols = [], [], [], [], []
    for p in ax.patches:
        if isinstance(p, Rectangle) and p.get_visible() and p.get_width() != 0:
            xs.append(p.get_x() + p.get_width() / 2)
            ws.append(p.get_width())
            ys.append(p.get_height())
            bs.append(p.get_y())
            cols.append(_hex(p.get_facecolor()) or "#888888")
    if not xs:
        return []
    return [{"type": "bar", "x": _nums(xs), "y": _nums(ys), "width": _nums(ws), "base": _nums(bs),
             "marker": {"color": cols}, "_label": _plain_label(ax.patches[0].get_label())}]


def _axis(ax: Any, which: str) -> dict[str, Any]:
    scale = ax.get_xscale() if which == "x" else ax.get_yscale()
    lo, hi = ax.get_xlim() if which == "x" else ax.get_ylim()
    label = ax.get_xlabel() if which == "x" else ax.get_ylabel()
    d: dict[str, Any] = {"showgrid": True, "gridcolor": "#e3e3e3", "zeroline": False, "linecolor": "#444",
                         "showline": True, "mirror": True, "ticks": "outside", "exponentformat": "power"}
    if scale == "log":
        d["type"] = "log"
        if lo > 0 and hi > 0 and math.isfinite(lo) and math.isfinite(hi):
            d["range"] = [math.log10(lo), math.log10(hi)]
    else:
        if math.isfinite(lo) and math.isfinite(hi):
            d["range"] = [float(f"{lo:.7g}"), float(f"{hi:.7g}")]
    if (which == "x" and ax.xaxis_inverted()) or (which == "y" and ax.yaxis_inverted()):
        d["autorange"] = "reversed"
        d.pop("range", None)
    if label:
        d["title"] = {"text": _tex(label), "font": {"size": 12}}
    return d


def _same_box(a: Any, b: Any) -> bool:
    pa, pb = a.get_position(), b.get_position()
    return bool(np.allclose(pa.bounds, pb.bounds, atol=1e-6))


def _color(tr: dict) -> str | None:
    c = tr.get("line", {}).get("color") if tr.get("mode", "").startswith("lines") else None
    m = tr.get("marker", {}).get("color")
    return c or (m if isinstance(m, str) else None)


def _proxy_labels(fig: Any, data: list[dict], groups: dict[str, str], group_axes: dict[str, set[int]],
                  shown: set[str]) -> None:
    """Unlabelled traces join the legend entry of their colour: proxy handles (a figure
    legend of handles that are not in any axes, e.g. one entry per model of a pole-zero map)
    and a method's error panel under its response, so clicking the entry toggles them all."""
    legends = list(getattr(fig, "legends", [])) + [a.get_legend() for a in fig.axes if a.get_legend() is not None]
    proxies: dict[str, str] = {}
    for leg in legends:
        hs = getattr(leg, "legend_handles", None) or getattr(leg, "legendHandles", [])
        for h, txt in zip(hs, leg.get_texts()):
            lab = _tex(txt.get_text())
            if not lab:
                continue
            getc = getattr(h, "get_color", None) or getattr(h, "get_facecolor", None)
            try:
                c = getc() if getc is not None else None
                c = c[0] if (c is not None and not isinstance(c, str) and len(c) and not isinstance(c[0], float)) else c
                hx = _hex(c) if c is not None else None
            except (TypeError, ValueError, IndexError):
                hx = None
            if hx is not None and hx not in proxies:
                proxies[hx] = lab
    if not proxies:
        return
    for tr in data:
        if tr.get("name"):
            continue
        plab = proxies.get(_color(tr) or "")
        if plab is None:
            continue
        lab = plab
        grp = _group(lab, groups, group_axes, tr["_ax"])
        tr.update(name=lab, legendgroup=grp, showlegend=grp not in shown)
        tr.pop("hoverinfo", None)
        shown.add(grp)


def _group(name: str, groups: dict[str, str], group_axes: dict[str, set[int]], ax: int) -> str:
    """The legend group of a trace: its label, or an earlier panel's group of the same
    method ("tustin" in an error panel joins "tustin (T = 0.1 s)" of the panel above)."""
    if name not in groups:
        base = name.split(" (")[0].strip()
        cand = next((g for g in group_axes if g.split(" (")[0].strip() == base and ax not in group_axes[g]), None)
        groups[name] = cand if cand is not None and base else name
    g = groups[name]
    group_axes.setdefault(g, set()).add(ax)
    return g


def figure_spec(fig: Any, width: int = 960) -> dict[str, Any]:
    """The plotly specification (``data``, ``layout``) of a matplotlib figure (not drawn)."""
    axes = [a for a in fig.axes if a.get_visible() and a.get_label() != "<colorbar>"]
    data: list[dict] = []
    layout: dict[str, Any] = {"margin": {"l": 70, "r": 20, "t": 40, "b": 50}, "hovermode": "closest",
                              "plot_bgcolor": "white", "paper_bgcolor": "white",
                              "font": {"family": "DejaVu Sans, Arial, sans-serif", "size": 12},
                              "legend": {"font": {"size": 11}, "tracegroupgap": 2, "groupclick": "togglegroup"},
                              "annotations": []}
    w_in, h_in = fig.get_size_inches()
    layout["height"] = int(round(min(1100, max(320, width * h_in / max(w_in, 1e-3)))))
    sup = getattr(fig, "_suptitle", None)
    if sup is not None and sup.get_text():
        layout["title"] = {"text": _tex(sup.get_text()), "x": 0.5, "font": {"size": 14}}
    ids: dict[int, tuple[str, str]] = {}
    bounds = [a.get_position().bounds for a in axes]
    if bounds:
        x0 = min(b[0] for b in bounds)
        x1 = max(b[0] + b[2] for b in bounds)
        y0 = min(b[1] for b in bounds)
        y1 = max(b[1] + b[3] for b in bounds)
    groups: dict[str, str] = {}          # full legend label -> legend group
    group_axes: dict[str, set[int]] = {}  # legend group -> axes it has traces in
    shown: set[str] = set()
    n = 0
    for ax in axes:
        twin = next((o for o in axes[: axes.index(ax)] if _same_box(o, ax) and id(o) in ids), None)
        n += 1
        xa, ya = ("x" if n == 1 else f"x{n}"), ("y" if n == 1 else f"y{n}")
        xkey, ykey = "xaxis" + xa[1:], "yaxis" + ya[1:]
        xd, yd = _axis(ax, "x"), _axis(ax, "y")
        l, b, w, h = ax.get_position().bounds
        sx = (x1 - x0) or 1.0
        sy = (y1 - y0) or 1.0
        dom_x = [max(0.0, (l - x0) / sx), min(1.0, (l + w - x0) / sx)]
        dom_y = [max(0.0, (b - y0) / sy), min(1.0, (b + h - y0) / sy)]
        if twin is not None:
            txa, tya = ids[id(twin)]
            xa = txa
            yd.update(overlaying=tya, side="right", showgrid=False)
            layout[ykey] = yd
            ids[id(ax)] = (xa, ya)
        else:
            xd["domain"] = [round(dom_x[0], 4), round(dom_x[1], 4)]
            yd["domain"] = [round(dom_y[0], 4), round(dom_y[1], 4)]
            xd["anchor"], yd["anchor"] = ya, xa
            layout[xkey], layout[ykey] = xd, yd
            ids[id(ax)] = (xa, ya)
        title = ax.get_title() or ax.get_title(loc="left")
        if title:
            layout["annotations"].append({"text": _tex(title), "showarrow": False, "xref": "paper", "yref": "paper",
                                          "x": (dom_x[0] + dom_x[1]) / 2, "y": dom_y[1], "yanchor": "bottom",
                                          "xanchor": "center", "font": {"size": 13}})
        traces: list[dict] = []
        for ln in ax.get_lines():
            tr = _line_trace(ln)
            if tr is not None:
                tr["_label"] = _plain_label(ln.get_label())
                traces.append(tr)
        for col in ax.collections:
            traces.extend(_collection_traces(col))
        traces.extend(_bar_traces(ax))
        for tr in traces:
            lab = tr.pop("_label")
            tr["xaxis"], tr["yaxis"] = xa, ya
            tr["_ax"] = id(ax)
            if lab:
                name = _tex(lab)
                grp = _group(name, groups, group_axes, id(ax))
                tr["name"], tr["legendgroup"] = name, grp
                tr["showlegend"] = grp not in shown
                shown.add(grp)
            else:
                tr["showlegend"] = False
                tr["hoverinfo"] = tr.get("hoverinfo", "x+y")
            data.append(tr)
        for t in ax.texts:
            s = t.get_text()
            if not s or not t.get_visible():
                continue
            px, py = t.get_position()
            if t.get_transform() == ax.transAxes:
                xr, yr = f"{xa} domain", f"{ya} domain"
            else:
                xr, yr = xa, ya
                if ax.get_xscale() == "log" and px > 0:
                    px = math.log10(px)
                if ax.get_yscale() == "log" and py > 0:
                    py = math.log10(py)
            layout["annotations"].append({"text": _tex(s).replace("\n", "<br>"), "showarrow": False, "xref": xr,
                                          "yref": yr, "x": float(px), "y": float(py), "font": {"size": 10, "color": "#555"},
                                          "xanchor": {"left": "left", "right": "right"}.get(t.get_ha(), "center"),
                                          "yanchor": {"top": "top", "bottom": "bottom"}.get(t.get_va(), "middle")})
        if ax.get_aspect() == "equal" and twin is None:
            layout[ykey].update(scaleanchor=xa, scaleratio=1, constrain="domain")
            layout[xkey]["constrain"] = "domain"
    _proxy_labels(fig, data, groups, group_axes, shown)
    sup = {id(getattr(fig, a, None)) for a in ("_suptitle", "_supxlabel", "_supylabel")}
    notes = [t.get_text() for t in fig.texts if id(t) not in sup and t.get_visible() and t.get_text().strip()]
    if notes:  # footnotes under the axes (figure-level text), clear of the x-axis title
        layout["margin"]["b"] = 72 + 16 * sum(n.count("\n") + 1 for n in notes)
        layout["annotations"].append({"text": "<br>".join(_tex(n).replace("\n", "<br>") for n in notes),
                                      "showarrow": False, "xref": "paper", "yref": "paper", "x": 0, "y": 0,
                                      "xanchor": "left", "yanchor": "top", "yshift": -56, "align": "left",
                                      "font": {"size": 10, "color": "#555"}})
    for tr in data:
        tr.pop("_ax", None)
    named = [t for t in data if t.get("showlegend")]
    if not named:
        layout["showlegend"] = False
    elif len(named) > 8:
        layout["legend"].update(font={"size": 10})
    return {"data": data, "layout": layout}


def spec_json(spec: dict[str, Any]) -> str:
    """The spec as compact JSON that is safe inside an HTML ``<script>`` element."""
    text = json.dumps(spec, separators=(",", ":"), allow_nan=False)
    return text.replace("</", "<\\/").replace("<!--", "<\\!--")


def _js_path() -> str | None:
    """plotly.js inside the installed plotly package, found without importing plotly (its
    import costs a third of a second and nothing of it is used)."""
    from importlib.util import find_spec

    try:
        spec = find_spec("plotly")
    except (ImportError, ValueError):
        return None
    for root in (spec.submodule_search_locations or []) if spec is not None else []:
        p = os.path.join(root, "package_data", "plotly.min.js")
        if os.path.isfile(p):
            return p
    return None


def plotly_missing() -> str | None:
    """Why the interactive figures cannot be drawn (None: they can)."""
    if _js_path() is None:
        return "plotly is not installed (pip install plotly): the report shows the static PNG figures"
    return None


_JS_CACHE: dict[str, str] = {}


def plotly_js() -> str:
    """The minified plotly.js of the installed plotly package (read once per process)."""
    p = _js_path()
    if p is None:
        raise RuntimeError(plotly_missing())
    if p not in _JS_CACHE:
        with open(p, encoding="utf-8") as fh:
            _JS_CACHE[p] = fh.read().replace("</script", "<\\/script")
    return _JS_CACHE[p]
