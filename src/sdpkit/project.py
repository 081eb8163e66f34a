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

from ._progress import with_progress
from ._schema import did_you_mean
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
    unit of work (a no-op by default; :func:`run_project` passes its :class:`sdpkit.Progress`).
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
            self._system = system_from_table(self.project["system"], error=self.error)
        return self._system


#: the keys of a system table, by form (one form per table), and those every form takes
SYSTEM_FORMS = {"num/den": ("num", "den", "ascending"), "zeros/poles/gain": ("zeros", "poles", "gain"),
                "A/B/C/D": ("A", "B", "C", "D")}
_SYSTEM_COMMON = ("name", "delay", "output_delay")
#: the most coefficients, poles or states a system table may give (checked before anything is built)
MAX_SYSTEM_ORDER = 1000


def system_from_table(table: Mapping[str, Any], where: str = "[system]", *, error: Any = None,
                      name: str = "system"):
    """Build an LTI system from a TOML table (one schema reader, errors ``FILE: [system.KEY] problem``).

    Accepted forms: ``num``/``den`` (descending powers of s, or ascending with
    ``ascending = true``); ``zeros``/``poles``/``gain`` (complex numbers as
    ``[re, im]`` pairs or strings like ``"-1+2j"``); ``A``/``B``/``C``/``D``.
    ``name`` is optional; ``delay`` (s, input transport delay) and ``output_delay`` (s)
    are optional (:mod:`sdpkit.delays`). ``error``: the error factory of the file
    (``ProjectContext.error``); without it the errors are :class:`ProjectError` worded
    ``[name.KEY] problem`` after ``where``'s file part.
    """
    from ._schema import TableReader
    from .systems import ss, tf, zpk

    if error is None:
        prefix = where.rsplit("[", 1)[0]
        error = lambda key, problem: ProjectError(f"{prefix}[{key}] {problem}")  # noqa: E731
    r = TableReader(table, name, error)
    r.only({k for keys in SYSTEM_FORMS.values() for k in keys} | set(_SYSTEM_COMMON))
    forms = [f for f, keys in SYSTEM_FORMS.items() if any(k in r for k in keys if k not in ("ascending", "gain", "D"))]
    if len(forms) != 1:
        got = "several: " + ", ".join(forms) if forms else "none"
        raise r.fail("", f"give exactly one form of the system: num/den, zeros/poles/gain or A/B/C/D (got {got})")
    form = forms[0]
    stray = [k for f, keys in SYSTEM_FORMS.items() if f != form for k in keys if k in r]
    if stray:
        raise r.fail(stray[0], f"belongs to another form than {form}; give one form")
    label = r.string("name", default=None)
    n = MAX_SYSTEM_ORDER + 1
    try:
        if form == "num/den":
            num = r.numbers("num", required="the numerator coefficients", most=n, what="coefficients")
            den = r.numbers("den", required="the denominator coefficients", most=n, what="coefficients")
            sys = tf(num, den, ascending=r.boolean("ascending", default=False), name=label)
        elif form == "zeros/poles/gain":
            roots = lambda v: [_complex(x) for x in _as_list(v, n)]  # noqa: E731
            z = r.value("zeros", roots, default=[])
            p = r.value("poles", roots, required="the poles (complex numbers)")
            sys = zpk(z, p, r.number("gain", default=1.0), name=label)
        else:
            A, B, C = (r.value(k, _matrix, required=f"{k} (a matrix: a list of rows)") for k in ("A", "B", "C"))
            sys = ss(A, B, C, r.value("D", _matrix, default=None), name=label)
    except ConfigError:
        raise
    except (ValueError, TypeError) as exc:
        raise r.fail("", str(exc)) from None
    delay = r.value("delay", _delays, default=None)
    out_delay = r.value("output_delay", _delays, default=None)
    if delay is not None or out_delay is not None:
        from .delays import with_delay

        try:
            sys = with_delay(sys, delay, out_delay)
        except ValueError as exc:
            raise r.fail("delay" if delay is not None else "output_delay", str(exc)) from None
    return sys


