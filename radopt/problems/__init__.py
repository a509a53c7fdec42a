"""The shipped problem files: spacecraft, trajectory-optimisation, closed-loop and open-loop.

The TOML files sit next to this module (package data, ``spacecraft/`` holds the spacecraft
files). ``resolve_problem`` turns a shipped name such as ``slew_90deg`` into its path (every
CLI command that takes a problem file uses it), ``list_problems`` describes the files and
``copy_problem`` copies one, with the spacecraft file it references, into a folder of yours.
"""

from __future__ import annotations

import re
import shutil
import tomllib
from dataclasses import dataclass
from pathlib import Path

from radopt.errors import InputError

PROBLEMS_DIR = Path(__file__).resolve().parent
"""Folder of the shipped problem files (inside the installed package)."""

DEFAULT_SPACECRAFT_REF = "spacecraft/cubesat_3u.toml"
"""Spacecraft a problem file uses when its [problem] table names none (relative path)."""

KINDS = ("spacecraft", "ocp", "scenario", "open-loop", "design", "campaign")
"""Kinds of problem file, in listing order: which loader reads them."""

# The table that marks each kind (what its loader requires), tested in this order.
_MARKERS = (("maneuver", "ocp"), ("phases", "scenario"), ("schedule", "open-loop"))


@dataclass(frozen=True)
class ProblemInfo:
    """One shipped file: its name (file stem), kind, one-line description and path."""

    name: str
    kind: str
    description: str
    path: Path

    def to_dict(self) -> dict:
        """JSON-ready dictionary (``file`` relative to the shipped folder)."""
        return {
            "name": self.name,
            "kind": self.kind,
            "description": self.description,
            "file": self.path.relative_to(PROBLEMS_DIR).as_posix(),
        }


def _kind(data: dict) -> str:
    if "problem" not in data:
        if "campaign" in data:
            return "campaign"  # radopt.campaign.load_campaign: [campaign] names its scenario
        if "design" in data:
            return "design"  # radopt.design.load_design: [design] names its spacecraft
        return "spacecraft" if "spacecraft" in data else "unknown"
    for table, kind in _MARKERS:
        if table in data:
            return kind
    if "schedule_csv" in data:
        return "open-loop"
    return "unknown"


def _description(text: str) -> str:
    """First sentence of the file's leading comment block."""
    lines = []
    for line in text.splitlines():
        s = line.strip()
        if not s.startswith("#"):
            break
        lines.append(s.lstrip("#").strip())
    joined = " ".join(t for t in lines if t)
    end = re.search(r"\.(\s|$)", joined)
    return joined[: end.start() + 1] if end else joined


def _read(path: Path) -> tuple[dict, str]:
    text = path.read_text(encoding="utf-8")
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path.name}: not valid TOML: {exc}") from None


BASE_DEPTH_MAX = 8
"""Deepest chain of [problem] base files (a longer one is taken for a cycle)."""


def _merged(base: dict, over: dict) -> dict:
    """base with over's tables merged in, table by table; any other value of over (a number,
    a list, an array of tables such as [[faults]]) replaces base's."""
    out = dict(base)
    for k, v in over.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = _merged(out[k], v)
        else:
            out[k] = v
    return out


def _base_path(path: Path, name: str) -> Path:
    beside = path.parent / name
    if beside.is_file():
        return beside
    # a shipped name (looked up by file name: the listing itself reads bases)
    stem = Path(name).stem
    found = sorted(p for p in PROBLEMS_DIR.rglob("*.toml") if p.stem == stem)
    if not found:
        raise InputError(
            f"{path.name}: problem.base: {name!r} is neither a file beside it nor a "
            f"shipped name (radopt problems list)"
        )
    return found[0]


def base_files(path: Path) -> list[Path]:
    """The chain of [problem] base files under a problem file (nearest first), for its
    provenance."""
    out: list[Path] = []
    while len(out) < BASE_DEPTH_MAX:
        data, _ = _read(path)
        pr = data.get("problem")
        if not isinstance(pr, dict) or not isinstance(pr.get("base"), str):
            break
        path = _base_path(path, pr["base"])
        out.append(path)
    return out


def with_base(data: dict, path: Path, depth: int = 0) -> dict:
    """A problem file's data over its [problem] base's: ``base = "hold_srp.toml"`` (a file
    beside this one, or a shipped name) gives every table this file does not set, table by
    table; the base's spacecraft is kept where it is (its path made absolute)."""
    pr = data.get("problem")
    if not isinstance(pr, dict) or "base" not in pr:
        return data
    name = pr["base"]
    if not isinstance(name, str) or not name:
        raise InputError(f"{path.name}: problem.base: expected a file name, got {name!r}")
    if depth >= BASE_DEPTH_MAX:
        raise InputError(
            f"{path.name}: problem.base: more than {BASE_DEPTH_MAX} files deep (a cycle?)"
        )
    bpath = _base_path(path, name)
    bdata, _ = _read(bpath)
    bdata = with_base(bdata, bpath, depth + 1)
    bpr = bdata.get("problem")
    if isinstance(bpr, dict):
        sc = bpr.get("spacecraft", DEFAULT_SPACECRAFT_REF)
        if isinstance(sc, str) and (bpath.parent / sc).is_file():
            bpr["spacecraft"] = str((bpath.parent / sc).resolve())
    merged = _merged(bdata, data)
    merged["problem"] = {k: v for k, v in merged["problem"].items() if k != "base"}
    return merged


