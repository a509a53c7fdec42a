"""Read an actuator design problem file (``problems/design_3u.toml``) into a DesignProblem.

Tables: ``[design]`` (the requirement: spacecraft, torque, power, dT, sink-temperature range,
mission, leak; plus optional faces, Knudsen band and peak, chamber depth, face margin),
``[space]`` (the choices: gases, pressure, gap, vane size, pairs per face, TED modules),
``[objective]`` (what to minimise, how to choose, search effort) and optional ``[[teds]]``
(TED modules of your own). Unknown keys are errors at every level; an error names the file,
the key path and the value.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from radopt.config import Key, TomlReader, table_keys
from radopt.design.layout import FACES
from radopt.design.teds import CATALOGUE, TedModule, get_ted
from radopt.errors import InputError
from radopt.physics.gas import Gas, get_gas
from radopt.physics.regimes import SELDEN_PEAK_KNUDSEN
from radopt.scenario import open_problem, resolve_spacecraft
from radopt.settings import REQUIRED, Settings, optional_number, setting
from radopt.spacecraft.model import Spacecraft, Vane

OBJECTIVES = ("power_W", "actuator_mass_kg", "dT_hold_K")
"""What [objective] minimise may name: hold power, actuator mass, hold temperature difference."""

CHOICES = ("knee", "first", "second")
"""How the chosen design is picked from the Pareto set (first/second: the best in that one)."""

PEAK_LENGTHS = ("gap", "vane_width")
"""What the force maximum's Knudsen number is referred to ([design] knudsen_peak_length)."""

_YEAR_S = 365.25 * 86400.0

_FACES_KEY = Key(
    "string",
    'faces that carry an actuator (a list, e.g. ["+x", "-x"])',
    doc_default="the faces of the spacecraft file's actuators",
)


def _range_setting(meaning: str, unit: str, lo: float, hi: float, toml: str, **kw) -> Any:
    """A [low, high] range of a design file (2 numbers, each in [lo, hi], low <= high)."""
    return setting(
        kw.pop("default", REQUIRED),
        meaning,
        unit,
        lo=lo,
        hi=hi,
        kind="vector",
        n=2,
        toml=toml,
        **kw,
    )


