"""The package's layers point only down (CONTRIBUTING.md, "Layers").

    core (systems, signals, reference, model, kernels, metrics, integration, delays, ...)
      <- methods (and conversions: d2c, d2d; loops: closed loops)
        <- design / nonlinear / precision
          <- study, budget, plots, report, project, workbench; codegen, realtime, parallel
            <- cli (sdpkit.cli and every ``*_cli`` module)

Two checks: a static one over every import statement in src/sdpkit (module-level and
function-level imports alike, so a lazy import cannot hide a crossed layer), and a
dynamic one that runs ``import sdpkit`` and ``sdp discretize ... --method tustin`` in a
fresh interpreter and walks ``sys.modules``.
"""

from __future__ import annotations

import ast
import json
import subprocess
import sys
from pathlib import Path

import pytest

SRC = Path(__file__).resolve().parents[2] / "src"
PKG = SRC / "sdpkit"

CORE, METHODS, DOMAIN, CONSUMER, CLI = range(5)
NAMES = {CORE: "core", METHODS: "methods", DOMAIN: "design/nonlinear/precision",
         CONSUMER: "study/plots/report/project (and codegen/realtime/parallel)", CLI: "cli"}

#: top-level modules and packages above the core; anything else at the top is core
TOP = {
    "methods": METHODS,
    "conversions": METHODS,  # d2c/d2d invert and re-apply the registry's methods
    "loops": METHODS,  # closed loops discretize their controller by a registry method
    "delay_loops": METHODS,  # internal-delay loops discretize their delay-free part by a registry method
    "budget": CONSUMER,  # error budgets and recommendations run sweeps
    "design": DOMAIN, "nonlinear": DOMAIN, "precision": DOMAIN,
    "study": CONSUMER, "plots": CONSUMER, "report": CONSUMER, "project": CONSUMER, "_workbench": CONSUMER,
    "_channels": CONSUMER,  # the sweep's channels (internal to study and budget)
    "evaluation": CONSUMER, "envelope": CONSUMER, "codegen": CONSUMER, "realtime": CONSUMER, "parallel": CONSUMER,
    "cli": CLI,
}
#: consumers of the core that nothing below the CLI's neighbours may import
CONSUMER_PACKAGES = ("codegen", "realtime", "parallel")
#: inside design/nonlinear/precision, the modules that run project tables and build report
#: sections belong to the consumer layer (figures are plain matplotlib: they stay)
PRESENTATION = ("_project", "_report")
#: known crossings, each with the change that removes it (none left: the exact reference reads
#: the RK tableau from sdpkit.integration since issue #10's integration core)
KNOWN: set[tuple[str, str]] = set()


def layer(module: str) -> int:
    parts = module.split(".")
    if len(parts) == 1:  # the package itself: a facade over the public API
        return CONSUMER
    last = parts[-1]
    if last == "cli" or last.startswith("_cli") or last.endswith("_cli"):
        return CLI
    top = TOP.get(parts[1], CORE)
    if top == DOMAIN and any(last == p or last.startswith(p + "_") or last.endswith(p) for p in PRESENTATION):
        return CONSUMER
    return top


def _module_name(path: Path) -> tuple[str, bool]:
    parts = list(path.relative_to(SRC).with_suffix("").parts)
    is_pkg = parts[-1] == "__init__"
    if is_pkg:
        parts = parts[:-1]
    return ".".join(parts), is_pkg


def _exists(module: str) -> bool:
    p = SRC.joinpath(*module.split("."))
    return p.with_suffix(".py").exists() or (p / "__init__.py").exists()


def sdpkit_imports(path: Path) -> list[tuple[str, int]]:
    """Every sdpkit module ``path`` imports (with line numbers), resolved to modules."""
    mod, is_pkg = _module_name(path)
    out = []
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.ImportFrom):
            if node.level:
                base = mod.split(".") if is_pkg else mod.split(".")[:-1]
                base = base[: len(base) - node.level + 1]
                target = ".".join(base + ([node.module] if node.module else []))
            else:
                target = node.module or ""
            if target.split(".")[0] != "sdpkit":
                continue
            for alias in node.names:
                sub = f"{target}.{alias.name}"
                out.append((sub if _exists(sub) else target, node.lineno))
        elif isinstance(node, ast.Import):
            out += [(a.name, node.lineno) for a in node.names if a.name.split(".")[0] == "sdpkit"]
    return out


def test_layer_map_examples():
    assert layer("sdpkit.systems") == CORE and layer("sdpkit.integration._tables") == CORE
    assert layer("sdpkit.methods.mapping") == METHODS
    assert layer("sdpkit.design.td") == DOMAIN and layer("sdpkit.precision._kernels") == DOMAIN
    assert layer("sdpkit.design._fo_project") == CONSUMER and layer("sdpkit.precision._project") == CONSUMER
    assert layer("sdpkit.design._plots_fo") == DOMAIN and layer("sdpkit.design._td_report") == CONSUMER
    assert layer("sdpkit.study") == CONSUMER and layer("sdpkit.parallel") == CONSUMER
    assert layer("sdpkit.cli") == CLI and layer("sdpkit._cli_workbench") == CLI and layer("sdpkit.design._fo_cli") == CLI


