"""Typed reading of TOML tables that names the file and key path in every error.

Each loader keeps its keys' accepted ranges in one table of `Key` entries (``KEYS`` in
radopt.spacecraft.loader, radopt.scenario, radopt.ocp.problem, radopt.mpc.scenario and
radopt.dynamics.open_loop) and reads through `TomlReader.key`; docs/keys.md is generated from
those tables (docs/make_keys.py, checked by tests/test_input_validation.py).

Integers: an integer key takes a TOML integer or a float that is exactly integral
(``intervals = 40.0`` is 40); ``2.7`` is an error, never truncated. Booleans are not numbers.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from radopt.errors import InputError


def read_toml(path: str | Path, what: str = "file") -> tuple[dict, str]:
    """Parse a TOML file; (data, file name). Missing, unreadable, non-UTF-8 (binary, UTF-16)
    or malformed files raise InputError naming the file (`what` names the kind if missing)."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        raise InputError(f"{path}: {what} not found") from None
    except IsADirectoryError:
        raise InputError(f"{path}: is a folder, not a TOML file") from None
    except OSError as exc:
        raise InputError(f"{path}: cannot read: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"{path.name}: not a UTF-8 TOML file") from None
    if "\0" in text:
        raise InputError(f"{path.name}: not a UTF-8 TOML file (contains NUL bytes)")
    try:
        return tomllib.loads(text), path.name
    except tomllib.TOMLDecodeError as exc:
        raise InputError(f"{path.name}: not valid TOML: {exc}") from None


def _g(x: float) -> str:
    return f"{x:g}"


@dataclass(frozen=True)
class Key:
    """One key of a problem file: kind, accepted range, unit, meaning and default.

    kind: "number", "integer", "vector" (n numbers, each in range; n None: 1 to 100),
    "boolean", "string", "choice" (one of options) or "table". lo/hi bound numbers (lo
    excluded if lo_open); default is the value used when the key is absent (None: required;
    a string for a number describes a default taken from elsewhere, e.g. "the
    spacecraft's", which the caller passes). `ceiling` marks a resource limit (steps,
    horizon, intervals, ...).
    """

    kind: str
    meaning: str
    unit: str = ""
    lo: float | None = None
    hi: float | None = None
    default: Any = None
    lo_open: bool = False
    n: int | None = None
    options: tuple[str, ...] = ()
    ceiling: bool = False
    doc_default: str = ""  # the default as the docs state it, when it is not a plain value

    def range_text(self) -> str:
        """Accepted values as text, e.g. ``(0, 100]`` or ``2 .. 2000``."""
        if self.kind == "choice":
            return " \\| ".join(self.options)
        if self.kind == "boolean":
            return "true \\| false"
        if self.lo is None and self.hi is None:
            return ""
        lo = "-inf" if self.lo is None else _g(self.lo)
        hi = "inf" if self.hi is None else _g(self.hi)
        if self.kind == "integer":
            return f"{int(self.lo or 0)} .. {'inf' if self.hi is None else int(self.hi)}"
        return f"{'(' if self.lo_open else '['}{lo}, {hi}]"

    def check(self, val: float) -> str | None:
        """Why val is out of range (None if in range)."""
        if self.lo is not None and (val <= self.lo if self.lo_open else val < self.lo):
            return "must be > " + _g(self.lo) if self.lo_open else "must be >= " + _g(self.lo)
        if self.hi is not None and val > self.hi:
            return "must be <= " + _g(self.hi)
        return None


_FROM_SPEC = object()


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
        if key not in self.data:
            raise self.fail(key, "missing (expected a non-empty array of tables)")
        val = self.data[key]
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

    def integer(
        self, key: str, default: int | None = None, lo: int | None = None, hi: int | None = None
    ) -> int:
        """A whole number in [lo, hi]: a TOML integer, or a float that is exactly integral
        (40.0); 2.7, true, "3", nan and inf are errors (nothing is truncated)."""
        if key not in self.data:
            if default is None:
                raise self.fail(key, "missing")
            return int(default)
        val = self.data[key]
        if isinstance(val, bool) or not isinstance(val, int | float):
            raise self.fail(key, f"expected a whole number, got {val!r}")
        if isinstance(val, float) and not (math.isfinite(val) and val == int(val)):
            raise self.fail(key, f"expected a whole number, got {val!r}")
        out = int(val)
        if lo is not None and out < lo:
            raise self.fail(key, f"must be >= {lo}, got {val!r}")
        if hi is not None and out > hi:
            raise self.fail(key, f"must be <= {hi}, got {val!r}")
        return out

    def key(self, keys: dict[str, Key], name: str, default: Any = _FROM_SPEC) -> Any:
        """Read key `name` ("table.key"; the part after the last dot is the TOML key) of this
        table by its entry in `keys`: type, range and default from the table (default
        overrides the table's, e.g. a value inherited from the spacecraft)."""
        spec = keys[name]
        key = name.rsplit(".", 1)[-1]
        dflt = spec.default if default is _FROM_SPEC else default
        if spec.kind in ("number", "integer", "vector") and isinstance(dflt, str):
            raise TypeError(f"{name}: the caller must pass the default ({dflt})")
        if spec.kind == "number":
            val = self.number(key, dflt)
        elif spec.kind == "integer":
            return self.integer(key, dflt, _int_or_none(spec.lo), _int_or_none(spec.hi))
        elif spec.kind == "vector":
            arr = self.vector(key, spec.n or 0, dflt)
            if key in self.data:
                for v in arr:
                    why = spec.check(float(v))
                    if why:
                        raise self.fail(
                            key, f"each component {why}{_unit(spec)}, got {self.data[key]!r}"
                        )
            return arr
        elif spec.kind == "boolean":
            return self.boolean(key, dflt)
        elif spec.kind == "choice":
            return self.choice(key, spec.options, dflt)
        elif spec.kind == "string":
            return self.string(key, dflt)
        else:
            raise TypeError(f"{name}: kind {spec.kind!r} is not read by TomlReader.key")
        if key in self.data:
            why = spec.check(val)
            if why:
                raise self.fail(key, f"{why}{_unit(spec)}, got {self.data[key]!r}")
        return val

    def vector(self, key: str, n: int, default: Any = None) -> np.ndarray:
        if key not in self.data:
            if default is None:
                raise self.fail(key, "missing")
            return np.asarray(default, dtype=float)
        val = self.data[key]
        if not isinstance(val, list) or not all(
            isinstance(v, int | float) and not isinstance(v, bool) for v in val
        ):
            raise self.fail(key, f"expected {n} numbers, got {val!r}")
        arr = np.asarray(val, dtype=float)
        if (n and arr.shape != (n,)) or (not n and not 1 <= arr.size <= 100):
            want = f"{n} numbers" if n else "a list of 1 to 100 numbers"
            raise self.fail(key, f"expected {want}, got {val!r}")
        if not np.all(np.isfinite(arr)):
            raise self.fail(key, f"must be finite, got {val!r}")
        return arr

    def string(self, key: str, default: str | None = None) -> str:
        if key not in self.data and default is None:
            raise self.fail(key, "missing")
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


def _int_or_none(x: float | None) -> int | None:
    return None if x is None else int(x)


def _unit(spec: Key) -> str:
    return f" {spec.unit}" if spec.unit and spec.unit != "1" else ""


def table_keys(keys: dict[str, Key], table: str) -> set[str]:
    """The TOML key names of `table` in a key table ("table.key" -> Key): what its
    unknown-key check accepts."""
    prefix = table + "."
    return {k[len(prefix) :] for k in keys if k.startswith(prefix)}


def keys_markdown(keys: dict[str, Key]) -> str:
    """A Markdown table of `keys`: key, accepted values, unit, default and meaning."""
    rows = ["| key | accepted | unit | default | meaning |", "|---|---|---|---|---|"]
    for name, k in keys.items():
        if k.doc_default:
            dflt = k.doc_default
        elif k.default is None:
            dflt = "required" if k.kind != "table" else ""
        elif isinstance(k.default, bool):
            dflt = "true" if k.default else "false"
        elif isinstance(k.default, str):
            dflt = k.default if k.kind not in ("string", "choice") else f'"{k.default}"'
        elif isinstance(k.default, (list, tuple)):
            dflt = "[" + ", ".join(_g(float(v)) for v in k.default) + "]"
        else:
            dflt = _g(float(k.default))
        acc = k.range_text()
        if k.kind == "vector" or (k.kind == "custom" and k.n):
            many = f"{k.n} numbers" if k.n else "a list of numbers"
            acc = f"{many}, each in {acc}" if acc else many
        if k.ceiling:
            acc += " (resource ceiling)"
        cells = (f"`{name}`", acc, k.unit, dflt, k.meaning.replace("|", "\\|"))
        rows.append("| " + " | ".join(cells) + " |")
    return "\n".join(rows) + "\n"
