"""The one machine-readable line every benchmark prints, read by bench/run_all.py.

``result("codegen.autopilot.double", 0.87, peer="fastest of simulate, lfilter C loop",
target="<= 1.5", unit="time ratio")`` prints::

    RESULT {"benchmark": "codegen.autopilot.double", "ratio": 0.87, "peer": "...", "target": "<= 1.5", "met": true, ...}

``benchmark``: a stable id (``script.case``); ``ratio``: the measured ratio the target is
about; ``target``: ``"<= x"`` or ``">= x"`` (or free text, then ``met`` is None);
further keyword values (times, sizes) are kept in bench/results.json.
"""

from __future__ import annotations

import json
import math
import os
import re

__all__ = ["result"]


def _met(ratio: float, target: str):
    m = re.fullmatch(r"\s*(<=|>=|<|>)\s*([0-9.eE+-]+)\s*x?\s*", target or "")
    if m is None or not math.isfinite(ratio):
        return None
    op, v = m.group(1), float(m.group(2))
    return {"<=": ratio <= v, ">=": ratio >= v, "<": ratio < v, ">": ratio > v}[op]


def result(benchmark: str, ratio: float, *, peer: str, target: str, **extra) -> dict:
    """Print the RESULT line of one measured ratio (and return it)."""
    r = float(ratio)
    rec = {"benchmark": benchmark, "ratio": round(r, 4) if math.isfinite(r) else None, "peer": peer,
           "target": target, "met": _met(r, target)}
    for k, v in extra.items():
        rec[k] = float(f"{v:.7g}") if isinstance(v, float) else v  # 7 significant digits (tiny optima stay)
    rec.setdefault("load", round(os.getloadavg()[0], 2))
    print("RESULT " + json.dumps(rec), flush=True)
    return rec
