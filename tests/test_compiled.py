"""radopt.compiled: CasADi functions built by the system compiler, cached by a hash.

A small function (a quadratic and its Jacobian, ~0.3 s to compile) checks the library against
CasADi's virtual machine, the cache hit, and every way the build can fail without raising:
no compiler, a failing compiler, an unwritable cache, a corrupt cached library; and that the
key separates platforms and leaves nothing but the library behind.
"""

import os
import subprocess
import sys
from pathlib import Path

import casadi as ca
import numpy as np
import pytest

import radopt.compiled as compiled
from radopt.compiled import (
    cache_dir,
    compile_functions,
    find_compiler,
    generated_source,
    library_path,
)

needs_cc = pytest.mark.skipif(find_compiler()[0] is None, reason="no C compiler")


def _f() -> ca.Function:
    x = ca.SX.sym("x", 3)
    y = ca.vertcat(x[0] * x[1] + ca.sin(x[2]), x[2] ** 2 - 3.0 * x[0])
    return ca.Function("radopt_test_quad", [x], [y, ca.jacobian(y, x)])


@pytest.fixture
def cache(tmp_path, monkeypatch) -> Path:
    monkeypatch.setenv("RADOPT_CACHE", str(tmp_path / "cache"))
    return tmp_path / "cache" / "test"


def _same_as_vm(fc: ca.Function) -> None:
    f = _f()
    x = np.array([0.3, -1.2, 2.0])
    for a, b in zip(f(x), fc(x), strict=True):
        assert np.array_equal(np.asarray(a), np.asarray(b))


@needs_cc
def test_compiles_equals_the_vm_and_is_cached(cache):
    a = compile_functions([_f()], "radopt_test_quad", "test")
    assert a.functions is not None and not a.cached and a.note == ""
    _same_as_vm(a.functions[0])
    # the cache holds the library and its checksum only: no C source, no temporary file or
    # build folder
    assert sorted(p.name for p in cache.iterdir()) == [a.library.name, a.library.name + ".sha256"]
    b = compile_functions([_f()], "radopt_test_quad", "test")
    assert b.cached and b.library == a.library
    _same_as_vm(b.functions[0])


@needs_cc
def test_corrupt_cached_library_is_rebuilt(cache):
    # e.g. a copy cut short, or a library written by another build of CasADi: put in place
    # before anything loads it (a process that has loaded a path keeps its first library)
    lib = library_path(generated_source([_f()], "radopt_test_quad"), "radopt_test_quad", "test")
    lib.parent.mkdir(parents=True)
    lib.write_bytes(b"not a shared library")
    b = compile_functions([_f()], "radopt_test_quad", "test")
    assert b.functions is not None and not b.cached and b.library == lib
    _same_as_vm(b.functions[0])


@needs_cc
def test_platform_is_part_of_the_key(cache, monkeypatch):
    a = compile_functions([_f()], "radopt_test_quad", "test")
    monkeypatch.setattr(compiled.platform, "machine", lambda: "some-other-cpu")
    b = compile_functions([_f()], "radopt_test_quad", "test")
    assert b.library != a.library and not b.cached  # never loads another machine's library


def test_missing_or_failing_compiler_is_a_note(cache, monkeypatch, tmp_path):
    monkeypatch.setenv("CC", str(tmp_path / "no-such-cc"))
    r = compile_functions([_f()], "radopt_test_quad", "test")
    assert r.functions is None and r.library is None and "no C compiler" in r.note
    false = tmp_path / "failing-cc"
    false.write_text("#!/bin/sh\necho 'cc: fatal error: out of memory' >&2\nexit 1\n")
    false.chmod(0o755)
    monkeypatch.setenv("CC", str(false))
    r = compile_functions([_f()], "radopt_test_quad", "test")
    assert r.functions is None and "failed: cc: fatal error: out of memory" in r.note
    assert not cache.exists() or not list(cache.glob("*.so"))
    assert not cache.exists() or not list(cache.iterdir())  # no source or build left behind


@needs_cc
def test_unwritable_cache_is_a_note(tmp_path, monkeypatch):
    blocker = tmp_path / "a-file"
    blocker.write_text("")
    monkeypatch.setenv("RADOPT_CACHE", str(blocker))  # its "test" folder cannot be made
    r = compile_functions([_f()], "radopt_test_quad", "test")
    assert r.functions is None and "cannot write the compile cache" in r.note


