"""Pieces shared by every problem file: spacecraft reference, disturbances, plant mismatch."""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import ClassVar

import numpy as np

from radopt.config import Key, TomlReader, read_toml
from radopt.dynamics.disturbances import gravity_gradient_gain_per_s2, nadir_inertial
from radopt.dynamics.orbit_disturbances import OrbitDisturbances
from radopt.dynamics.params import ModelParams
from radopt.dynamics.quaternion import check_unit_quaternion
from radopt.environment.settings import (
    EnvironmentSettings,
    OrbitSettings,
    environment_key_unused,
    orbit_key_unused,
)
from radopt.environment.timeline import build_timeline, sample_times
from radopt.errors import InputError
from radopt.physics.constants import SOLAR_PRESSURE_1AU_N_PER_M2
from radopt.problems import DEFAULT_SPACECRAFT_REF, PROBLEMS_DIR, resolve_problem, with_base
from radopt.settings import Settings, setting
from radopt.spacecraft.loader import KEYS as SPACECRAFT_KEYS
from radopt.spacecraft.loader import load_spacecraft
from radopt.spacecraft.model import Limits, Spacecraft

DEFAULT_SUN_I = (0.6, 0.8, 0.0)
"""Sun direction in the inertial frame when a problem file gives none (unit)."""

_SINK = SPACECRAFT_KEYS["thermal.sink_temperature_K"]
SINK_RANGE_K = (float(_SINK.lo or 0.0), float(_SINK.hi or 0.0))
"""Accepted sink temperature, K: the spacecraft's thermal.sink_temperature_K, and the plant's
after [mismatch] sink_temperature_offset_K."""

STEPS_MAX = 200_000
"""Most steps of an open- or closed-loop run (duration_s / dt_s): every step is held in
memory (the trajectory, the logs)."""

DURATION_KEY = Key(
    "number",
    f"run length: a whole number of dt_s, at most {STEPS_MAX} steps",
    "s",
    0.0,
    1e6,
    lo_open=True,
    ceiling=True,
)
"""[problem] duration_s of the open- and closed-loop files."""

AXIS_KEY = Key(
    "vector",
    "slew or spin axis, body frame at q0 (normalised; not zero)",
    "1",
    -1e3,
    1e3,
    [0.0, 0.0, 1.0],
    n=3,
)
"""The axis of a slew or spin: an OCP file's maneuver.axis, a scenario's phases.axis."""

LIMIT_KEYS: dict[str, Key] = {
    **{
        name: replace(key, default="the spacecraft's", doc_default="")
        for name, key in Limits.keys().items()
    },
    "limits.knudsen": Key(
        "vector",
        "band [low, high] on every pair's Knudsen number (low < high)",
        "1",
        1e-6,
        1e6,
        [1e-3, 10.0],
        n=2,
    ),
}
"""[limits] keys the OCP and closed-loop files share (problem file over spacecraft file)."""


def resolve_spacecraft(r: TomlReader, base_dir: Path) -> Spacecraft:
    """Load `spacecraft` (relative to the problem file, then to the shipped ones), default 3U."""
    name = r.key(KEYS, "problem.spacecraft")
    for cand in (base_dir / name, PROBLEMS_DIR / name):
        if name.strip() and cand.is_file():
            return load_spacecraft(cand)
    raise r.fail("spacecraft", f"file {name!r} not found next to the problem or in problems/")


