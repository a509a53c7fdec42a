"""Layers stay one-way (import-linter contracts in pyproject.toml) and the public API type-checks.

Both run the same commands as `make lint`, so CI keeps the contracts even without `make lint`.
"""

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parent.parent
BIN = Path(sys.executable).parent


def _tool(name: str) -> str:
    path = BIN / name
    if path.exists():
        return str(path)
    found = shutil.which(name)
    if found is None:
        pytest.fail(f"{name} not installed: install the dev extras (pip install -e '.[dev]')")
    return found


def test_import_contracts_hold():
    proc = subprocess.run(
        [_tool("lint-imports"), "--no-cache", "--no-logo"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=120,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr
    assert "0 broken" in proc.stdout, proc.stdout


def test_contracts_name_every_layer():
    # a layer renamed or dropped from the contracts would silently stop being checked
    import tomllib

    cfg = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]
    layers = next(c for c in cfg["contracts"] if c["type"] == "layers")["layers"]
    named = {m.strip() for layer in layers for m in layer.split("|")}
    packages = {
        f"radopt.{p.name}" for p in (ROOT / "radopt").iterdir() if (p / "__init__.py").exists()
    }
    base = {"radopt.plotting", "radopt.problems", "radopt.pointing"}  # the "base modules"
    assert packages - base <= named, packages - base - named


def test_public_api_type_checks(tmp_path):
    # mypy on radopt/__init__.py and the entry points' modules ([tool.mypy] files), ~10 s cold
    proc = subprocess.run(
        [_tool("mypy"), "--cache-dir", str(tmp_path / "mypy_cache")],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert proc.returncode == 0, proc.stdout + proc.stderr


# --- imports: no circles, few imports inside functions ------------------------------------------

import ast  # noqa: E402


def _modules() -> dict[str, Path]:
    out = {}
    for p in (ROOT / "radopt").rglob("*.py"):
        parts = list(p.relative_to(ROOT).with_suffix("").parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = p
    return out


def _imports(mods: dict[str, Path], name: str, *, in_functions: bool):
    """(imported radopt module, line, inside a function) of a module's imports, outside
    `if TYPE_CHECKING:`; with in_functions False, the module-level ones only."""
    path = mods[name]
    is_pkg = path.name == "__init__.py"
    out = []

    def target(node: ast.ImportFrom) -> str | None:
        if not node.level:
            return node.module
        base = name.split(".") if is_pkg else name.split(".")[:-1]
        base = base[: len(base) - (node.level - 1)]
        return ".".join(base + ([node.module] if node.module else []))

    def visit(node, infunc: bool) -> None:
        for ch in ast.iter_child_nodes(node):
            if isinstance(ch, ast.If) and "TYPE_CHECKING" in ast.unparse(ch.test):
                continue
            f = infunc or isinstance(ch, ast.FunctionDef | ast.AsyncFunctionDef)
            if isinstance(ch, ast.ImportFrom):
                m = target(ch)
                if m and m.split(".")[0] == "radopt":
                    for a in ch.names:
                        full = f"{m}.{a.name}"
                        out.append((full if full in mods else m, ch.lineno, f))
            elif isinstance(ch, ast.Import):
                out.extend((a.name, ch.lineno, f) for a in ch.names if a.name.startswith("radopt"))
            if f and not in_functions:
                continue
            visit(ch, f)

    visit(ast.parse(path.read_text()), False)
    return [(m, ln, f) for m, ln, f in out if m in mods and m != name]


def _cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on.add(v)
        for w in graph[v]:
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in graph:
        if v not in index:
            visit(v)
    return out


def test_cycle_finder_finds_a_circle():
    # the finder itself: a -> b -> c -> a is one circle, d -> a none
    g = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert _cycles(g) == [["a", "b", "c"]]


def test_no_import_cycle_between_modules():
    """No circle of imports: neither at module level nor through imports inside functions
    (mpc.plots <-> mpc.runner and campaign apply -> draws -> spec -> apply once were)."""
    mods = _modules()
    for in_functions in (False, True):
        graph = {
            m: {t for t, _, f in _imports(mods, m, in_functions=True) if in_functions or not f}
            for m in mods
        }
        assert _cycles(graph) == [], ("with" if in_functions else "without") + " local imports"


LOCAL_IMPORTS_MAX = 45
"""Most radopt imports inside function bodies (165 before issue 23; 19 after)."""


def _allowed_inside_a_function(module: str, target: str) -> bool:
    """Where an import inside a function is the right place: each keeps something heavy or
    optional off the import of a module that does not always need it."""
    return (
        # figures: matplotlib loads only when a figure is drawn
        target.rsplit(".", 1)[-1] == "plots"
        or target.startswith("radopt.plotting")
        # the allocation backends (cvxpy, OSQP, Clarabel, DAQP) are optional and load on use
        or (module == "radopt.allocation.registry" and target.endswith("_backend"))
        # listing the controllers (the parser, a campaign file's check) builds none of them
        or (module == "radopt.mpc.registry" and target.startswith("radopt.mpc."))
        # the parser (radopt --help) imports the scenario module; the allocators load on use
        or (module == "radopt.mpc.scenario" and target == "radopt.allocation")
        # radopt/__init__ imports the provenance helpers' users: the version is read late
        or (module == "radopt.provenance" and target == "radopt")
    )


def test_imports_inside_functions_are_few_and_each_has_its_reason():
    mods = _modules()
    local = [(m, t, ln) for m in mods for t, ln, f in _imports(mods, m, in_functions=True) if f]
    bad = [x for x in local if not _allowed_inside_a_function(x[0], x[1])]
    assert bad == [], "move these to the module's top (or say why not here): " + repr(bad)
    assert len(local) <= LOCAL_IMPORTS_MAX, len(local)