def list_problems() -> list[ProblemInfo]:
    """Every shipped file, spacecraft first, then by kind and name."""
    out = []
    for path in sorted(PROBLEMS_DIR.rglob("*.toml")):
        data, text = _read(path)
        data = with_base(data, path)
        out.append(ProblemInfo(path.stem, _kind(data), _description(text), path))
    order = {k: i for i, k in enumerate(KINDS)}
    return sorted(out, key=lambda p: (order.get(p.kind, len(KINDS)), p.name))


def _shipped(kind: str | None) -> dict[str, ProblemInfo]:
    return {p.name: p for p in list_problems() if kind is None or p.kind == kind}


def _lookup(name: str, kind: str | None) -> ProblemInfo:
    """The shipped file called `name` (stem, ``.toml`` optional) of `kind` (any if None)."""
    if kind is not None and kind not in KINDS:
        raise InputError(f"kind must be one of {', '.join(KINDS)}, got {kind!r}")
    stem = name.removesuffix(".toml")
    every = _shipped(None)
    wanted = _shipped(kind)
    what = f"{kind} file" if kind else "file"
    names = ", ".join(wanted) or "none"
    if stem in every and stem not in wanted:
        use = _KIND_USE.get(every[stem].kind)
        hint = f" (this is {use[0]}: {use[1]})" if use else ""
        raise InputError(
            f"{name!r} is a shipped {every[stem].kind} file, not a {kind} file{hint}; "
            f"shipped {what}s: {names}"
        )
    if stem not in wanted:
        raise InputError(
            f"{name!r}: no such file and no shipped {what} of that name; shipped: {names}"
        )
    return wanted[stem]


def resolve_problem(name_or_path: str | Path, *, kind: str | None = None) -> Path:
    """Path of a problem file given as an existing path or as a shipped name (``slew_90deg``).

    An existing file wins over a shipped name. `kind` (one of KINDS) restricts the shipped names
    accepted; the error when nothing matches lists the shipped names of that kind.
    """
    path = Path(name_or_path)
    if path.is_file():
        _check_kind(path, kind)
        return path
    if path.parent != Path(".") or path.suffix not in ("", ".toml"):
        raise InputError(f"{path}: file not found")
    return _lookup(path.name, kind).path


_KIND_USE = {
    "spacecraft": ("a spacecraft file", "pass it as --spacecraft or name it in [problem]"),
    "ocp": ("a slew / spin-up optimisation problem", "use radopt solve"),
    "scenario": ("a closed-loop scenario", "use radopt mpc (or compare-controllers)"),
    "open-loop": ("an open-loop command schedule", "use radopt simulate"),
    "design": ("an actuator design problem", "use radopt design"),
    "campaign": ("a Monte Carlo campaign", "use radopt campaign"),
}


def _check_kind(path: Path, kind: str | None) -> None:
    """Raise InputError naming the command that reads path when it is a file of another kind
    than the one wanted (a file that cannot be read or classified is left to its loader)."""
    if kind is None:
        return
    try:
        found = _kind(tomllib.loads(path.read_text(encoding="utf-8")))
    except (OSError, UnicodeError, tomllib.TOMLDecodeError):
        return
    if found == kind or found not in _KIND_USE or kind not in _KIND_USE:
        return
    what, use = _KIND_USE[found]
    raise InputError(f"{path.name}: this is {what}, not {_KIND_USE[kind][0]}: {use}")


def _spacecraft_ref(info: ProblemInfo) -> Path | None:
    """Shipped spacecraft file a problem references (None for a spacecraft file)."""
    if info.kind == "spacecraft":
        return None
    data, _ = _read(info.path)
    table = data.get("design", {}) if info.kind == "design" else data.get("problem", {})
    ref = table.get("spacecraft", DEFAULT_SPACECRAFT_REF)
    src = (PROBLEMS_DIR / str(ref)).resolve()
    if not src.is_file() or not src.is_relative_to(PROBLEMS_DIR):
        raise InputError(f"{info.path.name}: problem.spacecraft: {ref!r} is not a shipped file")
    return src


def copy_problem(name: str, dest_dir: str | Path, *, overwrite: bool = False) -> list[Path]:
    """Copy shipped file `name` and the spacecraft file it references into dest_dir.

    The copy keeps the shipped layout (spacecraft files under ``spacecraft/``), so it loads from
    dest_dir with no edit. An existing different file is kept unless overwrite; returns the
    paths written or already identical.
    """
    info = _lookup(name, None)
    dest = Path(dest_dir)
    sources = [info.path]
    if info.kind == "campaign":  # the campaign's scenario, then the scenario's spacecraft
        data, _ = _read(info.path)
        scen = (PROBLEMS_DIR / str(data.get("campaign", {}).get("scenario", ""))).resolve()
        if not scen.is_file() or not scen.is_relative_to(PROBLEMS_DIR):
            raise InputError(f"{info.path.name}: campaign.scenario is not a shipped file")
        info = _lookup(scen.stem, "scenario")
        sources.append(info.path)
    ref = _spacecraft_ref(info)
    if ref is not None:
        sources.append(ref)
    targets = [dest / src.relative_to(PROBLEMS_DIR) for src in sources]
    for src, dst in zip(sources, targets, strict=True):
        if dst.exists() and not overwrite and dst.read_bytes() != src.read_bytes():
            raise InputError(f"{dst}: already exists and differs from the shipped file")
    for src, dst in zip(sources, targets, strict=True):
        dst.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(src, dst)
    return targets


__all__ = [
    "DEFAULT_SPACECRAFT_REF",
    "KINDS",
    "PROBLEMS_DIR",
    "ProblemInfo",
    "copy_problem",
    "list_problems",
    "resolve_problem",
]
