"""Typed reading of TOML tables that names the file and key path in every error."""

from __future__ import annotations

import tomllib
from pathlib import Path
from typing import Any

import numpy as np

from radopt.errors import InputError


def read_toml(path: str | Path) -> tuple[dict, str]:
    """Parse a TOML file; (data, file name). Missing or malformed files raise InputError."""
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            return tomllib.load(fh), path.name
    except FileNotFoundError:
        raise InputError(f"{path}: file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path.name}: not valid TOML: {exc}") from None


class TomlReader:
    """Typed access to a TOML table that reports file and key path on error."""

    def __init__(self, fname: str, data: dict, path: str = "") -> None:
        self.fname, self.data, self.path = fname, data, path

    def _key(self, key: str) -> str:
        return f"{self.path}.{key}" if self.path else key

    def fail(self, key: str, msg: str) -> InputError:
        return InputError(f"{self.fname}: {self._key(key)}: {msg}")

    def has(self, key: str) -> bool:
        return key in self.data

    def sub(self, key: str, required: bool = True) -> TomlReader:
        val = self.data.get(key, None if required else {})
        if val is None:
            raise self.fail(key, "missing table")
        if not isinstance(val, dict):
            raise self.fail(key, f"expected a table, got {type(val).__name__}")
        return TomlReader(self.fname, val, self._key(key))

    def items(self, key: str) -> list[TomlReader]:
        val = self.data.get(key)
        if not isinstance(val, list) or not val:
            raise self.fail(key, "expected a non-empty array of tables")
        out = []
        for i, v in enumerate(val):
            if not isinstance(v, dict):
                raise InputError(f"{self.fname}: {self._key(key)}[{i}]: expected a table")
            out.append(TomlReader(self.fname, v, f"{self._key(key)}[{i}]"))
        return out

    def number(
        self,
        key: str,
        default: float | None = None,
        *,
        positive: bool = False,
        lo: float | None = None,
        hi: float | None = None,
    ) -> float:
        if key not in self.data:
            if default is None:
                raise self.fail(key, "missing")
            return float(default)
        val = self.data[key]
        if isinstance(val, bool) or not isinstance(val, int | float):
            raise self.fail(key, f"expected a number, got {val!r}")
        val = float(val)
        if not np.isfinite(val):
            raise self.fail(key, f"must be finite, got {val!r}")
        if positive and val <= 0:
            raise self.fail(key, f"must be > 0, got {val!r}")
        if lo is not None and val < lo:
            raise self.fail(key, f"must be >= {lo:g}, got {val!r}")
        if hi is not None and val > hi:
            raise self.fail(key, f"must be <= {hi:g}, got {val!r}")
        return val

    def vector(self, key: str, n: int, default: Any = None) -> np.ndarray:
        if key not in self.data:
            if default is None:
                raise self.fail(key, "missing")
            return np.asarray(default, dtype=float)
        val = self.data[key]
        try:
            arr = np.asarray(val, dtype=float)
        except (TypeError, ValueError):
            raise self.fail(key, f"expected {n} numbers, got {val!r}") from None
        if arr.shape != (n,):
            raise self.fail(key, f"expected {n} numbers, got {val!r}")
        if not np.all(np.isfinite(arr)):
            raise self.fail(key, f"must be finite, got {val!r}")
        return arr

    def string(self, key: str, default: str | None = None) -> str:
        val = self.data.get(key, default)
        if not isinstance(val, str):
            raise self.fail(key, f"expected a string, got {val!r}")
        return val

    def boolean(self, key: str, default: bool) -> bool:
        val = self.data.get(key, default)
        if not isinstance(val, bool):
            raise self.fail(key, f"expected true or false, got {val!r}")
        return val

    def choice(self, key: str, options: tuple[str, ...], default: str) -> str:
        val = self.string(key, default)
        if val not in options:
            raise self.fail(key, f"must be one of {', '.join(options)}, got {val!r}")
        return val

    def unknown_keys(self, allowed: set[str]) -> None:
        """Raise on keys not in allowed (catches typos in problem files)."""
        extra = sorted(set(self.data) - allowed)
        if extra:
            raise self.fail(extra[0], f"unknown key; allowed: {', '.join(sorted(allowed))}")
