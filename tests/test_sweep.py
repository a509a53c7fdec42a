"""The swept corpus (issue 25): every numeric key of every file kind at its bounds, just past
them, 0, -1, NaN and inf, each loaded from a file and classed.

The keys are the loaders' own tables (docs/keys.md and docs/design.md are rendered from the
same): spacecraft, OCP, closed-loop scenario, open-loop, campaign and design files. Each
case writes the shipped file with one key set to one value and loads it. Classes:

- ``correct``: it loads; where the key is a declared setting its value reads back as written
  (``read_back``), and the value lies in the declared range.
- ``clear_error``: a one-line InputError naming the file; past the declared range it names
  the key too.
- ``silent_wrong``: it loads with a value past the declared range, or reads back another value.
- ``traceback``: any other exception. ``hang``: over the time limit.

Half JSON and a crashed process cannot happen to a load in-process (the CLI's JSON is the
kept corpus's, tests/test_corpus.py). `python tests/test_sweep.py` prints the counts.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import math
import re
import signal
import sys
import tomllib
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from radopt.errors import InputError
from radopt.settings import Settings, _in_key_unit

ROOT = Path(__file__).resolve().parents[1]
PROBLEMS = ROOT / "radopt" / "problems"
_path = Path(__file__).with_name("corpus") / "make_corpus.py"
_spec = importlib.util.spec_from_file_location("make_corpus_sweep", _path)
corpus = importlib.util.module_from_spec(_spec)
sys.modules["make_corpus_sweep"] = corpus
_spec.loader.exec_module(corpus)

ARRAYS = {"actuators", "pairs", "phases", "failures", "faults", "schedule", "dispersions", "teds"}
"""Arrays of tables: a key in one is set in its first entry."""

_OWN_TED = {
    "name": "own",
    "seebeck_V_per_K": 6e-3,
    "resistance_ohm": 0.5,
    "conductance_W_per_K": 0.03,
    "current_max_A": 2.0,
    "voltage_max_V": 2.0,
    "mass_kg": 1e-3,
    "side_m": 5e-3,
}


def _kinds() -> dict:
    """kind -> (shipped file, loader, {key: Key})."""
    from radopt.campaign import load_campaign
    from radopt.campaign import spec as campaign_spec
    from radopt.design import problem as design_problem
    from radopt.dynamics import open_loop
    from radopt.mpc import scenario as mpc_scenario
    from radopt.ocp import problem as ocp_problem
    from radopt.scenario import KEYS as SHARED
    from radopt.spacecraft import loader

    def shared(*prefixes):
        return {k: v for k, v in SHARED.items() if k.startswith(prefixes)}

    return {
        "spacecraft": ("spacecraft/cubesat_3u.toml", loader.load_spacecraft, loader.KEYS),
        "ocp": (
            "slew_90deg.toml",
            ocp_problem.load_ocp,
            {**shared("disturbances."), **ocp_problem.KEYS},
        ),
        "scenario": (
            "hold_srp.toml",
            mpc_scenario.load_scenario,
            {**shared("disturbances.", "mismatch.", "initial."), **mpc_scenario.scenario_keys()},
        ),
        "open-loop": (
            "open_loop_step.toml",
            open_loop.load_open_loop,
            {**shared("disturbances.", "mismatch.", "initial."), **open_loop.KEYS},
        ),
        "campaign": ("campaign_hold.toml", load_campaign, campaign_spec.KEYS),
        "design": ("design_3u.toml", design_problem.load_design, design_problem.KEYS),
    }


def _values(key) -> list[tuple[str, float, bool]]:
    """(tag, value in the key's unit, inside the declared range) of a key's sweep."""
    lo, hi, integer = key.lo, key.hi, key.kind == "integer"
    out = []

    def inside(v: float) -> bool:
        if not math.isfinite(v):
            return False
        if lo is not None and (v <= lo if key.lo_open else v < lo):
            return False
        return hi is None or v <= hi

    if lo is not None:
        out.append(("lo", int(lo) if integer else float(lo), inside(lo)))
        past = lo - 1 if integer else lo - 1e-6 * max(abs(lo), 1e-3)
        out.append(("below_lo", past, inside(past)))
    if hi is not None:
        out.append(("hi", int(hi) if integer else float(hi), inside(hi)))
        past = hi + 1 if integer else hi + 1e-6 * max(abs(hi), 1e-3)
        out.append(("above_hi", past, inside(past)))
    for tag, v in (("zero", 0), ("minus_one", -1), ("nan", math.nan), ("inf", math.inf)):
        vv = v if (integer and isinstance(v, int)) else float(v)
        out.append((tag, vv, inside(float(v))))
    return out


def _path(kind: str, name: str, data: dict) -> list:
    """Where key `name` sits in a file's data (arrays of tables: their first entry), adding
    the entry a key needs where the shipped file has none."""
    parts = name.split(".")
    if kind == "spacecraft" and parts[0] in ("vane", "ted"):
        return ["actuators", 0, *parts]
    if kind == "spacecraft" and parts[:2] == ["actuators", "pairs"]:
        return ["actuators", 0, "pairs", 0, parts[2]]
    if kind == "scenario" and parts[0] == "failures":
        data.setdefault("failures", [{"t_s": 5.0, "pair": 0}])
    if kind == "scenario" and parts[0] == "faults":
        data.setdefault("faults", [{"t_s": 5.0, "kind": "ted_stuck", "pair": 0, "value": 0.01}])
    if kind == "design" and parts[0] == "teds":
        data["teds"] = [dict(_OWN_TED)]
        data["space"]["ted"] = [*data["space"].get("ted", []), _OWN_TED["name"]]
    if kind == "campaign" and parts[0] == "requirements":
        index_key = parts[1] not in ("metric", "max", "quantile")
        if index_key:
            data["requirements"] = [{"index": "RPE", "max_arcsec": 5.0}]
        return ["requirements", 0, parts[1]]
    out: list = []
    for p in parts[:-1]:
        out.append(p)
        if p in ARRAYS:
            out.append(0)
    return [*out, parts[-1]]


def _put(data: dict, path: list, value) -> None:
    node = data
    for p in path[:-1]:
        node = node.setdefault(p, {}) if isinstance(p, str) else node[p]
    node[path[-1]] = value


def _cases() -> list:
    out = []
    for kind, (_shipped, _, keys) in _kinds().items():
        for name, key in keys.items():
            if key.kind not in ("number", "integer", "vector", "custom") or (
                key.kind == "custom" and not key.n
            ):
                continue
            for tag, v, inside in _values(key):
                out.append(pytest.param(kind, name, tag, v, inside, id=f"{kind}/{name}={tag}"))
    return out


CASES = _cases()


def _settings_in(obj, depth: int = 0):
    """Every Settings instance reachable from obj through dataclass fields and tuples."""
    if depth > 4 or obj is None:
        return
    if isinstance(obj, Settings):
        yield obj
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name, None)
            if dataclasses.is_dataclass(v) or isinstance(v, tuple | list):
                yield from _settings_in(v, depth + 1)
    elif isinstance(obj, tuple | list):
        for v in obj:
            yield from _settings_in(v, depth + 1)


def read_back(obj, name: str) -> list | None:
    """The values (in the key's unit) of every declared setting `name` found in obj; None when
    no declared field holds the key (a key the loader derives a field from)."""
    found = []
    for s in _settings_in(obj):
        for f, d in type(s).declared():
            if d.toml is not None and type(s)._full(d.toml) == name:
                v = getattr(s, f.name)
                if v is None:
                    continue
                arr = np.ravel(np.asarray(v, dtype=float))
                found.append([_in_key_unit(float(x), d.to_si) for x in arr])
    return found or None


class _Timeout(BaseException):
    pass


def classify(kind: str, name: str, value, inside: bool, tmp: Path) -> tuple[str, str]:
    """(class, detail) of one case."""
    shipped, load, keys = _kinds()[kind]
    data = tomllib.loads((PROBLEMS / shipped).read_text())
    key = keys[name]
    written = [value] * (key.n or 3) if key.kind in ("vector", "custom") else value
    _put(data, _path(kind, name, data), written)
    fname = Path(shipped).name
    f = tmp / fname
    f.write_text(corpus.dumps(data))

    def alarm(signum, frame):
        raise _Timeout

    previous = signal.signal(signal.SIGALRM, alarm)
    signal.alarm(20)
    try:
        obj = load(f)
    except InputError as exc:
        msg = str(exc)
        one_line = "\n" not in msg and fname in msg
        last = name.rsplit(".", 1)[-1]
        if inside and re.search(rf"{re.escape(last)}: (each component )?must be [<>]=? ", msg):
            bounds = {f"{b:g}" for b in (key.lo, key.hi) if b is not None}
            shown = re.search(r"must be [<>]=? ([^ ,]+)", msg)
            if shown and shown.group(1) in bounds:  # refused by its own declared range
                return "range_contradiction", msg
        if one_line and (inside or last in msg):
            return "clear_error", msg
        return "unclear_error", msg
    except _Timeout:
        return "hang", "over 20 s"
    except Exception as exc:  # noqa: BLE001 - what the sweep is for
        return "traceback", f"{type(exc).__name__}: {exc}"
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)
    if not inside:
        return "silent_wrong", f"loaded {value!r}, past the declared range"
    got = read_back(obj, name)
    want = np.ravel(np.asarray(written, dtype=float))
    if got is not None and "principal values or a 3x3" in key.meaning:  # held as a matrix
        got = [list(np.diag(np.reshape(g, (3, 3)))) for g in got if len(g) == 9]
    if got is not None and "(normalised" in key.meaning:  # held as a unit vector
        want = want / np.linalg.norm(want)
    if got is not None and not any(
        len(g) == len(want) and np.allclose(g, want, rtol=1e-12, atol=0) for g in got
    ):
        return "silent_wrong", f"wrote {want.tolist()}, read back {got}"
    return "correct", ""


@pytest.mark.parametrize("kind, name, tag, value, inside", CASES)
def test_every_numeric_key_at_and_past_its_bounds(kind, name, tag, value, inside, tmp_path):
    cls, detail = classify(kind, name, value, inside, tmp_path)
    assert cls in ("correct", "clear_error"), (cls, detail)


def test_the_sweep_covers_every_file_kind():
    kinds = Counter(c.values[0] for c in CASES)
    assert set(kinds) == {"spacecraft", "ocp", "scenario", "open-loop", "campaign", "design"}
    assert sum(kinds.values()) >= 1000, kinds


if __name__ == "__main__":  # the counts by class, for the closing note
    import tempfile

    counts: Counter = Counter()
    bad = []
    for p in CASES:
        kind, name, tag, value, inside = p.values
        with tempfile.TemporaryDirectory() as tmp:
            cls, detail = classify(kind, name, value, inside, Path(tmp))
        counts[cls] += 1
        if cls not in ("correct", "clear_error"):
            bad.append((p.id, cls, detail))
    print(dict(counts), "of", len(CASES))
    for row in bad:
        print(*row)