@dataclass(frozen=True)
class DesignProblem(Settings):
    """A design problem: requirement, search space and objective (SI; time in s).

    reference_temperature_K is the spacecraft file's sink temperature: fill pressures are
    given there, and the chamber is sealed (pressure ~ T at fixed density) elsewhere. The
    numeric keys of [design], [space] and [objective] are declared on their fields and checked
    on construction, from a file or from code alike.
    """

    TABLE: ClassVar[str] = "design"
    DISPERSIBLE: ClassVar[bool] = False
    EXTRA_KEYS: ClassVar[dict[str, Key]] = {  # read by the loader (names, lists of strings)
        "spacecraft": Key(
            "string",
            "spacecraft file giving envelope, inertia, mass, SRP surface, the faces that carry "
            "actuators and the vane material (relative to this file, then the shipped ones)",
            default="spacecraft/cubesat_3u.toml",
        ),
        "name": Key("string", "name of the outputs", doc_default="the file's stem"),
        "faces": _FACES_KEY,
        "space.gases": Key("string", 'gas presets to try, e.g. ["He", "Ar/kinetic"]'),
        "space.ted": Key(
            "string",
            f"TED modules to try (shipped: {', '.join(CATALOGUE)}, or [[teds]] names)",
            doc_default="every shipped module",
        ),
        "objective.minimise": Key(
            "string",
            f"one or two of {', '.join(OBJECTIVES)} (two: a Pareto front)",
            default="power_W, actuator_mass_kg",
        ),
    }

    name: str
    source: str
    spacecraft: Spacecraft
    faces: tuple[str, ...]
    gases: tuple[Gas, ...]
    teds: tuple[TedModule, ...]
    objectives: tuple[str, ...]
    torque_required_Nm: float = setting(
        REQUIRED,
        "torque authority required about every body axis at dT_max",
        "N m",
        lo=1e-15,
        hi=1.0,
        kind="number",
    )
    power_max_W: float = setting(
        REQUIRED,
        "TED power budget to hold the required torque (steady)",
        "W",
        lo=1e-9,
        hi=100.0,
        kind="number",
    )
    dT_max_K: float = setting(
        REQUIRED, "largest pair temperature difference", "K", lo=1e-3, hi=50.0, kind="number"
    )
    sink_range_K: tuple[float, float] = _range_setting(
        "operating sink-temperature range [low, high]",
        "K",
        100.0,
        500.0,
        "sink_temperature_K",
    )
    pressure_range_Pa: tuple[float, float] = _range_setting(
        "fill pressure range at the spacecraft's sink temperature",
        "Pa",
        1e-3,
        1e5,
        "space.pressure_Pa",
    )
    gap_range_m: tuple[float, float] = _range_setting("gap range", "m", 1e-6, 0.1, "space.gap_m")
    length_range_m: tuple[float, float] = _range_setting(
        "vane length range", "m", 1e-3, 1.0, "space.vane_length_m"
    )
    width_range_m: tuple[float, float] = _range_setting(
        "vane width range", "m", 1e-3, 1.0, "space.vane_width_m"
    )
    pairs_range: tuple[int, int] = _range_setting(
        "pairs per face, [fewest, most]", "1", 1.0, 16.0, "space.pairs_per_face"
    )
    mission_s: float = setting(
        0.0,
        "mission length (end of life)",
        "yr",
        lo=0.0,
        hi=100.0,
        toml="mission_years",
        to_si=_YEAR_S,
    )
    leak_rate_Pa_m3_per_s: float = setting(
        0.0,
        "leak throughput of each chamber (constant: the fill pressure falls linearly)",
        "Pa m^3/s",
        lo=0.0,
        hi=1e-3,
    )
    knudsen_band: tuple[float, float] = _range_setting(
        "Knudsen numbers (lambda / gap) allowed over the whole operating range",
        "1",
        1e-6,
        1e6,
        "knudsen_band",
        default=(1e-3, 10.0),
    )
    knudsen_peak: float = setting(
        SELDEN_PEAK_KNUDSEN,
        "Kn of the force maximum (Selden et al. 2009)",
        "1",
        lo=1e-4,
        hi=100.0,
    )
    knudsen_peak_length: str = setting(
        "gap",
        "length the peak's Kn refers to: the gap (Kn = lambda/d, as the paper) or the vane "
        "width (as Selden et al. refer Kn to the plate)",
        options=PEAK_LENGTHS,
    )
    chamber_depth_m: float = setting(
        0.01, "depth of each face's gas chamber (volume for the leak)", "m", lo=1e-4, hi=0.2
    )
    face_margin_m: float = setting(
        0.0, "strip kept free at every face edge (rails, cells)", "m", lo=0.0, hi=0.1
    )
    current_max_A: float | None = optional_number(
        "TED operating current limit",
        "A",
        lo=1e-4,
        hi=100.0,
        doc_default="the TED's rating",
    )
    choose: str = setting(
        "knee",
        "chosen design: knee of the front, or best in the first/second",
        options=CHOICES,
        toml="objective.choose",
    )
    max_designs: int = setting(
        20, "most designs kept on the front", "1", lo=1, hi=200, toml="objective.max_designs"
    )
    starts: int = setting(
        3,
        "IPOPT starts per discrete choice",
        "1",
        lo=1,
        hi=20,
        ceiling=True,
        toml="objective.starts",
    )
    front_points: int = setting(
        4,
        "epsilon-constraint points per discrete choice",
        "1",
        lo=0,
        hi=50,
        ceiling=True,
        toml="objective.front_points",
    )

    def check(self) -> None:
        for f, d in self.declared():
            value = getattr(self, f.name)
            if d.key.kind == "vector" and d.key.n == 2 and value[0] > value[1]:
                raise InputError(
                    f"{self.name_of(f.name)}: [low, high] with low <= high, got {list(value)}"
                )
        lo, hi = self.pairs_range
        if lo != int(lo) or hi != int(hi):
            got = list(self.pairs_range)
            raise InputError(f"{self.name_of('pairs_range')}: expected whole numbers, got {got}")
        object.__setattr__(self, "pairs_range", (int(lo), int(hi)))
        if not self.knudsen_band[0] < self.knudsen_band[1]:
            raise InputError(
                f"design.knudsen_band: needs low < high, got {list(self.knudsen_band)}"
            )
        for face in self.faces:
            if face not in FACES:
                raise InputError(f"design.faces: unknown face {face!r}; one of {', '.join(FACES)}")
        for o in self.objectives:
            if o not in OBJECTIVES:
                raise InputError(
                    f"objective.minimise: unknown objective {o!r}; one of {', '.join(OBJECTIVES)}"
                )
        if not 1 <= len(self.objectives) <= 2:
            raise InputError(
                f"objective.minimise: one or two objectives, got {list(self.objectives)!r}"
            )
        if self.choose == "second" and len(self.objectives) < 2:
            raise InputError("objective.choose: 'second' needs two objectives in minimise")

    @property
    def reference_temperature_K(self) -> float:
        """Temperature at which the fill pressure is stated (the spacecraft's sink), K."""
        return float(self.spacecraft.sink_temperature_K)

    @property
    def vane(self) -> Vane:
        """Vane material and thickness (from the spacecraft file's first pair on a face)."""
        for p in self.spacecraft.pairs:
            if p.face in self.faces:
                return p.vane
        return self.spacecraft.pairs[0].vane

    @property
    def shear_corrections(self) -> tuple[float, float]:
        """The paper model's (x, beta) of the spacecraft file (for the written file)."""
        p = self.spacecraft.pairs[0]
        return float(p.x), float(p.beta)

    @property
    def corners(self) -> tuple[tuple[float, float], ...]:
        """(sink temperature K, mission time s) of the four corners every design must hold."""
        lo, hi = self.sink_range_K
        return tuple((T, t) for T in (lo, hi) for t in (0.0, self.mission_s))


