"""CasADi functions compiled to C by the system compiler, cached on disk by a hash of the source.

`compile_functions` generates one C file for a set of SX functions, compiles it into a shared
library (once: the file name carries a hash of the source, the flags and the CasADi version, so
a changed model compiles again and an unchanged one loads the library an earlier run left) and
loads the functions back with `casadi.external`. Without a usable compiler it returns the reason
instead, and the caller keeps the interpreted functions.

Every library is written with its size and SHA-256 beside it (``<lib>.sha256``) and verified
before it is loaded: a library cut short, emptied, zero-filled or replaced (or one without
its checksum, from an older cache) is never mapped into the process (a truncated shared
object kills it with SIGBUS on load, beyond any exception handler); it is rebuilt once, with
a warning.
"""

from __future__ import annotations

import hashlib
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import casadi as ca

from radopt.log import logger

DEFAULT_FLAGS = ("-O1",)
"""Optimisation flags: -O1 runs the generated straight-line code at about the speed of -O2 and
compiles several times faster."""


def cache_dir(kind: str = "nmpc") -> Path:
    """Where compiled libraries of one kind ("nmpc", "ocp") are kept: $RADOPT_CACHE/<kind>,
    else the user's cache directory ($XDG_CACHE_HOME or ~/.cache)/radopt/<kind>; without any
    of these (no home directory), a radopt folder in the system's temporary directory."""
    env = os.environ.get("RADOPT_CACHE")
    if env:
        return Path(env) / kind
    xdg = os.environ.get("XDG_CACHE_HOME")
    try:
        base = Path(xdg) if xdg else Path.home() / ".cache"
    except RuntimeError:  # no HOME and no password entry
        base = Path(tempfile.gettempdir())
    return base / "radopt" / kind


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

    The hash covers the generated source, the flags, the CasADi version and the platform (a
    cache shared between machines never loads another architecture's library). A missing or
    failing compiler, an unwritable cache or a library that does not load (a corrupt file is
    deleted and built once more) give Compiled(functions=None, note=<why>); nothing is raised.
    """
    t0 = time.perf_counter()
    src = generated_source(fs, name)
    lib = library_path(src, name, kind, flags)

    def failed(why: str) -> Compiled:
        return Compiled(None, None, False, time.perf_counter() - t0, why)

    if lib.is_file():
        damage = library_damage(lib)
        if damage is None:
            loaded, _ = _load(fs, lib)
            if loaded is not None:
                return Compiled(loaded, lib, True, time.perf_counter() - t0)
            damage = "it does not load"
        # truncated, corrupt or foreign: never loaded, built once more (replacing it)
        logger.warning("compile cache: %s %s; rebuilding it", lib, damage)
        lib.unlink(missing_ok=True)
    why = _build(src, name, lib, flags)
    if why:
        return failed(why)
    loaded, why = _load(fs, lib)
    if loaded is None:
        lib.unlink(missing_ok=True)
        return failed(f"the compiled library {lib} does not load: {why}")
    return Compiled(loaded, lib, False, time.perf_counter() - t0)


def checksum_path(lib: Path) -> Path:
    """Where a library's size and SHA-256 are kept: <lib>.sha256."""
    return lib.with_name(lib.name + ".sha256")


def _digest(data: bytes) -> str:
    return f"{len(data)} {hashlib.sha256(data).hexdigest()}"


def library_damage(lib: Path) -> str | None:
    """Why the cached library may not be loaded (None: it is whole): its checksum file is
    missing or unreadable, or its size or SHA-256 differ from the ones written at build."""
    try:
        want = checksum_path(lib).read_text().strip()
    except (OSError, UnicodeDecodeError):
        return "has no checksum (written by an older radopt, or cut short)"
    try:
        data = lib.read_bytes()
    except OSError as exc:
        return f"cannot be read ({exc.strerror or exc})"
    got = _digest(data)
    if got != want:
        size = want.split(" ")[0]
        return f"is damaged ({len(data)} bytes, {size} written, or another checksum)"
    return None


def _load(fs: list[ca.Function], lib: Path) -> tuple[tuple[ca.Function, ...] | None, str]:
    """fs loaded from lib, or None and the loader's first line."""
    try:
        return tuple(ca.external(f.name(), str(lib)) for f in fs), ""
    except RuntimeError as exc:
        return None, _first_line(str(exc), type(exc).__name__)


def generated_source(fs: list[ca.Function], name: str) -> str:
    """The C source CasADi generates for fs in one file <name>.c."""
    with tempfile.TemporaryDirectory() as tmp:
        c_name = f"{name}.c"
        cg = ca.CodeGenerator(c_name, {"with_header": False})
        for f in fs:
            cg.add(f)
        cg.generate(tmp + os.sep)
        return Path(tmp, c_name).read_text()


def library_path(src: str, name: str, kind: str, flags: tuple[str, ...] = DEFAULT_FLAGS) -> Path:
    """Where the library of src is cached: <cache_dir(kind)>/<name>_<hash>.so, the hash over the
    source, the flags, the CasADi version and the platform."""
    tag = [src, *flags, ca.__version__, sys.platform, platform.machine()]
    key = hashlib.sha256("\n".join(tag).encode()).hexdigest()[:16]
    return cache_dir(kind) / f"{name}_{key}.so"


def _first_line(text: str, default: str) -> str:
    lines = text.strip().splitlines()
    return lines[0] if lines else default


def _build(src: str, name: str, lib: Path, flags: tuple[str, ...]) -> str:
    """Compile src into lib; "" on success, else why not. The compiler works in a private
    temporary directory and the library is moved into place atomically, so concurrent builds
    of one library (campaign workers on a cold cache) neither clash nor see a partial file."""
    cc, why = find_compiler()
    if cc is None:
        return why
    try:
        lib.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=lib.parent, prefix=".build-") as tmp:
            c_file = Path(tmp, f"{name}.c")
            c_file.write_text(src)
            out = Path(tmp, lib.name)
            try:
                r = subprocess.run(
                    [cc, *flags, "-fPIC", "-shared", str(c_file), "-o", str(out), "-lm"],
                    capture_output=True,
                    text=True,
                    check=False,
                )
            except OSError as exc:  # the compiler vanished or cannot run
                return f"{cc}: {exc}"
            if r.returncode != 0:
                return f"{cc} failed: {_first_line(r.stderr, 'no message')}"
            check = Path(tmp, checksum_path(lib).name)
            check.write_text(_digest(out.read_bytes()) + "\n")
            # the checksum first: a run that sees the new library also sees its checksum
            os.replace(check, checksum_path(lib))
            os.replace(out, lib)  # atomic: a concurrent run sees the whole library or none
    except OSError as exc:  # the cache cannot be written (read-only, full, no permission)
        return f"cannot write the compile cache {lib.parent}: {exc}"
    return ""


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
    "checksum_path",
    "compile_casadi",
    "compile_function",
    "compile_functions",
    "find_compiler",
    "generated_source",
    "library_damage",
    "library_path",
]
