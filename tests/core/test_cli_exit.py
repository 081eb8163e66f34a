"""The ``sdp`` program (sdpkit.cli.main with argv None): the collector's thresholds raised at
the start, gc.freeze() at the end so the exit does not walk every object the run left;
in-process calls with an argv are left alone."""

from __future__ import annotations

import gc
import subprocess
import sys

from sdpkit import cli


def test_program_gc_settings_only_as_the_program(monkeypatch, capsys):
    calls = []
    monkeypatch.setattr(gc, "freeze", lambda: calls.append("freeze"))
    monkeypatch.setattr(gc, "set_threshold", lambda *t: calls.append(t))
    assert cli.main(["--version"]) == 0
    assert calls == []  # called from Python with an argv: the process goes on as it was
    monkeypatch.setattr(sys, "argv", ["sdp", "--version"])
    assert cli.main() == 0
    assert calls == [cli.GC_THRESHOLDS, "freeze"]
    monkeypatch.setattr(sys, "argv", ["sdp", "--no-such-option"])
    assert cli.main() == 2  # the exit code of a user error is kept
    assert calls == [cli.GC_THRESHOLDS, "freeze"] * 2
    assert "sdp (sdpkit)" in capsys.readouterr().out


def test_the_program_still_exits_with_its_code_and_output():
    ok = subprocess.run([sys.executable, "-m", "sdpkit.cli", "--version"], capture_output=True, text=True, timeout=120)
    assert ok.returncode == 0 and ok.stdout.startswith("sdp (sdpkit) ")
    bad = subprocess.run([sys.executable, "-m", "sdpkit.cli", "discretize", "--num", "1", "--den", "1 1", "--T", "-1"],
                         capture_output=True, text=True, timeout=120)
    assert bad.returncode == 2 and bad.stderr.startswith("error:") and "Traceback" not in bad.stderr
