"""Read a TOML spacecraft file into a validated Spacecraft.

Every error names the file, the key path and the problem, e.g.
``cubesat_3u.toml: actuators[3].pairs[1].direction: not a unit vector (norm 0.70)``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radopt.config import Key, read_toml
from radopt.config import TomlReader as _Reader
from radopt.errors import InputError
from radopt.log import logger
from radopt.physics.gas import Gas, get_gas
from radopt.physics.knudsen import PAPER_BOUNDS
from radopt.physics.ted import TedParams
from radopt.problems import DEFAULT_SPACECRAFT_REF, PROBLEMS_DIR, resolve_problem
from radopt.spacecraft.model import Limits, Spacecraft, Surface, Vane, VanePair
from radopt.spacecraft.thermal import pair_thermal, steady_pair_current_A

DEFAULT_SPACECRAFT = PROBLEMS_DIR / DEFAULT_SPACECRAFT_REF

_FACES = ("+x", "-x", "+y", "-y", "+z", "-z")

# Allowed keys of every table (anything else is a typo and an error).
_ROOT_KEYS = {"spacecraft", "surface", "limits", "thermal", "actuators"}
_BODY_KEYS = {"name", "mass_kg", "inertia_kgm2", "com_offset_m", "dimensions_m"}
_SURFACE_KEYS = {"specular", "diffuse", "cp_offset_m"}
_LIMITS_KEYS = {"dT_max_K", "power_max_W", "current_max_A"}
_THERMAL_KEYS = {"sink_temperature_K"}
_VANE_KEYS = {
    "length_m",
    "width_m",
    "thickness_m",
    "gap_m",
    "density_kg_per_m3",
    "specific_heat_J_per_kgK",
    "emissivity",
}
_TED_KEYS = {"seebeck_V_per_K", "resistance_ohm", "conductance_W_per_K", "current_max_A"}
_PAIR_OVERRIDES = {"gas", "alpha", "pressure_Pa", "vane", "ted", "x", "beta"}
_ACTUATOR_KEYS = {"face", "pairs"} | _PAIR_OVERRIDES
_PAIR_KEYS = {"position_m", "direction"} | _PAIR_OVERRIDES

_TED = TedParams()
_PAIR_TABLE = "actuators[i] or actuators[i].pairs[j] (a pair's value wins)"

KEYS: dict[str, Key] = {
    # [spacecraft]
    "spacecraft.name": Key("string", "name in outputs", doc_default="the file's stem"),
    "spacecraft.mass_kg": Key("number", "total mass", "kg", 0.01, 1000.0),
    "spacecraft.inertia_kgm2": Key(
        "vector",
        "inertia about the centre of mass: 3 principal values or a 3x3 array; symmetric, "
        "positive definite, J1 + J2 >= J3; every entry and eigenvalue checked",
        "kg m^2",
        1e-6,
        1e3,
        n=3,
    ),
    "spacecraft.com_offset_m": Key(
        "vector", "centre of mass from the geometric centre", "m", -1.0, 1.0, [0.0, 0.0, 0.0], n=3
    ),
    "spacecraft.dimensions_m": Key("vector", "box edge lengths", "m", 0.01, 10.0, n=3),
    # [surface]
    "surface.specular": Key("number", "specular fraction of sunlight", "1", 0.0, 1.0, 0.1),
    "surface.diffuse": Key(
        "number", "diffuse fraction (specular + diffuse <= 1)", "1", 0.0, 1.0, 0.3
    ),
    "surface.cp_offset_m": Key(
        "vector",
        "SRP centre of pressure from the centre of mass",
        "m",
        -1.0,
        1.0,
        [0.01, 0.0, 0.0],
        n=3,
    ),
    # [limits]
    "limits.dT_max_K": Key(
        "number",
        "per-pair |temperature difference| (the TEDs must hold it at the sink)",
        "K",
        1e-3,
        50.0,
        Limits.dT_max_K,
    ),
    "limits.power_max_W": Key("number", "total TED power", "W", 1e-6, 100.0, Limits.power_max_W),
    "limits.current_max_A": Key(
        "number",
        "operating TED current limit (at most the weakest TED's rating)",
        "A",
        1e-4,
        100.0,
        "the weakest TED's current_max_A",
    ),
    # [thermal]
    "thermal.sink_temperature_K": Key(
        "number", "structure (sink) and gas temperature", "K", 100.0, 500.0, 293.15
    ),
    # [[actuators]]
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
    # vane = { ... } (on an actuator or a pair)
    "vane.length_m": Key("number", "vane length", "m", 1e-3, 1.0),
    "vane.width_m": Key("number", "vane width", "m", 1e-3, 1.0),
    "vane.thickness_m": Key("number", "vane thickness", "m", 1e-6, 0.01),
    "vane.gap_m": Key("number", "gap between the hot and cold vane", "m", 1e-6, 0.1),
    "vane.density_kg_per_m3": Key("number", "vane density", "kg/m^3", 100.0, 25000.0, 2700.0),
    "vane.specific_heat_J_per_kgK": Key(
        "number", "vane specific heat", "J/(kg K)", 10.0, 5000.0, 900.0
    ),
    "vane.emissivity": Key("number", "vane emissivity", "1", 0.0, 1.0, 0.1),
    # ted = { ... } (on an actuator or a pair)
    "ted.seebeck_V_per_K": Key(
        "number", "TED Seebeck coefficient", "V/K", 1e-6, 1.0, _TED.seebeck_V_per_K
    ),
    "ted.resistance_ohm": Key(
        "number", "TED electrical resistance", "Ohm", 1e-4, 1e3, _TED.resistance_ohm
    ),
    "ted.conductance_W_per_K": Key(
        "number", "TED thermal conductance", "W/K", 1e-5, 10.0, _TED.conductance_W_per_K
    ),
    "ted.current_max_A": Key("number", "TED current rating", "A", 1e-4, 100.0, _TED.current_max_A),
}
"""Every key of a spacecraft file: kind, range, unit, default, meaning (docs/keys.md)."""


def _is_number(v) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def _inertia(r: _Reader) -> np.ndarray:
    key = "inertia_kgm2"
    if key not in r.data:
        raise r.fail(key, "missing")
    raw = r.data[key]
    flat = raw if isinstance(raw, list) else None
    if flat is not None and all(isinstance(row, list) for row in flat):
        flat = [v for row in flat for v in row]
    if flat is None or not all(_is_number(v) for v in flat):
        raise r.fail(key, f"expected 3 principal values or a 3x3 array of numbers, got {raw!r}")
    J = np.asarray(raw, dtype=float) if len(flat) in (3, 9) else np.zeros(0)
    if J.shape == (3,):
        J = np.diag(J)
    if J.shape != (3, 3):
        raise r.fail(key, f"expected 3 principal values or a 3x3 array, got {raw!r}")
    if not np.all(np.isfinite(J)):
        raise r.fail(key, f"must be finite, got {raw!r}")
    spec = KEYS["spacecraft.inertia_kgm2"]
    if np.abs(J).max() > spec.hi:
        raise r.fail(key, f"entries must be within +-{spec.hi:g} kg m^2, got {raw!r}")
    if not np.allclose(J, J.T, rtol=1e-12, atol=1e-15):
        raise r.fail(key, "not symmetric")
    eig = np.linalg.eigvalsh(J)
    if eig.min() <= 0:
        raise r.fail(key, f"not positive definite (eigenvalues {eig.tolist()})")
    if eig.min() < spec.lo:
        raise r.fail(key, f"principal moments must be >= {spec.lo:g} kg m^2, got {eig.tolist()}")
    # Triangle inequality of principal moments: any rigid body satisfies it.
    if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        raise r.fail(key, f"principal moments {eig.tolist()} violate J1 + J2 >= J3")
    return J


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
    v.unknown_keys(_VANE_KEYS)
    d = base.__dict__ if base is not None else {}

    def get(key: str):
        name = f"vane.{key}"
        return v.key(KEYS, name, d.get(key, KEYS[name].default))

    return Vane(
        length_m=get("length_m"),
        width_m=get("width_m"),
        thickness_m=get("thickness_m"),
        gap_m=get("gap_m"),
        density_kg_per_m3=get("density_kg_per_m3"),
        specific_heat_J_per_kgK=get("specific_heat_J_per_kgK"),
        emissivity=get("emissivity"),
    )


def _ted(r: _Reader, inherited: TedParams | None) -> TedParams:
    base = inherited or TedParams()
    if not r.has("ted"):
        return base
    t = r.sub("ted")
    t.unknown_keys(_TED_KEYS)
    return TedParams(**{k: t.key(KEYS, f"ted.{k}", getattr(base, k)) for k in sorted(_TED_KEYS)})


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
    for table, keys in ((body, _BODY_KEYS), (surf, _SURFACE_KEYS), (lim, _LIMITS_KEYS)):
        table.unknown_keys(keys)
    th.unknown_keys(_THERMAL_KEYS)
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
        sources=tuple((k, f"spacecraft file {fname}") for k in sorted(_LIMITS_KEYS) if lim.has(k)),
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
        inertia_kgm2=_inertia(body),
        com_offset_m=body.key(KEYS, "spacecraft.com_offset_m"),
        dimensions_m=dims,
        surface=surface,
        limits=limits,
        sink_temperature_K=sink_K,
        pairs=tuple(pairs),
        source=source,
    )
