"""The one loader of generated, disk-cached numba modules (the model cache folder).

numba's on-disk cache (``cache=True``) notices a change to a function's own source file
only, not to the files of the functions it calls. Compiled code whose callees live in
other files is therefore written as a generated module whose *file name* carries a hash of
every source it depends on: a changed dependency gives a new file, hence a fresh compile.

The folder is ``$SDPKIT_CACHE_DIR`` or ``$XDG_CACHE_HOME/sdpkit`` (``~/.cache/sdpkit``),
created with mode 0700; ``SDPKIT_NO_CACHE=1`` turns caching off (the module is then
compiled in memory). The files are code that is imported, so a folder (or an entry in
it) that another user owns or can write is refused with
:class:`~sdpkit.errors.UnsafeCacheError` (:func:`sdpkit._io.check_private_dir`). A
folder that cannot be written falls back to memory silently.
"""

from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import threading
import types
from pathlib import Path

__all__ = ["cache_dir", "source_hash", "generated_module"]


def cache_dir() -> Path | None:
    """The folder for generated modules, or None when caching is off."""
    if os.environ.get("SDPKIT_NO_CACHE", "").strip() not in ("", "0"):
        return None
    env = os.environ.get("SDPKIT_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "sdpkit"


def source_hash(*texts: str) -> str:
    """A short hash of the texts, numba's and numpy's versions and the Python version."""
    import numba
    import numpy as np

    h = hashlib.sha256()
    for t in (*texts, numba.__version__, np.__version__, sys.version):
        h.update(t.encode("utf-8"))
        h.update(b"\0")
    return h.hexdigest()[:20]


_LOCK = threading.RLock()


def _write_once(path: Path, text: str) -> None:
    if path.is_file() and path.read_text(encoding="utf-8") == text:
        return
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def generated_module(prefix: str, key: str, source: str, memory_source: str | None = None) -> types.ModuleType:
    """Import ``source`` as the module ``<prefix>_<key>`` from the cache folder.

    ``memory_source`` (default ``source``) is what runs in memory when caching is off or
    the folder cannot be written (typically the same text with ``cache=False``).
    Thread-safe: a module is entered in ``sys.modules`` before its body has run, so
    without the lock a second thread could get it half made (the word-length study's
    threads both ask for the loop module on a first run).
    """
    name = f"_sdpkit_{prefix}_{key}"
    with _LOCK:
        if name in sys.modules:
            return sys.modules[name]
        return _load(name, prefix, key, source, memory_source)


def _load(name: str, prefix: str, key: str, source: str, memory_source: str | None) -> types.ModuleType:
    folder = cache_dir()
    if folder is not None:
        from ._io import check_private_dir

        try:
            folder.mkdir(mode=0o700, parents=True, exist_ok=True)
        except OSError:
            folder = None
    if folder is not None:
        check_private_dir(folder, "the model cache folder", "SDPKIT_CACHE_DIR")
        path = folder / f"{prefix}_{key}.py"
        try:
            _write_once(path, source)
            spec = importlib.util.spec_from_file_location(name, path)
            assert spec is not None and spec.loader is not None
            mod = importlib.util.module_from_spec(spec)
            sys.modules[name] = mod
            spec.loader.exec_module(mod)
            return mod
        except OSError:
            sys.modules.pop(name, None)
    mod = types.ModuleType(name)
    mod.__file__ = f"<sdpkit {prefix} {key}>"
    sys.modules[name] = mod
    exec(compile(memory_source if memory_source is not None else source, mod.__file__, "exec"), mod.__dict__)
    return mod