@dataclass(frozen=True)
class Disturbances(Settings):
    """Disturbance settings of a scenario (SI; the [disturbances] table).

    sun_I is the unit sun direction in the inertial frame (normalised here), altitude_m sets
    the gravity-gradient gain and the nadir rotation, torque_const_Nm a constant body torque.
    """

    TABLE: ClassVar[str] = "disturbances"

    srp: bool = setting(True, "solar radiation pressure torque on")
    sun_I: np.ndarray = setting(
        DEFAULT_SUN_I,
        "sun direction, inertial frame (normalised; not zero)",
        "1",
        lo=-1e3,
        hi=1e3,
        array=True,
    )
    srp_pressure_N_per_m2: float = setting(
        SOLAR_PRESSURE_1AU_N_PER_M2,
        "solar radiation pressure (4.56e-6 at 1 AU); with an [orbit]: at 1 AU, scaled by the "
        "lit share of the Sun's disc / d^2",
        "N/m^2",
        lo=0.0,
        hi=1e-3,
    )
    gravity_gradient: bool = setting(False, "gravity-gradient torque on")
    altitude_m: float = setting(
        500e3, "circular-orbit altitude (gravity gradient, nadir)", "m", lo=1e5, hi=1e8
    )
    torque_const_Nm: np.ndarray = setting(
        (0.0, 0.0, 0.0), "constant body torque", "N m", lo=-1e-3, hi=1e-3, array=True
    )
    aero: bool = setting(False, "aerodynamic torque on (needs an [orbit]; closed loop)")
    magnetic: bool = setting(
        False, "residual-dipole magnetic torque on (needs an [orbit]; closed loop)"
    )

    def check(self) -> None:
        n = float(np.linalg.norm(self.sun_I))
        if not n >= 1e-6:
            raise InputError(
                f"disturbances.sun_I: must be a non-zero vector, got {self.sun_I.tolist()}"
            )
        unit = self.sun_I / n
        unit.flags.writeable = False
        object.__setattr__(self, "sun_I", unit)

    def params_at(self, base: ModelParams, t_s: float) -> ModelParams:
        """Model parameters with the disturbance state at time t_s."""
        gg = gravity_gradient_gain_per_s2(self.altitude_m) if self.gravity_gradient else 0.0
        return base.with_(
            sun_I=self.sun_I,
            srp_pressure_N_per_m2=self.srp_pressure_N_per_m2 if self.srp else 0.0,
            nadir_I=nadir_inertial(t_s, self.altitude_m),
            gravity_gradient_gain_per_s2=gg,
            torque_const_Nm=self.torque_const_Nm,
        )


@dataclass(frozen=True)
class Mismatch(Settings):
    """The plant's parameters as multiples of the model's (the [mismatch] table)."""

    TABLE: ClassVar[str] = "mismatch"

    force_gain: float = setting(1.0, "radiometric force multiplier", "1", lo=0.01, hi=10.0)
    inertia_scale: tuple[float, float, float] = setting(
        (1.0, 1.0, 1.0), "principal-axis inertia multipliers", "1", lo=0.1, hi=10.0
    )
    alpha_scale: float = setting(1.0, "accommodation multiplier", "1", lo=0.1, hi=10.0)
    gap_conductance_scale: float = setting(
        1.0, "gas-gap conductance multiplier", "1", lo=0.1, hi=10.0
    )
    ted_conductance_scale: float = setting(1.0, "TED conductance multiplier", "1", lo=0.1, hi=10.0)
    sink_temperature_offset_K: float = setting(
        0.0,
        f"plant sink temperature minus the model's (the sum stays in "
        f"[{SINK_RANGE_K[0]:g}, {SINK_RANGE_K[1]:g}] K)",
        "K",
        lo=-100.0,
        hi=100.0,
    )

    def plant(self, nominal: ModelParams) -> ModelParams:
        """The plant's parameters: these multiples of the nominal ones (InputError if the
        plant's sink temperature leaves the accepted range)."""
        sink = nominal.sink_temperature_K + self.sink_temperature_offset_K
        if not SINK_RANGE_K[0] <= sink <= SINK_RANGE_K[1]:
            raise InputError(
                f"mismatch.sink_temperature_offset_K: puts the plant's sink at {sink:g} K, "
                f"outside [{SINK_RANGE_K[0]:g}, {SINK_RANGE_K[1]:g}] K"
            )
        S = np.diag(np.sqrt(self.inertia_scale))
        return nominal.with_(
            force_gain=self.force_gain,
            inertia_kgm2=S @ nominal.inertia_kgm2 @ S,
            alpha_scale=self.alpha_scale,
            gap_conductance_scale=self.gap_conductance_scale,
            ted_conductance_scale=self.ted_conductance_scale,
            sink_temperature_K=sink,
        )


@dataclass(frozen=True)
class Initial(Settings):
    """The initial attitude and rate of a run (the [initial] table)."""

    TABLE: ClassVar[str] = "initial"
    DISPERSIBLE: ClassVar[bool] = False  # a campaign disperses initial errors instead

    q: np.ndarray = setting(
        (1.0, 0.0, 0.0, 0.0),
        "attitude quaternion, scalar first (unit)",
        "1",
        lo=-1.0,
        hi=1.0,
        array=True,
    )
    w_radps: np.ndarray = setting(
        (0.0, 0.0, 0.0), "body rate", "rad/s", lo=-1.0, hi=1.0, array=True, dispersible=True
    )

    def check(self) -> None:
        object.__setattr__(self, "q", check_unit_quaternion("initial.q", self.q))


