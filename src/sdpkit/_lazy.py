"""A module imported on first use: ``sla = lazy_module("scipy.linalg")``.

``import scipy.linalg`` costs about 0.4 s (it pulls in scipy's array-API layer and, with
it, parts of numpy.testing and numpy.f2py); most commands never call it. A module that
needs it at call time binds the name through :func:`lazy_module` at the top and writes
``sla.expm(...)`` as usual: the first attribute read imports the real module and copies
the attribute into the stand-in, so later reads are plain attribute look-ups. For type
checkers the name stays the real module::

    if TYPE_CHECKING:
        import scipy.linalg as sla
    else:
        sla = lazy_module("scipy.linalg")
"""

from __future__ import annotations

import importlib
import types
from typing import TYPE_CHECKING, Any

__all__ = ["lazy_module", "sla"]


class _LazyModule(types.ModuleType):
    """Stand-in for a module that is imported when an attribute is first read."""

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__") and attr.endswith("__"):
            raise AttributeError(attr)
        real = importlib.import_module(self.__name__)
        value = getattr(real, attr)
        setattr(self, attr, value)
        return value

    def __repr__(self) -> str:
        return f"<lazy module {self.__name__!r}>"


def lazy_module(name: str) -> Any:
    """A stand-in for the module ``name`` that imports it on the first attribute read."""
    return _LazyModule(name)


# scipy.linalg, the one every core module needs at call time: one stand-in for all of them
# (``from ._lazy import sla``)
if TYPE_CHECKING:
    import scipy.linalg as sla
else:
    sla = lazy_module("scipy.linalg")
