"""TOML model files: reading, checking (every problem as a :class:`ModelFileError` naming
file, line and key), trim and maneuvers; :func:`load_model` and :func:`model_from_toml`.
"""

from __future__ import annotations

import keyword
import math
import tomllib
from pathlib import Path
from typing import Any, Mapping

import numpy as np

from . import _inputs as sched
from ._expr import _NAME_RE, _RESERVED, ModelFileError, _Locator, _parse_expr, _Where
from ._model import NonlinearModel, TrimResult

# --------------------------------------------------------------------------- file models


__all__ = ["load_model", "model_from_toml"]

_MODEL_KEYS = {
    "name", "description", "states", "inputs", "parameters", "definitions", "equations",
    "initial", "units", "limits", "trim", "outputs", "default_maneuver",
}


class _FileImpl:
    """The sympy side of a model built from a file: expressions, codegen, Jacobian."""

    def __init__(self, text: str, file: str, overrides: Mapping[str, float], base_dir: Path | None):
        self.text, self.file, self.overrides, self.base_dir = text, file, dict(overrides), base_dir
        self._kernels = None
        self._jac = None
        self._outs = None

    def reduce(self):
        return (_rebuild_file_model, (self.text, self.file, self.overrides, str(self.base_dir) if self.base_dir else None))

    def rebuild(self, values):
        o = dict(self.overrides)
        o.update(values)
        return _rebuild_file_model(self.text, self.file, o, str(self.base_dir) if self.base_dir else None)

    # set by _build_file_model
    def setup(self, syms_x, syms_u, syms_p, exprs, out_exprs, rhs_src, model):
        self.syms_x, self.syms_u, self.syms_p = syms_x, syms_u, syms_p
        self.exprs, self.out_exprs, self.rhs_src = exprs, out_exprs, rhs_src
        import sympy as sp

        args = (list(syms_x), list(syms_u), list(syms_p))
        self._f = sp.lambdify(args, exprs, modules="math")

    def kernels(self):
        if self._kernels is None:
            from ._codegen import kernels_from_source

            self._kernels = kernels_from_source(self.rhs_src)
        return self._kernels

    def evaluate(self, x, u, p):
        return np.array(self._f(list(x), list(u), list(p)), dtype=float)

    def jacobian(self, x, u, p):
        if self._jac is None:
            import sympy as sp

            M = sp.Matrix(self.exprs)
            A = M.jacobian(list(self.syms_x))
            B = M.jacobian(list(self.syms_u)) if self.syms_u else sp.zeros(len(self.exprs), 0)
            args = (list(self.syms_x), list(self.syms_u), list(self.syms_p))
            self._jac = (sp.lambdify(args, A, modules="numpy"), sp.lambdify(args, B, modules="numpy") if self.syms_u else None)
        fa, fb = self._jac
        A = np.array(fa(list(x), list(u), list(p)), dtype=float).reshape(len(self.syms_x), len(self.syms_x))
        B = (
            np.array(fb(list(x), list(u), list(p)), dtype=float).reshape(len(self.syms_x), len(self.syms_u))
            if fb is not None
            else np.zeros((len(self.syms_x), 0))
        )
        return A, B

    def outputs(self, X, U, p):
        import sympy as sp

        if self._outs is None:
            args = (list(self.syms_x), list(self.syms_u), list(self.syms_p))
            self._outs = {k: sp.lambdify(args, e, modules="numpy") for k, e in self.out_exprs.items()}
        res = {}
        for k, f in self._outs.items():
            v = f(list(X.T), list(U.T), list(p))
            res[k] = np.broadcast_to(np.asarray(v, dtype=float), (X.shape[0],)).copy()
        return res


_REBUILT: dict = {}