KEYS: dict[str, Key] = {
    "problem.spacecraft": Key(
        "string",
        "spacecraft file, relative to the problem file, then to the shipped ones",
        default=DEFAULT_SPACECRAFT_REF,
    ),
    "problem.base": Key(
        "string",
        "a problem file this one builds on (beside it, or a shipped name): every table this "
        "file does not set comes from it, table by table (radopt.problems.with_base)",
        doc_default="none",
    ),
    **Disturbances.keys(),
    **Mismatch.keys(),
    **Initial.keys(),
}
"""Keys shared by the OCP, scenario and open-loop files (docs/keys.md)."""


def read_disturbances(root: TomlReader) -> Disturbances:
    """The optional [disturbances] table."""
    return Disturbances.read(root.sub("disturbances", required=False))


def read_orbit(
    root: TomlReader, dist: Disturbances, sc: Spacecraft, duration_s: float, dt_s: float
) -> OrbitDisturbances | None:
    """The optional [orbit] and [environment] tables: the environment sampled at every step
    of the run (None without an [orbit]: the fixed Sun of [disturbances])."""
    d = root.sub("disturbances", required=False)
    env = EnvironmentSettings.read(root.sub("environment", required=False))  # keys first
    if not root.has("orbit"):
        for key in ("aero", "magnetic"):
            if getattr(dist, key):
                raise d.fail(key, "needs an [orbit] (the wind and the field come from it)")
        if root.has("environment"):
            raise root.fail("environment", "needs an [orbit] table (the environment of what?)")
        return None
    ot = root.sub("orbit")
    orbit = OrbitSettings.read(ot)
    for key in sorted(ot.data):
        why = orbit_key_unused(key, orbit)
        if why:
            raise ot.fail(key, why)
    et = root.sub("environment", required=False)
    for key in sorted(et.data):
        why = environment_key_unused(
            key,
            env,
            earth=orbit.type != "heliocentric",
            aero=dist.aero,
            magnetic=dist.magnetic,
        )
        if why:
            raise et.fail(key, why)
    if d.has("altitude_m"):
        raise d.fail("altitude_m", "is not read with an [orbit] (the orbit sets the altitude)")
    if orbit.type != "heliocentric" and d.has("sun_I"):
        raise d.fail(
            "sun_I", f"is not read with an orbit of type {orbit.type!r} (the ephemeris sets it)"
        )
    if orbit.type == "heliocentric":
        for key in ("gravity_gradient", "aero", "magnetic"):
            if getattr(dist, key):
                raise d.fail(key, "acts near the Earth only, not in a heliocentric orbit")
    try:
        timeline = build_timeline(orbit, env, sample_times(duration_s, dt_s), dist.sun_I)
    except InputError as exc:
        raise InputError(f"{root.fname}: {exc}") from None
    return OrbitDisturbances(
        timeline,
        srp=dist.srp,
        gravity_gradient=dist.gravity_gradient,
        aero=dist.aero,
        magnetic=dist.magnetic,
        srp_pressure_1au_N_per_m2=dist.srp_pressure_N_per_m2,
        drag_coefficient=env.drag_coefficient,
        residual_dipole_Am2=env.residual_dipole_Am2,
        torque_const_Nm=tuple(float(v) for v in dist.torque_const_Nm),
        orbit_settings=orbit,
        environment_settings=env,
    )


def require_no_orbit(root: TomlReader, dist: Disturbances) -> None:
    """Files without an orbit (OCP, open loop): the orbit's torques are errors, not ignored."""
    d = root.sub("disturbances", required=False)
    for key in ("aero", "magnetic"):
        if getattr(dist, key):
            raise d.fail(key, "needs an [orbit], which only closed-loop scenarios read")


def read_mismatch(root: TomlReader, nominal: ModelParams) -> ModelParams:
    """Plant parameters from the optional [mismatch] table (multipliers on nominal values)."""
    mismatch = Mismatch.read(root.sub("mismatch", required=False))
    try:
        return mismatch.plant(nominal)
    except InputError as exc:
        raise InputError(f"{root.fname}: {exc}") from None


