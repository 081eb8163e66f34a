"""``sdp realtime``: run an exported model at a fixed frame, or calibrate it."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import typer

from ..cli import emit_json, user_errors


def register(app: typer.Typer, design_app: typer.Typer) -> None:
    from .._cli_options import MODEL, with_options
    from ..codegen._cli import exported_code

    @app.command("realtime")
    @user_errors
    @with_options(model=MODEL)
    def realtime_cmd(
        model,
        input_kind: str | None = typer.Option(None, "--input", help="step, ramp, sine or maneuver (default: step; a model file's maneuver)"),
        amplitude: float = typer.Option(1.0, "--amplitude", help="input amplitude (slope for a ramp)"),
        frequency: float = typer.Option(1.0, "--frequency", help="sine frequency, rad/s"),
        csv: Path | None = typer.Option(None, "--csv", help="input from a CSV file (time, value columns)"),  # noqa: B008
        duration: float = typer.Option(1.0, "--duration", help="seconds of frames to run"),
        frame: float | None = typer.Option(None, "--frame", help="frame time in s (default: the model's T)"),
        no_rt: bool = typer.Option(False, "--no-rt", help="do not ask for SCHED_FIFO"),
        priority: int = typer.Option(50, "--priority", help="SCHED_FIFO priority 1..99"),
        do_calibrate: bool = typer.Option(False, "--calibrate", help="measure and print the highest sustainable frame rate"),
        margin: float = typer.Option(1.0, "--margin", help="calibration margin (1.0: frame twice the p99.9 need)"),
        out: Path | None = typer.Option(None, "--out", help="folder for the histogram plot and report (optional)"),  # noqa: B008
        json_out: bool = typer.Option(False, "--json", help="print JSON"),
    ):
        """Run the model's C at a fixed frame in real time (compute time, lateness, overruns), or --calibrate."""
        from .. import realtime
        from .._cli_workbench import input_from_cli

        model, opts, code = exported_code(model)
        kind = input_kind or ("maneuver" if opts else "step")
        if csv is not None:
            if not csv.exists():
                raise FileNotFoundError(f"no such file: {csv}")
            u = csv
        elif kind == "maneuver":
            if not opts:
                raise ValueError("--input maneuver needs a nonlinear model file")
            n = 20_000 if do_calibrate else max(1, int(round(duration / (frame or code.info["T"]))))  # noqa: RUF046
            u = realtime._maneuver_input(model, float(code.info["T"]), n)
        else:
            u = input_from_cli(kind, amplitude, frequency)
        if do_calibrate:
            from ._report import calibration_section

            cal = realtime.calibrate(code, u, margin=margin, rt=not no_rt, priority=priority)
            s = _report_or_json(cal, out, f"Real-time calibration of {code.name}", calibration_section, json_out)
            if s is None:
                return
            typer.echo(f"{code.name} ({code.arith.label}): compute p50 {s['compute_p50_us']:.3f} us, "
                       f"p99.9 {s['compute_p999_us']:.3f} us back to back, {s['cold_compute_p999_us']:.3f} us after a sleep; "
                       f"wake-up lateness p99.9 {s['lateness_p999_us']:.1f} us")
            doubled = len(cal.check["attempts"]) - 1 if cal.check else 0
            typer.echo(f"highest sustainable frame rate: {cal.rate_hz:.6g} Hz (frame {cal.frame_min_s * 1e6:.4g} us = "
                       f"(p99.9 compute + p99.9 lateness) x {1 + margin:g} (margin {margin:g})"
                       + (f" x 2^{doubled} after {doubled} check run(s) with overruns)" if doubled else ")"))
            if cal.check:
                typer.echo(f"check run at that rate: {cal.check['frames']} frames, {cal.check['overruns']} overruns")
            for n in cal.notes:
                typer.echo(f"note: {n}")
            return
        from ._report import run_section

        r = realtime.run(code, u, duration, frame=frame, rt=not no_rt, priority=priority)
        s = _report_or_json(r, out, f"Real-time run of {code.name}", run_section, json_out)
        if s is None:
            return
        typer.echo(f"{r.name} ({r.arith}): {r.frames} frames at {s['frame_rate_hz']:g} Hz, {r.overruns} overruns")
        typer.echo(f"compute us: p50 {s['compute_p50_us']:.3f}  p99 {s['compute_p99_us']:.3f}  "
                   f"p99.9 {s['compute_p999_us']:.3f}  max {s['compute_max_us']:.3f}")
        typer.echo(f"lateness us: p50 {s['lateness_p50_us']:.1f}  max {s['lateness_max_us']:.1f}")
        typer.echo(f"SCHED_FIFO: {'yes' if r.sched_fifo else 'no'}, memory locked: {'yes' if r.mlocked else 'no'}")
        for n in r.notes:
            typer.echo(f"note: {n}")


def _report_or_json(result: Any, out: Path | None, title: str, section: Any, json_out: bool) -> dict | None:
    """Write the report of ``result`` into ``out`` (if given); print its summary as JSON and
    return None with ``--json``, else return the summary for the text lines."""
    s = result.summary()
    if out is not None:
        from ..report import write_report

        write_report(out, title, [section(result)])
    if json_out:
        emit_json(s)
        return None
    return s
