"""A system ready to be partitioned: per-state right-hand sides, their costs and couplings.

:class:`PartitionedSystem` is made from a linear state-space system (:func:`linear_system`)
or a nonlinear model file (:func:`model_system`). Either way it holds

- generated code for ``block_rhs(need, want, X_, U_, P_, K_, fp, st, OUT_, C_)``: the
  derivatives of the states marked in ``want``, computing only the common
  subexpressions marked in ``need``, with every operation rounded to the format
  (:mod:`sdpkit.parallel._arith`: emulated formats, or native float64). The expressions are the
  model's own after one common-subexpression elimination of the whole right-hand side, so
  every state's derivative is computed by the same operations whichever block it is in:
  a partitioned synchronous run equals the serial one bit for bit;
- the operation counts of each state's expression and of each shared subexpression, the
  basis of the cost model;
- the Jacobian at the initial point, the basis of the automatic partitioning;
- the input history and an exact (linear, matrix exponential) or tight (DOP853,
  rtol 1e-12) reference solution.

Linear systems evaluate ``x'_i = sum_j A_ij x_j + sum_l B_il u_l`` row by row, left to right,
in the operation order of :func:`sdpkit.precision.simulate_linear`.

:func:`with_feedback` closes a loop with a state feedback on one input, e.g. a
pitch-attitude hold ``de = de_0 + k_theta (theta - theta_0 - theta_cmd) + k_q q``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np

from .._repr import notebook_repr

__all__ = ["OP_KINDS", "PartitionedSystem", "linear_system", "model_system", "with_feedback"]

#: operation kinds counted by the cost model
OP_KINDS = ("add", "mul", "div", "sqrt", "fn")


@notebook_repr
@dataclass(frozen=True, eq=False)
class PartitionedSystem:
    """A system in the form the partitioned simulation runs (see the module docs).

    ``state_ops[i]`` and ``cse_ops[j]`` are operation counts (dicts over :data:`OP_KINDS`)
    of state i's own expression and of shared subexpression j; ``deps[i]`` the shared
    subexpressions state i needs (a closed set). ``jacobian`` is df/dx at ``x0``.
    ``inputs_at(t)`` returns the input samples (len(t), m); ``reference(T, n)`` the
    reference states at ``k T``, k = 0..n. ``t_final`` is the default run length.
    """

    name: str
    states: tuple[str, ...]
    inputs: tuple[str, ...]
    x0: np.ndarray
    params: np.ndarray
    consts: np.ndarray
    source: str
    n_cse: int
    state_ops: tuple[Mapping[str, int], ...]
    cse_ops: tuple[Mapping[str, int], ...]
    deps: tuple[frozenset, ...]
    jacobian: np.ndarray
    inputs_at: Callable[[np.ndarray], np.ndarray]
    reference: Callable[[float, int], np.ndarray]
    t_final: float
    kind: str = "linear"
    theta_index: int | None = None
    extra: Mapping[str, Any] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return len(self.states)

    @property
    def m(self) -> int:
        return len(self.inputs)

    def block_ops(self, block: Sequence[int]) -> dict[str, int]:
        """Operations to evaluate the derivatives of ``block`` once (shared
        subexpressions counted once per block)."""
        tot = dict.fromkeys(OP_KINDS, 0)
        need: set[int] = set()
        for i in block:
            need |= self.deps[i]
            for k, v in self.state_ops[i].items():
                tot[k] += v
        for j in need:
            for k, v in self.cse_ops[j].items():
                tot[k] += v
        return tot

    def masks(self, blocks: Sequence[Sequence[int]]) -> tuple[np.ndarray, np.ndarray]:
        """``(need, want)`` boolean arrays (P, n_cse) and (P, n) for a partition."""
        need = np.zeros((len(blocks), max(self.n_cse, 1)), dtype=np.bool_)
        want = np.zeros((len(blocks), self.n), dtype=np.bool_)
        for b, blk in enumerate(blocks):
            for i in blk:
                want[b, i] = True
                for j in self.deps[i]:
                    need[b, j] = True
        return need, want


# ------------------------------------------------------------------ code printing


class _Printer:
    """sympy expression -> ops-call source, counting operations."""

    _OPS_FN = frozenset({"sin", "cos", "tan", "exp", "log", "tanh", "atan"})
    _MATH_FN = frozenset({"asin", "acos", "sinh", "cosh"})

    def __init__(self, names: Mapping[Any, str]):
        self.names = dict(names)
        self.consts: list[float] = []
        self._cidx: dict[float, int] = {}
        self.count: dict[str, int] = {}

    def const(self, v: float) -> str:
        v = float(v)
        key = v if v != 0 else 0.0
        if key not in self._cidx:
            self._cidx[key] = len(self.consts)
            self.consts.append(key)
        return f"K_[{self._cidx[key]}]"

    def _op(self, kind: str, text: str) -> str:
        self.count[kind] = self.count.get(kind, 0) + 1
        return text

    def expr(self, e) -> str:
        self.count = dict.fromkeys(OP_KINDS, 0)
        return self._p(e)

    def _mulfold(self, parts: list[str]) -> str:
        acc = parts[0]
        for p in parts[1:]:
            acc = self._op("mul", f"o_mul({acc}, {p}, fp, st)")
        return acc

    def _p(self, e) -> str:
        import sympy as sp

        if e in self.names:
            return self.names[e]
        if e.is_Number or isinstance(e, sp.NumberSymbol):
            return self.const(float(e))
        if e.is_Symbol:
            raise ValueError(f"unknown symbol {e} in an expression")
        if e.is_Add:
            terms = list(e.args)
            out = None
            for t in terms:
                neg = t.could_extract_minus_sign()
                body = self._p(-t) if neg else self._p(t)
                if out is None:
                    out = f"(-{body})" if neg else body
                else:
                    out = self._op("add", f"o_{'sub' if neg else 'add'}({out}, {body}, fp, st)")
            return out
        if e.is_Mul:
            coeff, rest = e.as_coeff_Mul()
            if coeff == -1:
                return f"(-{self._p(rest)})"
            num, den = [], []
            if coeff != 1:
                num.append(self.const(float(coeff)))
            for f in sp.Mul.make_args(rest):
                if f.is_Pow and f.exp.is_Number and f.exp < 0:
                    den.append(self._p(sp.Pow(f.base, -f.exp)))
                else:
                    num.append(self._p(f))
            top = self._mulfold(num) if num else self.const(1.0)
            if den:
                return self._op("div", f"o_div({top}, {self._mulfold(den)}, fp, st)")
            return top
        if e.is_Pow:
            b, x = e.base, e.exp
            if b == sp.E:
                return self._op("fn", f"o_store(math.exp({self._p(x)}), fp, st)")
            if x.is_Integer and int(x) > 0:
                bb = self._p(b)
                return self._mulfold([bb] * int(x))
            if x.is_Integer and int(x) < 0:
                return self._op("div", f"o_div({self.const(1.0)}, {self._p(sp.Pow(b, -x))}, fp, st)")
            if x == sp.Rational(1, 2):
                return self._op("sqrt", f"o_sqrt({self._p(b)}, fp, st)")
            if x == sp.Rational(-1, 2):
                return self._op("div", f"o_div({self.const(1.0)}, {self._op('sqrt', f'o_sqrt({self._p(b)}, fp, st)')}, fp, st)")
            return self._op("fn", f"o_store(math.pow({self._p(b)}, {self._p(x)}), fp, st)")
        name = type(e).__name__.lower()
        args = [self._p(a) for a in e.args]
        if name in self._OPS_FN:
            return self._op("fn", f"o_store(math.{name}({args[0]}), fp, st)")
        if name == "atan2":
            return self._op("fn", f"o_store(math.atan2({args[0]}, {args[1]}), fp, st)")
        if name in self._MATH_FN:
            return self._op("fn", f"o_store(math.{name}({args[0]}), fp, st)")
        if name == "abs":
            return f"abs({args[0]})"
        if name == "sign":
            return f"_sign({args[0]})"
        if name in ("min", "max"):
            acc = args[0]
            for a in args[1:]:
                acc = f"{name}({acc}, {a})"
            return acc
        raise ValueError(f"the expression {e} uses {type(e).__name__}, which the partitioned simulation cannot print")


def _source(cse_lines: Sequence[str], out_lines: Sequence[str]) -> str:
    lines = ["def block_rhs(need, want, X_, U_, P_, K_, fp, st, OUT_, C_):"]
    for j, text in enumerate(cse_lines):
        lines.append(f"    if need[{j}]:")
        lines.append(f"        C_[{j}] = {text}")
    for i, text in enumerate(out_lines):
        lines.append(f"    if want[{i}]:")
        lines.append(f"        OUT_[{i}] = {text}")
    if not cse_lines and not out_lines:  # pragma: no cover - systems have states
        lines.append("    pass")
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------ linear systems


def linear_system(
    A: Any,
    B: Any,
    *,
    x0: Any = None,
    u: Any = 1.0,
    t_final: float = 10.0,
    states: Sequence[str] | None = None,
    name: str = "linear",
) -> PartitionedSystem:
    """A linear system ``x' = A x + B u`` with a constant input ``u`` (a step, the
    word-length study's input); the reference is exact (augmented matrix exponential)."""
    A = np.array(A, dtype=float)
    if A.ndim != 2 or A.shape[0] != A.shape[1] or A.shape[0] < 1:
        raise ValueError(f"A must be a square matrix, got shape {A.shape}")
    n = A.shape[0]
    if n > 64:
        raise ValueError(f"at most 64 states are supported, got {n}")
    B = np.array(B, dtype=float).reshape(n, -1)
    m = B.shape[1]
    if not (np.all(np.isfinite(A)) and np.all(np.isfinite(B))):
        raise ValueError("A and B must be finite")
    uval = np.broadcast_to(np.array(u, dtype=float).reshape(-1), (m,)).copy()
    if not np.all(np.isfinite(uval)):
        raise ValueError("u must be finite")
    x0v = np.zeros(n) if x0 is None else np.array(x0, dtype=float).reshape(-1)
    if x0v.size != n or not np.all(np.isfinite(x0v)):
        raise ValueError(f"x0 must be {n} finite numbers")
    names = tuple(states) if states is not None else tuple(f"x{i + 1}" for i in range(n))
    if len(names) != n:
        raise ValueError(f"states must name {n} states, got {len(names)}")
    t_final = float(t_final)
    if not (t_final > 0 and math.isfinite(t_final)):
        raise ValueError(f"t_final must be a positive number of seconds, got {t_final!r}")
    lines, ops = [], []
    for i in range(n):
        acc = f"o_mul(P_[{i * n}], X_[0], fp, st)"
        for j in range(1, n):
            acc = f"o_add({acc}, o_mul(P_[{i * n + j}], X_[{j}], fp, st), fp, st)"
        for l in range(m):
            acc = f"o_add({acc}, o_mul(P_[{n * n + i * m + l}], U_[{l}], fp, st), fp, st)"
        lines.append(acc)
        nnz = int(np.count_nonzero(A[i]) + np.count_nonzero(B[i]))
        ops.append({"add": max(nnz - 1, 0), "mul": nnz, "div": 0, "sqrt": 0, "fn": 0})
    params = np.concatenate([A.ravel(), B.ravel()])

    def inputs_at(t):
        return np.broadcast_to(uval, (np.asarray(t).size, m)).copy()

    def reference(T, nsteps):
        from ..reference import uniform_states as step_states

        return _linear_reference(A, B, uval, x0v, T, nsteps, step_states)

    return PartitionedSystem(
        name=name, states=names, inputs=tuple(f"u{l + 1}" for l in range(m)), x0=x0v, params=params,
        consts=np.zeros(1), source=_source([], lines), n_cse=0, state_ops=tuple(ops), cse_ops=(),
        deps=tuple(frozenset() for _ in range(n)), jacobian=A.copy(), inputs_at=inputs_at,
        reference=reference, t_final=t_final, kind="linear",
        theta_index=names.index("theta") if "theta" in names else None,
        extra={"A": A, "B": B, "u": uval},
    )


