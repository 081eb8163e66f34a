"""examples/autopilot.ipynb runs (nbclient, a real kernel) and reproduces the numbers of
``sdp run examples/autopilot.toml`` (its results.csv) to rtol 1e-12; it is committed
without outputs."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
NOTEBOOK = ROOT / "examples" / "autopilot.ipynb"

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")
pytest.importorskip("pandas")

PROBE = """
import json as _json
print("SDPKIT-PROBE" + _json.dumps({"records": res.tidy(), "repr_len": len(repr(res)),
      "html_len": len(res._repr_html_()), "file": sdpkit.__file__}))
"""


def test_committed_without_outputs():
    nb = nbformat.read(NOTEBOOK, as_version=4)
    for cell in nb.cells:
        if cell.cell_type == "code":
            assert cell.outputs == [] and cell.execution_count is None
    assert NOTEBOOK.stat().st_size < 20_000


def test_notebook_reproduces_sdp_run(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""),
               MPLBACKEND="Agg")
    out = tmp_path / "report"
    cli = subprocess.Popen([sys.executable, "-m", "sdpkit.cli", "run", str(ROOT / "examples" / "autopilot.toml"),
                            "--out", str(out), "--quiet"], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                           text=True)
    try:
        nb = nbformat.read(NOTEBOOK, as_version=4)
        nb.cells.append(nbformat.v4.new_code_cell(PROBE))
        old = dict(os.environ)
        os.environ.update(env)   # the kernel inherits this environment
        try:
            nbclient.NotebookClient(nb, timeout=300, kernel_name="python3",
                                    resources={"metadata": {"path": str(NOTEBOOK.parent)}}).execute()
        finally:
            os.environ.clear()
            os.environ.update(old)
    finally:
        _, err = cli.communicate(timeout=600)
    assert cli.returncode == 0, err
    text = "".join(o.get("text", "") for o in nb.cells[-1].outputs if o.get("output_type") == "stream")
    probe = json.loads(text.split("SDPKIT-PROBE", 1)[1])
    assert probe["file"].startswith(str(ROOT / "src"))
    assert probe["repr_len"] < 400 and probe["html_len"] < 20_000
    # every cell ran; the table cell shows labels, the sweep cell its HTML
    outputs = [o for c in nb.cells if c.cell_type == "code" for o in c.outputs]
    assert not [o for o in outputs if o.get("output_type") == "error"]
    html = [o["data"]["text/html"] for o in outputs if "text/html" in o.get("data", {})]
    assert any("method \\ T" in h and "tustin-prewarp-1" in h for h in html)
    with open(out / "results.csv", newline="") as f:
        cli_rows = list(csv.DictReader(f))
    nb_rows = probe["records"]
    assert len(cli_rows) == len(nb_rows) == 1200
    key = lambda r: (r["method"], r["input"], r["index"], float(r["T"]))  # noqa: E731
    want = {key(r): r for r in cli_rows}
    for r in nb_rows:
        c = want[key(r)]
        v = float(c["value"]) if c["value"] else math.nan
        if math.isnan(v):
            assert r["value"] is None or math.isnan(r["value"]) or math.isinf(r["value"])
        else:
            assert math.isclose(r["value"], v, rel_tol=1e-12, abs_tol=0.0), (key(r), r["value"], v)
        assert str(r["stable"]) == c["stable"] and r["flag"] == c["flag"]
