"""CasADi functions compiled to machine code once per machine, kept in a disk cache.

The step NLP's stage functions (its Jacobian and Hessian blocks, a few thousand operations
each, evaluated 16 times per solver iteration) run about ten times faster compiled than in
CasADi's virtual machine. :func:`compiled_functions` generates their C code
(``casadi.CodeGenerator``), compiles it with the system C compiler (``cc -O1 -shared``) into
``<cache>/casadi-<hash>.so`` and loads it back (``casadi.external``). The file name is a hash of
the functions (their serialization), the compiler command and the CasADi version, so a changed
function gets a new file and an unchanged one is compiled once per machine (a few seconds), then
loaded in milliseconds by every later process. The library is written under a temporary name and
renamed, so concurrent processes never load a half-written file.

Settings (environment):

* ``ATHLETE_OPT_COMPILE``: ``0`` / ``off`` / ``false`` turns compilation off (the functions then
  run in CasADi's virtual machine: the same arithmetic, the same results up to rounding);
* ``ATHLETE_OPT_CACHE``: the cache directory (default ``$XDG_CACHE_HOME/athlete_opt`` or
  ``~/.cache/athlete_opt``);
* ``CC``: the compiler (default ``cc``).

Without a compiler, or if compiling fails, :func:`compiled_functions` returns None and says
why in :data:`LAST_ERROR`; the caller keeps the uncompiled functions.
"""

from __future__ import annotations

import ctypes
import hashlib
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import casadi as ca

__all__ = [
    "LAST_ERROR",
    "cache_dir",
    "compiled_functions",
    "compiled_library",
    "compiling_enabled",
]

#: Why the last :func:`compiled_functions` call returned None ("" if it did not).
LAST_ERROR = ""
_FLAGS = ("-O1", "-shared", "-fPIC")
_LIB_FLAGS = ("-O2", "-shared", "-fPIC")
_TIMEOUT = 300.0  # [s] for one compilation


def compiling_enabled() -> bool:
    """False if ``ATHLETE_OPT_COMPILE`` is ``0``, ``off``, ``false`` or ``no``."""
    return os.environ.get("ATHLETE_OPT_COMPILE", "1").strip().lower() not in (
        "0",
        "off",
        "false",
        "no",
    )


def cache_dir() -> Path:
    """The directory of the compiled libraries (see the module docstring)."""
    env = os.environ.get("ATHLETE_OPT_CACHE")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "athlete_opt"


def compiled_functions(functions: list[ca.Function]) -> list[ca.Function] | None:
    """The ``functions`` compiled into one shared library (cached); None if that fails.

    The returned functions have the same names, inputs and outputs as the given ones.
    """
    global LAST_ERROR
    cc = _compiler()
    if cc is None:
        return None
    # the key: the functions' serialization (a third of the cost of generating their C code,
    # which only a cache miss needs), the compiler command and the CasADi version
    key = hashlib.sha256(
        "\n".join([*(f.serialize() for f in functions), cc, *_FLAGS, ca.__version__]).encode()
    ).hexdigest()[:20]
    # the symbols carry the key: two libraries loaded in one process never share a name
    names = [f"{f.name()}_{key}" for f in functions]
    lib = cache_dir() / f"casadi-{key}.so"
    if not lib.exists():
        renamed = []
        for f, name in zip(functions, names, strict=True):
            ins = f.sx_in()
            renamed.append(ca.Function(name, ins, f.call(ins), f.name_in(), f.name_out()))
        if not _build(_source(renamed), lib, cc, _FLAGS):
            return None
    try:
        return [ca.external(name, str(lib)) for name in names]
    except RuntimeError as exc:
        LAST_ERROR = f"loading {lib} failed: {exc}"
        return None


def compiled_library(source: str, name: str) -> ctypes.CDLL | None:
    """The C ``source`` compiled (``cc -O2``) into a shared library (cached); None if that fails.

    The cache file is ``<cache>/<name>-<hash>.so``, the hash of the source and the compiler
    command, so a changed source gets a new file. :data:`LAST_ERROR` says why on None; the
    caller keeps its own (numpy) implementation then.
    """
    global LAST_ERROR
    cc = _compiler()
    if cc is None:
        return None
    key = hashlib.sha256("\n".join([source, cc, *_LIB_FLAGS]).encode()).hexdigest()[:20]
    lib = cache_dir() / f"{name}-{key}.so"
    if not lib.exists() and not _build(source, lib, cc, _LIB_FLAGS):
        return None
    try:
        return ctypes.CDLL(str(lib))
    except OSError as exc:
        LAST_ERROR = f"loading {lib} failed: {exc}"
        return None


def _compiler() -> str | None:
    """The C compiler's command, or None (and :data:`LAST_ERROR` says why); clears the error."""
    global LAST_ERROR
    LAST_ERROR = ""
    if not compiling_enabled():
        LAST_ERROR = "compilation turned off (ATHLETE_OPT_COMPILE)"
        return None
    cc = os.environ.get("CC", "cc")
    if shutil.which(cc) is None:
        LAST_ERROR = f"no C compiler {cc!r} on the PATH"
        return None
    return cc


def _build(source: str, lib: Path, cc: str, flags: tuple[str, ...]) -> bool:
    """Compile ``source`` into ``lib`` (written under a temporary name, then renamed)."""
    global LAST_ERROR
    try:
        lib.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
            src = Path(tmp) / "functions.c"
            out = Path(tmp) / "functions.so"
            src.write_text(source)
            done = subprocess.run(
                [cc, *flags, str(src), "-o", str(out)],
                capture_output=True,
                text=True,
                timeout=_TIMEOUT,
                check=False,
            )
            if done.returncode != 0 or not out.exists():
                LAST_ERROR = f"{cc} failed: {done.stderr.strip()[-500:]}"
                return False
            os.replace(out, lib)
    except (OSError, subprocess.SubprocessError) as exc:
        LAST_ERROR = f"compiling failed: {exc}"
        return False
    return True


def _source(functions: list[ca.Function]) -> str:
    gen = ca.CodeGenerator("casadi_functions.c", {"with_header": False})
    for f in functions:
        gen.add(f)
    return gen.dump()
