"""Read a TOML spacecraft file into a validated Spacecraft.

Every error names the file, the key path and the problem, e.g.
``cubesat_3u.toml: actuators[3].pairs[1].direction: not a unit vector (norm 0.70)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radopt.config import Key, read_toml, table_keys
from radopt.config import TomlReader as _Reader
from radopt.errors import InputError
from radopt.log import logger
from radopt.physics.gas import Gas, get_gas
from radopt.physics.knudsen import PAPER_BOUNDS
from radopt.physics.ted import TedParams
from radopt.problems import DEFAULT_SPACECRAFT_REF, PROBLEMS_DIR, resolve_problem
from radopt.spacecraft.model import (
    Limits,
    Spacecraft,
    Surface,
    Vane,
    VanePair,
    check_inertia,
)
from radopt.spacecraft.thermal import pair_thermal, steady_pair_current_A

DEFAULT_SPACECRAFT = PROBLEMS_DIR / DEFAULT_SPACECRAFT_REF

_FACES = ("+x", "-x", "+y", "-y", "+z", "-z")

_PAIR_OVERRIDES = {"gas", "alpha", "pressure_Pa", "vane", "ted", "x", "beta"}
_ACTUATOR_KEYS = {"face", "pairs"} | _PAIR_OVERRIDES
_PAIR_KEYS = {"position_m", "direction"} | _PAIR_OVERRIDES
_ROOT_KEYS = {"spacecraft", "surface", "limits", "thermal", "actuators"}

_PAIR_TABLE = "actuators[i] or actuators[i].pairs[j] (a pair's value wins)"

_ACTUATOR_KEY_TABLE: dict[str, Key] = {
    "actuators.face": Key("choice", "face the actuator sits on", options=_FACES),
    "actuators.gas": Key(
        "string", f'gas preset, e.g. "He/paper" (on {_PAIR_TABLE})', doc_default="required"
    ),
    "actuators.alpha": Key(
        "number",
        f"accommodation coefficient (on {_PAIR_TABLE})",
        "1",
        1e-9,
        1.0,
        "the gas preset's",
    ),
    "actuators.pressure_Pa": Key(
        "number", f"chamber gas pressure (on {_PAIR_TABLE})", "Pa", 1e-3, 1e5, "required"
    ),
    "actuators.x": Key("number", f"force-model parameter x (on {_PAIR_TABLE})", "1", 0.0, 1.0, 0.5),
    "actuators.beta": Key(
        "number", f"force-model parameter beta (on {_PAIR_TABLE})", "1", 0.0, 1.0, 0.5
    ),
    "actuators.pairs.position_m": Key(
        "vector",
        "pair position from the geometric centre (within the body + 2 cm)",
        "m",
        -10.0,
        10.0,
        n=3,
    ),
    "actuators.pairs.direction": Key(
        "vector", "unit force direction for dT > 0", "1", -1.0, 1.0, n=3
    ),
}


def _keys() -> dict[str, Key]:
    body = Spacecraft.keys()
    thermal = {k: body.pop(k) for k in list(body) if k.startswith("thermal.")}
    return {
        **body,
        **Surface.keys(),
        **Limits.keys(),
        **thermal,
        **_ACTUATOR_KEY_TABLE,
        **Vane.keys(),
        **TedParams.keys(),
    }


KEYS: dict[str, Key] = _keys()
"""Every key of a spacecraft file: kind, range, unit, default, meaning (docs/keys.md). The
body, surface, limits, vane and TED keys are those the dataclasses declare
(radopt.spacecraft.model, radopt.physics.ted: a value built in code is checked as a file's)."""


def _inertia(r: _Reader, fname: str) -> np.ndarray:
    """spacecraft.inertia_kgm2 checked as Spacecraft checks it (errors name the file)."""
    if not r.has("inertia_kgm2"):
        raise r.fail("inertia_kgm2", "missing")
    try:
        return check_inertia("spacecraft.inertia_kgm2", r.data["inertia_kgm2"])
    except InputError as exc:
        raise InputError(f"{fname}: {exc}") from None


def _gas(r: _Reader, inherited: Gas | None) -> Gas:
    if not r.has("gas"):
        if inherited is None:
            raise r.fail("gas", "missing")
        gas = inherited
    else:
        name = r.string("gas")
        try:
            gas = get_gas(name)
        except InputError as exc:
            raise r.fail("gas", str(exc)) from None
    if r.has("alpha"):
        gas = gas.with_alpha(r.key(KEYS, "actuators.alpha", None))
    return gas


def _vane(r: _Reader, inherited: Vane | None) -> Vane:
    base = inherited
    if not r.has("vane"):
        if base is None:
            raise r.fail("vane", "missing table")
        return base
    v = r.sub("vane")
    v.unknown_keys(table_keys(KEYS, "vane"))
    d = base.__dict__ if base is not None else {}

    def get(key: str):
        name = f"vane.{key}"
        return v.key(KEYS, name, d.get(key, KEYS[name].default))

    return Vane(**{key: get(key) for key in table_keys(KEYS, "vane")})


def _ted(r: _Reader, inherited: TedParams | None) -> TedParams:
    base = inherited or TedParams()
    if not r.has("ted"):
        return base
    t = r.sub("ted")
    names = table_keys(KEYS, "ted")
    t.unknown_keys(names)
    return TedParams(**{k: t.key(KEYS, f"ted.{k}", getattr(base, k)) for k in sorted(names)})


def _check_teds_hold(lim: _Reader, pairs: list[VanePair], dT_max_K: float, sink_K: float) -> None:
    """Raise unless every pair's TEDs can hold +-dT_max_K at the sink temperature (steady)."""

    for p in pairs:
        try:
            i_max = float(np.max(steady_pair_current_A(pair_thermal(p, sink_K), dT_max_K, sink_K)))
        except ValueError as exc:  # no real current: the TED cannot pump that heat
            raise lim.fail(
                "dT_max_K",
                f"pair {p.index}'s TEDs cannot hold {dT_max_K:g} K at the sink temperature "
                f"{sink_K:g} K ({exc})",
            ) from None
        if not np.isfinite(i_max):
            raise lim.fail(
                "dT_max_K", f"pair {p.index}: no finite TED current holds {dT_max_K:g} K"
            )


def _index_ranges(idx: list[int]) -> str:
    """[0, 1, 2, 5] -> "0-2, 5"."""
    out, start = [], None
    for k, i in enumerate(idx):
        if start is None:
            start = i
        if k + 1 == len(idx) or idx[k + 1] != i + 1:
            out.append(f"{start}" if start == i else f"{start}-{i}")
            start = None
    return ", ".join(out)


def knudsen_warnings(pairs, sink_K: float, fname: str = "spacecraft") -> list[str]:
    """One message per fill pressure whose Knudsen number lies outside the band in which the
    force model is valid (the transitional regime, radopt.physics.knudsen.PAPER_BOUNDS).

    The force model (paper eqs. 1-3) holds for 0.001 <= Kn <= 10; outside it the computed
    forces are extrapolations (the model is not refused: a design study may go there)."""

    lo, hi = PAPER_BOUNDS.kn_low, PAPER_BOUNDS.kn_high
    groups: dict[tuple[str, float, float], list[int]] = {}
    for p in pairs:
        kn = float(p.design(sink_K).knudsen)
        if not lo <= kn <= hi:
            groups.setdefault((p.gas.symbol, float(p.pressure_Pa), kn), []).append(p.index)
    return [
        f"{fname}: pressure_Pa = {pr:g} Pa of {gas} (pair{'s' if len(idx) > 1 else ''} "
        f"{_index_ranges(idx)}) gives Kn = {kn:.3g} at {sink_K:g} K, outside the force "
        f"model's valid Knudsen band [{lo:g}, {hi:g}] (transitional regime); its forces are "
        "extrapolated"
        for (gas, pr, kn), idx in groups.items()
    ]


def load_spacecraft(path: str | Path | None = None) -> Spacecraft:
    """Load and validate a spacecraft TOML file or shipped name (default: cubesat_3u)."""
    path = Path(path) if path is not None else DEFAULT_SPACECRAFT
    if not path.exists() and path.parent == Path(".") and path.suffix in ("", ".toml"):
        path = resolve_problem(path, kind="spacecraft")  # a shipped name (cubesat_3u)
    data, fname = read_toml(path, "spacecraft file")
    return spacecraft_from_dict(data, fname=fname, source=str(path))


def spacecraft_from_dict(data: dict, *, fname: str = "<dict>", source: str = "") -> Spacecraft:
    """Build a validated Spacecraft from parsed TOML data (errors name `fname`)."""
    root = _Reader(fname, data)
    root.unknown_keys(_ROOT_KEYS)
    body = root.sub("spacecraft")
    surf = root.sub("surface", required=False)
    lim = root.sub("limits", required=False)
    th = root.sub("thermal", required=False)
    for table in (body, surf, lim, th):
        table.unknown_keys(table_keys(KEYS, table.path))
    specular = surf.key(KEYS, "surface.specular")
    diffuse = surf.key(KEYS, "surface.diffuse")
    if specular + diffuse > 1.0:
        raise surf.fail("diffuse", f"specular + diffuse = {specular + diffuse:g} exceeds 1")
    surface = Surface(specular, diffuse, surf.key(KEYS, "surface.cp_offset_m"))
    dims = body.key(KEYS, "spacecraft.dimensions_m")
    sink_K = th.key(KEYS, "thermal.sink_temperature_K")
    half = dims / 2.0
    pairs: list[VanePair] = []
    for ia, act in enumerate(root.items("actuators")):
        act.unknown_keys(_ACTUATOR_KEYS)
        face = act.string("face")  # KEYS["actuators.face"]
        if face not in _FACES:
            raise act.fail("face", f"unknown face {face!r}; one of {', '.join(_FACES)}")
        gas_a = _gas(act, None) if act.has("gas") else None
        vane_a = _vane(act, None) if act.has("vane") else None
        ted_a = _ted(act, None)
        p_a = act.key(KEYS, "actuators.pressure_Pa", None) if act.has("pressure_Pa") else None
        for pr in act.items("pairs"):
            pr.unknown_keys(_PAIR_KEYS)
            pos = pr.key(KEYS, "actuators.pairs.position_m", None)
            if np.any(np.abs(pos) > half * (1 + 1e-9) + 0.02):
                raise pr.fail("position_m", f"{pos.tolist()} lies outside the body {dims.tolist()}")
            u = pr.key(KEYS, "actuators.pairs.direction", None)
            norm = float(np.linalg.norm(u))
            if abs(norm - 1.0) > 1e-6:
                raise pr.fail("direction", f"not a unit vector (norm {norm:.2f})")
            gas = _gas(pr, gas_a)
            pressure = (
                pr.key(KEYS, "actuators.pressure_Pa", p_a)
                if (pr.has("pressure_Pa") or p_a is not None)
                else None
            )
            if pressure is None:
                raise pr.fail("pressure_Pa", "missing (set it on the pair or its actuator)")
            pair = VanePair(
                index=len(pairs),
                actuator=ia,
                face=face,
                position_m=pos,
                direction=u / norm,
                vane=_vane(pr, vane_a),
                gas=gas,
                pressure_Pa=pressure,
                ted=_ted(pr, ted_a),
                x=pr.key(KEYS, "actuators.x", act.key(KEYS, "actuators.x")),
                beta=pr.key(KEYS, "actuators.beta", act.key(KEYS, "actuators.beta")),
            )
            try:
                pair.design(sink_K)
            except InputError as exc:
                raise pr.fail("vane", str(exc)) from None
            pairs.append(pair)
    # the operating current limit: [limits] current_max_A, else the weakest TED's rating
    rating = min(p.ted.current_max_A for p in pairs)
    limits = Limits(
        dT_max_K=lim.key(KEYS, "limits.dT_max_K"),
        power_max_W=lim.key(KEYS, "limits.power_max_W"),
        current_max_A=lim.key(KEYS, "limits.current_max_A", rating),
        sources=tuple(
            (k, f"spacecraft file {fname}")
            for k in sorted(table_keys(KEYS, "limits"))
            if lim.has(k)
        ),
    )
    if limits.current_max_A is not None and limits.current_max_A > rating:
        raise lim.fail(
            "current_max_A",
            f"{limits.current_max_A!r} A exceeds the weakest TED's rating {rating:g} A",
        )
    _check_teds_hold(lim, pairs, limits.dT_max_K, sink_K)
    for msg in knudsen_warnings(pairs, sink_K, fname):
        logger.warning("%s", msg)
    return Spacecraft(
        name=body.string("name", Path(fname).stem),
        mass_kg=body.key(KEYS, "spacecraft.mass_kg"),
        inertia_kgm2=_inertia(body, fname),
        com_offset_m=body.key(KEYS, "spacecraft.com_offset_m"),
        dimensions_m=dims,
        surface=surface,
        limits=limits,
        sink_temperature_K=sink_K,
        pairs=tuple(pairs),
        source=source,
    )