def _as_list(v: Any, most: int) -> list:
    if not isinstance(v, list):
        raise ValueError(f"must be a list, got {v!r}")
    if len(v) > most:
        raise ValueError(f"has {len(v)} entries; at most {most - 1} are supported")
    return v


def _matrix(v: Any) -> list:
    """A matrix as a list of rows of numbers (a list of numbers is one row)."""
    rows = _as_list(v, MAX_SYSTEM_ORDER + 1)
    rows = [rows] if rows and not isinstance(rows[0], list) else rows
    for row in rows:
        for x in _as_list(row, MAX_SYSTEM_ORDER + 1):
            if isinstance(x, bool) or not isinstance(x, (int, float)):
                raise ValueError(f"must be a matrix of numbers (a list of rows), got {v!r}")
    return rows


def _complex(v: Any) -> complex:
    if isinstance(v, (list, tuple)):
        if len(v) != 2:
            raise ValueError(f"a complex number as a list must be [re, im], got {v!r}")
        return complex(float(v[0]), float(v[1]))
    if isinstance(v, str):
        try:
            return complex(v.replace(" ", "").replace("i", "j"))
        except ValueError:
            pass
    elif not isinstance(v, bool) and isinstance(v, (int, float, complex)):
        return complex(v)
    raise ValueError(f"a complex number is a number, [re, im] or a string such as \"-1+2j\", got {v!r}")


def _delays(v: Any) -> Any:
    """A delay in seconds, or one per channel (checked by :func:`sdpkit.delays.with_delay`)."""
    for x in (v if isinstance(v, list) else [v]):
        if isinstance(x, bool) or not isinstance(x, (int, float)):
            raise ValueError(f"must be a number of seconds or a list of them, got {v!r}")
    return v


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
    unknown = sorted(set(doc) - set(SECTION_HANDLERS) - _OTHER_KEYS)
    if unknown:
        valid = sorted(set(SECTION_HANDLERS) | _OTHER_KEYS)
        hints = "".join(did_you_mean(k, valid, k if len(unknown) > 1 else "") for k in unknown)
        raise ProjectError(f"{path}: unknown top-level keys {unknown}{hints}; valid keys: {valid}")
    for key in ("title", "description"):
        if key in doc and not isinstance(doc[key], str):
            raise ProjectError(f"{path}: [{key}] must be a string, got {doc[key]!r}")
    if not any(k in doc for k in SECTION_HANDLERS):
        raise ProjectError(f"{path}: nothing to run; add one of {sorted(SECTION_HANDLERS)}")
    return doc


def _handler(key: str):
    mod, func = SECTION_HANDLERS[key].split(":")
    return getattr(importlib.import_module(mod), func)


@with_progress
def project_sections(path: str | Path, progress: Any = None, overrides: Mapping[str, Mapping[str, Any]] | None = None,
                     executor: Any = None, journal: Any = None) -> tuple[str, list[Section]]:
    """Run every study of a project file and return (title, sections); writes nothing.

    ``overrides`` sets keys of tables, e.g. ``{"study": {"budget": {"mse": 1e-4}}}`` (the
    command line's ``--budget``); a table named there must be in the file. ``progress``:
    see :mod:`sdpkit._progress`."""
    path = Path(path)
    doc = load_project(path)
    for key, vals in (overrides or {}).items():
        if key not in doc:
            raise ProjectError(f"{path}: has no [{key}] table to apply {sorted(vals)} to")
        doc[key] = {**doc[key], **dict(vals)}
    ctx = ProjectContext(path=path, project=doc, executor=executor, journal=journal, progress=progress)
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


@with_progress
def run_project(path: str | Path, out_dir: str | Path, progress: Any = None,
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
    ``progress``: see :mod:`sdpkit._progress` (each study a stage, then "writing report").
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
    with progress.stage("writing report"):
        files = write_report(out_dir, title, sections, extra={"project": str(Path(path))}, pdf=pdf, jobs=jobs)
    if jr is not None:
        jr.remove()
    return files
