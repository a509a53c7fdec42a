"""The bad-input corpus: mutations of the shipped files and bad CLI arguments, each with its
expected class.

``cases()`` builds every case in memory (tests/test_corpus.py runs them in-process);
``python tests/corpus/make_corpus.py`` prints the counts by class and kind, and with
``--write DIR`` writes each case's files and command line to DIR for inspection.

Classes:

- ``error``: a clean error. Exit 2, nothing on stdout, exactly one line on stderr that names
  the file (or the argument) and holds every fragment of ``needs`` (the key, the value).
- ``ok``: a correct result. Exit 0 (with --json, stdout parses) or, for ``mode = "load"``
  (problems whose run is too long for the suite), the loader returns and ``verify`` confirms
  the value read is the value written (nothing silently replaced).

Mutations: delete a required key or table, wrong type (string, boolean, table, array),
NaN / inf / -inf, negative, huge (1e300), tiny (1e-300), fractional integers, misspelt keys
and tables, wrong array lengths, and whole-file damage (empty, binary, UTF-16, UTF-8 with a
byte-order mark, truncated, not TOML, a folder, missing).
"""

from __future__ import annotations

import copy
import json
import math
import sys
import tomllib
from collections import Counter
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
PROBLEMS = ROOT / "radopt" / "problems"
SPACECRAFT_REF = "spacecraft/cubesat_3u.toml"


@dataclass
class Case:
    """One corpus entry: files to write, a command line (or a loader), the expected class."""

    id: str
    kind: str  # spacecraft | ocp | scenario | open-loop | cli
    expect: str  # error | ok
    argv: list[str]  # "{dir}" is the case folder, "{out}" an empty output folder
    files: dict[str, bytes] = field(default_factory=dict)
    needs: tuple[str, ...] = ()  # fragments the error line must hold
    mode: str = "cli"  # cli | load
    main: str = ""  # the file the loader reads (mode "load") / the error names
    verify: Callable[[Any], bool] | None = None
    time_limit_s: int = 10


# --- a small TOML writer (enough for the shipped files' structure) ------------------------------


