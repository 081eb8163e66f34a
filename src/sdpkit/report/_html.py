"""The report page: one self-contained HTML file that answers first.

Layout: title; a Summary (each study's question and answer, its answer table, what was
flagged and why, a link to the details); the contents; then every section with its text,
its figures, then its tables. Figures are interactive (plotly, its script embedded once
in the page's head) with the PNG file named under each; without plotly the PNGs are
embedded instead. Tables wider than the page are split repeating their key columns
(:mod:`._tables`); a section with many table rows shows each table collapsed under its
caption (``<details>``), opened by a click, by printing, or by ``#print`` in the address
(what ``sdp run --pdf`` uses). The print stylesheet drops the contents and the plot
toolbars, keeps figures and table rows unbroken across pages and fits figures to A4.
"""

from __future__ import annotations

import base64
import html
from typing import Any, Mapping, Sequence

from ._tables import WRAP_CHARS, estimate_width, fmt_cell, key_columns, split_table

__all__ = ["render_page", "CSS"]

#: a section whose tables hold more rows than this shows them collapsed
COLLAPSE_ROWS = 24

CSS = """
*{box-sizing:border-box}
body{font-family:"DejaVu Sans",system-ui,-apple-system,"Segoe UI",Roboto,sans-serif;max-width:1132px;margin:1.5em auto;padding:0 16px;color:#222;line-height:1.4}
h1{border-bottom:2px solid #446;padding-bottom:.2em;font-size:1.7em}h2{margin-top:1.8em;color:#335;border-bottom:1px solid #ccd}
h3{margin:1em 0 .3em;color:#335}
.tw{max-width:100%;overflow-x:auto;margin:.6em 0 1em}
table{border-collapse:collapse;font-size:13.6px}th,td{border:1px solid #bbc;padding:.2em .5em;text-align:right;white-space:nowrap}
td.t{text-align:left}td.w{white-space:normal;min-width:12em;max-width:26em;text-align:left}
th{background:#eef;white-space:normal}td:first-child,th:first-child{text-align:left}
caption{caption-side:top;text-align:left;font-style:italic;padding:.3em 0;white-space:normal;max-width:1060px}
.part{font-style:normal;color:#666}
figure{margin:1em 0;break-inside:avoid}figure img{max-width:100%;border:1px solid #ddd}
figcaption{font-style:italic;color:#555;font-size:.92em}
.plt{width:100%;min-height:300px;outline:1px solid #e5e5e5}
.meta{color:#666;font-size:.85em}
nav ul{columns:2;margin:.3em 0}nav li{break-inside:avoid}
.summary{background:#f6f7fb;border:1px solid #d7dae8;border-radius:6px;padding:.2em 1em .8em;margin:1em 0}.summary h2{margin-top:.5em}
.answer{margin:.6em 0 1em}.answer p{margin:.35em 0}.q{color:#444}.a{font-weight:600}
ul.flags{margin:.3em 0;padding-left:1.4em;color:#7a3b00}ul.flags li{margin:.1em 0}
details{margin:.4em 0}details>summary{cursor:pointer;color:#335}details[open]>summary{margin-bottom:.3em}
.more{color:#444}
@media print{
  @page{size:A4;margin:14mm 12mm}
  body{max-width:none;margin:0;padding:0;font-size:10pt}
  nav,.modebar-container,.noprint{display:none!important}
  h2{break-after:avoid}h3{break-after:avoid}
  .summary{break-inside:avoid}
  .tw{overflow:visible}table{font-size:8pt}tr{break-inside:avoid}
  .plt{outline:none;break-inside:avoid}
  details>summary{list-style:none}details>summary::-webkit-details-marker{display:none}
  a{color:inherit;text-decoration:none}
}
"""