def _linear_reference(A, B, u, x0, T, nsteps, step_states):
    from scipy.linalg import expm

    X = step_states(A, B, u, T, nsteps)  # from x = 0
    if np.any(x0 != 0):
        Phi = expm(A * T)
        xk = x0.copy()
        free = np.empty((nsteps + 1, x0.size))
        for k in range(nsteps + 1):
            free[k] = xk
            xk = Phi @ xk
        X = X + free
    return X


# ------------------------------------------------------------------ model files


def model_system(model, maneuver: str | None = None, *, t_final: float | None = None) -> PartitionedSystem:
    """A nonlinear model file (:func:`sdpkit.nonlinear.load_model`) over one maneuver.

    Inputs are the maneuver's schedules evaluated at each time the method needs (not held
    over the frame). The reference is DOP853 at rtol 1e-12 with the same inputs.
    """
    import sympy as sp

    impl = getattr(model, "_impl", None)
    if impl is None or not hasattr(impl, "exprs"):
        raise ValueError("only models from model files can be partitioned (their expressions are needed)")
    man = model.maneuver(maneuver)
    tf = float(man.t_final if t_final is None else t_final)
    if not (tf > 0 and math.isfinite(tf)):
        raise ValueError(f"t_final must be a positive number of seconds, got {t_final!r}")
    return _from_exprs(
        list(impl.exprs), list(impl.syms_x), list(impl.syms_u), list(impl.syms_p), model, man, tf, sp
    )


