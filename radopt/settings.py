"""Settings declared once: a frozen dataclass per TOML table, each field carrying its key.

A field made by `setting` holds everything radopt knows of the setting: its default (SI), the
TOML key that sets it (and the factor from the key's unit to SI), its kind, accepted range,
unit and meaning (a `radopt.config.Key`), and whether a campaign may disperse it. From these
one declaration come the file reader (`Settings.read`), the check on construction (from a
file or from code alike: the same one-line error naming the key), the unknown-key check, the
docs' key table (`Settings.keys`, docs/make_keys.py), the campaign's dispersible keys and
the read-back of the applied value (`Settings.toml_value`).

Symbolic values (CasADi expressions, which the compiled NMPC stage substitutes for its
settings) are not checked: they stand in for values that were.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from radopt.config import Key, TomlReader, _unit
from radopt.errors import InputError

_META = "radopt.setting"

_NO_KEY = object()

REQUIRED: Any = dataclasses.MISSING
"""The default of a setting that has none: the field must be given (a required file key)."""


@dataclass(frozen=True)
class Declared:
    """What a `setting` field declares: its key (range and default in the key's unit), the
    TOML key name (None: set by code only, still checked), the factor from the key's unit to
    the field's SI value, whether a campaign may disperse it, and whether None is allowed."""

    key: Key
    toml: str | None
    to_si: float = 1.0
    dispersible: bool = True
    optional: bool = False
    reader: Any = None  # kind "custom": reader(table, key) -> the SI value
    array: bool = False  # a vector held as a float NumPy array (the physics does arithmetic)
    hint: str = ""  # added to an out-of-range error: why the range is what it is


def setting(
    default: Any,
    meaning: str,
    unit: str = "",
    *,
    lo: float | None = None,
    hi: float | None = None,
    lo_open: bool = False,
    kind: str | None = None,
    n: int | None = None,
    options: tuple[str, ...] = (),
    ceiling: bool = False,
    doc_default: str = "",
    toml: Any = _NO_KEY,
    to_si: float = 1.0,
    dispersible: bool | None = None,
    optional: bool = False,
    reader: Any = None,
    array: bool = False,
    hint: str = "",
) -> Any:
    """A dataclass field declaring one setting (see the module docstring).

    default: the SI value; unit, lo, hi: in the TOML key's unit (value = key * to_si); n=0
    for a vector of any length (1 to 100). kind
    is inferred from the default (bool, int, float, tuple: "vector", str with options:
    "choice") unless given; kind "custom" is read by reader(table, key) -> SI value and
    checked by the class's `check`. toml: the key name (default: the field's name; None: not
    a file key; a dotted name is a key of another table, e.g. "thermal.sink_temperature_K").
    dispersible: numbers, integers and vectors of file keys by default (the class's
    DISPERSIBLE). REQUIRED as the default: the field must be given (give kind=). array: a
    vector held as a float NumPy array. hint: text added to an out-of-range error (from a
    file or from code), e.g. why the range is what it is.
    """
    if kind is None:
        if isinstance(default, bool):
            kind = "boolean"
        elif isinstance(default, int):
            kind = "integer"
        elif isinstance(default, float):
            kind = "number"
        elif isinstance(default, tuple):
            kind, n = "vector", len(default) if n is None else (n or None)
        elif isinstance(default, str):
            kind = "choice" if options else "string"
        else:
            raise TypeError(f"setting {meaning!r}: give kind= for a default of {default!r}")
    key_default: Any = None if default is REQUIRED else default
    if isinstance(default, float) and to_si != 1.0:
        key_default = default / to_si
    elif isinstance(default, tuple):
        key_default = [float(v) / to_si for v in default]
    key = Key(
        kind,
        meaning,
        unit,
        lo,
        hi,
        key_default,
        lo_open=lo_open,
        n=n,
        options=options,
        ceiling=ceiling,
        doc_default=doc_default,
    )
    decl = {
        "key": key,
        "toml": toml,
        "to_si": to_si,
        "optional": optional,
        "reader": reader,
        "array": array,
        "hint": hint,
    }
    if dispersible is not None:
        decl["dispersible"] = dispersible
    if default is REQUIRED:
        return dataclasses.field(metadata={_META: decl})
    return dataclasses.field(default=default, metadata={_META: decl})


def optional_number(meaning: str, unit: str = "", **kw: Any) -> Any:
    """A `setting` number that may be absent: None (the default) means not set, e.g. a limit
    taken from elsewhere or a value an option switches on."""
    return setting(None, meaning, unit, kind="number", optional=True, **kw)


def setting_of_key(key: Key, default: Any, **changes: Any) -> Any:
    """A `setting` field declared by an existing `Key` (its kind, range, unit, meaning), with
    `changes` to the declaration: one declaration of a key two tables share."""
    kw = {
        "meaning": key.meaning,
        "unit": key.unit,
        "lo": key.lo,
        "hi": key.hi,
        "lo_open": key.lo_open,
        "kind": key.kind,
        "n": key.n,
        "options": key.options,
        "ceiling": key.ceiling,
        "doc_default": key.doc_default,
    }
    kw.update(changes)
    return setting(default, **kw)


def setting_like(cls: type, field: str, **changes: Any) -> Any:
    """A `setting` field declared as `cls.field` is, with `changes` to its declaration (e.g.
    default=REQUIRED, doc_default=...)."""
    for f in dataclasses.fields(cls):
        if f.name == field and _META in f.metadata:
            meta = dict(f.metadata[_META])
            key = meta.pop("key")
            default = changes.pop("default", f.default)
            return setting_of_key(key, default, **{**meta, **changes})
    raise TypeError(f"{cls.__name__}.{field} is not a declared setting")


def _symbolic(value: Any) -> bool:
    return type(value).__module__.split(".")[0] == "casadi"


def is_number(value: Any) -> bool:
    """A real number (Python or NumPy, not a bool, not a CasADi symbol)."""
    return isinstance(value, int | float | np.integer | np.floating) and not isinstance(
        value, bool | np.bool_
    )


def _in_key_unit(value: float, to_si: float) -> Any:
    """An SI value in the key's unit, as a file would have written it: the value itself for
    factor 1, else the shortest decimal that gives the value back when multiplied by the
    factor (7 arcsec reads back as 7.0, not 6.999999999999999)."""
    if to_si == 1.0:
        return value
    v = float(value) / to_si
    if not math.isfinite(v):
        return v
    for digits in range(1, 18):
        x = float(f"{v:.{digits}g}")
        if x * to_si == float(value):
            return x
    return v


def why_not(key: Key, value: Any, to_si: float = 1.0) -> tuple[str, Any] | None:
    """(reason, the value in the key's unit) if value is not a valid SI value of key, else
    None. The reasons are TomlReader's, so a setting built in code fails as a file does."""
    kind = key.kind
    if kind == "custom":  # checked by the class's check()
        return None
    if kind == "boolean":
        return None if isinstance(value, bool) else ("expected true or false", value)
    if kind in ("string", "choice"):
        if not isinstance(value, str):
            return ("expected a string", value)
        if kind == "choice" and value not in key.options:
            return (f"must be one of {', '.join(key.options)}", value)
        return None
    if kind == "integer":
        if not isinstance(value, int) or isinstance(value, bool):
            return ("expected a whole number", value)
        if key.lo is not None and value < key.lo:
            return (f"must be >= {int(key.lo)}", value)
        if key.hi is not None and value > key.hi:
            return (f"must be <= {int(key.hi)}", value)
        return None
    if kind == "number":
        if not is_number(value):
            return ("expected a number", value)
        shown = _in_key_unit(value, to_si)
        if not math.isfinite(shown):
            return ("must be finite", shown)
        why = key.check(float(shown))
        return (why + _unit(key), shown) if why else None
    if kind == "vector":
        if not isinstance(value, tuple) or not all(map(is_number, value)):
            return (f"expected {key.n or 'a list of 1 to 100'} numbers", value)
        shown = [_in_key_unit(v, to_si) for v in value]
        if (key.n and len(value) != key.n) or not 1 <= len(value) <= 100:
            return (f"expected {key.n or 'a list of 1 to 100'} numbers", shown)
        if not all(math.isfinite(v) for v in shown):
            return ("must be finite", shown)
        for v in shown:
            why = key.check(float(v))
            if why:
                return (f"each component {why}{_unit(key)}", shown)
        return None
    raise TypeError(f"kind {kind!r} is not a setting's kind")


def _normalised(key: Key, value: Any) -> Any:
    """A value in its declared form: an integral float or NumPy integer for an integer, a
    NumPy bool for a boolean, a list or array for a vector (a tuple of floats); anything
    else as given (the check then names it)."""
    kind = key.kind
    if kind == "integer" and is_number(value) and float(value) == int(value):
        return int(value)
    if kind == "boolean" and isinstance(value, np.bool_):
        return bool(value)
    if kind == "number" and isinstance(value, np.integer | np.floating):
        return float(value)
    if kind == "vector" and isinstance(value, list | tuple | np.ndarray):
        arr = list(np.ravel(np.asarray(value, dtype=object))) if np.ndim(value) else [value]
        if all(map(is_number, arr)):
            return tuple(float(v) for v in arr)
    return value


class Settings:
    """Base of the settings dataclasses (frozen, one per TOML table, named by TABLE).

    A subclass declares its fields with `setting`; EXTRA_KEYS are keys of the table that the
    loader reads itself to derive a field (e.g. [nmpc] horizon_s for horizon), documented
    and accepted with the declared ones. `check` may add checks across fields.
    """

    TABLE: ClassVar[str] = ""
    EXTRA_KEYS: ClassVar[dict[str, Key]] = {}
    DISPERSIBLE: ClassVar[bool] = True  # the default of the numeric file keys

    def __init_subclass__(cls, **kw: Any) -> None:
        super().__init_subclass__(**kw)
        cls._declared_cache = None

    def __post_init__(self) -> None:
        self.normalise()
        for f, d in self.declared():
            value = getattr(self, f.name)
            if value is None and d.optional:
                continue
            if _symbolic(value) or (isinstance(value, tuple) and any(map(_symbolic, value))):
                continue
            value = _normalised(d.key, value)
            object.__setattr__(self, f.name, value)
            bad = why_not(d.key, value, d.to_si)
            if bad:
                raise InputError(f"{self.name_of(f.name)}: {bad[0]}, got {bad[1]!r}{d.hint}")
            if d.array:
                arr = np.array(value, dtype=float)
                arr.flags.writeable = False  # frozen like the dataclass around it
                object.__setattr__(self, f.name, arr)
        self.check()

    def normalise(self) -> None:
        """Bring values to their declared form before the checks (e.g. a scalar for a
        vector); none by default. Frozen: set with object.__setattr__."""

    def check(self) -> None:
        """Checks across fields or of custom kinds (InputError naming the key); none by
        default."""

    @classmethod
    def declared(cls) -> list[tuple[dataclasses.Field, Declared]]:
        """(field, declaration) of every `setting` field, in field order."""
        if cls.__dict__.get("_declared_cache") is None:
            out = []
            for f in dataclasses.fields(cls):
                meta = f.metadata.get(_META)
                if meta is None:
                    continue
                toml = f.name if meta["toml"] is _NO_KEY else meta["toml"]
                k = meta["key"]
                dispersible = meta.get(
                    "dispersible",
                    cls.DISPERSIBLE and k.kind in ("number", "integer", "vector"),
                )
                out.append(
                    (
                        f,
                        Declared(
                            key=k,
                            toml=toml,
                            to_si=meta["to_si"],
                            dispersible=bool(dispersible and toml is not None),
                            optional=meta["optional"],
                            reader=meta["reader"],
                            array=meta["array"],
                            hint=meta["hint"],
                        ),
                    )
                )
            cls._declared_cache = out
        return cls._declared_cache

    @classmethod
    def _full(cls, toml: str) -> str:
        """The full key name of a declared TOML key ("table.key")."""
        return toml if "." in toml else f"{cls.TABLE}.{toml}"

    @classmethod
    def name_of(cls, field: str) -> str:
        """How errors name a field: "table.key" for a file key, else "Class.field"."""
        for f, d in cls.declared():
            if f.name == field and d.toml is not None:
                return cls._full(d.toml)
        return f"{cls.__name__}.{field}"

    @classmethod
    def keys(cls) -> dict[str, Key]:
        """The file keys ("table.key" -> Key), declared fields then EXTRA_KEYS."""
        out = {cls._full(d.toml): d.key for _, d in cls.declared() if d.toml is not None}
        out.update({cls._full(k): v for k, v in cls.EXTRA_KEYS.items()})
        return out

    @classmethod
    def key_names(cls) -> set[str]:
        """The TOML key names of the class's own table."""
        prefix = f"{cls.TABLE}."
        return {name[len(prefix) :] for name in cls.keys() if name.startswith(prefix)}

    @classmethod
    def dispersible(cls) -> dict[str, int | None]:
        """Dispersible keys ("table.key" -> None for a number, n for a vector of n)."""
        return {
            cls._full(d.toml): (d.key.n if d.key.kind == "vector" else None)
            for _, d in cls.declared()
            if d.dispersible
        }

    @classmethod
    def read(cls, table: TomlReader, **given: Any) -> Any:
        """The settings of a TOML table: the keys it sets, the field defaults for the others,
        `given` for fields the caller derived. Unknown keys and bad values are InputErrors
        naming the file and the key."""
        return cls.read_tables({cls.TABLE: table}, **given)

    @classmethod
    def read_tables(cls, tables: dict[str, TomlReader], **given: Any) -> Any:
        """As `read`, for settings whose keys lie in several tables (table name -> table,
        e.g. a design file's [design], [space] and [objective])."""
        names = cls.keys()
        for tname, table in tables.items():
            table.unknown_keys({n[len(tname) + 1 :] for n in names if n.startswith(tname + ".")})
        vals = dict(given)
        for f, d in cls.declared():
            if d.toml is None or f.name in vals:
                continue
            name = cls._full(d.toml)
            tname, key = name.rsplit(".", 1)
            table = tables.get(tname)
            if table is None or not table.has(key):
                if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                    if table is None:
                        raise InputError(f"{next(iter(tables.values())).fname}: {name}: missing")
                    raise table.fail(key, "missing")  # a required key (no default)
                continue
            if d.reader is not None:
                vals[f.name] = d.reader(table, key)
                continue
            try:
                v = table.key({name: d.key}, name)
            except InputError as exc:
                raise InputError(f"{exc}{d.hint}") from None
            if d.key.kind == "vector":
                v = tuple(float(x) * d.to_si for x in v)
            elif d.key.kind == "number":
                v = float(v) * d.to_si
            vals[f.name] = v
        try:
            return cls(**vals)
        except InputError as exc:
            raise InputError(f"{next(iter(tables.values())).fname}: {exc}") from None

    def toml_value(self, key: str) -> Any:
        """The value of file key `key` (no table prefix) in the key's unit: the read-back of a
        dispersed setting."""
        for f, d in self.declared():
            if d.toml == key:
                v = getattr(self, f.name)
                if d.key.kind == "vector":
                    return [_in_key_unit(x, d.to_si) for x in v]
                return _in_key_unit(v, d.to_si) if d.key.kind == "number" else v
        raise KeyError(f"{self.TABLE}.{key}")


def built_in_file(fname: str, cls: type, **values: Any) -> Any:
    """cls(**values), its InputError (a settings object names the key) prefixed by the file
    it was read from."""
    try:
        return cls(**values)
    except InputError as exc:
        raise InputError(f"{fname}: {exc}") from None


def unit_vector(obj: Settings, field: str) -> None:
    """Normalise a field of 3 numbers to unit length (None stays None); InputError naming
    the key unless it is 3 finite numbers of norm 1 within 1e-3."""
    raw = getattr(obj, field)
    if raw is None:
        return
    try:
        b = np.asarray(raw, dtype=float)
    except (TypeError, ValueError):
        b = np.full(1, np.nan)
    if b.shape != (3,) or not np.all(np.isfinite(b)):
        raise InputError(f"{obj.name_of(field)}: expected 3 numbers, got {raw!r}")
    n = float(np.linalg.norm(b))
    if abs(n - 1.0) > 1e-3:
        raise InputError(
            f"{obj.name_of(field)}: must be a unit vector (|b| = 1 within 1e-3), got {b.tolist()}"
        )
    object.__setattr__(obj, field, tuple(float(v) for v in b / n))


def read_3(table: TomlReader, key: str) -> tuple[float, ...]:
    """Three finite numbers from a table (a reader for a custom-kind 3-vector)."""
    return tuple(float(v) for v in table.vector(key, 3))
