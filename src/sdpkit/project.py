"""TOML project files -> studies -> reports.

A project file is a TOML document. Its top-level tables say which studies to run; each
study kind is handled by the module that owns the concept (the LTI workbench by
:mod:`sdpkit.study`, designs by :mod:`sdpkit.design`, ARSO by :mod:`sdpkit.nonlinear`,
word-length studies by :mod:`sdpkit.precision`, parallel-processor studies by
:mod:`sdpkit.parallel`). Every handler returns report sections;
:func:`run_project` collects them and writes one report.

Top-level keys:

- ``title`` (string), ``description`` (string): shown at the top of the report;
- ``[system]``: the continuous LTI system shared by the LTI studies (see :func:`system_from_table`);
- one table per study kind, listed in :data:`SECTION_HANDLERS`.

Unknown top-level keys are rejected with the list of valid ones, so a typo never
silently drops part of a study.
"""

from __future__ import annotations

import importlib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Callable, Mapping

from ._validate import as_bool
from .errors import ConfigError
from .report import Section, write_report

__all__ = ["load_project", "run_project", "ProjectContext", "ProjectError", "SECTION_HANDLERS"]

#: top-level table -> "module:function" of its handler, run in this order.
SECTION_HANDLERS: dict[str, str] = {
    "study": "sdpkit._workbench:project_section",
    "design": "sdpkit.design._project:project_section",
    "nonlinear": "sdpkit.nonlinear._project:project_section",
    "wordlength": "sdpkit.precision._project:project_section",
    "export": "sdpkit.codegen._project:project_section",
    "parallel": "sdpkit.parallel._project:project_section",
    "envelope": "sdpkit.envelope._project:project_section",
}
_OTHER_KEYS = {"title", "description", "system"}


class ProjectError(ConfigError):
    """A project file that cannot be run; the message names the file and key."""


@dataclass
class ProjectContext:
    """What a section handler gets besides its own table.

    ``path`` is the project file (relative paths inside it resolve against its folder),
    ``project`` the whole parsed document, ``progress`` a callable
    ``progress(description, total) -> advance`` returning a function to call once per
    unit of work (a no-op by default; the CLI passes a rich progress bar).
    ``executor``: what the studies run their grids on (None: each study's default; see
    :mod:`sdpkit.executor`), ``journal``: a :class:`sdpkit.executor.Journal` keeping the
    finished tasks of the run (None: none kept).
    """

    path: Path
    project: Mapping[str, Any]
    progress: Callable[[str, int], Callable[[], None]] = field(
        default=lambda description, total: (lambda: None)
    )
    executor: Any = None
    journal: Any = None
    _system: Any = None

    @property
    def base_dir(self) -> Path:
        return self.path.parent

    def resolve(self, p: str | Path) -> Path:
        p = Path(p)
        return p if p.is_absolute() else (self.base_dir / p)

    def error(self, key: str, problem: str) -> ProjectError:
        return ProjectError(f"{self.path}: [{key}] {problem}")

    def system(self):
        """The project's ``[system]`` as an :class:`sdpkit.LTISystem` (parsed once)."""
        if self._system is None:
            if "system" not in self.project:
                raise self.error("system", "this study needs a [system] table (num/den, zeros/poles/gain or A/B/C/D)")
            self._system = system_from_table(self.project["system"], where=f"{self.path}: [system]")
        return self._system


def system_from_table(table: Mapping[str, Any], where: str = "[system]"):
    """Build an LTI system from a TOML table.

    Accepted forms: ``num``/``den`` (descending powers of s, or ascending with
    ``ascending = true``); ``zeros``/``poles``/``gain`` (complex numbers as
    ``[re, im]`` pairs or strings like ``"-1+2j"``); ``A``/``B``/``C``/``D``.
    ``name`` is optional; ``delay`` (s, input transport delay) and ``output_delay`` (s)
    are optional (:mod:`sdpkit.delays`).
    """
    from .systems import ss, tf, zpk

    t = dict(table)
    name = t.pop("name", None)
    try:
        if "num" in t or "den" in t:
            if "num" not in t or "den" not in t:
                raise ValueError("a transfer function needs both 'num' and 'den'")
            asc = as_bool(t.pop("ascending", False), "ascending")
            num, den = t.pop("num"), t.pop("den")
            sys = tf(num, den, ascending=asc, name=name)
        elif "poles" in t:
            z = [_complex(v) for v in t.pop("zeros", [])]
            p = [_complex(v) for v in t.pop("poles")]
            k = float(t.pop("gain", 1.0))
            sys = zpk(z, p, k, name=name)
        elif "A" in t:
            missing = [k for k in ("B", "C") if k not in t]
            if missing:
                raise ValueError(f"a state space needs A, B and C (D optional); missing {missing}")
            A = t.pop("A")
            B = t.pop("B")
            C = t.pop("C")
            D = t.pop("D", None)
            sys = ss(A, B, C, D, name=name)
        else:
            raise ValueError("give num/den, zeros/poles/gain, or A/B/C/D")
    except (ValueError, TypeError) as exc:
        raise ProjectError(f"{where}: {exc}") from None
    delay, out_delay = t.pop("delay", None), t.pop("output_delay", None)
    if t:
        raise ProjectError(f"{where}: unknown keys {sorted(t)}")
    if delay is not None or out_delay is not None:
        from .delays import with_delay

        try:
            sys = with_delay(sys, delay, out_delay)
        except ValueError as exc:
            raise ProjectError(f"{where}: {exc}") from None
    return sys


