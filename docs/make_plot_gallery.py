"""Regenerate the pictures of docs/plots.md from the example projects.

    PYTHONPATH=src python3 docs/make_plot_gallery.py            # every picture
    PYTHONPATH=src python3 docs/make_plot_gallery.py autopilot  # one example's pictures

Each example runs as ``sdp run`` would (``project_sections``); the figures named below are
rendered by the report's own renderer (:func:`sdpkit._figrender.render_pngs`) laid out and
rendered at a lower resolution (docs only), into ``docs/img/plots/<picture>.png``. Nothing else is written.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "docs" / "img" / "plots"
DPI = 72

#: example -> {figure name in its report: picture name in docs}
GALLERY = {
    "autopilot": {"error_vs_T_0": "error_vs_period", "responses_0": "responses", "periods": "periods",
                  "bode": "bode", "pzmap": "pzmap", "frequency_error_3": "frequency_errors"},
    "fo_first_order": {"fo_bode": "fo_bode", "fo_responses_0": "fo_responses", "fo_off_period_0": "fo_off_period",
                       "fo_history": "fo_history"},
    "td_fourth_order": {"td_minmax_weighted_on_step": "td_zone"},
    "short_period": {"wordlength_total": "wordlength_total", "wordlength_fig2_1": "wordlength_error_model"},
    "aircraft": {"arso_history": "arso_history"},
}


def main(argv: list[str]) -> int:
    import sdpkit._figstyle as style
    from sdpkit._figrender import render_pngs
    from sdpkit.project import project_sections

    style.DPI = DPI  # lay the figures out at the resolution they are rendered at

    wanted = argv or list(GALLERY)
    unknown = [w for w in wanted if w not in GALLERY]
    if unknown:
        print(f"error: unknown example {unknown}; choose from {list(GALLERY)}", file=sys.stderr)
        return 2
    OUT.mkdir(parents=True, exist_ok=True)
    for ex in wanted:
        t0 = time.perf_counter()
        _, sections = project_sections(ROOT / "examples" / f"{ex}.toml")
        figs = {f.name: f.build() for s in sections for f in s.figures}
        names = GALLERY[ex]
        missing = [n for n in names if n not in figs]
        if missing:
            print(f"error: {ex} has no figure {missing}; it has {sorted(figs)}", file=sys.stderr)
            return 1
        pngs = render_pngs({names[n]: figs[n] for n in names})
        for pic, data in pngs.items():
            (OUT / f"{pic}.png").write_bytes(data)
            print(f"docs/img/plots/{pic}.png  {len(data) / 1024:.0f} kB")
        print(f"{ex}: {time.perf_counter() - t0:.1f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main(sys.argv[1:]))
