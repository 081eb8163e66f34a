"""The ``[export]`` table of a project file: export, compile, verify, FMU, real-time run.

Keys (defaults in brackets)::

    [export]
    method = "tustin"            # the method chosen for the project's [system]
    T = 0.05                     # its frame time, s (required)
    options = { prewarp = 1.0 }  # the method's options [{}]
    arith = ["double", "float", "Q15.16"]   # ["double", "float"]
    form = "auto"                # sos, ss or auto
    name = "model"               # C prefix
    verify_steps = 100000        # samples of the verification runs
    fmu = true                   # build and check the FMU (needs fmpy) [true]
    [export.realtime]            # a real-time run of the double export (optional)
    duration = 1.0
    input = { kind = "sine", amplitude = 1.0, frequency = 1.0 }
    calibrate = true
    margin = 1.0
    rt = true

Every export is compiled with the system compiler and run: double against
``DiscreteModel.simulate`` (relative error), float and fixed point against the emulation
of :mod:`sdpkit.precision._discrete` (bit-identical or not, event counts). The report
gets those tables, the FMU's validation and the real-time histogram; the files
themselves come from ``sdp export c|fmu PROJECT --out DIR`` (which read this table).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from .._schema import MISSING

__all__ = ["export_settings", "project_section"]

_KEYS = {"method", "T", "options", "arith", "form", "name", "verify_steps", "fmu", "realtime"}
_RT_KEYS = {"duration", "input", "calibrate", "margin", "rt", "frame"}


def export_settings(table: Mapping[str, Any], error: Any = None, name: str = "export") -> dict[str, Any]:
    """Checked settings of an [export] table (one schema reader; ``error`` is the file's
    error factory, ``ProjectContext.error`` or :func:`sdpkit._schema.file_error`)."""
    from .._schema import TableReader, file_error
    from ..signals import signal_from_spec
    from ._ccode import arith_spec, check_name

    r = TableReader(table, name, error or file_error("project"))
    r.only(_KEYS)
    arith = r.strings("arith", default=["double", "float"], single=True, most=16, what="arithmetics")
    r.value("arith", lambda _: [arith_spec(a) for a in arith], default=None)
    opts = r.sub("options")
    rt = r.sub("realtime")
    realtime: dict[str, Any] = {}
    if rt is not None:
        rt.only(_RT_KEYS)
        realtime = {k: v for k, v in {
            "duration": rt.number("duration", positive=True, hi=3600.0), "frame": rt.number("frame", positive=True),
            "input": rt.value("input", lambda v: (signal_from_spec(v), v)[1]),
            "calibrate": rt.boolean("calibrate"), "margin": rt.number("margin", lo=0.0, hi=100.0),
            "rt": rt.boolean("rt")}.items() if v is not MISSING}
    return {"method": r.string("method", default="tustin", what="a method name"),
            "T": r.number("T", positive=True, required="the frame time T (s)"),
            "options": {} if opts is None else dict(opts.table),
            "arith": arith, "form": r.choice("form", ["auto", "sos", "ss"], default="auto"),
            "name": r.value("name", check_name, default="model"),
            "verify_steps": r.integer("verify_steps", lo=100, hi=10_000_000, default=100_000),
            "fmu": r.boolean("fmu", default=True), "realtime": realtime}


def _verify(m, code, u):
    from ..precision._discrete import simulate_discrete
    from . import load

    cm = load(code)
    a = code.arith
    if a.kind == "double":
        y, _ = cm.run(u)
        from ._linear import zform_reference

        ref = zform_reference(m, u, code.info["form"]).reshape(y.shape)
        err = float(np.max(np.abs(y - ref)) / np.max(np.abs(ref)))
        return {"check": "relative error vs DiscreteModel.simulate's kernel", "value": err, "passed": err <= 1e-13}
    if a.kind == "float":
        y, _ = cm.run(u.astype(np.float32))
        emu = simulate_discrete(m, u, "float", form=code.info["form"])
        same = bool(np.array_equal(y.astype(float), emu.y))
        return {"check": "bit-identical to the binary32 emulation", "value": same, "passed": same}
    fmt = a.fixed
    raw = np.ldexp(fmt.quantize(u).values, fmt.n).astype(np.int32)
    y, counts = cm.run(raw)
    emu = simulate_discrete(m, u, fmt, form=code.info["form"])
    same = bool(np.array_equal(y.astype(np.int64), emu.raw)) and counts == emu.counts
    return {"check": f"bit-identical to the {fmt.name} emulation, counts {counts}", "value": same, "passed": same}


def project_section(table: Mapping[str, Any], ctx: Any):
    from ..methods import discretize
    from ..report import Section, Table
    from . import export_c

    where = f"{ctx.path}: [export]"
    s = export_settings(table, ctx.error)
    try:
        m = discretize(ctx.system(), s["T"], s["method"], **s["options"])
        codes = [export_c(m, a, name=f"{s['name']}_{i}" if i else s["name"], form=s["form"])
                 for i, a in enumerate(s["arith"])]
    except (TypeError, ValueError) as exc:
        raise ctx.error("export", str(exc)) from None
    rng = np.random.default_rng(0)
    n = s["verify_steps"]
    u = np.sin(0.7 * np.arange(n) * m.T) + 0.2 * rng.standard_normal(n)
    rows, data = [], []
    for code in codes:
        v = _verify(m, code, u)
        lines = code.source.count("\n") + code.header.count("\n")
        rows.append((code.arith.label, code.info["form"], lines, v["check"], v["value"], "yes" if v["passed"] else "NO"))
        data.append({"arith": code.arith.label, "form": code.info["form"], **v})
    sections = [Section(
        "Export to C",
        text=(f"{m.method} at T = {m.T:g} s (order {m.order}) exported as C99 in {len(codes)} arithmetic(s), compiled with "
              f"the system compiler (-std=c99 -O2 -Wall -Wextra -Werror -pedantic -ffp-contract=off) and run over {n} "
              "samples. Files: sdp export c PROJECT --out DIR (and sdp export fmu PROJECT --out DIR)."),
        tables=(Table(("arith", "form", "lines", "verification", "value", "passed"), tuple(rows)),),
        data={"model": {"method": m.method, "T": m.T, "order": m.order}, "exports": data}, key="export")]
    if s["fmu"]:
        sections.append(_fmu_section(m, codes[0], u[:2000]))
    rt = s["realtime"]
    if rt:
        sections.extend(_realtime_sections(codes[0], rt, where, ctx))
    return sections


def _fmu_section(m, code, u):
    import tempfile

    from ..report import Section, Table
    from ._fmu import build_fmu

    try:
        import fmpy
        from fmpy.validation import validate_fmu
    except ImportError:
        return Section("FMU", text="fmpy is not installed (pip install fmpy): the FMU was not built.")
    with tempfile.TemporaryDirectory() as d:
        p = build_fmu(code, f"{d}/{code.name}.fmu")
        problems = validate_fmu(str(p))
        N = u.size
        t = np.arange(N) * m.T
        sig = np.zeros(N, dtype=[("time", float), ("u[1]", float)])
        sig["time"], sig["u[1]"] = t, u
        err = float("nan")
        if code.info["nu"] == 1 and code.arith.kind == "double":
            r = fmpy.simulate_fmu(str(p), stop_time=t[-1], step_size=m.T, output_interval=m.T, input=sig, output=["y[1]"])
            ref = m.simulate(u).y if code.info["ny"] == 1 else m.simulate(u).y[:, 0]
            err = float(np.max(np.abs(r["y[1]"][1:] - ref[:-1])) / np.max(np.abs(ref)))
    rows = (("fmpy.validate_fmu problems", len(problems)), ("fmpy.simulate_fmu vs simulate (relative)", err))
    return Section("FMU (FMI 2.0 co-simulation)", text=("; ".join(problems) if problems else "no validation problems. ")
                   + "The output at t(k+1) is the frame's y(k).", tables=(Table(("check", "value"), rows),),
                   data={"problems": problems, "simulate_error": err}, key="fmu")


def _realtime_sections(code, rt, where, ctx):
    from .. import realtime
    from ..realtime._report import calibration_section, run_section
    from ..signals import signal_from_spec

    try:
        sig = signal_from_spec(rt.get("input", {"kind": "step"}), base_dir=ctx.base_dir)
        run = realtime.run(code, sig, float(rt.get("duration", 1.0)), frame=rt.get("frame"), rt=bool(rt.get("rt", True)))
    except (TypeError, ValueError) as exc:
        raise ctx.error("export.realtime", str(exc)) from None
    out = [run_section(run)]
    if rt.get("calibrate", False):
        out.append(calibration_section(realtime.calibrate(code, margin=float(rt.get("margin", 1.0)), rt=bool(rt.get("rt", True)))))
    return out
