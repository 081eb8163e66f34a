"""Generated C: the :class:`CCode` result, names, arithmetic choice and literals."""

from __future__ import annotations

import re
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._repr import notebook_repr
from ..precision._discrete import fixed_word
from ..precision._fixed import FixedFormat

__all__ = ["Arith", "CCode", "arith_spec", "c_double", "c_float", "check_name", "sdpkit_version"]

_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_]{0,39}$")
_RESERVED = {
    "auto", "break", "case", "char", "const", "continue", "default", "do", "double", "else", "enum",
    "extern", "float", "for", "goto", "if", "inline", "int", "long", "register", "restrict", "return",
    "short", "signed", "sizeof", "static", "struct", "switch", "typedef", "union", "unsigned", "void",
    "volatile", "while", "main",
}


def check_name(name: str) -> str:
    """A C identifier usable as the prefix of the generated names."""
    if not isinstance(name, str) or not _NAME.match(name) or name in _RESERVED or name.startswith("sdpkit_"):
        raise ValueError(
            f"name must be a C identifier (letters, digits, '_', not starting with a digit, "
            f"at most 40 characters, not a C keyword or 'sdpkit_*'), got {name!r}"
        )
    return name


@notebook_repr
@dataclass(frozen=True)
class Arith:
    """The arithmetic of the generated code: ``kind`` is ``double``, ``float`` or ``fixed``."""

    kind: str
    fixed: FixedFormat | None = None

    @property
    def label(self) -> str:
        return self.fixed.name if self.fixed is not None else self.kind

    @property
    def ctype(self) -> str:
        return {"double": "double", "float": "float", "fixed": "int32_t"}[self.kind]

    @property
    def emulation(self) -> Any:
        """The argument :func:`sdpkit.precision._discrete.simulate_discrete` takes."""
        return self.fixed if self.fixed is not None else self.kind


def arith_spec(arith: Any) -> Arith:
    """``"double"``, ``"float"``, ``"Qm.n"`` (e.g. ``"Q15.16"``) or a FixedFormat."""
    if isinstance(arith, Arith):
        return arith
    if isinstance(arith, FixedFormat):
        return Arith("fixed", fixed_word(arith))
    if isinstance(arith, str):
        key = arith.strip().lower()
        if key in ("double", "float64"):
            return Arith("double")
        if key in ("float", "float32", "single"):
            return Arith("float")
        if key.startswith("q"):
            return Arith("fixed", fixed_word(arith.strip()))
    raise ValueError(f"arith must be 'double', 'float' or a fixed-point format 'Qm.n' (e.g. Q15.16), got {arith!r}")


def c_double(v: float) -> str:
    """A C double literal that reads back exactly (shortest round-trip decimal)."""
    v = float(v)
    if not np.isfinite(v):
        raise ValueError(f"cannot write the non-finite coefficient {v!r} as C")
    text = repr(v)
    if "e" not in text and "." not in text and "inf" not in text:
        text += ".0"
    return text


def c_float(v: float) -> str:
    """A C float literal of ``v`` rounded to binary32 (shortest round-trip decimal + f)."""
    f = np.float32(v)
    if not np.isfinite(f):
        raise ValueError(f"the coefficient {v!r} overflows binary32")
    text = str(f)  # numpy's shortest round-trip binary32 decimal
    if "e" not in text and "." not in text:
        text += ".0"
    return text + "f"


def sdpkit_version() -> str:
    from .. import __version__

    return __version__


@notebook_repr
@dataclass(frozen=True)
class CCode:
    """Generated C99: ``header`` (``NAME.h``) and ``source`` (``NAME.c``).

    ``info``: what was generated (sizes, form, arithmetic, method, provenance);
    ``needs_libm``: the code calls math.h functions (nonlinear models only).
    """

    name: str
    header: str
    source: str
    arith: Arith
    info: Mapping[str, Any] = field(default_factory=dict)
    needs_libm: bool = False

    @property
    def files(self) -> dict[str, str]:
        return {f"{self.name}.h": self.header, f"{self.name}.c": self.source}

    def write(self, out_dir: str | Path) -> list[Path]:
        """Write ``NAME.h`` and ``NAME.c`` into ``out_dir`` (created), each atomically."""
        from .._io import atomic_write_text

        d = Path(out_dir)
        d.mkdir(parents=True, exist_ok=True)
        return [atomic_write_text(d / fn, text) for fn, text in self.files.items()]