_JS = """
(function(){
  var printing = location.hash === '#print';
  function openAll(){ document.querySelectorAll('details').forEach(function(d){ d.open = true; }); }
  if (printing) { openAll(); }
  var divs = Array.prototype.slice.call(document.querySelectorAll('div.plt'));
  var drawn = 0;
  divs.forEach(function(d){
    var spec = JSON.parse(document.getElementById(d.getAttribute('data-spec')).textContent);
    if (printing) { spec.layout.width = 700; }
    Plotly.newPlot(d, spec.data, spec.layout, {responsive: !printing, displaylogo: false,
      modeBarButtonsToRemove: ['select2d', 'lasso2d'],
      toImageButtonOptions: {format: 'png', filename: d.getAttribute('data-name')}}).then(function(){
        drawn += 1; document.body.setAttribute('data-figures-drawn', String(drawn)); });
  });
  document.body.setAttribute('data-figures', String(divs.length));
  window.addEventListener('beforeprint', function(){
    openAll(); divs.forEach(function(d){ Plotly.relayout(d, {width: 700}); }); });
  window.addEventListener('afterprint', function(){
    divs.forEach(function(d){ Plotly.relayout(d, {width: null, autosize: true}); }); });
})();
"""


def _e(s: Any) -> str:
    return html.escape(str(s))


def _paras(text: str) -> list[str]:
    return [p.strip() for p in str(text).split("\n\n") if p.strip()]


def _table_html(t: Any, collapsed: bool) -> str:
    text_rows = [[fmt_cell(c) for c in r] for r in t.rows]
    keys = key_columns(t.columns, t.rows)
    groups = split_table(t.columns, text_rows, keys)
    wide = [j for j in range(len(t.columns)) if any(len(r[j]) > WRAP_CHARS for r in text_rows)]
    textual = [j for j in range(len(t.columns)) if all(isinstance(r[j], str) or r[j] is None for r in t.rows)]
    parts = []
    for g_i, g in enumerate(groups):
        cap = _e(t.caption)
        if len(groups) > 1:
            first, last = t.columns[g[keys]] if len(g) > keys else "", t.columns[g[-1]]
            cap += f' <span class="part">(part {g_i + 1} of {len(groups)}: {_e(first)} to {_e(last)})</span>'
        out = ['<div class="tw"><table>']
        if cap:
            out.append(f"<caption>{cap}</caption>")
        out.append("<tr>" + "".join(f"<th>{_e(t.columns[j])}</th>" for j in g) + "</tr>")
        for r in text_rows:
            cells = []
            for j in g:
                cls = ' class="w"' if j in wide else (' class="t"' if j in textual else "")
                cells.append(f"<td{cls}>{_e(r[j])}</td>")
            out.append("<tr>" + "".join(cells) + "</tr>")
        out.append("</table></div>")
        parts.append("".join(out))
    body = "\n".join(parts)
    if collapsed:
        head = t.caption or ", ".join(map(str, t.columns[:4]))
        if len(head) > 160:
            head = head[:157].rsplit(" ", 1)[0] + " ..."
        return (f'<details class="tbl"><summary>Table: {_e(head)} ({len(t.rows)} rows)</summary>\n{body}\n</details>')
    return body


def _figure_html(f: Any, specs: Mapping[str, str] | None, pngs: Mapping[str, bytes], k: int) -> str:
    cap = f"{_e(f.caption)} " if f.caption else ""
    link = f'(<a href="{_e(f.name)}.png">{_e(f.name)}.png</a>)'
    if specs is not None and f.name in specs:
        return (f'<figure><div class="plt" id="fig-{k}" data-name="{_e(f.name)}" data-spec="spec-{k}"></div>'
                f'<script type="application/json" id="spec-{k}">{specs[f.name]}</script>'
                f"<figcaption>{cap}{link}</figcaption></figure>")
    b64 = base64.b64encode(pngs[f.name]).decode("ascii")
    return (f'<figure><img alt="{_e(f.caption or f.name)}" src="data:image/png;base64,{b64}">'
            f"<figcaption>{cap}{link}</figcaption></figure>")


