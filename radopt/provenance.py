"""Where a result came from: radopt version, git commit, input-file hashes, seed.

Every summary.json radopt writes carries ``"provenance": provenance(input_files, seed)``, so a
result can be traced to the code and the inputs that made it. A base module: it imports no
layer (the Monte Carlo campaign and every writer call the same function).
"""

from __future__ import annotations

import functools
import hashlib
import subprocess
from collections.abc import Iterable
from pathlib import Path
from typing import Any

__all__ = ["file_sha256", "git_commit", "git_dirty", "provenance", "radopt_version"]


def radopt_version() -> str:
    """The installed radopt version ("0+unknown" from a source tree that is not installed)."""
    from radopt import __version__

    return __version__


def git_commit() -> str | None:
    """The commit (git rev-parse HEAD) of the checkout radopt runs from, or None when radopt
    is not run from a git checkout or git is missing (never raises)."""
    return _git_state()[0]


def git_dirty() -> bool | None:
    """True when the checkout has uncommitted changes to tracked files (None: no checkout)."""
    return _git_state()[1]


@functools.lru_cache(maxsize=1)
def _git_state() -> tuple[str | None, bool | None]:
    here = Path(__file__).resolve().parent
    try:
        head = subprocess.run(
            ["git", "rev-parse", "HEAD"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
        if head.returncode != 0:
            return None, None
        commit = head.stdout.strip()
        # the checkout must be radopt's own (not a repository radopt is installed inside)
        top = subprocess.run(
            ["git", "rev-parse", "--show-toplevel"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
        if top.returncode != 0 or Path(top.stdout.strip()).resolve() != here.parent:
            return None, None
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"],
            cwd=here,
            capture_output=True,
            text=True,
            timeout=5,
            check=False,
        )
        is_dirty = bool(dirty.stdout.strip()) if dirty.returncode == 0 else None
        return (commit or None), (is_dirty if commit else None)
    except (OSError, subprocess.SubprocessError, ValueError):
        return None, None


def file_sha256(path: str | Path) -> str | None:
    """sha256 of a file's bytes (hex), None when it cannot be read."""
    try:
        h = hashlib.sha256()
        with open(path, "rb") as f:
            for chunk in iter(lambda: f.read(1 << 16), b""):
                h.update(chunk)
        return h.hexdigest()
    except OSError:
        return None


def provenance(input_files: Iterable[str | Path | None] = (), seed: Any = None) -> dict:
    """The "provenance" entry of a summary.json.

    input_files: the files the result was made from (problem file, its spacecraft file...;
    None entries and duplicates are skipped); seed: the random seed (None when there is none).
    Returns {"radopt_version", "git_commit" and "git_dirty" (None outside a checkout),
    "input_files": [{"path", "sha256"}], "seed"}.
    """
    files, seen = [], set()
    for p in input_files:
        if p is None or str(p) == "":
            continue
        path = Path(p)
        key = str(path.resolve())
        if key in seen:
            continue
        seen.add(key)
        files.append({"path": str(path), "sha256": file_sha256(path)})
    if seed is not None and hasattr(seed, "item"):
        seed = seed.item()
    return {
        "radopt_version": radopt_version(),
        "git_commit": git_commit(),
        "git_dirty": git_dirty(),
        "input_files": files,
        "seed": seed,
    }