def test_cache_dir_without_a_home(monkeypatch):
    monkeypatch.delenv("RADOPT_CACHE", raising=False)
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)

    def no_home():
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.setattr(compiled.Path, "home", staticmethod(no_home))
    d = cache_dir("nmpc")
    assert d.parts[-2:] == ("radopt", "nmpc") and d.is_absolute()
    monkeypatch.setenv("XDG_CACHE_HOME", "/x/cache")
    assert cache_dir("ocp") == Path("/x/cache/radopt/ocp")
    monkeypatch.setenv("RADOPT_CACHE", "/y")
    assert cache_dir("ocp") == Path("/y/ocp")


_CHILD = """
import logging, sys
logging.basicConfig(level=logging.WARNING)
import numpy as np, casadi as ca
sys.path.insert(0, {tests!r})
from test_compiled import _f
from radopt.compiled import compile_functions
c = compile_functions([_f()], "radopt_test_quad", "test")
x = np.array([0.3, -1.2, 2.0])
same = all(np.array_equal(np.asarray(a), np.asarray(b)) for a, b in zip(_f()(x), c.functions[0](x)))
print("cached" if c.cached else "built", "same" if same else "differs")
"""


def _in_child(cache: Path) -> subprocess.CompletedProcess:
    """compile_functions in a fresh process (a process keeps the first library it loaded from
    a path, so a damaged file must meet a process that never mapped it)."""
    env = {**os.environ, "RADOPT_CACHE": str(cache.parent)}
    code = _CHILD.format(tests=str(Path(__file__).parent))
    return subprocess.run(
        [sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=600
    )


def _damage(kind: str, lib: Path, other: Path) -> None:
    data = lib.read_bytes()
    if kind == "truncated_1000":
        lib.write_bytes(data[:1000])
    elif kind == "truncated_half":
        lib.write_bytes(data[: len(data) // 2])
    elif kind == "empty":
        lib.write_bytes(b"")
    elif kind == "zero_filled":
        lib.write_bytes(bytes(len(data)))
    elif kind == "foreign_with_its_checksum":  # another library and its checksum copied over
        lib.write_bytes(other.read_bytes())
        compiled.checksum_path(lib).write_bytes(compiled.checksum_path(other).read_bytes())
    elif kind == "no_checksum":  # a cache written before checksums: verified by a rebuild
        compiled.checksum_path(lib).unlink()


@needs_cc
@pytest.mark.parametrize(
    "kind",
    [
        "truncated_1000",
        "truncated_half",
        "empty",
        "zero_filled",
        "foreign_with_its_checksum",
        "no_checksum",
    ],
)
def test_a_damaged_cached_library_is_rebuilt_never_loaded(tmp_path, kind):
    """A library cut to 1 000 bytes or to half killed `radopt mpc` with SIGBUS (exit 135, no
    message) every time; now each kind of damage is found before the library is mapped, the
    library is rebuilt once with a warning, and the process lives (exit 0, the VM's values)."""
    cache = tmp_path / "cache" / "test"
    first = _in_child(cache)
    assert first.returncode == 0 and first.stdout.split() == ["built", "same"], first.stderr
    lib = next(cache.glob("radopt_test_quad_*.so"))
    other = cache / "radopt_other.so"
    if kind == "foreign_with_its_checksum":
        x = ca.SX.sym("x")
        c = compile_functions([ca.Function("radopt_other", [x], [2 * x])], "radopt_other", "test")
        other = c.library
    _damage(kind, lib, other)
    # a foreign library with its own checksum passes the check (only loading it fails, and
    # is caught); every other kind is found before any load
    assert (compiled.library_damage(lib) is None) == (kind == "foreign_with_its_checksum")
    again = _in_child(cache)
    assert again.returncode == 0, (again.returncode, again.stderr[-2000:])
    assert again.stdout.split() == ["built", "same"], again.stderr
    assert "rebuilding it" in again.stderr
    assert compiled.library_damage(lib) is None  # whole again, with its checksum
    third = _in_child(cache)
    assert third.stdout.split() == ["cached", "same"] and "rebuilding" not in third.stderr
