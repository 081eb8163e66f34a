"""Compile generated C with the system compiler and run it through ctypes.

The flags are the ones the code is written for (:data:`CFLAGS`): strict C99, all warnings
as errors, and no fused multiply-add, so that the arithmetic is the documented one.
Builds go to a folder per source hash (``build_dir``, default a temporary folder of
this process removed at exit), so each variant is compiled once.
"""

from __future__ import annotations

import atexit
import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from .._repr import notebook_repr
from ._ccode import CCode

__all__ = ["CFLAGS", "CompiledModel", "CompilerNotFound", "build_cache_dir", "compile_shared", "find_compiler", "load"]

#: the flags every export is compiled and tested with
CFLAGS = ("-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic", "-ffp-contract=off")

INSTALL_HINT = (
    "install a C compiler: 'apt-get install gcc' (Debian/Ubuntu), 'dnf install gcc' (Fedora), "
    "'xcode-select --install' (macOS), or set CC to one"
)


class CompilerNotFound(RuntimeError):
    """No C compiler was found (the message names what to install)."""


def find_compiler() -> str:
    """The C compiler: ``$CC``, else the first of cc, gcc, clang on PATH."""
    env = os.environ.get("CC", "").strip()
    if env:
        exe = shutil.which(env.split()[0])
        if exe is None:
            raise CompilerNotFound(f"CC={env!r} is not an executable on PATH; {INSTALL_HINT}")
        return exe
    for c in ("cc", "gcc", "clang"):
        exe = shutil.which(c)
        if exe:
            return exe
    raise CompilerNotFound(f"no C compiler found (looked for $CC, cc, gcc, clang); {INSTALL_HINT}")


_TMP: list[str] = []


def build_cache_dir() -> Path:
    """This process's build folder (``$SDPKIT_BUILD_DIR`` if set, else a temporary one)."""
    env = os.environ.get("SDPKIT_BUILD_DIR")
    if env:
        p = Path(env)
        p.mkdir(parents=True, exist_ok=True)
        return p
    if not _TMP:
        d = tempfile.mkdtemp(prefix="sdpkit-build-")
        _TMP.append(d)
        atexit.register(shutil.rmtree, d, True)
    return Path(_TMP[0])


def run_compiler(sources: dict[str, str], output: str, *, build_dir: str | Path | None = None,
                 shared: bool = True, extra: tuple[str, ...] = (), libs: tuple[str, ...] = ()) -> Path:
    """Compile ``sources`` (file name -> text) into ``output`` in a hashed folder; cached."""
    cc = find_compiler()
    flags = list(CFLAGS) + (["-shared", "-fPIC"] if shared else []) + list(extra)
    h = hashlib.sha256()
    for part in [cc, *flags, *libs, output] + [f"{k}\0{v}" for k, v in sorted(sources.items())]:
        h.update(part.encode() + b"\0")
    root = Path(build_dir) if build_dir is not None else build_cache_dir()
    d = root / h.hexdigest()[:20]
    target = d / output
    if target.exists():
        return target
    tmp = Path(tempfile.mkdtemp(prefix="build-", dir=root))
    try:
        for fn, text in sources.items():
            (tmp / fn).write_text(text)
        cfiles = [fn for fn in sources if fn.endswith(".c")]
        cmd = [cc, *flags, *cfiles, "-o", output, *libs]
        res = subprocess.run(cmd, check=False, cwd=tmp, capture_output=True, text=True)
        if res.returncode != 0:
            msg = (res.stderr or res.stdout).strip().splitlines()
            raise RuntimeError("the C compiler failed on generated code (" + " ".join(cmd) + "):\n" + "\n".join(msg[:30]))
        try:
            tmp.rename(d)
        except OSError:  # another process built it first
            shutil.rmtree(tmp, ignore_errors=True)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    return target


