"""CasADi functions compiled to C by the system compiler, cached on disk by a hash of the source.

`compile_functions` generates one C file for a set of SX functions, compiles it into a shared
library (once: the file name carries a hash of the source, the flags and the CasADi version, so
a changed model compiles again and an unchanged one loads the library an earlier run left) and
loads the functions back with `casadi.external`. Without a usable compiler it returns the reason
instead, and the caller keeps the interpreted functions.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

DEFAULT_FLAGS = ("-O1",)
"""Optimisation flags: -O1 runs the generated straight-line code at about the speed of -O2 and
compiles several times faster."""


def cache_dir(kind: str = "nmpc") -> Path:
    """Where compiled libraries of one kind ("nmpc", "ocp") are kept: $RADOPT_CACHE/<kind>,
    else the user's cache directory ($XDG_CACHE_HOME or ~/.cache)/radopt/<kind>."""
    env = os.environ.get("RADOPT_CACHE")
    base = Path(env) if env else Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache")
    return (base if env else base / "radopt") / kind


def find_compiler() -> tuple[str | None, str]:
    """The C compiler to use and, when there is none, why: $CC if set (it must exist), else
    gcc or cc on the PATH."""
    env = os.environ.get("CC")
    if env:
        found = shutil.which(env)
        return (found, "") if found else (None, f"no C compiler: CC={env!r} is not an executable")
    for name in ("gcc", "cc"):
        found = shutil.which(name)
        if found:
            return found, ""
    return None, "no C compiler found (gcc or cc on the PATH, or $CC)"


@dataclass(frozen=True)
class Compiled:
    """Outcome of `compile_functions`: the loaded functions (None when not compiled) and why.

    compile_time_s is the code generation and compiler time of this call, s (about 0 when the
    library came from the cache).
    """

    functions: tuple[ca.Function, ...] | None
    library: Path | None
    cached: bool
    compile_time_s: float
    note: str = ""


def compile_functions(
    fs: list[ca.Function], name: str, kind: str, flags: tuple[str, ...] = DEFAULT_FLAGS
) -> Compiled:
    """fs compiled into one shared library <cache>/<name>_<hash>.so and loaded back (by name).

    The hash covers the generated source, the flags and the CasADi version. A compiler error or
    a missing compiler gives Compiled(functions=None, note=<why>); nothing is raised.
    """
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as tmp:
        c_name = f"{name}.c"
        cg = ca.CodeGenerator(c_name, {"with_header": False})
        for f in fs:
            cg.add(f)
        cg.generate(tmp + os.sep)
        src = Path(tmp, c_name).read_text()
    key = hashlib.sha256("\n".join([src, *flags, ca.__version__]).encode()).hexdigest()[:16]
    d = cache_dir(kind)
    lib = d / f"{name}_{key}.so"
    cached = lib.is_file()
    if not cached:
        cc, why = find_compiler()
        if cc is None:
            return Compiled(None, None, False, time.perf_counter() - t0, why)
        d.mkdir(parents=True, exist_ok=True)
        c_file = d / f"{name}_{key}.c"
        c_file.write_text(src)
        tmp_lib = lib.with_suffix(f".{os.getpid()}.tmp")
        try:
            r = subprocess.run(
                [cc, *flags, "-fPIC", "-shared", str(c_file), "-o", str(tmp_lib), "-lm"],
                capture_output=True,
                text=True,
                check=False,
            )
        except OSError as exc:  # the compiler vanished or cannot run
            return Compiled(None, None, False, time.perf_counter() - t0, f"{cc}: {exc}")
        if r.returncode != 0:
            first = (r.stderr.strip().splitlines() or ["no message"])[0]
            return Compiled(None, None, False, time.perf_counter() - t0, f"{cc} failed: {first}")
        os.replace(tmp_lib, lib)  # atomic: a concurrent run sees the whole library or none
        c_file.unlink(missing_ok=True)  # megabytes, regenerated from the functions if needed
    loaded = tuple(ca.external(f.name(), str(lib)) for f in fs)
    return Compiled(loaded, lib, cached, time.perf_counter() - t0)


@dataclass(frozen=True)
class CompiledFunction:
    """One function through `compile_casadi`: the loaded one (None when not compiled), its
    library, why not (note) and the code generation plus compiler time, s (compile_s)."""

    function: ca.Function | None
    library: Path | None
    note: str
    compile_s: float
    cached: bool = False


def compile_casadi(f: ca.Function, flags: tuple[str, ...] = DEFAULT_FLAGS) -> CompiledFunction:
    """f alone compiled (cached under cache_dir("nmpc")); see `compile_functions`."""
    c = compile_functions([f], f.name(), "nmpc", flags)
    fun = c.functions[0] if c.functions else None
    return CompiledFunction(fun, c.library, c.note, c.compile_time_s, c.cached)


def compile_function(f: ca.Function, flags: tuple[str, ...] = DEFAULT_FLAGS) -> ca.Function | None:
    """f compiled to C by the system compiler (cached by the source's hash); None without one."""
    return compile_casadi(f, flags).function


__all__ = [
    "Compiled",
    "CompiledFunction",
    "cache_dir",
    "compile_casadi",
    "compile_function",
    "compile_functions",
    "find_compiler",
]