_TABLES = ("design", "space", "objective", "teds")
KEYS: dict[str, Key] = dict(
    sorted(
        {**DesignProblem.keys(), **TedModule.keys()}.items(),
        key=lambda item: _TABLES.index(item[0].split(".")[0]),
    )
)
"""Every key of a design file: kind, range, unit, default, meaning (docs/design.md): those
DesignProblem and TedModule declare."""


def _strings(r: TomlReader, key: str, default: list[str] | None = None) -> list[str]:
    if key not in r.data:
        if default is None:
            raise r.fail(key, "missing")
        return list(default)
    val = r.data[key]
    if not isinstance(val, list) or not val or not all(isinstance(v, str) for v in val):
        raise r.fail(key, f"expected a non-empty list of strings, got {val!r}")
    if len(set(val)) != len(val):
        raise r.fail(key, f"lists a value twice: {val!r}")
    return list(val)


def _custom_teds(root: TomlReader) -> dict[str, TedModule]:
    if "teds" not in root.data:
        return {}
    out: dict[str, TedModule] = {}
    for t in root.items("teds"):
        if t.has("name") and t.string("name") in out:
            raise t.fail("name", f"module {t.string('name')!r} defined twice")
        module = TedModule.read(t, source=f"{root.fname} [[teds]]")
        out[module.name] = module
    return out


def load_design(path: str | Path) -> DesignProblem:
    """Load and validate a design problem file (a path or a shipped name, e.g. design_3u)."""
    root, path = open_problem(path, {"design", "space", "objective", "teds"})
    d = root.sub("design")
    sp = root.sub("space")
    ob = root.sub("objective", required=False)
    for table in (d, sp, ob):
        table.unknown_keys(table_keys(KEYS, table.path))
    sc = resolve_spacecraft(d, Path(path).parent)  # design.spacecraft, as a scenario's
    sc_faces = sorted({p.face for p in sc.pairs}, key=FACES.index)
    gases = []
    for g in _strings(sp, "gases"):
        try:
            gases.append(get_gas(g))
        except InputError as exc:
            raise sp.fail("gases", str(exc)) from None
    custom = _custom_teds(root)
    teds = []
    # default: every module, the file's own ones too (one of a shipped name replaces it)
    names = _strings(sp, "ted", list(dict.fromkeys([*CATALOGUE, *custom])))
    for name in names:
        try:
            teds.append(get_ted(name, custom))
        except InputError as exc:
            raise sp.fail("ted", str(exc)) from None
    unused = [n for n in custom if n not in names]
    if unused:  # a module defined and never tried: never silently ignored
        raise sp.fail(
            "ted", f"does not list the [[teds]] module(s) {unused} this file defines ({names})"
        )
    return DesignProblem.read_tables(
        {"design": d, "space": sp, "objective": ob},
        name=d.string("name", Path(path).stem),
        source=str(path),
        spacecraft=sc,
        faces=tuple(_strings(d, "faces", sc_faces)),
        gases=tuple(gases),
        teds=tuple(teds),
        objectives=tuple(_strings(ob, "minimise", ["power_W", "actuator_mass_kg"])),
    )


__all__ = ["CHOICES", "KEYS", "OBJECTIVES", "PEAK_LENGTHS", "DesignProblem", "load_design"]