def glue_source(code: CCode) -> str:
    """A small C file exposing the model to ctypes (block runs and counters)."""
    n = code.name
    counts = ("c[0] = s->n_inexact; c[1] = s->n_underflow; c[2] = s->n_saturated; c[3] = s->n_wrapped;"
              if code.arith.kind == "fixed" else "c[0] = c[1] = c[2] = c[3] = 0; (void)s;")
    return f"""#include <stddef.h>
#include "{n}.h"
size_t sdpkit_state_size(void);
void sdpkit_run({n}_state *s, long n, const {n}_real *U, {n}_real *Y);
void sdpkit_counts(const {n}_state *s, unsigned long long *c);
void sdpkit_init({n}_state *s);
void sdpkit_reset({n}_state *s, const {n}_real *x0);
void sdpkit_get_x(const {n}_state *s, {n}_real *x);

size_t sdpkit_state_size(void) {{ return sizeof({n}_state); }}
void sdpkit_run({n}_state *s, long n, const {n}_real *U, {n}_real *Y)
{{
    long k;
    for (k = 0; k < n; k++) {{
        {n}_step(s, U + k * {n.upper()}_NU, Y + k * {n.upper()}_NY);
    }}
}}
void sdpkit_counts(const {n}_state *s, unsigned long long *c) {{ {counts} }}
void sdpkit_init({n}_state *s) {{ {n}_init(s); }}
void sdpkit_reset({n}_state *s, const {n}_real *x0) {{ {n}_reset(s, x0); }}
void sdpkit_get_x(const {n}_state *s, {n}_real *x)
{{
    int i;
    for (i = 0; i < {n.upper()}_NX; i++) {{
        x[i] = s->x[i];
    }}
}}
"""


def compile_shared(code: CCode, *, build_dir: str | Path | None = None) -> Path:
    """The shared library of ``code`` plus the ctypes glue (compiled once per source)."""
    srcs = dict(code.files)
    srcs["sdpkit_glue.c"] = glue_source(code)
    return run_compiler(srcs, f"lib{code.name}.so", build_dir=build_dir,
                        libs=("-lm",) if code.needs_libm else ())


_NP = {"double": np.float64, "float": np.float32, "fixed": np.int32}


@notebook_repr
@dataclass(frozen=True, eq=False)
class CompiledModel:
    """A compiled export loaded with ctypes: :meth:`run` steps it over input samples."""

    code: CCode
    path: Path
    lib: Any

    @property
    def dtype(self):
        return _NP[self.code.arith.kind]

    def run(self, u: Any, x0: Any = None) -> tuple[np.ndarray, dict]:
        """Step from rest (or state ``x0``) over ``u`` (N,) or (N, nu) of the C type's
        values (raw words for fixed point); returns (y (N, ny), counts)."""
        nu, ny = self.code.info["nu"], self.code.info["ny"]
        U = np.asarray(u)
        if U.ndim == 1:
            U = U.reshape(-1, 1)
        if U.ndim != 2 or U.shape[1] != nu:
            raise ValueError(f"input must have shape (N,) or (N, {nu}), got {np.shape(u)}")
        U = np.ascontiguousarray(U, dtype=self.dtype)
        Y = np.empty((U.shape[0], ny), dtype=self.dtype)
        st = ctypes.create_string_buffer(int(self.lib.sdpkit_state_size()))
        self.lib.sdpkit_init(st)
        if x0 is not None:
            xv = np.ascontiguousarray(np.asarray(x0).reshape(-1), dtype=self.dtype)
            self.lib.sdpkit_reset(st, xv.ctypes.data_as(ctypes.c_void_p))
        self.lib.sdpkit_run(st, ctypes.c_long(U.shape[0]), U.ctypes.data_as(ctypes.c_void_p), Y.ctypes.data_as(ctypes.c_void_p))
        c = (ctypes.c_ulonglong * 4)()
        self.lib.sdpkit_counts(st, c)
        counts = {"n_inexact": c[0], "n_underflow": c[1], "n_saturated": c[2], "n_wrapped": c[3]}
        return Y, counts


def load(code: CCode, *, build_dir: str | Path | None = None) -> CompiledModel:
    """Compile ``code`` (cached) and load it."""
    path = compile_shared(code, build_dir=build_dir)
    lib = ctypes.CDLL(str(path))
    lib.sdpkit_state_size.restype = ctypes.c_size_t
    for f in ("sdpkit_run", "sdpkit_counts", "sdpkit_init", "sdpkit_reset", "sdpkit_get_x"):
        getattr(lib, f).restype = None
    return CompiledModel(code, path, lib)
