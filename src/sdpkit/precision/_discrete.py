"""A discrete model's step as a fixed sequence of multiply-adds, emulated in any arithmetic.

This is the operation order of the C code that :mod:`sdpkit.codegen` writes, so that an
emulated run here and the compiled code agree bit for bit.

A :class:`StepProgram` is a list of assignments ``v[target] = t_0 + t_1 + ... + t_r``
over one vector of variables (inputs, states, temporaries, outputs), executed in order,
each sum evaluated left to right: ``acc = t_0``, ``acc = acc + t_1``, ... Every term is
``c * v[j]`` (one rounded product) or, where the coefficient is exactly 1, ``v[j]`` itself.
Terms whose coefficient is exactly zero are left out (they change nothing but the sign
of a zero); a subtraction is an addition of the negated coefficient (exact).

Realizations (``form``):

- ``"sos"`` (SISO): the cascade of second-order sections of :attr:`DiscreteModel.sos`
  in transposed direct form II, as :func:`sdpkit.kernels.sos_filter` and
  ``scipy.signal.sosfilt``: per section, ``o = b0*x + z0``;
  ``z0 = b1*x + (-a1)*o + z1``; ``z1 = b2*x + (-a2)*o``; ``x = o``.
- ``"ss"``: ``y_i = sum_j C_ij x_j + sum_l D_il u_l`` (outputs first, from x(k)), then
  ``w_i = sum_j A_ij x_j + sum_l B_il u_l`` for every state, then ``x = w``.

Arithmetic: ``"double"`` (float64), any :class:`~sdpkit.precision.Format` (coefficients,
inputs and every product and sum correctly rounded to it; binary32 with ``nearest`` is
IEEE single precision), or a signed :class:`~sdpkit.precision.FixedFormat` Q(m, n) of
at most 32 bits: values are integers ``k`` (value ``k * 2**-n``); a product is the exact
64-bit integer product, rounded to n fraction bits to nearest, ties to even, as
``FixedFormat.quantize`` does, then saturated (or wrapped); a sum is exact, then
saturated (or wrapped). The counts of inexact products, products that underflowed to
zero and overflows are returned, as ``FixedResult`` counts them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numba import njit
from numba.core import types as nt
from numba.extending import overload

from . import _kernels as K
from ._fixed import FixedFormat
from ._formats import Format, get_format

__all__ = ["DiscreteSimulation", "StepProgram", "fixed_word", "simulate_discrete", "step_program"]


@dataclass(frozen=True, eq=False)
class StepProgram:
    """One step of a linear discrete model as ordered assignments (module docstring).

    Variables: ``v[0:nu]`` the inputs, ``v[nu:nu+nx]`` the states, then ``n_temp``
    temporaries, then ``v[-ny:]`` the outputs. Assignment ``s`` writes ``v[target[s]]``
    from the terms ``start[s]:start[s+1]``: coefficient ``coef[t]`` times ``v[src[t]]``
    (``unit[t]``: the coefficient is exactly 1 and no product is formed).
    """

    form: str
    nu: int
    nx: int
    ny: int
    n_temp: int
    target: np.ndarray
    start: np.ndarray
    coef: np.ndarray
    src: np.ndarray
    unit: np.ndarray

    @property
    def n_vars(self) -> int:
        return self.nu + self.nx + self.n_temp + self.ny

    def var(self, kind: str, i: int) -> int:
        """Index of input ``u``, state ``x``, temporary ``w`` or output ``y`` number i."""
        base = {"u": 0, "x": self.nu, "w": self.nu + self.nx, "y": self.nu + self.nx + self.n_temp}[kind]
        return base + i

    def kind_of(self, v: int) -> tuple[str, int]:
        for kind, base, size in (("u", 0, self.nu), ("x", self.nu, self.nx),
                                 ("w", self.nu + self.nx, self.n_temp),
                                 ("y", self.nu + self.nx + self.n_temp, self.ny)):
            if base <= v < base + size:
                return kind, v - base
        raise IndexError(v)  # pragma: no cover

    def statements(self):
        """``(target, [(coef, src, unit), ...])`` for every assignment, in order."""
        for s in range(self.target.size):
            lo, hi = int(self.start[s]), int(self.start[s + 1])
            yield int(self.target[s]), [(float(self.coef[t]), int(self.src[t]), bool(self.unit[t])) for t in range(lo, hi)]



class _Builder:
    def __init__(self):
        self.target: list[int] = []
        self.start: list[int] = [0]
        self.coef: list[float] = []
        self.src: list[int] = []

    def assign(self, tgt: int, terms) -> None:
        for c, j in terms:
            c = float(c)
            if c == 0.0:
                continue
            self.coef.append(c)
            self.src.append(j)
        self.target.append(tgt)
        self.start.append(len(self.coef))


def sos_mismatch(model: Any) -> float:
    """The relative difference of the model's second-order sections and its state space
    at the check points of :attr:`sdpkit.DiscreteModel.sos_check` (the one check
    ``simulate`` also relies on, threshold :data:`sdpkit.model.SOS_TOL` = 1e-9); ``inf``
    where the sections could not be checked, or where the model's zeros themselves were
    not reliable."""
    chk = model.sos_check
    if chk is None:
        return float("inf")
    return float(chk.error) if chk.reliable or chk.error > chk.tolerance else float("inf")


def step_program(model: Any, form: str = "auto") -> StepProgram:
    """The :class:`StepProgram` of a :class:`~sdpkit.DiscreteModel` in ``form``.

    ``form``: ``"sos"`` (SISO only), ``"ss"``, or ``"auto"`` (sos for SISO models whose
    zeros are known and whose sections reproduce the state space's frequency response to
    :data:`sdpkit.model.SOS_TOL` (1e-9, :attr:`~sdpkit.DiscreteModel.sos_check`), ss otherwise; an explicit "sos" that fails that check is an error). Runge-Kutta models are taken in their held-input
    form ``B`` (what a simulator fed once per frame computes); see docs/export.md.
    """
    if form not in ("auto", "sos", "ss"):
        raise ValueError(f"form must be 'auto', 'sos' or 'ss', got {form!r}")
    nu, ny, nx = model.B.shape[1], model.C.shape[0], model.order
    siso_ok = model.is_siso and model.zeros is not None and model.gain is not None
    if form == "sos" and not siso_ok:
        raise ValueError(
            "form 'sos' needs a SISO model with known zeros; this one has "
            f"{nu} inputs and {ny} outputs: use form 'ss'"
        )
    if siso_ok and form in ("auto", "sos"):
        from ..model import SOS_TOL

        mismatch = sos_mismatch(model)
        if not mismatch <= SOS_TOL:
            if form == "sos":
                raise ValueError(
                    f"the model's second-order sections disagree with its state space (relative "
                    f"frequency-response difference {mismatch:.3g} > {SOS_TOL:g}: its zeros are "
                    "ill-determined); use form 'ss'"
                )
            siso_ok = False
    if form == "auto":
        form = "sos" if siso_ok else "ss"
    for k in ("A", "B", "C", "D"):
        if not np.all(np.isfinite(getattr(model, k))):
            raise ValueError(f"the model's {k} matrix has non-finite entries")
    b = _Builder()
    if form == "sos":
        sos = np.asarray(model.sos, dtype=float)
        if not np.all(np.isfinite(sos)):
            raise ValueError("the model's second-order sections have non-finite coefficients")
        ns = sos.shape[0]
        prog_nx, n_temp = 2 * ns, ns
        U, X, W, Y = 0, nu, nu + prog_nx, nu + prog_nx + n_temp
        xin = U
        for s in range(ns):
            b0, b1, b2, _, a1, a2 = sos[s]
            z0, z1, o = X + 2 * s, X + 2 * s + 1, W + s
            b.assign(o, [(b0, xin), (1.0, z0)])
            b.assign(z0, [(b1, xin), (-a1, o), (1.0, z1)])
            b.assign(z1, [(b2, xin), (-a2, o)])
            xin = o
        b.assign(Y, [(1.0, xin)])
    else:
        A, B, C, D = model.A, model.B, model.C, model.D
        prog_nx, n_temp = nx, nx
        U, X, W, Y = 0, nu, nu + nx, nu + 2 * nx
        for i in range(ny):
            b.assign(Y + i, [(C[i, j], X + j) for j in range(nx)] + [(D[i, l], U + l) for l in range(nu)])
        for i in range(nx):
            b.assign(W + i, [(A[i, j], X + j) for j in range(nx)] + [(B[i, l], U + l) for l in range(nu)])
        for i in range(nx):
            b.assign(X + i, [(1.0, W + i)])
    coef = np.array(b.coef, dtype=float)
    return StepProgram(
        form, nu, prog_nx, ny, n_temp,
        np.array(b.target, dtype=np.int64), np.array(b.start, dtype=np.int64), coef,
        np.array(b.src, dtype=np.int64), coef == 1.0,
    )


# ----------------------------------------------------------------- fixed point words

def fixed_word(fmt: Any) -> FixedFormat:
    """A FixedFormat the C export can use: signed, at most 32 bits, at least 1 fraction bit
    (``"Q15.16"`` strings accepted)."""
    if isinstance(fmt, str):
        text = fmt.strip()
        if not (text[:1] in "Qq" and "." in text):
            raise ValueError(f"a fixed-point format is written Qm.n (e.g. Q15.16), got {fmt!r}")
        try:
            m, n = (int(v) for v in text[1:].split("."))
        except ValueError:
            raise ValueError(f"a fixed-point format is written Qm.n with integers m, n, got {fmt!r}") from None
        fmt = FixedFormat(m, n)
    if not isinstance(fmt, FixedFormat):
        raise TypeError(f"expected a FixedFormat or 'Qm.n', got {fmt!r}")
    if not fmt.signed:
        raise ValueError(f"{fmt.name}: signals need a signed fixed-point word")
    if fmt.word_bits > 32:
        raise ValueError(f"{fmt.name} has {fmt.word_bits} bits; the C export supports words of up to 32 bits (m + n + 1 <= 32)")
    if fmt.n < 1:
        raise ValueError(f"{fmt.name}: at least one fraction bit is needed (n >= 1)")
    return fmt


# ----------------------------------------------------------------- kernels

@njit(cache=True, inline="always", error_model="numpy")
def _fit(q, kmin, kmax, wrap, counts):  # pragma: no cover
    if q > kmax or q < kmin:
        if wrap:
            counts[3] += 1
            span = kmax - kmin + 1
            q = (q - kmin) % span + kmin
        else:
            counts[2] += 1
            q = kmax if q > kmax else kmin
    return q


@njit(cache=True, inline="always", error_model="numpy")
def _fx_mul(a, b, n, kmin, kmax, wrap, counts):  # pragma: no cover
    p = a * b
    q = p >> n  # floor(p / 2**n)
    rem = p - (q << n)
    if rem != 0:
        counts[0] += 1
        half = np.int64(1) << (n - 1)
        if rem > half or (rem == half and (q & 1) == 1):
            q += 1
        if q == 0:
            counts[1] += 1
    return _fit(q, kmin, kmax, wrap, counts)


# The arithmetic of a run is chosen at compile time by the type of ``ar``: None for
# double, a Format's ``params`` tuple (t, emin, emax, sub, sat) for a floating-point
# format, ``(n, kmin, kmax, wrap, counts)`` for fixed point. One program interpreter
# (:func:`_run`) over the three: the same terms in the same order in every arithmetic.

def _mul(ar, a, b):  # pragma: no cover - compiled only, through the overload below
    raise NotImplementedError


def _add(ar, a, b):  # pragma: no cover - compiled only, through the overload below
    raise NotImplementedError


def _zero(ar):  # pragma: no cover - compiled only, through the overload below
    raise NotImplementedError


def _is_double(ar) -> bool:
    return isinstance(ar, nt.NoneType)


def _is_format(ar) -> bool:
    return isinstance(ar, nt.UniTuple)


@overload(_mul)
def _mul_in(ar, a, b):
    if _is_double(ar):
        return lambda ar, a, b: a * b
    if _is_format(ar):
        return lambda ar, a, b: K.mul_scalar(a, b, ar[0], ar[1], ar[2], ar[3], ar[4], 0, 0)
    return lambda ar, a, b: _fx_mul(a, b, ar[0], ar[1], ar[2], ar[3], ar[4])


@overload(_add)
def _add_in(ar, a, b):
    if _is_double(ar):
        return lambda ar, a, b: a + b
    if _is_format(ar):
        return lambda ar, a, b: K.add_scalar(a, b, ar[0], ar[1], ar[2], ar[3], ar[4], 0, 0)
    return lambda ar, a, b: _fit(a + b, ar[1], ar[2], ar[3], ar[4])


@overload(_zero)
def _zero_in(ar):
    if _is_double(ar) or _is_format(ar):
        return lambda ar: 0.0
    return lambda ar: np.int64(0)


@njit(cache=True, error_model="numpy")
def _run(target, start, coef, src, unit, nu, ny, ybase, x0, U, Y, ar):  # pragma: no cover
    """Execute the program on every input row ``U[k]`` from the state ``x0``, outputs into ``Y``
    (``x0``, ``U``, ``Y`` and ``coef`` of the arithmetic's storage type: float64 or int64)."""
    nv = ybase + ny
    v = np.zeros(nv, dtype=Y.dtype)
    for i in range(x0.size):
        v[nu + i] = x0[i]
    for k in range(U.shape[0]):
        for l in range(nu):
            v[l] = U[k, l]
        for s in range(target.size):
            lo = start[s]
            hi = start[s + 1]
            acc = _zero(ar)
            for t in range(lo, hi):
                term = v[src[t]] if unit[t] else _mul(ar, coef[t], v[src[t]])
                acc = term if t == lo else _add(ar, acc, term)
            v[target[s]] = acc
        for i in range(ny):
            Y[k, i] = v[ybase + i]


def fixed_mul(a: Any, b: Any, fmt: Any) -> tuple[np.ndarray, np.ndarray]:
    """Products of fixed-point integers ``a*b`` (raw words), rounded and fitted as in a step;
    returns (raw results, counts [inexact, underflow, saturated, wrapped])."""
    fmt = fixed_word(fmt)
    a = np.asarray(a, dtype=np.int64).ravel()
    b = np.asarray(b, dtype=np.int64).ravel()
    out = np.empty(a.size, dtype=np.int64)
    counts = np.zeros(4, dtype=np.int64)
    kmax = (1 << (fmt.m + fmt.n)) - 1
    _mul_all(a, b, fmt.n, -kmax - 1, kmax, fmt.overflow == "wrap", counts, out)
    return out, counts


@njit(cache=True, error_model="numpy")
def _mul_all(a, b, n, kmin, kmax, wrap, counts, out):  # pragma: no cover
    for i in range(a.size):
        out[i] = _fx_mul(a[i], b[i], n, kmin, kmax, wrap, counts)


# ----------------------------------------------------------------- simulation

@dataclass(frozen=True, eq=False)
class DiscreteSimulation:
    """Outputs of an emulated run of a :class:`StepProgram`.

    ``y`` (N, ny) in float64 (the values of the format); for fixed point ``raw`` holds the
    integer words and ``counts`` the events of the run (``n_inexact``, ``n_underflow``,
    ``n_saturated``, ``n_wrapped``) — the input's own quantization is in ``input_counts``.
    ``x_final``: the state after the last step (program layout).
    """

    y: np.ndarray
    arith: str
    form: str
    raw: np.ndarray | None = None
    counts: dict | None = None
    input_counts: dict | None = None
    x_final: np.ndarray | None = None


def _arith(arith: Any):
    if isinstance(arith, FixedFormat):
        return "fixed", fixed_word(arith)
    if isinstance(arith, str):
        key = arith.strip().lower()
        if key in ("double", "float64", "binary64"):
            return "double", None
        if key in ("float", "float32", "single"):
            return "float", get_format("binary32")
        if key[:1] == "q" and "." in key:
            return "fixed", fixed_word(arith)
    if isinstance(arith, Format):
        return "float", arith
    try:
        return "float", get_format(arith)
    except (ValueError, TypeError):
        raise ValueError(
            f"unknown arithmetic {arith!r}; use 'double', 'float', a Format name (binary32, ...) or 'Qm.n'"
        ) from None


def _counts(c: np.ndarray) -> dict:
    return {"n_inexact": int(c[0]), "n_underflow": int(c[1]), "n_saturated": int(c[2]), "n_wrapped": int(c[3])}


def simulate_discrete(program: Any, u: Any, arith: Any = "float", *, form: str = "auto", x0: Any = None) -> DiscreteSimulation:
    """Run a :class:`StepProgram` (or a DiscreteModel, in ``form``) on input samples ``u``
    (shape (N,) or (N, nu)) in ``arith``: ``"double"``, ``"float"`` (binary32), a
    :class:`Format`, or a fixed-point ``"Qm.n"`` / :class:`FixedFormat`."""
    prog = program if isinstance(program, StepProgram) else step_program(program, form)
    kind, fmt = _arith(arith)
    U = np.asarray(u, dtype=float)
    if U.ndim == 1:
        U = U.reshape(-1, 1)
    if U.ndim != 2 or U.shape[1] != prog.nu or U.shape[0] < 1:
        raise ValueError(f"input samples must have shape (N,) or (N, {prog.nu}) with N >= 1, got {np.shape(u)}")
    if not np.all(np.isfinite(U)):
        raise ValueError("input samples contain non-finite values")
    x = np.zeros(prog.nx) if x0 is None else np.asarray(x0, dtype=float).reshape(prog.nx)
    N = U.shape[0]
    ybase = prog.nu + prog.nx + prog.n_temp
    args = (prog.target, prog.start)
    if kind == "double":
        Y = np.empty((N, prog.ny))
        _run(*args, prog.coef, prog.src, prog.unit, prog.nu, prog.ny, ybase, x, np.ascontiguousarray(U), Y, None)
        return DiscreteSimulation(Y, "double", prog.form)
    if kind == "float":
        Y = np.empty((N, prog.ny))
        c = fmt.round(prog.coef)
        _run(*args, c, prog.src, prog.unit, prog.nu, prog.ny, ybase, fmt.round(x),
             np.ascontiguousarray(fmt.round(U)), Y, fmt.params)
        return DiscreteSimulation(Y, fmt.name, prog.form)
    cq = quantize_coefficients(prog, fmt)
    uq = fmt.quantize(U)
    ku = np.ascontiguousarray(np.ldexp(uq.values, fmt.n).astype(np.int64))
    kx = np.ldexp(fmt.quantize(x).values, fmt.n).astype(np.int64)
    kmax = (1 << (fmt.m + fmt.n)) - 1
    Y = np.empty((N, prog.ny), dtype=np.int64)
    counts = np.zeros(4, dtype=np.int64)
    _run(*args, cq, prog.src, prog.unit, prog.nu, prog.ny, ybase, kx, ku, Y,
         (fmt.n, -kmax - 1, kmax, fmt.overflow == "wrap", counts))
    return DiscreteSimulation(
        np.ldexp(Y.astype(float), -fmt.n), fmt.name, prog.form, raw=Y, counts=_counts(counts),
        input_counts={"n_inexact": uq.n_inexact, "n_underflow": uq.n_underflow,
                      "n_saturated": uq.n_saturated, "n_wrapped": uq.n_wrapped},
    )


def quantize_coefficients(prog: StepProgram, fmt: FixedFormat) -> np.ndarray:
    """The program's coefficients as raw words of ``fmt`` (nearest); a coefficient out of
    the word's range is an error, not a silent saturation. Unit terms (no product) get
    the raw value ``2**n`` and are not checked: no product is formed for them."""
    c = np.where(prog.unit, 0.0, prog.coef)
    q = fmt.quantize(c)
    if q.n_overflow:
        bad = c[(c > fmt.max) | (c < fmt.min)]
        raise ValueError(
            f"{q.n_overflow} coefficient(s) of the {prog.form} realization lie outside the range of "
            f"{fmt.name} [{fmt.min:g}, {fmt.max:g}] (largest magnitude {np.max(np.abs(bad)):g}); "
            "use more integer bits or the other form"
        )
    raw = np.ldexp(q.values, fmt.n).astype(np.int64)
    raw[prog.unit] = 1 << fmt.n
    return raw
