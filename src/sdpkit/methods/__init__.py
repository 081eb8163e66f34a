"""The registry of named discretization and simulation methods.

Each method is a :class:`Method`: a validated record with its name, family, expected
order of accuracy, options (with types, defaults and checks) and the function that
builds the :class:`~sdpkit.model.DiscreteModel`. :func:`discretize` looks a method up
by name (unknown names raise ``ValueError`` listing the valid ones), checks ``T`` and
the options (an option that does not apply to the method is ignored with a warning,
unlike python-control issue #900) and calls it.

Families (one module each): ``mapping`` (zoh, foh, impulse, tustin, matched,
forward/backward Euler), ``multistep`` (integration-operator substitution: Euler, AB-k,
Adams-Moulton/Schneider, delayed Tustin, Milne, a user operator), ``zforms``
(Boxer-Thaler, Madwed), ``sage`` (the report's 1-SAGE listing) and ``runge_kutta``
(RK2, RK4).

Methods that run a designer (``fo``, ``sage-ls``, ``td``) live in :mod:`sdpkit.design` and
are *providers*: :data:`_PROVIDERS` names the module that registers them, and it is
imported by name the first time one of its methods is asked for (or the whole list is),
so this package, like the rest of the core, never imports a higher layer.
"""

from __future__ import annotations

import importlib
import warnings
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from .. import integration
from .._validate import check_period
from ..diagnostics import SdpkitWarning as _SdpkitWarning
from ..model import DiscreteModel
from ..systems import LTISystem, as_system

__all__ = ["REGISTRY", "Method", "Option", "discretize", "get_method", "methods", "register"]


@dataclass(frozen=True)
class Option:
    """A method option: name, converter (float, int, ...), default and a check.

    ``check(value, T)`` returns an error message (str) when the value is invalid.
    """

    name: str
    convert: Callable[[Any], Any]
    default: Any
    doc: str
    check: Callable[[Any, float], str | None] | None = None
    required: bool = False  # the method cannot run without it (no default)


@dataclass(frozen=True)
class Method:
    """A named method of the registry."""

    name: str
    family: str
    summary: str
    build: Callable[[LTISystem, float, Mapping[str, Any]], DiscreteModel]
    options: tuple[Option, ...] = ()
    aliases: tuple[str, ...] = ()
    order: int | None = None
    z_form: bool = True
    siso_only: bool = False
    preserves: tuple[str, ...] = ()
    reference: str = ""

    def __post_init__(self) -> None:
        if not self.name or self.name != self.name.lower() or " " in self.name:
            raise ValueError(f"method names are lower-case-with-hyphens, got {self.name!r}")
        names = [o.name for o in self.options]
        if len(set(names)) != len(names):
            raise ValueError(f"method {self.name!r} declares an option twice")

    def resolve_options(self, T: float, given: Mapping[str, Any]) -> dict[str, Any]:
        """Convert and check the options; warn about (and drop) ones that do not apply."""
        known = {o.name: o for o in self.options}
        out: dict[str, Any] = {}
        for k in given:
            if k not in known:
                valid = ", ".join(known) if known else "none"
                warnings.warn(
                    f"option {k!r} does not apply to method {self.name!r} and is ignored (its options: {valid})",
                    _SdpkitWarning,
                    stacklevel=4,
                )
                continue
        for o in self.options:
            v = given.get(o.name, o.default)
            if v is None and o.required:
                raise ValueError(f"method {self.name!r} needs the option {o.name!r} ({o.doc})")
            if v is not None:
                try:
                    v = o.convert(v)
                except (TypeError, ValueError):
                    raise ValueError(f"option {o.name!r} of method {self.name!r}: cannot use {v!r} ({o.doc})") from None
                if o.check is not None:
                    msg = o.check(v, T)
                    if msg:
                        raise ValueError(f"option {o.name!r} of method {self.name!r}: {msg}")
            out[o.name] = v
        return out


REGISTRY: dict[str, Method] = {}
_ALIASES: dict[str, str] = {}

#: modules above the core that register methods when imported, with the names (and
#: aliases) they provide; loaded on first use by :func:`get_method` and :func:`methods`.
_PROVIDERS: dict[str, tuple[str, ...]] = {
    "sdpkit.design._fo_method": ("fo", "frequency-optimal"),
    "sdpkit.design._sage_method": ("sage-ls", "sage-least-squares", "oda-ls", "td", "time-domain", "minmax"),
}
_LOADED: set[str] = set()