def _rebuild_file_model(text, file, overrides, base_dir):
    """Unpickling: rebuild from the file's text (memoized per process, for workers)."""
    key = (text, file, tuple(sorted(overrides.items())), base_dir)
    m = _REBUILT.get(key)
    if m is None:
        m = model_from_toml(text, file=file, overrides=overrides, base_dir=base_dir)
        if len(_REBUILT) > 32:
            _REBUILT.clear()
        _REBUILT[key] = m
    return m


def _names(value: Any, where: _Where, table: str, key: str, allow_empty: bool = False) -> list[str]:
    if not isinstance(value, list) or not all(isinstance(v, str) for v in value):
        raise where.err(table, key, f"expected a list of names, got {value!r}")
    if not value and not allow_empty:
        raise where.err(table, key, "the list is empty")
    seen = set()
    for v in value:
        if not _NAME_RE.match(v) or keyword.iskeyword(v):
            raise where.err(table, key, f"{v!r} is not a valid name (letters, digits and '_', not starting with a digit)")
        if v in _RESERVED:
            raise where.err(table, key, f"{v!r} is reserved (a function or constant name)")
        if v in seen:
            raise where.err(table, key, f"{v!r} is listed twice")
        seen.add(v)
    return list(value)


def _number(v: Any, where: _Where, table: str, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise where.err(table, key, f"expected a number, got {v!r}")
    f = float(v)
    if not math.isfinite(f):
        raise where.err(table, key, f"non-finite value {v!r}")
    return f


def _table(doc: Mapping, key: str, where: _Where, parent: str, required: bool = False) -> dict:
    if key not in doc:
        if required:
            raise where.err(parent, None, f"missing table [{parent}.{key}]" if parent else f"missing [{key}]")
        return {}
    v = doc[key]
    if not isinstance(v, dict):
        raise where.err(parent, key, f"expected a table, got {type(v).__name__}")
    return v


def load_model(path: str | Path, **overrides: float) -> NonlinearModel:
    """Load a model file (TOML), or the model a project file's ``[nonlinear]`` names.

    ``overrides`` replace parameter values (before the trim is solved).
    """
    path = Path(path)
    if not path.is_file():
        raise ModelFileError(f"model file {str(path)!r} does not exist")
    text = path.read_text(encoding="utf-8")
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{path}: not valid TOML: {exc}") from None
    if "model" not in doc and isinstance(doc.get("nonlinear"), dict):
        nl = doc["nonlinear"]
        ref = nl.get("model")
        if isinstance(ref, str):
            target = Path(ref)
            target = target if target.is_absolute() else path.parent / target
            if not target.is_file():
                line = _Locator(text).line("nonlinear.model")
                loc = f"{path}:{line}" if line else str(path)
                raise ModelFileError(f"{loc}: [nonlinear] model: model file {str(target)!r} does not exist")
            return load_model(target, **overrides)
        raise ModelFileError(f"{path}: [nonlinear] needs 'model = \"model-file.toml\"' (the model file, relative to {path})")
    return _build_file_model(doc, text, str(path), overrides, path.parent)


def model_from_toml(
    text: str, *, file: str = "<model>", overrides: Mapping[str, float] | None = None, base_dir: str | Path | None = None
) -> NonlinearModel:
    """Build a model from the text of a model file (``file`` is used in messages)."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ModelFileError(f"{file}: not valid TOML: {exc}") from None
    base = Path(base_dir) if base_dir is not None else None
    return _build_file_model(doc, text, file, dict(overrides or {}), base)


def _build_file_model(doc, text, file, overrides, base_dir, prefix=""):
    import sympy as sp

    where = _Where(str(file), _Locator(text), prefix)
    if "model" not in doc:
        raise ModelFileError(f"{file}: missing [model] table (states, inputs, parameters, equations, initial)")
    if not prefix:
        top_unknown = set(doc) - {"model", "maneuvers"}
        if top_unknown:
            raise ModelFileError(
                f"{file}: unknown top-level tables {sorted(top_unknown)}; a model file has [model] and [maneuvers.NAME]"
            )
    m = _table(doc, "model", where, "", required=True)
    unknown = set(m) - _MODEL_KEYS
    if unknown:
        raise where.err("model", sorted(unknown)[0], f"unknown key; valid keys: {sorted(_MODEL_KEYS)}")
    name = str(m.get("name", Path(file).stem))
    if "states" not in m:
        raise where.err("model", None, "missing 'states' (the list of state names)")
    states = _names(m["states"], where, "model", "states")

    raw_inputs = m.get("inputs", [])
    if isinstance(raw_inputs, dict):
        inputs = _names(list(raw_inputs), where, "model", "inputs", allow_empty=True)
        nominal = {k: _number(v, where, "model.inputs", k) for k, v in raw_inputs.items()}
    else:
        inputs = _names(raw_inputs, where, "model", "inputs", allow_empty=True)
        nominal = {k: 0.0 for k in inputs}

    # parameters: numbers or expressions of earlier parameters
    ptab = _table(m, "parameters", where, "model")
    unknown_ov = set(overrides) - set(ptab)
    if unknown_ov:
        raise ModelFileError(f"{file}: cannot override unknown parameters {sorted(unknown_ov)}; parameters: {list(ptab)}")
    names_taken = set(states) | set(inputs)
    pvals: dict[str, float] = {}
    for k, v in ptab.items():
        if not _NAME_RE.match(k) or keyword.iskeyword(k) or k in _RESERVED:
            raise where.err("model.parameters", k, f"{k!r} is not a valid parameter name")
        if k in names_taken:
            raise where.err("model.parameters", k, f"{k!r} is already a state or input name")
        if k in overrides:
            pvals[k] = float(overrides[k])
            continue
        if isinstance(v, str):
            e = _parse_expr(v, {n: sp.Float(x) for n, x in pvals.items()}, where, "model.parameters", k,
                            hint=" (a parameter expression may use only parameters defined above it)")
            if e.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
                raise where.err("model.parameters", k, f"{v!r} evaluates to a non-finite value ({e})")
            try:
                val = float(e)
            except (TypeError, ValueError):
                raise where.err("model.parameters", k, f"{v!r} does not evaluate to a real number ({e})") from None
            if not math.isfinite(val):
                raise where.err("model.parameters", k, f"{v!r} evaluates to a non-finite value ({val})")
            pvals[k] = val
        else:
            pvals[k] = _number(v, where, "model.parameters", k)
    params = list(pvals)

    syms_x = [sp.Symbol(f"_s{i}", real=True) for i in range(len(states))]
    syms_u = [sp.Symbol(f"_u{i}", real=True) for i in range(len(inputs))]
    syms_p = [sp.Symbol(f"_p{i}", real=True) for i in range(len(params))]
    ns: dict[str, Any] = {}
    ns.update(zip(states, syms_x))
    ns.update(zip(inputs, syms_u))
    ns.update(zip(params, syms_p))

    # definitions (in order; each may use the earlier ones)
    for k, v in _table(m, "definitions", where, "model").items():
        if not _NAME_RE.match(k) or keyword.iskeyword(k) or k in _RESERVED:
            raise where.err("model.definitions", k, f"{k!r} is not a valid name")
        if k in ns:
            raise where.err("model.definitions", k, f"{k!r} is already a state, input or parameter name")
        ns[k] = _parse_expr(v, ns, where, "model.definitions", k,
                            hint=" (definitions may use states, inputs, parameters and definitions above them)")

    eqs = _table(m, "equations", where, "model", required=True)
    for k in eqs:
        if k not in states:
            raise where.err("model.equations", k, f"equation for {k!r}, which is not a state; states: {states}")
    missing = [s for s in states if s not in eqs]
    if missing:
        raise where.err("model.equations", None, f"missing state equation for {missing} (one equation per state: its time derivative)")
    exprs = [_parse_expr(eqs[s], ns, where, "model.equations", s) for s in states]
    for s, e in zip(states, exprs):
        if e.has(sp.zoo, sp.nan, sp.oo, -sp.oo):
            raise where.err("model.equations", s, f"the expression is not finite ({e})")

    out_tab = _table(m, "outputs", where, "model")
    out_exprs = {}
    for k, v in out_tab.items():
        if not _NAME_RE.match(k):
            raise where.err("model.outputs", k, f"{k!r} is not a valid name")
        out_exprs[k] = _parse_expr(v, ns, where, "model.outputs", k)

    # initial state
    init_tab = _table(m, "initial", where, "model")
    for k in init_tab:
        if k not in states:
            raise where.err("model.initial", k, f"{k!r} is not a state; states: {states}")
    trim_tab = _table(m, "trim", where, "model")
    trim_unknowns = trim_tab.get("unknowns", [])
    x0 = {}
    for s in states:
        if s in init_tab:
            x0[s] = _number(init_tab[s], where, "model.initial", s)
        elif s in trim_unknowns:
            x0[s] = 0.0
        else:
            raise where.err("model.initial", None, f"no initial value for state {s!r}")

    units = _table(m, "units", where, "model")
    for k, v in units.items():
        if k not in ns and k not in out_exprs:
            raise where.err("model.units", k, f"{k!r} is not a state, input, parameter, definition or output")
        if not isinstance(v, str):
            raise where.err("model.units", k, f"a unit must be a string, got {v!r}")

    lo = np.full(len(states), -np.inf)
    hi = np.full(len(states), np.inf)
    for k, v in _table(m, "limits", where, "model").items():
        if k not in states:
            raise where.err("model.limits", k, f"{k!r} is not a state; states: {states}")
        if not (isinstance(v, list) and len(v) == 2):
            raise where.err("model.limits", k, f"expected [lower, upper], got {v!r}")
        a, b = (float(x) if isinstance(x, (int, float)) and not isinstance(x, bool) else None for x in v)
        if a is None or b is None or math.isnan(a) or math.isnan(b) or not a < b:
            raise where.err("model.limits", k, f"expected [lower, upper] numbers with lower < upper, got {v!r}")
        i = states.index(k)
        lo[i], hi[i] = a, b

    # the right-hand side source
    from sympy.printing.pycode import PythonCodePrinter

    printer = PythonCodePrinter({"fully_qualified_modules": True})
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    lines = ["def rhs(X_, U_, P_, OUT_):"]
    used = set().union(*[e.free_symbols for e in exprs]) if exprs else set()
    for i, s in enumerate(syms_x):
        if s in used:
            lines.append(f"    {s.name} = X_[{i}]")
    for i, s in enumerate(syms_u):
        if s in used:
            lines.append(f"    {s.name} = U_[{i}]")
    for i, s in enumerate(syms_p):
        if s in used:
            lines.append(f"    {s.name} = P_[{i}]")
    for sym, e in repl:
        lines.append(f"    {sym.name} = {printer.doprint(e)}")
    for i, e in enumerate(red):
        lines.append(f"    OUT_[{i}] = {printer.doprint(sp.Float(e) if e.is_number else e)}")
    rhs_src = "\n".join(lines) + "\n"

    impl = _FileImpl(text, str(file), overrides, base_dir)
    impl.setup(syms_x, syms_u, syms_p, exprs, out_exprs, rhs_src, None)

    # maneuvers
    maneuvers = _maneuvers(doc.get("maneuvers", {}), where, inputs, base_dir)
    dm = m.get("default_maneuver")
    if dm is not None:
        if dm not in maneuvers:
            raise where.err("model", "default_maneuver", f"unknown maneuver {dm!r}; maneuvers: {list(maneuvers)}")
        maneuvers = {dm: maneuvers[dm], **{k: v for k, v in maneuvers.items() if k != dm}}

    x0v = np.array([x0[s] for s in states])
    u0v = np.array([nominal[k] for k in inputs], dtype=float)
    trim = None
    if trim_tab:
        x0v, u0v, pvals, trim = _solve_trim(trim_tab, where, states, inputs, pvals, x0v, u0v, impl.evaluate)
    eq_text = {s: str(eqs[s]) for s in states}
    return NonlinearModel(
        name=name,
        states=tuple(states),
        inputs=tuple(inputs),
        parameters=pvals,
        initial=x0v,
        nominal_inputs=u0v,
        units={str(k): str(v) for k, v in units.items()},
        lower=lo,
        upper=hi,
        maneuvers=maneuvers,
        trim=trim,
        equations=eq_text,
        outputs={k: str(v) for k, v in out_tab.items()},
        description=str(m.get("description", "")),
        source=str(file),
        _impl=impl,
    )


def _solve_trim(tab, where, states, inputs, pvals, x0, u0, evaluate):
    from scipy.optimize import root

    valid = {"unknowns", "zero", "tolerance"}
    for k in tab:
        if k not in valid:
            raise where.err("model.trim", k, f"unknown key; valid keys: {sorted(valid)}")
    unknowns = _names(tab.get("unknowns", []), where, "model.trim", "unknowns")
    zero = _names(tab.get("zero", []), where, "model.trim", "zero")
    for z in zero:
        if z not in states:
            raise where.err("model.trim", "zero", f"{z!r} is not a state (zero lists the states whose derivative must vanish)")
    slots = []
    for u in unknowns:
        if u in states:
            slots.append(("x", states.index(u)))
        elif u in inputs:
            slots.append(("u", inputs.index(u)))
        elif u in pvals:
            slots.append(("p", list(pvals).index(u)))
        else:
            raise where.err("model.trim", "unknowns", f"{u!r} is not a state, input or parameter")
    if len(unknowns) != len(zero):
        raise where.err("model.trim", None, f"{len(unknowns)} unknowns but {len(zero)} derivatives to zero; they must match")
    tol = _number(tab.get("tolerance", 1e-9), where, "model.trim", "tolerance")
    zi = [states.index(z) for z in zero]
    p0 = np.array(list(pvals.values()), dtype=float)

    def unpack(z):
        x, u, p = x0.copy(), u0.copy(), p0.copy()
        for (kind, i), v in zip(slots, z):
            {"x": x, "u": u, "p": p}[kind][i] = v
        return x, u, p

    def F(z):
        x, u, p = unpack(z)
        try:
            d = evaluate(x, u, p)
        except (ValueError, ZeroDivisionError, OverflowError):
            return np.full(len(zi), 1e10)
        return d[zi]

    z0 = []
    for kind, i in slots:
        z0.append({"x": x0, "u": u0, "p": p0}[kind][i])
    sol = root(F, np.array(z0, dtype=float), method="hybr", options={"xtol": 1e-14})
    res = float(np.max(np.abs(F(sol.x)))) if len(zi) else 0.0
    if not np.all(np.isfinite(sol.x)) or not res <= tol:
        raise where.err("model.trim", None, f"trim did not converge (largest remaining derivative {res:.3g} > tolerance {tol:g}); "
                        "check the unknowns' starting values in [model.initial], [model.inputs] or [model.parameters]")
    x, u, p = unpack(sol.x)
    newp = dict(zip(pvals, p.tolist()))
    return x, u, newp, TrimResult({n: float(v) for n, v in zip(unknowns, sol.x)}, tuple(zero), res)


_SCHED_KINDS = {
    "constant": {"value"},
    "step": {"time", "amplitude"},
    "ramp": {"start", "slope", "end"},
    "piecewise": {"times", "values", "interpolation"},
    "csv": {"file", "time_column", "value_column", "interpolation"},
    "sum": {"terms"},
}


def _schedule(spec, where, table, key, base_dir) -> sched.Schedule:
    if isinstance(spec, (int, float)) and not isinstance(spec, bool):
        return sched.Constant(_number(spec, where, table, key))
    if not isinstance(spec, dict):
        raise where.err(table, key, f"a schedule is a number or a table with 'kind' ({sorted(_SCHED_KINDS)}), got {spec!r}")
    kind = spec.get("kind")
    if kind not in _SCHED_KINDS:
        raise where.err(table, key, f"unknown schedule kind {kind!r}; valid kinds: {sorted(_SCHED_KINDS)}")
    extra = set(spec) - _SCHED_KINDS[kind] - {"kind"}
    if extra:
        raise where.err(table, key, f"unknown keys {sorted(extra)} for a {kind!r} schedule; valid: {sorted(_SCHED_KINDS[kind])}")
    try:
        if kind == "constant":
            return sched.Constant(_number(spec.get("value", 0.0), where, table, key))
        if kind == "step":
            return sched.Step(_number(spec.get("time", 0.0), where, table, key), _number(spec.get("amplitude", 1.0), where, table, key))
        if kind == "ramp":
            end = spec.get("end")
            return sched.Ramp(_number(spec.get("start", 0.0), where, table, key), _number(spec.get("slope", 1.0), where, table, key),
                        None if end is None else _number(end, where, table, key))
        if kind == "piecewise":
            for k in ("times", "values"):
                if not isinstance(spec.get(k), list):
                    raise where.err(table, key, f"a piecewise schedule needs a list '{k}'")
                for v in spec[k]:
                    _number(v, where, table, key)
            return sched.Piecewise(tuple(spec["times"]), tuple(spec["values"]), spec.get("interpolation", "linear"))
        if kind == "csv":
            if "file" not in spec or not isinstance(spec["file"], str):
                raise where.err(table, key, "a csv schedule needs 'file' (a path, relative to the model file)")
            p = Path(spec["file"])
            if not p.is_absolute() and base_dir is not None:
                p = Path(base_dir) / p
            return sched.schedule_from_csv(p, spec.get("value_column", 1), spec.get("time_column", 0), spec.get("interpolation", "linear"))
        terms = spec.get("terms")
        if not isinstance(terms, list) or not terms:
            raise where.err(table, key, "a sum schedule needs a non-empty list 'terms'")
        return sched.Sum(tuple(_schedule(t, where, table, key, base_dir) for t in terms))
    except ModelFileError:
        raise
    except ValueError as exc:
        raise where.err(table, key, str(exc)) from None


def _maneuvers(tab, where, inputs, base_dir) -> dict[str, sched.Maneuver]:
    if not isinstance(tab, dict):
        raise where.err("maneuvers", None, "expected [maneuvers.NAME] tables")
    out = {}
    for mname, spec in tab.items():
        t = f"maneuvers.{mname}"
        if not isinstance(spec, dict):
            raise where.err("maneuvers", mname, "expected a table")
        valid = {"t_final", "inputs", "relative", "description"}
        for k in spec:
            if k not in valid:
                raise where.err(t, k, f"unknown key; valid keys: {sorted(valid)}")
        if "t_final" not in spec:
            raise where.err(t, None, "missing 't_final' (the maneuver's duration, s)")
        tf = _number(spec["t_final"], where, t, "t_final")
        if tf <= 0:
            raise where.err(t, "t_final", f"must be > 0, got {tf}")
        rel = spec.get("relative", True)
        if not isinstance(rel, bool):
            raise where.err(t, "relative", f"expected true or false, got {rel!r}")
        scheds = {}
        itab = spec.get("inputs", {})
        if not isinstance(itab, dict):
            raise where.err(t, "inputs", "expected a table of input schedules")
        for iname, s in itab.items():
            if iname not in inputs:
                raise where.err(f"{t}.inputs", iname, f"{iname!r} is not an input; inputs: {inputs}")
            scheds[iname] = _schedule(s, where, f"{t}.inputs", iname, base_dir)
        absolute = () if rel else tuple(scheds)
        out[mname] = sched.Maneuver(mname, tf, scheds, absolute, str(spec.get("description", "")))
    return out