def _from_exprs(exprs, sx, su, sp_, model, man, tf, sp, feedback=None):
    names = {s: f"X_[{i}]" for i, s in enumerate(sx)}
    names.update({s: f"U_[{i}]" for i, s in enumerate(su)})
    names.update({s: f"P_[{i}]" for i, s in enumerate(sp_)})
    repl, red = sp.cse(exprs, symbols=sp.numbered_symbols("_c"))
    csym = {s: j for j, (s, _) in enumerate(repl)}
    names.update({s: f"C_[{j}]" for s, j in csym.items()})
    pr = _Printer(names)
    cse_lines: list[str] = []
    cse_ops: list[dict] = []
    cse_deps: list[frozenset] = []

    def needs(e) -> frozenset:
        """The common subexpressions ``e`` reads, directly or through another."""
        d: set[int] = set()
        for f in e.free_symbols:
            if f in csym:
                d.add(csym[f])
                d |= cse_deps[csym[f]]
        return frozenset(d)

    for _s, e in repl:
        cse_lines.append(pr.expr(e))
        cse_ops.append(dict(pr.count))
        cse_deps.append(needs(e))
    out_lines, st_ops, deps = [], [], []
    for e in red:
        out_lines.append(pr.expr(sp.Float(e) if e.is_number else e))
        st_ops.append(dict(pr.count))
        deps.append(needs(e))
    states = tuple(model.states)
    inputs = tuple(model.inputs)
    pvec = np.array(model.parameter_vector, dtype=float)
    x0 = np.array(model.initial, dtype=float)
    nominal = np.array(model.nominal_inputs, dtype=float)
    fb = feedback or {}
    f_args = (list(sx), list(su), list(sp_))
    J = np.array(sp.lambdify(f_args, sp.Matrix(exprs).jacobian(sx), modules="numpy")(list(x0), list(nominal), list(pvec)),
                 dtype=float).reshape(len(sx), len(sx))
    offsets = dict(fb.get("offsets", {}))

    def inputs_at(t):
        t = np.asarray(t, dtype=float)
        U = np.empty((t.size, len(inputs)))
        tq = t + 1e-12
        for j, nm in enumerate(inputs):
            base = 0.0 if nm in man.absolute else float(nominal[j])
            s = man.schedules.get(nm)
            U[:, j] = base if s is None else base + s(tq)
            if nm in offsets:
                U[:, j] += offsets[nm](tq)
        return U

    fnum = sp.lambdify(f_args, exprs, modules="math")

    def reference(T, nsteps):
        from scipy.integrate import solve_ivp

        tt = np.arange(nsteps + 1) * float(T)

        def f(t, x):
            return np.array(fnum(list(x), list(inputs_at(np.array([t]))[0]), list(pvec)), dtype=float)

        sol = solve_ivp(f, (0.0, tt[-1]), x0, method="DOP853", t_eval=tt, rtol=1e-12,
                        atol=1e-12 * np.maximum(np.abs(x0), 1.0), max_step=max(T, 1e-3) * 8)
        if not sol.success or sol.y.shape[1] != tt.size:
            raise ValueError(f"the reference solution failed: {sol.message}")
        return np.ascontiguousarray(sol.y.T)

    return PartitionedSystem(
        name=str(model.name) + (" (closed loop)" if feedback else ""), states=states, inputs=inputs, x0=x0,
        params=pvec, consts=np.array(pr.consts or [0.0]), source=_source(cse_lines, out_lines),
        n_cse=len(repl), state_ops=tuple(st_ops), cse_ops=tuple(cse_ops), deps=tuple(deps), jacobian=J,
        inputs_at=inputs_at, reference=reference, t_final=tf, kind="model",
        theta_index=states.index("theta") if "theta" in states else None,
        extra={"model": model, "maneuver": man, "exprs": exprs, "syms": (sx, su, sp_)},
    )