def _val(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, list):
        return "[" + ", ".join(_val(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{_k(k)} = {_val(x)}" for k, x in v.items()) + " }"
    raise TypeError(type(v))


def _k(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k.isascii() else json.dumps(k)


def _is_aot(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, dict) for x in v)


def dumps(d: dict) -> str:
    """TOML text of d: plain keys, then [tables], then [[arrays of tables]] (inline inside)."""
    out: list[str] = []

    def emit(table: dict, prefix: str) -> None:
        for k, v in table.items():
            if not isinstance(v, dict) and not _is_aot(v):
                out.append(f"{_k(k)} = {_val(v)}")
        for k, v in table.items():
            name = f"{prefix}{_k(k)}"
            if isinstance(v, dict):
                out.append(f"\n[{name}]")
                emit(v, name + ".")
            elif _is_aot(v):
                for item in v:
                    out.append(f"\n[[{name}]]")
                    for kk, vv in item.items():
                        out.append(f"{_k(kk)} = {_val(vv)}")

    emit(d, "")
    return "\n".join(out).lstrip("\n") + "\n"


# --- mutations ------------------------------------------------------------------------------------

_MISSING = object()


def _parse(shipped: str) -> dict:
    return tomllib.loads((PROBLEMS / shipped).read_text())


def _set(d: dict, path: tuple, value: Any) -> dict:
    d = copy.deepcopy(d)
    node = d
    for p in path[:-1]:
        node = node[p]
    if value is _MISSING:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return d


def _rename(d: dict, path: tuple, new: str) -> dict:
    d = copy.deepcopy(d)
    node = d
    for p in path[:-1]:
        node = node[p]
    items = list(node.items())
    node.clear()
    for k, v in items:
        node[new if k == path[-1] else k] = v
    return d


def _key_text(path: tuple) -> str:
    """The key path as radopt names it: actuators[0].vane.gap_m."""
    text = ""
    for p in path:
        text += f"[{p}]" if isinstance(p, int) else (f".{p}" if text else p)
    return text


BAD_SCALARS = [
    ("nan", float("nan"), "must be finite"),
    ("inf", float("inf"), "must be finite"),
    ("-inf", float("-inf"), "must be finite"),
    ("string", "1.0", "expected a"),
    ("bool", True, "expected a"),
    ("table", {"a": 1}, "expected a"),
    ("huge", 1e300, "1e+300"),
]
"""Values no numeric key accepts (the last fragment must appear in the message)."""


INTEGER_KEYS = {"intervals", "substeps", "resim_substeps", "threads", "horizon", "seed", "pair"}
"""Integer keys: NaN and inf are "not a whole number"."""


class Builder:
    """Collects the cases of one file kind built from one shipped file."""

    def __init__(self, kind: str, shipped: str, argv: list[str], out: list[Case]) -> None:
        self.kind, self.shipped, self.argv, self.out = kind, shipped, argv, out
        self.base = _parse(shipped)
        self.fname = Path(shipped).name

    def _files(self, text: bytes) -> dict[str, bytes]:
        files = {self.fname: text}
        if self.kind != "spacecraft":
            files[SPACECRAFT_REF] = (PROBLEMS / SPACECRAFT_REF).read_bytes()
        return files

    def add(self, cid: str, data: dict | bytes, expect: str, needs=(), **kw) -> None:
        text = data if isinstance(data, bytes) else dumps(data).encode()
        if expect == "ok" and self.kind in ("ocp", "scenario") and "time_limit_s" not in kw:
            kw.setdefault("mode", "load")  # a solve or a closed-loop run: checked at load
        argv = [a.replace("{file}", "{dir}/" + self.fname) for a in self.argv]
        self.out.append(
            Case(
                id=f"{self.kind}/{cid}",
                kind=self.kind,
                expect=expect,
                argv=argv,
                files=self._files(text),
                needs=tuple(needs),
                main=self.fname,
                **kw,
            )
        )

    def numeric(
        self, path: tuple, *, negative_ok=False, tiny_ok=False, tiny_needs=None, extra=()
    ) -> None:
        """The bad scalars plus negative and tiny values at path (a number key)."""
        key = _key_text(path)
        for tag, v, frag in BAD_SCALARS:
            if path[-1] in INTEGER_KEYS and frag == "must be finite":
                frag = "whole number"
            self.add(f"{key}={tag}", _set(self.base, path, v), "error", (key, frag))
        self.add(
            f"{key}=negative",
            _set(self.base, path, -1.0),
            "ok" if negative_ok else "error",
            () if negative_ok else (key, "-1.0"),
        )
        self.add(
            f"{key}=tiny",
            _set(self.base, path, 1e-300),
            "ok" if tiny_ok else "error",
            () if tiny_ok else (tiny_needs or (key, "1e-300")),
        )
        for item in extra:
            tag, v, expect = item[:3]
            needs = item[3] if len(item) > 3 else ((key,) if expect == "error" else ())
            self.add(f"{key}={tag}", _set(self.base, path, v), expect, needs)

    def vector(self, path: tuple, n: int, extra=()) -> None:
        key = _key_text(path)
        good = self._get(path)
        self.add(f"{key}=short", _set(self.base, path, good[:-1]), "error", (key, f"{n} numbers"))
        self.add(f"{key}=long", _set(self.base, path, [*good, 0.0]), "error", (key, f"{n} numbers"))
        self.add(f"{key}=scalar", _set(self.base, path, 1.0), "error", (key,))
        self.add(f"{key}=nan", _set(self.base, path, [float("nan")] + good[1:]), "error", (key,))
        self.add(f"{key}=bools", _set(self.base, path, [True] * n), "error", (key, "True"))
        self.add(f"{key}=strings", _set(self.base, path, ["1"] * n), "error", (key,))
        self.add(f"{key}=huge", _set(self.base, path, [1e300] * n), "error", (key, "1e+300"))
        for item in extra:
            tag, v, expect = item[:3]
            needs = item[3] if len(item) > 3 else ((key,) if expect == "error" else ())
            self.add(f"{key}={tag}", _set(self.base, path, v), expect, needs)

    def delete(self, path: tuple, expect: str = "error") -> None:
        key = _key_text(path)
        needs = (key, "missing") if expect == "error" else ()
        self.add(f"{key}=deleted", _set(self.base, path, _MISSING), expect, needs)

    def misspell(self, path: tuple, new: str) -> None:
        key = _key_text((*path[:-1], new))
        self.add(f"{key}=misspelt", _rename(self.base, path, new), "error", (key, "unknown"))

    def _get(self, path: tuple) -> Any:
        node = self.base
        for p in path:
            node = node[p]
        return node

    def whole_file(self) -> None:
        """File-level damage: every one names the file."""
        text = (PROBLEMS / self.shipped).read_bytes()
        utf8 = "not a UTF-8 TOML file"
        self.add("file=empty", b"", "error", ("missing",))
        self.add("file=binary", bytes(range(256)) * 4, "error", (utf8,))
        self.add("file=utf16", text.decode().encode("utf-16"), "error", (utf8,))
        self.add("file=bom", b"\xef\xbb\xbf" + text, "error", ("not valid TOML",))
        self.add(
            "file=truncated",
            text[: len(text) // 2].rsplit(b"\n", 1)[0] + b"\n[x",
            "error",
            ("not valid TOML",),
        )
        self.add("file=not-toml", b"this is not = = toml\n", "error", ("not valid TOML",))
        self.add("file=nul", text + b"\x00", "error", (utf8,))


def _spacecraft(out: list[Case]) -> None:
    b = Builder("spacecraft", SPACECRAFT_REF, ["geometry", "--spacecraft", "{file}", "--json"], out)
    base = b.base
    b.add("shipped", base, "ok")
    b.whole_file()
    b.numeric(("spacecraft", "mass_kg"))
    b.numeric(("surface", "specular"), tiny_ok=True, extra=[("two", 2.0, "error")])
    b.numeric(("surface", "diffuse"), tiny_ok=True, extra=[("sum>1", 0.95, "error")])
    b.numeric(("limits", "dT_max_K"), extra=[("1.5", 1.5, "ok"), ("51", 51.0, "error")])
    b.numeric(("limits", "power_max_W"), extra=[("0.02", 0.02, "ok")])
    b.numeric(
        ("thermal", "sink_temperature_K"),
        extra=[("1e-3", 1e-3, "error"), ("150", 150.0, "ok"), ("600", 600.0, "error")],
    )
    a0 = ("actuators", 0)
    b.numeric(
        (*a0, "pressure_Pa"),
        extra=[
            ("0.3", 0.3, "error", ("actuators[0].pairs[0].vane", "raise the pressure")),
            ("20", 20.0, "ok"),
        ],
    )
    for k in ("length_m", "width_m", "thickness_m", "gap_m"):
        b.numeric((*a0, "vane", k))
    b.numeric((*a0, "vane", "emissivity"), tiny_ok=True)
    for k in ("seebeck_V_per_K", "resistance_ohm", "conductance_W_per_K", "current_max_A"):
        b.numeric((*a0, "ted", k))
    b.add(
        "actuators[0].ted.current_max_A=fraction-of-an-amp",
        _set(base, (*a0, "ted", "current_max_A"), 0.5),
        "ok",
    )
    b.add(
        "limits.current_max_A=5",
        _set(base, ("limits", "current_max_A"), 5.0),
        "error",
        ("limits.current_max_A", "rating"),
    )
    b.add("limits.current_max_A=1", _set(base, ("limits", "current_max_A"), 1.0), "ok")
    b.add("actuators[0].x=1e-300", _set(base, (*a0, "x"), 1e-300), "ok")
    b.add("actuators[0].x=2", _set(base, (*a0, "x"), 2.0), "error", ("actuators[0].x",))
    b.add(
        "actuators[0].beta=nan",
        _set(base, (*a0, "beta"), float("nan")),
        "error",
        ("actuators[0].beta", "finite"),
    )
    b.add("actuators[0].alpha=0", _set(base, (*a0, "alpha"), 0.0), "error", ("actuators[0].alpha",))
    inertia = ("spacecraft", "inertia_kgm2")
    J = base["spacecraft"]["inertia_kgm2"]
    for tag, v, frag in [
        ("nan", [[float("nan"), 0, 0], J[1], J[2]], "must be finite"),
        ("inf-principal", [float("inf"), 1.0, 1.0], "must be finite"),
        ("2x3", J[:2], "3x3"),
        ("rows-of-2", [r[:2] for r in J], "3x3"),
        ("strings", [["a", 0, 0], J[1], J[2]], "numbers"),
        ("bools", [True, True, True], "numbers"),
        ("asymmetric", [[0.04, 0.01, 0], [0, 0.04, 0], [0, 0, 0.006]], "not symmetric"),
        ("negative", [0.04, 0.04, -0.006], "not positive definite"),
        ("triangle", [0.001, 0.001, 0.04], "J1 + J2 >= J3"),
        ("huge", [1e300, 1e300, 1e300], "1e+300"),
        ("tiny", [1e-300, 1e-300, 1e-300], ">= 1e-06"),
        ("scalar", 0.04, "3 principal values"),
    ]:
        b.add(f"inertia={tag}", _set(base, inertia, v), "error", ("spacecraft.inertia_kgm2", frag))
    b.add("inertia=principal", _set(base, inertia, [0.04198, 0.04198, 0.006667]), "ok")
    b.add("inertia=ints", _set(base, inertia, [1, 1, 1]), "ok")
    b.vector(("spacecraft", "dimensions_m"), 3, extra=[("zero", [0.1, 0.0, 0.34], "error")])
    b.vector(("spacecraft", "com_offset_m"), 3)
    b.vector(("surface", "cp_offset_m"), 3)
    p0 = (*a0, "pairs", 0)
    b.vector((*p0, "position_m"), 3, extra=[("outside", [1.0, 0.0, 0.0], "error")])
    b.vector(
        (*p0, "direction"),
        3,
        extra=[("zero", [0.0, 0.0, 0.0], "error"), ("not-unit", [0.7, 0.0, 0.0], "error")],
    )
    for path in (
        ("spacecraft", "mass_kg"),
        ("spacecraft", "inertia_kgm2"),
        ("spacecraft", "dimensions_m"),
        (*a0, "face"),
        (*a0, "pairs"),
        (*p0, "position_m"),
        (*p0, "direction"),
        ("spacecraft",),
        ("actuators",),
    ):
        b.delete(path)
    # gas and pressure may sit on the pair instead: the first pair is named
    b.add(
        "gas=deleted",
        _set(base, (*a0, "gas"), _MISSING),
        "error",
        ("actuators[0].pairs[0].gas", "missing"),
    )
    b.add(
        "pressure_Pa=deleted",
        _set(base, (*a0, "pressure_Pa"), _MISSING),
        "error",
        ("actuators[0].pairs[0].pressure_Pa", "missing"),
    )
    b.delete(("thermal",), "ok")
    b.delete(("limits",), "ok")
    b.misspell(("spacecraft", "mass_kg"), "mass_kgg")
    b.misspell(("spacecraft",), "spacecraf")
    b.misspell(("limits", "dT_max_K"), "dt_max_K")
    b.misspell((*a0, "vane"), "vanes")
    b.add("face=+w", _set(base, (*a0, "face"), "+w"), "error", ("actuators[0].face", "+w"))
    b.add("face=int", _set(base, (*a0, "face"), 3), "error", ("actuators[0].face",))
    b.add("gas=Xe", _set(base, (*a0, "gas"), "Xe"), "error", ("actuators[0].gas", "Xe"))
    b.add("gas=int", _set(base, (*a0, "gas"), 1), "error", ("actuators[0].gas",))
    b.add("pairs=table", _set(base, (*a0, "pairs"), {"a": 1}), "error", ("actuators[0].pairs",))
    b.add("pairs=empty", _set(base, (*a0, "pairs"), []), "error", ("actuators[0].pairs",))
    b.add("actuators=string", _set(base, ("actuators",), "x"), "error", ("actuators",))
    b.add("name=int", _set(base, ("spacecraft", "name"), 3), "error", ("spacecraft.name",))


def _ocp(out: list[Case]) -> None:
    b = Builder("ocp", "slew_90deg.toml", ["solve", "{file}", "--out", "{out}", "--json"], out)
    base = b.base

    def ok(cid, data, verify):
        b.add(cid, data, "ok", mode="load", verify=verify)

    ok("shipped", base, lambda p: p.grid.intervals == 30 and p.grid.substeps == 3)
    ok("intervals=40.0", _set(base, ("grid", "intervals"), 40.0), lambda p: p.grid.intervals == 40)
    ok("margin=0", _set(base, ("limits", "margin"), 0.0), lambda p: p.limits.margin == 0.0)
    ok("dT_max_K=1.5", _set(base, ("limits", "dT_max_K"), 1.5), lambda p: p.limits.dT_max_K == 1.5)
    ok(
        "max_iter=50",
        _set(base, ("solver", "max_iter"), 50),
        lambda p: p.solver.options["max_iter"] == 50,
    )
    ok(
        "angle=-45",
        _set(base, ("maneuver", "angle_deg"), -45.0),
        lambda p: abs(abs(p.rotation_angle_rad) - 0.7853981633974483) < 1e-12,
    )
    b.whole_file()
    for key, extra in [
        (("grid", "intervals"), [("2.9", 2.9, "error"), ("1e7", 1e7, "error"), ("1", 1, "error")]),
        (("grid", "substeps"), [("0.5", 0.5, "error"), ("1000", 1000, "error")]),
        (("grid", "resim_substeps"), [("1e9", 1e9, "error")]),
        (("limits", "dT_max_K"), []),
        (("limits", "power_max_W"), []),
        (("limits", "current_max_A"), [("3", 3.0, "error")]),
    ]:
        b.numeric(key, extra=extra)
    # tiny: loads (the solve's pre-check names the bang-bang bound, exit 1)
    b.numeric(("problem", "max_time_s"), tiny_ok=True, extra=[("1e6", 1e6, "error")])
    b.numeric(("limits", "margin"), tiny_ok=True, extra=[("0.5", 0.5, "error")])
    b.numeric(
        ("maneuver", "angle_deg"), negative_ok=True, tiny_ok=True, extra=[("1000", 1000.0, "error")]
    )
    b.vector(
        ("maneuver", "axis"),
        3,
        extra=[
            ("zero", [0.0, 0.0, 0.0], "error"),
            ("overflow", [1e200, 1e200, 0.0], "error"),
            ("underflow", [1e-200, 0.0, 0.0], "error"),
        ],
    )
    b.vector(("limits", "knudsen"), 2, extra=[("reversed", [10.0, 0.001], "error")])
    b.add(
        "print_level=12",
        _set(base, ("solver", "print_level"), 12),
        "error",
        ("solver.print_level", "12"),
    )
    b.add(
        "max_iter=2.5", _set(base, ("solver", "max_iter"), 2.5), "error", ("solver.max_iter", "2.5")
    )
    b.add("max_iter=1e12", _set(base, ("solver", "max_iter"), 1e12), "error", ("solver.max_iter",))
    b.add(
        "solver.nosuch=1",
        _set(base, ("solver", "max_itr"), 5),
        "error",
        ("solver.max_itr", "not an IPOPT option"),
    )
    b.add("threads=1.5", _set(base, ("grid", "threads"), 1.5), "error", ("grid.threads", "1.5"))
    b.add("method=nope", _set(base, ("grid", "method"), "nope"), "error", ("grid.method", "nope"))
    b.add(
        "objective=nope",
        _set(base, ("problem", "objective"), "nope"),
        "error",
        ("problem.objective",),
    )
    b.add(
        "min_energy-without-final-time",
        _set(base, ("problem", "objective"), "min_energy"),
        "error",
        ("problem.final_time_s",),
    )
    b.add("type=spin", _set(base, ("maneuver", "type"), "spin"), "error", ("maneuver.type",))
    b.add(
        "spacecraft=missing",
        _set(base, ("problem", "spacecraft"), "nope.toml"),
        "error",
        ("problem.spacecraft", "nope.toml"),
    )
    b.add(
        "spacecraft=empty",
        _set(base, ("problem", "spacecraft"), ""),
        "error",
        ("problem.spacecraft",),
    )
    b.add("eigenaxis=1", _set(base, ("problem", "eigenaxis"), 1), "error", ("problem.eigenaxis",))
    b.add(
        "q0=not-unit",
        _set(base, ("maneuver", "q0"), [1.0, 1.0, 0.0, 0.0]),
        "error",
        ("maneuver.q0", "unit"),
    )
    b.delete(("maneuver",))
    b.delete(("problem",))
    b.delete(("maneuver", "angle_deg"))
    b.misspell(("grid", "intervals"), "interval")
    b.misspell(("maneuver",), "manoeuvre")
    b.misspell(("problem", "max_time_s"), "max_time")


def _scenario(out: list[Case]) -> None:
    argv = ["mpc", "{file}", "--controller", "pd", "--duration", "2", "--out", "{out}", "--json"]
    b = Builder("scenario", "slew_settle.toml", argv, out)
    base = b.base

    def ok(cid, data, verify):
        b.add(cid, data, "ok", mode="load", verify=verify)

    ok("shipped", base, lambda s: s.hold_window_s == (300.0, 600.0))
    ok("horizon=12.0", _set(base, ("nmpc", "horizon"), 12.0), lambda s: s.nmpc.horizon == 12)
    ok(
        "window=[10,50]",
        _set(base, ("problem", "hold_window_s"), [10.0, 50.0]),
        lambda s: s.hold_window_s == (10.0, 50.0),
    )
    ok("seed=7", _set(base, ("problem", "seed"), 7), lambda s: s.seed == 7)
    ok(
        "failure",
        {**base, "failures": [{"t_s": 10.0, "pair": 3}]},
        lambda s: s.failures == ((10.0, 3),),
    )
    b.add("run-pd-2s", base, "ok", time_limit_s=60)  # one real closed-loop run, 2 steps
    b.whole_file()
    for key, extra in [
        (
            ("problem", "dt_s"),
            [
                ("1e-9", 1e-9, "error"),
                ("0.7", 0.7, "error", ("problem.duration_s", "dt_s = 0.7")),
            ],
        ),
        (("problem", "duration_s"), [("1e6", 1e6, "error"), ("600.5", 600.5, "error")]),
        (("nmpc", "horizon"), [("2.7", 2.7, "error"), ("1e9", 1e9, "error")]),
        (("torque", "horizon"), [("1e9", 1e9, "error")]),
        (("torque", "lag_s"), []),
        (("limits", "dT_max_K"), []),
        (("limits", "current_max_A"), [("5", 5.0, "error")]),
        (("mismatch", "force_gain"), []),
        (("mismatch", "alpha_scale"), []),
    ]:
        b.numeric(key, extra=extra)
    b.numeric(("torque", "w_tau"), tiny_ok=True)
    b.numeric(
        ("problem", "seed"),
        tiny_ok=False,
        extra=[("1.5", 1.5, "error"), ("2**40", 2.0**40, "error")],
    )
    b.vector(
        ("problem", "hold_window_s"),
        2,
        extra=[
            ("reversed", [600.0, 300.0], "error"),
            ("beyond", [300.0, 9000.0], "error"),
            ("negative", [-1.0, 600.0], "error"),
        ],
    )
    b.vector(("phases", 0, "axis"), 3, extra=[("zero", [0.0, 0.0, 0.0], "error")])
    b.vector(("mismatch", "inertia_scale"), 3, extra=[("zero", [0.0, 1.0, 1.0], "error")])
    b.vector(("initial", "q"), 4, extra=[("not-unit", [1.0, 1.0, 0.0, 0.0], "error")])
    b.vector(("disturbances", "sun_I"), 3, extra=[("zero", [0.0, 0.0, 0.0], "error")])
    with_limits = _set(base, ("limits", "knudsen"), [10.0, 0.001])
    b.add("knudsen=reversed", with_limits, "error", ("limits.knudsen", "low < high"))
    b.add(
        "delay_steps=1e300",
        {**base, "sensors": {"delay_steps": 1e300}},
        "error",
        ("sensors.delay_steps",),
    )
    b.add(
        "failure-pair=3.7",
        {**base, "failures": [{"t_s": 10.0, "pair": 3.7}]},
        "error",
        ("failures[0].pair", "3.7"),
    )
    b.add(
        "failure-pair=99",
        {**base, "failures": [{"t_s": 10.0, "pair": 99}]},
        "error",
        ("failures[0].pair", "99"),
    )
    b.add(
        "failure-pair=true",
        {**base, "failures": [{"t_s": 10.0, "pair": True}]},
        "error",
        ("failures[0].pair",),
    )
    b.add(
        "failure-late",
        {**base, "failures": [{"t_s": 9999.0, "pair": 1}]},
        "error",
        ("failures[0].t_s",),
    )
    b.add(
        "failure-typo",
        {**base, "failures": [{"t_s": 1.0, "pairs": 1}]},
        "error",
        ("failures[0].pairs", "unknown"),
    )
    b.add("phase-late", _set(base, ("phases", 0, "t_s"), 9999.0), "error", ("phases[0].t_s",))
    b.add(
        "phase-type=nope", _set(base, ("phases", 0, "type"), "nope"), "error", ("phases[0].type",)
    )
    b.add(
        "allocator=nope",
        _set(base, ("problem", "allocator"), "nope"),
        "error",
        ("problem.allocator", "nope"),
    )
    b.add("nmpc.dt_s=1.5", _set(base, ("nmpc", "dt_s"), 1.5), "error", ("nmpc.dt_s",))
    b.add(
        "latency=100",
        _set(base, ("problem", "command_latency_s"), 100.0),
        "error",
        ("problem.command_latency_s",),
    )
    b.add(
        "estimator=nope",
        _set(base, ("estimator", "type"), "nope"),
        "error",
        ("estimator.type", "nope"),
    )
    b.add(
        "sink-offset=-250",
        _set(base, ("mismatch", "sink_temperature_offset_K"), -250.0),
        "error",
        ("mismatch.sink_temperature_offset_K",),
    )
    b.delete(("phases",))
    b.delete(("problem", "duration_s"))
    b.delete(("phases", 0, "angle_deg"))
    b.misspell(("nmpc", "horizon"), "horizn")
    b.misspell(("mismatch",), "mismatches")
    b.misspell(("problem", "hold_window_s"), "hold_window")


def _open_loop(out: list[Case]) -> None:
    argv = ["simulate", "{file}", "--out", "{out}", "--json"]
    b = Builder("open-loop", "open_loop_step.toml", argv, out)
    short = _set(_set(b.base, ("problem", "duration_s"), 4.0), ("schedule", 1, "t_s"), 2.0)
    b.base = short  # the mutations fly 4 s, not 600
    b.add("shipped-short", short, "ok", time_limit_s=60)
    # the ideal actuator: 3 torque channels, so 0.02 on [0, 1] is 0.02 N m about x and y
    b.add("ideal", _set(short, ("problem", "actuator"), "ideal"), "ok", time_limit_s=60)
    b.add(
        "ideal-5Nm",
        _set(_set(short, ("problem", "actuator"), "ideal"), ("schedule", 0, "value"), 5.0),
        "error",
        ("schedule[0].value",),
    )
    b.whole_file()
    b.numeric(
        ("problem", "dt_s"),
        extra=[
            ("1e-9", 1e-9, "error"),
            ("3", 3.0, "error", ("problem.duration_s", "dt_s = 3")),
        ],
    )
    b.numeric(("problem", "duration_s"), extra=[("1e9", 1e9, "error"), ("4.5", 4.5, "error")])
    b.numeric(
        ("schedule", 0, "value"),
        negative_ok=True,
        tiny_ok=True,
        extra=[("1000", 1000.0, "error"), ("2.9", 2.9, "error"), ("-2.9", -2.9, "error")],
    )
    b.numeric(
        ("schedule", 1, "t_s"),
        tiny_needs=("same time",),  # 1e-300 s is step 0 (within 1e-9 of the grid), as entry 0
        extra=[("0.5", 0.5, "error"), ("4", 4.0, "error"), ("0", 0.0, "error", ("same time",))],
    )
    for tag, v, frag in [
        ("bool", [True], "[True]"),
        ("float", [0.5], "0.5"),
        ("dup", [0, 0], "twice"),
        ("empty", [], "non-empty"),
        ("range", [99], "99"),
        ("neg", [-1], "-1"),
        ("scalar", 0, "channel"),
    ]:
        b.add(
            f"channels={tag}",
            _set(short, ("schedule", 0, "channels"), v),
            "error",
            ("schedule[0].channels", frag),
        )
    b.add(
        "values=short",
        _set(_set(short, ("schedule", 0, "channels"), _MISSING), ("schedule", 0, "values"), [0.1]),
        "error",
        ("schedule[0].values",),
    )
    b.add(
        "values+value",
        _set(short, ("schedule", 0, "values"), [0.0] * 24),
        "error",
        ("schedule[0].values",),
    )
    b.add("same-time", _set(short, ("schedule", 1, "t_s"), 0.0), "error", ("schedule",))
    b.add(
        "controls=nope",
        _set(short, ("problem", "controls"), "nope"),
        "error",
        ("problem.controls",),
    )
    b.add(
        "actuator=nope",
        _set(short, ("problem", "actuator"), "nope"),
        "error",
        ("problem.actuator",),
    )
    b.add(
        "csv-missing",
        {**_set(short, ("schedule",), _MISSING), "schedule_csv": "none.csv"},
        "error",
        ("schedule_csv",),
    )
    b.misspell(("problem", "actuator"), "actuater")
    b.misspell(("schedule", 0, "value"), "valu")
    b.misspell(("initial",), "inital")
    b.add(
        "top-level-spacecraft",
        {**short, "spacecraft": {"name": "x"}},
        "error",
        ("spacecraft", "unknown key"),
    )
    b.delete(("problem", "duration_s"))
    b.delete(("problem",))
    b.delete(("schedule", 0, "t_s"))


def _cli(out: list[Case]) -> None:
    def add(cid, argv, expect, needs=(), **kw):
        out.append(Case(f"cli/{cid}", "cli", expect, argv, needs=tuple(needs), **kw))

    add("problems-list", ["problems", "list", "--json"], "ok")
    add("allocators-list", ["allocators", "list", "--json"], "ok")
    add("allocate-ok", ["allocate", "--torque=1e-9,0,0", "--json"], "ok")
    add("allocate-tiny", ["allocate", "--torque=1e-15,2e-15,0", "--method", "osqp", "--json"], "ok")
    add("allocate-zero", ["allocate", "--torque=0,0,0", "--json"], "ok")
    add("table1", ["paper", "table1", "--json"], "ok")
    add(
        "compare-small",
        ["allocators", "compare", "--n", "3", "--methods", "active-set,pinv-clip", "--json"],
        "ok",
    )
    for tag, t, frag in [
        ("two", "1,2", "--torque"),
        ("letters", "a,b,c", "--torque"),
        ("nan", "nan,0,0", "--torque"),
        ("inf", "inf,0,0", "--torque"),
        ("huge", "1e308,1e308,0", "--torque"),
        ("empty", ",,", "--torque"),
        ("four", "1,2,3,4", "--torque"),
    ]:
        add(f"torque={tag}", ["allocate", f"--torque={t}"], "error", (frag,))
    for tag, f, frag in [
        ("30", "30", "--failed"),
        ("neg", "-1", "--failed"),
        ("dup", "1,1", "--failed"),
        ("letters", "a", "--failed"),
        ("float", "1.5", "--failed"),
        ("all", ",".join(str(i) for i in range(24)), "--failed"),
    ]:
        add(f"failed={tag}", ["allocate", "--torque=1e-9,0,0", f"--failed={f}"], "error", (frag,))
    add("method=nope", ["allocate", "--torque=1e-9,0,0", "--method", "nope"], "error", ("nope",))
    for tag, s in [
        ("0", "0"),
        ("-1", "-1"),
        ("1", "1"),
        ("1e9", "1e9"),
        ("float", "2.5"),
        ("huge", "100000000"),
    ]:
        add(f"bench-steps={tag}", ["bench", "mpc", "--steps", s], "error", ("--steps",))
    add("bench-ipopt-steps=0", ["bench", "mpc", "--ipopt-steps", "0"], "error", ("--ipopt-steps",))
    for tag, m, frag in [
        ("nope", "nope", "nope"),
        ("heuristic-only", "pinv-clip", "exact"),
        ("dup", "active-set,active-set", "twice"),
        ("empty-item", "osqp,", "--methods"),
    ]:
        add(
            f"methods={tag}",
            ["allocators", "compare", "--methods", m],
            "error",
            ("--methods", frag),
        )
    for tag, n in [("0", "0"), ("neg", "-5"), ("float", "2.5"), ("huge", "1000000000")]:
        add(f"compare-n={tag}", ["allocators", "compare", "--n", n], "error", ("--n",))
    add("compare-seed=-1", ["allocators", "compare", "--seed", "-1"], "error", ("--seed",))
    add("compare-plot=txt", ["allocators", "compare", "--plot", "x.txt"], "error", ("--plot",))
    add("geometry-plot=noext", ["geometry", "--plot", "pic"], "error", ("--plot",))
    for tag, d in [
        ("nan", "nan"),
        ("neg", "-5"),
        ("zero", "0"),
        ("frac", "2.5"),
        ("inf", "inf"),
        ("long", "99999"),
        ("word", "ten"),
    ]:
        add(
            f"duration={tag}",
            ["mpc", "hold_srp", f"--duration={d}", "--out", "{out}"],
            "error",
            ("--duration",),
        )
    add("controller=nope", ["mpc", "hold_srp", "--controller", "nope"], "error", ("--controller",))
    for cmd in (
        ["mpc", "hold_srp"],
        ["simulate", "open_loop_step"],
        ["solve", "slew_90deg"],
        ["compare-controllers", "hold_srp"],
        ["paper", "figures"],
    ):
        add(f"out=empty-{cmd[0]}", [*cmd, "--out", ""], "error", ("--out",))
    for tag, t in [("neg", "-5"), ("zero", "0"), ("nan", "nan"), ("huge", "1e9")]:
        add(
            f"temperature={tag}",
            ["paper", "table1", "--temperature", t],
            "error",
            ("--temperature",),
        )
    add("wrong-kind-mpc", ["mpc", "slew_90deg"], "error", ("slew_90deg",))
    add("wrong-kind-solve", ["solve", "hold_srp"], "error", ("hold_srp",))
    add("wrong-kind-simulate", ["simulate", "hold_srp"], "error", ("hold_srp",))
    add("wrong-kind-spacecraft", ["geometry", "--spacecraft", "hold_srp"], "error", ("hold_srp",))
    add("no-such-file", ["solve", "{dir}/none.toml"], "error", ("none.toml", "not found"))
    add("no-such-name", ["mpc", "holdsrp"], "error", ("holdsrp",))
    add("folder", ["simulate", "{dir}"], "error", ("not found",))
    add("unknown-command", ["fly"], "error", ("fly",))
    add("missing-file-arg", ["solve"], "error", ("file",))
    add("unknown-option", ["geometry", "--colour"], "error", ("--colour",))
    add("copy-unknown", ["problems", "copy", "nope", "{out}"], "error", ("nope",))


def cases() -> list[Case]:
    """Every corpus case."""
    out: list[Case] = []
    _spacecraft(out)
    _ocp(out)
    _scenario(out)
    _open_loop(out)
    _cli(out)
    ids = [c.id for c in out]
    dup = [i for i, n in Counter(ids).items() if n > 1]
    assert not dup, dup
    return out


def counts(cs: list[Case]) -> dict:
    """{"by_class": ..., "by_kind": {kind: {class: n}}}."""
    by_kind: dict = {}
    for c in cs:
        by_kind.setdefault(c.kind, Counter())[c.expect] += 1
    return {
        "total": len(cs),
        "by_class": dict(Counter(c.expect for c in cs)),
        "by_kind": {k: dict(v) for k, v in by_kind.items()},
    }


if __name__ == "__main__":
    cs = cases()
    if len(sys.argv) == 3 and sys.argv[1] == "--write":
        dest = Path(sys.argv[2])
        for c in cs:
            d = dest / c.id.replace("/", "__")
            for name, data in c.files.items():
                (d / name).parent.mkdir(parents=True, exist_ok=True)
                (d / name).write_bytes(data)
            (d / "case.json").write_text(
                json.dumps({"argv": c.argv, "expect": c.expect, "needs": c.needs, "mode": c.mode})
            )
    print(json.dumps(counts(cs), indent=2))
