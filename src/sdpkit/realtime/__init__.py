"""Run an exported model in real time: a fixed frame on the monotonic clock, measured in C.

- :func:`run`: drives the model's C (``NAME_step``) from a C loop whose frames start at
  absolute times ``t0 + k T`` (``clock_nanosleep(TIMER_ABSTIME)`` on
  ``CLOCK_MONOTONIC``), with ``SCHED_FIFO`` and locked memory when the system permits
  (the result says when it did not and why), and returns the outputs with the per-frame
  compute time, start lateness and overruns (:class:`RealtimeRun`).
- :func:`calibrate`: compute time per frame back to back and the wake-up lateness of a
  short sleeping run, and from them the highest frame rate sustainable with a stated
  margin (:class:`Calibration`).

The input is an sdpkit signal (sampled at ``k T``), an array of samples or a CSV file
(``sdpkit.from_csv``). The recorded outputs are the exported code's, so for ``double``
they equal ``DiscreteModel.simulate`` on the same samples. See docs/export.md.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .._repr import notebook_repr
from .._validate import positive_number
from ..codegen._ccode import CCode

__all__ = ["Calibration", "RealtimeRun", "calibrate", "frame_stats", "run"]

#: SCHED_FIFO priority asked for by default (1..99)
DEFAULT_PRIORITY = 50
_ERRNO = {1: "EPERM (not permitted: needs CAP_SYS_NICE / CAP_IPC_LOCK or an rlimit)", 12: "ENOMEM (RLIMIT_MEMLOCK too small)",
          22: "EINVAL", 38: "ENOSYS"}


def _errno_text(e: int) -> str:
    return _ERRNO.get(int(e), f"errno {int(e)}")


def frame_stats(compute_ns: np.ndarray, lateness_ns: np.ndarray | None = None) -> dict[str, float]:
    """p50, p99, p99.9 and max compute time (us); max and p99.9 lateness (us)."""
    c = np.asarray(compute_ns, dtype=float) / 1e3
    out = {"compute_p50_us": float(np.percentile(c, 50)), "compute_p99_us": float(np.percentile(c, 99)),
           "compute_p999_us": float(np.percentile(c, 99.9)), "compute_max_us": float(np.max(c)),
           "compute_mean_us": float(np.mean(c))}
    if lateness_ns is not None:
        lt = np.asarray(lateness_ns, dtype=float) / 1e3
        out.update(lateness_p50_us=float(np.percentile(lt, 50)), lateness_p999_us=float(np.percentile(lt, 99.9)),
                   lateness_max_us=float(np.max(lt)))
    return out


@notebook_repr
@dataclass(frozen=True, eq=False)
class RealtimeRun:
    """One real-time run: outputs, per-frame timings and what the system allowed.

    ``y`` (N, ny) recorded outputs; ``u`` (N, nu) the input samples; ``compute_ns`` and
    ``lateness_ns`` per frame; ``overruns``: frames that ended after the next frame's
    start; ``sched_fifo`` / ``mlocked``: whether real-time scheduling and locked memory
    were in force, with ``notes`` saying why not.
    """

    y: np.ndarray
    u: np.ndarray
    t: np.ndarray
    compute_ns: np.ndarray
    lateness_ns: np.ndarray
    overruns: int
    frame_s: float
    T: float
    sched_fifo: bool
    mlocked: bool
    priority: int
    name: str
    arith: str
    notes: tuple[str, ...] = ()

    @property
    def frames(self) -> int:
        return int(self.y.shape[0])

    def summary(self) -> dict[str, Any]:
        s = {"model": self.name, "arith": self.arith, "frames": self.frames, "frame_s": self.frame_s,
             "frame_rate_hz": 1.0 / self.frame_s, "T": self.T, "real_time": self.frame_s == self.T,
             "overruns": int(self.overruns), "sched_fifo": self.sched_fifo, "mlocked": self.mlocked,
             "priority": self.priority}
        s.update(frame_stats(self.compute_ns, self.lateness_ns))
        s["notes"] = list(self.notes)
        return s


@notebook_repr
@dataclass(frozen=True)
class Calibration:
    """Compute time and wake-up lateness, and the highest sustainable frame rate.

    ``frame_min_s = (p99.9 compute + p99.9 lateness) * (1 + margin)``, the compute time
    being the larger of the back-to-back one and the one measured after sleeps (cold
    caches); ``rate_hz`` its inverse. ``check``: the summary of a run at that rate (overruns counted), if made.
    """

    name: str
    arith: str
    frames: int
    margin: float
    stats: dict = field(default_factory=dict)
    frame_min_s: float = math.nan
    rate_hz: float = math.nan
    sched_fifo: bool = False
    mlocked: bool = False
    check: dict | None = None
    notes: tuple[str, ...] = ()

    def summary(self) -> dict[str, Any]:
        return {"model": self.name, "arith": self.arith, "frames": self.frames, "margin": self.margin,
                "frame_min_s": self.frame_min_s, "rate_hz": self.rate_hz, "sched_fifo": self.sched_fifo,
                "mlocked": self.mlocked, **self.stats, "check": self.check, "notes": list(self.notes)}


def _code(model: Any, arith: Any, name: str, options: dict) -> CCode:
    if isinstance(model, CCode):
        if "T" not in model.info:
            raise ValueError("the C code carries no sampling period; export it with sdpkit.codegen.export_c")
        return model
    from ..codegen import export_c

    return export_c(model, arith, name=name, **options)


def _samples(code: CCode, u: Any, n: int) -> np.ndarray:
    from ..signals import Signal, from_csv

    nu = code.info["nu"]
    T = float(code.info["T"])
    if isinstance(u, (str, Path)):
        u = from_csv(u)
    if isinstance(u, Signal):
        if nu != 1:
            raise ValueError(f"the model has {nu} inputs; give an array (N, {nu}) or a list of signals")
        U = np.asarray(u(np.arange(n) * T), dtype=float).reshape(n, 1)
    elif isinstance(u, (list, tuple)) and u and all(isinstance(s, Signal) for s in u):
        if len(u) != nu:
            raise ValueError(f"the model has {nu} inputs but {len(u)} signals were given")
        tk = np.arange(n) * T
        U = np.column_stack([np.asarray(s(tk), dtype=float) for s in u])
    else:
        U = np.asarray(u, dtype=float)
        if U.ndim == 1:
            U = U.reshape(-1, 1)
        if U.ndim != 2 or U.shape[1] != nu:
            raise ValueError(f"input samples must have shape (N,) or (N, {nu}), got {np.shape(u)}")
        if U.shape[0] < n:
            raise ValueError(f"{n} frames need {n} input samples, got {U.shape[0]}")
        U = U[:n]
    if not np.all(np.isfinite(U)):
        raise ValueError("the input has non-finite values")
    return np.ascontiguousarray(U)


def _maneuver_input(model: Any, T: float, n: int) -> np.ndarray | None:
    """A NonlinearModel's default maneuver sampled at T over n frames (held at its last
    value beyond its end), or None for other models."""
    from ..nonlinear import NonlinearModel

    if not isinstance(model, NonlinearModel) or not model.maneuvers:
        return None
    _, U = model.maneuver().sample(T, model.inputs, model.nominal_inputs)
    if U.shape[0] < n:
        U = np.vstack([U, np.repeat(U[-1:], n - U.shape[0], axis=0)])
    return np.ascontiguousarray(U[:n])


def _frames(duration: Any, frame_s: float, limit: int = 50_000_000) -> int:
    d = positive_number(duration, "duration")
    n = round(d / frame_s)
    if n < 1:
        raise ValueError(f"duration {d} s is shorter than one frame ({frame_s} s)")
    if n > limit:
        raise ValueError(f"{n} frames is more than the runner records ({limit}); shorten the duration")
    return n


def _notes(flags: dict, rt: bool) -> tuple[bool, bool, list[str]]:
    notes = []
    fifo = bool(flags.get("sched_fifo", 0))
    locked = bool(flags.get("mlockall", 0))
    if not rt:
        notes.append("real-time scheduling not requested (rt=False): normal time-sharing scheduler")
    elif not fifo:
        notes.append(f"SCHED_FIFO refused: {_errno_text(flags.get('sched_errno', 0))}; ran with the normal scheduler")
    if not locked:
        notes.append(f"mlockall refused: {_errno_text(flags.get('mlockall_errno', 0))}; memory not locked")
    return fifo, locked, notes


def _priority(rt: bool, priority: int) -> int:
    if isinstance(priority, bool) or not isinstance(priority, int) or not 1 <= priority <= 99:
        raise ValueError(f"priority must be an integer in [1, 99], got {priority!r}")
    return priority if rt else 0


def run(model: Any, u: Any, duration: float, *, arith: Any = "double", name: str = "model", frame: float | None = None,
        rt: bool = True, priority: int = DEFAULT_PRIORITY, build_dir: str | Path | None = None, **options: Any) -> RealtimeRun:
    """Run ``model`` (a DiscreteModel, a NonlinearModel with ``T=``/``method=`` options,
    or exported :class:`~sdpkit.codegen.CCode`) for ``duration`` seconds of frames.

    ``frame``: the frame time in seconds (default the model's ``T``: real time; another
    value runs faster or slower than real time, and the summary says so). ``rt``: ask for
    SCHED_FIFO at ``priority`` and locked memory. ``u=None``: a nonlinear model's
    default maneuver (held at its last value beyond its end).
    """
    from ._runner import build_runner, run_frames

    code = _code(model, arith, name, options)
    T = float(code.info["T"])
    fs = T if frame is None else float(frame)
    if not (math.isfinite(fs) and 1e-7 <= fs <= 10.0):
        raise ValueError(f"frame must be between 1e-7 and 10 s, got {frame!r}")
    n = _frames(duration, fs)
    if u is None:
        u = _maneuver_input(model, T, n)
        if u is None:
            raise ValueError("give the input u (a signal, samples or a CSV file); only nonlinear models have a default (their maneuver)")
    U = _samples(code, u, n)
    prio = _priority(rt, priority)
    exe = build_runner(code, build_dir=build_dir)
    Y, comp, late, flags = run_frames(exe, "run", round(fs * 1e9), U, code.info["ny"], prio, timeout=3 * n * fs + 30)
    fifo, locked, notes = _notes(flags, rt)
    if fs != T:
        notes.append(f"frame {fs:g} s differs from the model's T = {T:g} s: not real time for this model")
    return RealtimeRun(Y, U, np.arange(n) * T, comp, late, int(flags.get("overruns", 0)), fs, T, fifo, locked, prio,
                       code.name, code.arith.label, tuple(notes))


def calibrate(model: Any, u: Any = None, *, frames: int = 20_000, margin: float = 1.0, arith: Any = "double",
              name: str = "model", rt: bool = True, priority: int = DEFAULT_PRIORITY, check: bool = True,
              check_duration: float = 0.2, build_dir: str | Path | None = None, **options: Any) -> Calibration:
    """Measure the compute time per frame (``frames`` frames back to back) and the
    wake-up lateness of a sleeping run, and give the highest sustainable frame rate
    ``1 / ((p99.9 compute + p99.9 lateness) * (1 + margin))``. With ``check``, run
    ``check_duration`` s at that rate; on an overrun the frame doubles and is checked
    again, so the rate reported was held without overrun at least once. ``u`` defaults to
    a nonlinear model's maneuver, else a unit step on every input."""
    from ._runner import build_runner, run_frames

    code = _code(model, arith, name, options)
    if isinstance(frames, bool) or not isinstance(frames, int) or not 100 <= frames <= 10_000_000:
        raise ValueError(f"frames must be an integer in [100, 1e7], got {frames!r}")
    if not (isinstance(margin, (int, float)) and math.isfinite(margin) and 0 <= margin <= 100):
        raise ValueError(f"margin must be a number in [0, 100] (1.0 = the frame is twice the need), got {margin!r}")
    nu = code.info["nu"]
    if u is None:
        u = _maneuver_input(model, float(code.info["T"]), frames)
    U = np.ones((frames, nu)) if u is None else _samples(code, u, frames)
    prio = _priority(rt, priority)
    exe = build_runner(code, build_dir=build_dir)
    _, comp, _, flags = run_frames(exe, "calib", 1000, U, code.info["ny"], prio, timeout=60)
    # wake-up lateness: a short sleeping run at a relaxed frame (1 ms, or 10x the compute)
    st = frame_stats(comp)
    relaxed = max(1e-3, 10 * st["compute_p999_us"] * 1e-6)
    nl = max(50, min(1000, int(0.2 / relaxed)))
    _, cold, late, _ = run_frames(exe, "run", int(relaxed * 1e9), U[:nl] if U.shape[0] >= nl else np.ones((nl, nu)),
                                  code.info["ny"], prio, timeout=3 * nl * relaxed + 30)
    lt = np.asarray(late, float) / 1e3
    cs = frame_stats(cold)
    stats = {**st, "cold_compute_p50_us": cs["compute_p50_us"], "cold_compute_p999_us": cs["compute_p999_us"],
             "lateness_p50_us": float(np.percentile(lt, 50)), "lateness_p999_us": float(np.percentile(lt, 99.9)),
             "lateness_max_us": float(np.max(lt))}
    # a frame after a sleep starts with cold caches: take the larger of the two p99.9
    need = (max(stats["compute_p999_us"], stats["cold_compute_p999_us"]) + max(stats["lateness_p999_us"], 0.0)) * 1e-6
    fmin = need * (1.0 + margin)
    fifo, locked, notes = _notes(flags, rt)
    chk = None
    if check:
        # the check decides: a run at the rate must have no overrun, else the frame doubles
        attempts = []
        for attempt in range(6):
            nc = max(100, int(check_duration / fmin))
            Uc = np.ones((nc, nu)) if u is None else np.resize(U, (nc, nu))
            _, cc, cl, cf = run_frames(exe, "run", max(round(fmin * 1e9), 1), Uc, code.info["ny"], prio,
                                       timeout=3 * nc * fmin + 30)
            chk = {"frames": nc, "frame_s": fmin, "overruns": int(cf.get("overruns", 0)), **frame_stats(cc, cl)}
            attempts.append({"frame_s": fmin, "overruns": chk["overruns"]})
            if chk["overruns"] == 0 or attempt == 5:
                break
            fmin *= 2.0
        chk["attempts"] = attempts
        if chk["overruns"]:
            notes.append(f"the check run still overran at {1 / fmin:.4g} Hz: this machine cannot hold a frame rate reliably")
    return Calibration(code.name, code.arith.label, frames, float(margin), stats, fmin, 1.0 / fmin, fifo, locked, chk,
                       tuple(notes))