# ------------------------------------------------------------------ closed loop


def with_feedback(
    system: PartitionedSystem,
    input: str,
    gains: Mapping[str, float],
    command: Mapping[str, float] | None = None,
) -> PartitionedSystem:
    """Close the loop ``u_input = u_input(t) + sum_s g_s (x_s - x0_s - cmd_s)``.

    ``gains`` maps state names to gains; ``command`` maps a state name to a step
    command applied from t = 0 (e.g. ``{"theta": 0.05}``). With ``gains = {theta: k_theta,
    q: k_q}`` this is a pitch-attitude hold. The closed-loop Jacobian must be stable
    (eigenvalues with Re < 0, up to free integrators such as range); else ``ValueError``.
    """
    if input not in system.inputs:
        raise ValueError(f"unknown input {input!r}; inputs: {list(system.inputs)}")
    g = np.zeros(system.n)
    for s, v in gains.items():
        if s not in system.states:
            raise ValueError(f"feedback gain on unknown state {s!r}; states: {list(system.states)}")
        if not math.isfinite(float(v)):
            raise ValueError(f"feedback gain on {s!r} must be finite, got {v!r}")
        g[system.states.index(s)] = float(v)
    cmd = dict(command or {})
    for s in cmd:
        if s not in gains:
            raise ValueError(f"command on {s!r}, which has no feedback gain; gains: {sorted(gains)}")
    offset = -sum(float(gains[s]) * float(v) for s, v in cmd.items())
    j = system.inputs.index(input)
    if system.kind == "linear":
        A, B, u = system.extra["A"], system.extra["B"], system.extra["u"].copy()
        Acl = A + np.outer(B[:, j], g)
        x0 = system.x0
        if np.any(x0 != 0):
            raise ValueError("closed loops of linear systems need x0 = 0")
        u[j] = u[j] + offset
        out = linear_system(Acl, B, u=u, t_final=system.t_final, states=system.states, name=system.name + " (closed loop)")
    else:
        import sympy as sp

        sx, su, sp_ = system.extra["syms"]
        law = su[j] + sum(float(g[i]) * (sx[i] - float(system.x0[i])) for i in range(system.n) if g[i] != 0)
        exprs = [e.subs(su[j], law) for e in system.extra["exprs"]]

        def step(t, _v=offset):
            return np.where(np.asarray(t) >= 0.0, _v, 0.0)

        out = _from_exprs(exprs, sx, su, sp_, system.extra["model"], system.extra["maneuver"], system.t_final, sp,
                          feedback={"offsets": {input: step}})
    ev = np.linalg.eigvals(out.jacobian)
    if np.max(ev.real) > 1e-9:
        raise ValueError(f"the closed loop is unstable (eigenvalue {ev[np.argmax(ev.real)]:.4g}); check the gains' signs")
    return replace(out, extra={**out.extra, "feedback": {"input": input, "gains": dict(gains), "command": cmd}})