def open_problem(
    path: str | Path, tables: set[str], overrides: dict | None = None
) -> tuple[TomlReader, Path]:
    """Parse a problem file (a path or a shipped name) and reject unknown top-level tables.

    overrides maps dotted keys ("mismatch.force_gain", "sensors.gyro.arw_rad_per_sqrt_s",
    "failures") to values set in the parsed file before it is read, so they pass the same
    checks as the file's own values (a Monte Carlo campaign's dispersions).
    """
    path = resolve_problem(path)
    data, fname = read_toml(path)
    data = with_base(data, path)
    for dotted, value in (overrides or {}).items():
        set_dotted(data, dotted, value, fname)
    root = TomlReader(fname, data)
    root.unknown_keys(tables)
    return root, path


def read_initial(root: TomlReader) -> tuple[np.ndarray, np.ndarray]:
    """The optional [initial] table: unit quaternion q (scalar first) and body rate, rad/s."""
    ini = Initial.read(root.sub("initial", required=False))
    return ini.q, ini.w_radps


def set_dotted(data: dict, dotted: str, value, fname: str = "file") -> None:
    """Set data["a"]["b"]["c"] = value for dotted = "a.b.c", creating missing tables; value
    None removes the key (an empty ``failures`` list: no failures)."""
    parts = dotted.split(".")
    node = data
    for i, part in enumerate(parts[:-1]):
        nxt = node.setdefault(part, {})
        if not isinstance(nxt, dict):
            where = ".".join(parts[: i + 1])
            raise InputError(f"{fname}: {where} is not a table; cannot set {dotted}")
        node = nxt
    if value is None:
        node.pop(parts[-1], None)
    else:
        node[parts[-1]] = value


SPACECRAFT_LIMIT_KEYS = ("dT_max_K", "power_max_W", "current_max_A")
"""[limits] keys a problem file shares with its spacecraft file."""


def effective_limits(lim: TomlReader, keys: dict[str, Key], sc: Spacecraft) -> Spacecraft:
    """The spacecraft with the limits in force: one rule for every problem file.

    A key set in the problem file's [limits] wins; else the spacecraft file's; else the one
    default of radopt.spacecraft.model.LIMIT_DEFAULTS (current_max_A: the weakest TED's
    rating). Limits.sources says where each value came from (limits_report).
    """
    import dataclasses

    src = dict(sc.limits.sources)
    vals: dict = {}
    for k in SPACECRAFT_LIMIT_KEYS:
        base = sc.current_max_A if k == "current_max_A" else getattr(sc.limits, k)
        vals[k] = lim.key(keys, f"limits.{k}", base)
        if lim.has(k):
            src[k] = f"problem file {lim.fname}"
    rating = min(p.ted.current_max_A for p in sc.pairs)
    if vals["current_max_A"] > rating:
        raise lim.fail(
            "current_max_A",
            f"{vals['current_max_A']!r} A exceeds the weakest TED's rating {rating:g} A",
        )
    limits = dataclasses.replace(sc.limits, **vals, sources=tuple(sorted(src.items())))
    return dataclasses.replace(sc, limits=limits)


def limits_report(sc: Spacecraft, extra: dict | None = None) -> dict:
    """{key: {"value": v, "source": s}} of the limits in force (summary.json "limits").

    extra adds problem-only limits as key -> (value, source)."""
    out = {}
    for k in SPACECRAFT_LIMIT_KEYS:
        v = sc.current_max_A if k == "current_max_A" else getattr(sc.limits, k)
        out[k] = {"value": v, "source": sc.limits.source(k)}
    for k, (v, s) in (extra or {}).items():
        out[k] = {"value": v.tolist() if hasattr(v, "tolist") else v, "source": s}
    return out


def limits_text(report: dict) -> list[str]:
    """One line per limit of a limits_report, for the CLI's text output."""
    return [f"{k} = {v['value']} ({v['source']})" for k, v in report.items()]


def file_limits_report(
    path: str | Path, sc: Spacecraft, values: dict, defaults: dict[str, str] | None = None
) -> dict:
    """limits_report for a problem already loaded: values (key -> value in force) with the
    source of each read from the file's [limits] table (problem file), else the spacecraft's
    (Limits.sources), else defaults[key] (a problem-only key left at its default)."""
    data, fname = read_toml(Path(path), "problem file")
    given = data.get("limits") if isinstance(data.get("limits"), dict) else {}
    out = {}
    for k, v in values.items():
        if k in given:
            src = f"problem file {fname}"
        elif k in SPACECRAFT_LIMIT_KEYS:
            src = sc.limits.source(k)
        else:
            src = f"default ({(defaults or {}).get(k, 'the key default, docs/keys.md')})"
        out[k] = {"value": v.tolist() if hasattr(v, "tolist") else v, "source": src}
    return out