def _summary_html(sections: Sequence[Any]) -> str:
    answers = [(i, s) for i, s in enumerate(sections) if getattr(s, "answer", None) is not None]
    if not answers:
        return ""
    out = ['<section id="summary" class="summary"><h2>Summary</h2>']
    for i, s in answers:
        a = s.answer
        out.append('<div class="answer">')
        out.append(f"<h3>{_e(a.kind or s.title)}</h3>")
        out.append(f'<p class="q">Question: {_e(a.question)}</p>')
        for j, p in enumerate(_paras(a.answer)):
            out.append(f'<p class="{"a" if j == 0 else "more"}">{"Answer: " if j == 0 else ""}{_e(p)}</p>')
        if a.table is not None:
            out.append(_table_html(a.table, collapsed=False))
        if a.flagged:
            out.append('<p>Flagged (left out of the answer):</p><ul class="flags">'
                       + "".join(f"<li>{_e(x)}</li>" for x in a.flagged) + "</ul>")
        out.append(f'<p class="noprint"><a href="#s{i}">Details: {_e(s.title)}</a></p></div>')
    out.append("</section>")
    return "\n".join(out)


def render_page(title: str, sections: Sequence[Any], pngs: Mapping[str, bytes], meta: str = "",
                specs: Mapping[str, str] | None = None, plotly_js: str | None = None) -> str:
    """The page. ``specs``: figure name -> plotly spec JSON (``None``: PNGs embedded);
    ``plotly_js``: the library's source, embedded once when there are specs."""
    interactive = bool(specs) and plotly_js is not None
    head = ['<!DOCTYPE html>', '<html lang="en"><head><meta charset="utf-8">',
            '<meta name="viewport" content="width=device-width, initial-scale=1">',
            f"<title>{_e(title)}</title><style>{CSS}</style>"]
    if interactive:
        head.append(f'<script type="text/javascript">{plotly_js}</script>')
    head.append("</head><body>")
    out = head + [f"<h1>{_e(title)}</h1>"]
    if meta:
        out.append(f'<p class="meta">{_e(meta)}</p>')
    summ = _summary_html(sections)
    if summ:
        out.append(summ)
    out.append('<nav><details open><summary>Contents</summary><ul>')
    if summ:
        out.append('<li><a href="#summary">Summary</a></li>')
    for i, s in enumerate(sections):
        out.append(f'<li><a href="#s{i}">{_e(s.title)}</a></li>')
    out.append("</ul></details></nav>")
    k = 0
    for i, s in enumerate(sections):
        out.append(f'<section id="s{i}"><h2>{_e(s.title)}</h2>')
        paras = _paras(s.text)
        for p in paras[:3]:
            out.append(f"<p>{_e(p)}</p>")
        if len(paras) > 3:
            out.append(f"<details><summary>{len(paras) - 3} more paragraphs</summary>"
                       + "".join(f"<p>{_e(p)}</p>" for p in paras[3:]) + "</details>")
        for f in s.figures:
            out.append(_figure_html(f, specs if interactive else None, pngs, k))
            k += 1
        shown = [t for t in s.tables if not getattr(t, "hidden", False)]
        rows = sum(len(t.rows) for t in shown)
        collapse = rows > COLLAPSE_ROWS and len(shown) > 1 or rows > 2 * COLLAPSE_ROWS
        for t in shown:
            out.append(_table_html(t, collapsed=collapse))
        out.append("</section>")
    if interactive:
        out.append(f"<script>{_JS}</script>")
    out.append("</body></html>")
    return "\n".join(out)


def page_width_estimate(t: Any) -> float:
    """The widest part of a table after splitting (px), for tests and callers."""
    text_rows = [[fmt_cell(c) for c in r] for r in t.rows]
    keys = key_columns(t.columns, t.rows)
    return max(estimate_width([t.columns[j] for j in g], [[r[j] for j in g] for r in text_rows])
               for g in split_table(t.columns, text_rows, keys))