def _complex(v: Any) -> complex:
    if isinstance(v, (list, tuple)):
        if len(v) != 2:
            raise ValueError(f"a complex number as a list must be [re, im], got {v!r}")
        return complex(float(v[0]), float(v[1]))
    if isinstance(v, str):
        return complex(v.replace(" ", "").replace("i", "j"))
    return complex(v)


def load_project(path: str | Path) -> dict[str, Any]:
    """Parse and check the top level of a project file."""
    path = Path(path)
    if not path.is_file():
        raise ProjectError(f"project file {str(path)!r} does not exist")
    try:
        with path.open("rb") as fh:
            doc = tomllib.load(fh)
    except tomllib.TOMLDecodeError as exc:
        raise ProjectError(f"{path}: not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        raise ProjectError(f"{path}: not a text (UTF-8 TOML) file: byte {exc.start} cannot be decoded") from None
    except RecursionError:
        raise ProjectError(f"{path}: arrays or tables nested too deeply to be read") from None
    except OSError as exc:
        raise ProjectError(f"{path}: cannot be read: {exc.strerror}") from None
    unknown = set(doc) - set(SECTION_HANDLERS) - _OTHER_KEYS
    if unknown:
        valid = sorted(set(SECTION_HANDLERS) | _OTHER_KEYS)
        raise ProjectError(f"{path}: unknown top-level keys {sorted(unknown)}; valid keys: {valid}")
    if not any(k in doc for k in SECTION_HANDLERS):
        raise ProjectError(f"{path}: nothing to run; add one of {sorted(SECTION_HANDLERS)}")
    return doc


def _handler(key: str):
    mod, func = SECTION_HANDLERS[key].split(":")
    return getattr(importlib.import_module(mod), func)


def project_sections(path: str | Path, progress=None, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                     executor: Any = None, journal: Any = None) -> tuple[str, list[Section]]:
    """Run every study of a project file and return (title, sections); writes nothing.

    ``overrides`` sets keys of tables, e.g. ``{"study": {"budget": {"mse": 1e-4}}}`` (the
    command line's ``--budget``); a table named there must be in the file."""
    path = Path(path)
    doc = load_project(path)
    for key, vals in (overrides or {}).items():
        if key not in doc:
            raise ProjectError(f"{path}: has no [{key}] table to apply {sorted(vals)} to")
        doc[key] = {**doc[key], **dict(vals)}
    ctx = ProjectContext(path=path, project=doc, executor=executor, journal=journal)
    if progress is not None:
        ctx.progress = progress
    title = str(doc.get("title", path.stem))
    sections: list[Section] = []
    if doc.get("description"):
        sections.append(Section(title="About this study", text=str(doc["description"])))
    for key in SECTION_HANDLERS:
        if key in doc:
            sections.extend(_handler(key)(doc[key], ctx))
    return title, sections


def journal_path(out_dir: str | Path) -> Path:
    """Where ``run_project`` keeps the journal of a run writing into ``out_dir`` (beside it)."""
    out = Path(out_dir)
    return out.parent / f".{out.name}.sdp-journal.jsonl"


def run_fingerprint(path: str | Path, overrides: Mapping[str, Any] | None = None) -> str:
    """A hash of a project file's bytes, the overrides and the sdpkit version: a journal of
    the run is used again only for the same run."""
    import hashlib
    import json

    from . import __version__

    h = hashlib.sha256(Path(path).read_bytes())
    h.update(json.dumps(overrides or {}, sort_keys=True, default=str).encode())
    h.update(str(__version__).encode())
    return h.hexdigest()


def run_project(path: str | Path, out_dir: str | Path, progress=None,
                overrides: Mapping[str, Mapping[str, Any]] | None = None, pdf: bool = False,
                jobs: int | None = None, *, executor: Any = None, resume: bool = False,
                journal: bool = False) -> dict[str, Path]:
    """Run a project file and write its report into ``out_dir``; returns the files written.

    All computation happens before the first file is written: a failing study leaves an
    existing report untouched (and a bad ``out_dir``, or ``pdf=True`` without a headless
    Chromium, is refused before any work). ``pdf``: also write ``report.pdf``; ``jobs``:
    processes rendering the PNGs (see :func:`sdpkit.report.write_report`).
    ``executor``: what the studies run their grids on (:mod:`sdpkit.executor`).
    ``journal`` (or ``resume``): keep finished tasks in :func:`journal_path` as they finish;
    ``resume``: take the tasks already there from an interrupted run of the same project
    (:func:`run_fingerprint`). The journal is removed once the report is written.
    """
    from ._io import check_out_path

    check_out_path(out_dir, folder=True)
    if pdf:
        from .report._pdf import NO_BROWSER, PdfError, find_browser

        if find_browser() is None:
            raise PdfError(NO_BROWSER)
    jr = None
    if journal or resume:
        from .executor import Journal

        load_project(path)
        jr = Journal(journal_path(out_dir), run_fingerprint(path, overrides), resume=resume)
    title, sections = project_sections(path, progress=progress, overrides=overrides, executor=executor, journal=jr)
    files = write_report(out_dir, title, sections, extra={"project": str(Path(path))}, pdf=pdf, jobs=jobs)
    if jr is not None:
        jr.remove()
    return files