def test_imports_point_down():
    files = sorted(PKG.rglob("*.py"))
    assert len(files) > 50
    bad: list[str] = []
    for f in files:
        mod, _ = _module_name(f)
        me = layer(mod)
        for target, line in sdpkit_imports(f):
            them = layer(target)
            rel = f.relative_to(SRC.parent)
            if (mod, target) in KNOWN:
                continue
            if them > me:
                bad.append(f"{rel}:{line}: {mod} ({NAMES[me]}) imports {target} ({NAMES[them]})")
            elif target.split(".")[1:2] and target.split(".")[1] in CONSUMER_PACKAGES and me < CONSUMER:
                bad.append(f"{rel}:{line}: {mod} imports the consumer {target}")
    assert not bad, "imports that point up a layer:\n" + "\n".join(dict.fromkeys(bad))


def test_no_known_crossing_is_left_unused():
    """A KNOWN crossing that no import uses any more is removed from the list."""
    used = {(_module_name(f)[0], target) for f in PKG.rglob("*.py") for target, _ in sdpkit_imports(f)}
    assert KNOWN <= used, sorted(KNOWN - used)


def test_the_checker_sees_lazy_imports(tmp_path):
    # a function-level import is found as well as a module-level one
    src = "import numpy\n\ndef f():\n    from ..design.td import td\n    from . import mapping\n"
    p = PKG / "methods" / "_layering_probe.py"
    try:
        p.write_text(src)
        found = dict(sdpkit_imports(p))
    finally:
        p.unlink()
    assert found == {"sdpkit.design.td": 4, "sdpkit.methods.mapping": 5}
    assert layer("sdpkit.design.td") > layer("sdpkit.methods._layering_probe")


def _fresh(code: str) -> dict:
    env_code = ("import sys, json\n" + code +
                "\nmods = sorted(m for m in sys.modules if m == 'sdpkit' or m.startswith('sdpkit.'))"
                "\nprint(json.dumps({'sdpkit': mods, 'numba': 'numba' in sys.modules,"
                " 'scipy.signal': 'scipy.signal' in sys.modules, 'scipy': 'scipy' in sys.modules,"
                " 'scipy.linalg': 'scipy.linalg' in sys.modules, 'pydantic': 'pydantic' in sys.modules,"
                " 'numpy.ma': 'numpy.ma' in sys.modules}))")
    out = subprocess.run([sys.executable, "-c", env_code], capture_output=True, text=True, timeout=120, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_sdpkit_loads_no_designer_and_no_heavy_dependency():
    r = _fresh("import sdpkit")
    assert r["sdpkit"] == ["sdpkit"]
    assert not r["numba"] and not r["scipy"]


def test_discretize_tustin_command_loads_no_design_nonlinear_or_precision_module():
    r = _fresh("from sdpkit.cli import main\n"
               "rc = main(['discretize', '--num', '1', '--den', '1 1.4 1', '--T', '0.1', '--method', 'tustin',"
               " '--json'])\nassert rc == 0, rc")
    loaded = [m for m in r["sdpkit"] if m.split(".")[1:2] and m.split(".")[1] in ("design", "nonlinear", "precision")]
    assert loaded == []
    assert not r["numba"] and not r["scipy.signal"]
    assert "sdpkit.methods.mapping" in r["sdpkit"]
    # the startup cost of a small command (issue #17): scipy.linalg (~0.4 s, numpy LU and
    # balancing in sdpkit._linalg instead), pydantic (typer 0.29; pinned below it) and
    # numpy.ma (np.unique's first call) are not loaded
    assert not r["scipy"], "sdp discretize --method tustin imported scipy"
    assert not r["pydantic"], "the CLI imported pydantic (typer >= 0.29?)"
    assert not r["numpy.ma"]


def test_library_discretize_loads_no_designer():
    r = _fresh("import sdpkit\nm = sdpkit.discretize(sdpkit.tf([1.0], [1.0, 1.4, 1.0]), 0.1, 'tustin')\n"
               "assert m.T == 0.1")
    assert [m for m in r["sdpkit"] if m.startswith(("sdpkit.design", "sdpkit.nonlinear", "sdpkit.precision"))] == []
    assert not r["scipy.linalg"] and not r["numba"]


@pytest.mark.parametrize("name", ["fo", "sage-ls", "td"])
def test_designer_methods_register_on_first_use(name):
    r = _fresh(f"import sdpkit\nm = sdpkit.get_method({name!r})\nassert m.name == {name!r}")
    assert any(m.startswith("sdpkit.design.") for m in r["sdpkit"])


def test_methods_function_survives_subpackage_import():
    import sdpkit
    import sdpkit.methods  # noqa: F401  (the subpackage; sdpkit.methods stays the function)

    assert callable(sdpkit.methods) and {m.name for m in sdpkit.methods()} >= {"zoh", "tustin", "fo", "sage", "sage-ls", "td"}
    assert sdpkit.get_method("tustin").name == "tustin"
    with pytest.raises(ValueError, match="valid methods"):
        sdpkit.get_method("no-such-method")


def test_every_public_name_resolves_lazily():
    import sdpkit

    assert sorted(sdpkit.__all__) == sorted(sdpkit._EXPORTS)
    for name in sdpkit.__all__:
        assert getattr(sdpkit, name) is not None, name
    assert "__version__" in dir(sdpkit) or sdpkit.__version__
