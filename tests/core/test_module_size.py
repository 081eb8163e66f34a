"""Issue #10: no module of the package is over 600 lines (one concept per module)."""

from __future__ import annotations

from pathlib import Path

import sdpkit

LIMIT = 600


def test_no_module_over_600_lines():
    root = Path(sdpkit.__file__).resolve().parent
    sizes = {p.relative_to(root).as_posix(): len(p.read_text(encoding="utf-8").splitlines())
             for p in sorted(root.rglob("*.py"))}
    assert len(sizes) > 50  # the whole package was read
    over = {name: n for name, n in sizes.items() if n > LIMIT}
    assert not over, f"modules over {LIMIT} lines: {over}"
