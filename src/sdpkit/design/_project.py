"""``[design]`` in project files: a dispatcher to the designers' own handlers.

Each sub-table ``[design.<kind>]`` is handled by the function registered in
:data:`DESIGN_HANDLERS` (``"module:function"``, called as ``function(table, ctx)`` and
returning report sections), in the order listed. Unknown kinds are rejected with the
list of valid ones.
"""

from __future__ import annotations

import importlib
from typing import Any, Mapping

from .._schema import did_you_mean

__all__ = ["project_section", "DESIGN_HANDLERS"]

#: sub-table -> "module:function" of its handler
DESIGN_HANDLERS: dict[str, str] = {
    "fo": "sdpkit.design._fo_project:fo_sections",
    "td": "sdpkit.design._td_report:project_section",
}


def project_section(table: Mapping[str, Any], ctx) -> list:
    """Run every ``[design.<kind>]`` sub-table; returns their report sections."""
    if not isinstance(table, Mapping):
        raise ctx.error("design", "must be a table with sub-tables such as [design.fo]")
    unknown = sorted(set(table) - set(DESIGN_HANDLERS))
    if unknown:
        hints = "".join(did_you_mean(k, DESIGN_HANDLERS, k if len(unknown) > 1 else "") for k in unknown)
        raise ctx.error("design", f"unknown designs {unknown}{hints}; valid: {sorted(DESIGN_HANDLERS)}")
    if not table:
        raise ctx.error("design", f"nothing to design; add one of {sorted(f'[design.{k}]' for k in DESIGN_HANDLERS)}")
    sections = []
    for key, target in DESIGN_HANDLERS.items():
        if key in table:
            mod, func = target.split(":")
            if not isinstance(table[key], Mapping):
                raise ctx.error(f"design.{key}", "must be a table")
            sections.extend(getattr(importlib.import_module(mod), func)(table[key], ctx))
    return sections