def _load_providers(name: str | None = None) -> None:
    """Import the provider of ``name`` (all providers when None or when no provider
    declares it: a provider may register more names than it declares)."""
    wanted = [m for m, names in _PROVIDERS.items() if name in names] if name is not None else []
    for mod in wanted or list(_PROVIDERS):
        if mod not in _LOADED:
            _LOADED.add(mod)
            importlib.import_module(mod)


def register(method: Method) -> Method:
    """Add a method to the registry (names and aliases must be new)."""
    for n in (method.name, *method.aliases):
        if n in REGISTRY or n in _ALIASES:
            raise ValueError(f"method name {n!r} is already registered")
    REGISTRY[method.name] = method
    for a in method.aliases:
        _ALIASES[a] = method.name
    return method


def get_method(name: str) -> Method:
    """The method registered under ``name`` (or one of its aliases)."""
    if not isinstance(name, str):
        raise TypeError(f"a method is given by its name (a string), got {name!r}")
    key = name.strip().lower().replace("_", "-")
    key = _ALIASES.get(key, key)
    if key not in REGISTRY:  # integration spellings: AB2, ab-2, RK-4, adams_bashforth_2 ...
        key = integration.ALIASES.get(integration.normalize(name), key)
    if key not in REGISTRY:
        _load_providers(key)
        key = _ALIASES.get(key, key)
    if key not in REGISTRY:
        raise ValueError(f"unknown method {name!r}; valid methods: {', '.join(sorted(REGISTRY))}")
    return REGISTRY[key]


def methods(family: str | None = None) -> list[Method]:
    """All registered methods (optionally of one family), in registry order (the core's
    methods first, then the providers' in the order of :data:`_PROVIDERS`)."""
    _load_providers()
    rank = {mod: i + 1 for i, mod in enumerate(_PROVIDERS)}
    out = sorted(REGISTRY.values(), key=lambda m: rank.get(m.build.__module__, 0))  # stable: core first
    if family is not None:
        fams = sorted({m.family for m in out})
        if family not in fams:
            raise ValueError(f"unknown method family {family!r}; valid: {', '.join(fams)}")
        out = [m for m in out if m.family == family]
    return out


def discretize(system: Any, T: float, method: str = "zoh", **options: Any) -> DiscreteModel:
    """The discrete model of ``system`` at sampling period ``T`` (s) by ``method``.

    ``system`` is anything :func:`sdpkit.as_system` accepts (sdpkit, scipy.signal or
    python-control systems). See :func:`methods` for the names and their options.
    Every method also takes ``frame_delay`` (whole frames: the output used that many
    frames late, as a real-time simulator does) and ``phase_at`` (rad/s: the phase error
    there, in ``model.info["frame_delay"]``); a system with transport delays takes
    ``thiran_order`` (see :mod:`sdpkit.delays`).
    """
    sys = as_system(system)
    T = check_period(T)
    m = get_method(method)
    if m.siso_only and not sys.is_siso:
        raise ValueError(f"method {m.name!r} needs a SISO system; this one has {sys.n_inputs} inputs and {sys.n_outputs} outputs")
    options = dict(options)
    frames, phase_at = options.pop("frame_delay", 0), options.pop("phase_at", None)
    if getattr(sys, "has_delay", False):  # transport delays: exact for zoh/foh/impulse, else approximated
        from ..delays import discretize_delayed

        model = discretize_delayed(sys, T, m, options)
    else:
        opts = m.resolve_options(T, options)
        from ._retry import build_checked

        model = build_checked(m, sys, T, opts)
        from .. import diagnostics as _dg

        _dg.emit(_dg.check_period_for(sys, T) + _dg.check_pole_mapping(sys, model), stacklevel=3)
    if frames or phase_at is not None:  # the real-time simulator's computation delay (sdpkit.delays)
        from ..delays import add_frame_delay

        model = add_frame_delay(model, frames, phase_at)
    return model


# populate the registry (order = listing order)
from . import mapping as _mapping  # noqa: E402,F401
from . import multistep as _multistep  # noqa: E402,F401
from . import runge_kutta as _runge_kutta  # noqa: E402,F401
from . import sage as _sage  # noqa: E402,F401
from . import zforms as _zforms  # noqa: E402,F401
