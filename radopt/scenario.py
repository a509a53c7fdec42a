"""Pieces shared by every problem file: spacecraft reference, disturbances, plant mismatch."""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from radopt.config import Key, TomlReader, read_toml
from radopt.dynamics.disturbances import gravity_gradient_gain_per_s2, nadir_inertial
from radopt.dynamics.params import ModelParams
from radopt.dynamics.quaternion import check_unit_quaternion
from radopt.errors import InputError
from radopt.physics.constants import SOLAR_PRESSURE_1AU_N_PER_M2
from radopt.problems import DEFAULT_SPACECRAFT_REF, PROBLEMS_DIR, resolve_problem
from radopt.spacecraft.loader import KEYS as SPACECRAFT_KEYS
from radopt.spacecraft.loader import load_spacecraft
from radopt.spacecraft.model import Spacecraft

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

LIMIT_KEYS: dict[str, Key] = {
    "limits.dT_max_K": replace(SPACECRAFT_KEYS["limits.dT_max_K"], default="the spacecraft's"),
    "limits.power_max_W": replace(
        SPACECRAFT_KEYS["limits.power_max_W"], default="the spacecraft's"
    ),
    "limits.current_max_A": replace(
        SPACECRAFT_KEYS["limits.current_max_A"],
        default="the spacecraft's",
        meaning="TED current limit (at most the weakest TED's rating)",
    ),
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

KEYS: dict[str, Key] = {
    "problem.spacecraft": Key(
        "string",
        "spacecraft file, relative to the problem file, then to the shipped ones",
        default=DEFAULT_SPACECRAFT_REF,
    ),
    # [disturbances]
    "disturbances.srp": Key("boolean", "solar radiation pressure torque on", default=True),
    "disturbances.sun_I": Key(
        "vector",
        "sun direction, inertial frame (normalised; not zero)",
        "1",
        -1e3,
        1e3,
        list(DEFAULT_SUN_I),
        n=3,
    ),
    "disturbances.srp_pressure_N_per_m2": Key(
        "number",
        "solar radiation pressure (4.56e-6 at 1 AU)",
        "N/m^2",
        0.0,
        1e-3,
        SOLAR_PRESSURE_1AU_N_PER_M2,
    ),
    "disturbances.gravity_gradient": Key("boolean", "gravity-gradient torque on", default=False),
    "disturbances.altitude_m": Key(
        "number", "circular-orbit altitude (gravity gradient, nadir)", "m", 1e5, 1e8, 500e3
    ),
    "disturbances.torque_const_Nm": Key(
        "vector", "constant body torque", "N m", -1e-3, 1e-3, [0.0, 0.0, 0.0], n=3
    ),
    # [mismatch]: the plant's parameters as multiples of the model's
    "mismatch.force_gain": Key("number", "radiometric force multiplier", "1", 0.01, 10.0, 1.0),
    "mismatch.inertia_scale": Key(
        "vector", "principal-axis inertia multipliers", "1", 0.1, 10.0, [1.0, 1.0, 1.0], n=3
    ),
    "mismatch.alpha_scale": Key("number", "accommodation multiplier", "1", 0.1, 10.0, 1.0),
    "mismatch.gap_conductance_scale": Key(
        "number", "gas-gap conductance multiplier", "1", 0.1, 10.0, 1.0
    ),
    "mismatch.ted_conductance_scale": Key(
        "number", "TED conductance multiplier", "1", 0.1, 10.0, 1.0
    ),
    "mismatch.sink_temperature_offset_K": Key(
        "number",
        f"plant sink temperature minus the model's (the sum stays in "
        f"[{SINK_RANGE_K[0]:g}, {SINK_RANGE_K[1]:g}] K)",
        "K",
        -100.0,
        100.0,
        0.0,
    ),
    # [initial]
    "initial.q": Key(
        "vector", "attitude quaternion, scalar first (unit)", "1", -1.0, 1.0, [1, 0, 0, 0], n=4
    ),
    "initial.w_radps": Key("vector", "body rate", "rad/s", -1.0, 1.0, [0.0, 0.0, 0.0], n=3),
}
"""Keys shared by the OCP, scenario and open-loop files (docs/keys.md)."""


def resolve_spacecraft(r: TomlReader, base_dir: Path) -> Spacecraft:
    """Load `spacecraft` (relative to the problem file, then to the shipped ones), default 3U."""
    name = r.key(KEYS, "problem.spacecraft")
    for cand in (base_dir / name, PROBLEMS_DIR / name):
        if name.strip() and cand.is_file():
            return load_spacecraft(cand)
    raise r.fail("spacecraft", f"file {name!r} not found next to the problem or in problems/")


@dataclass(frozen=True)
class Disturbances:
    """Disturbance settings of a scenario (SI; the defaults are the problem files' defaults).

    sun_I is the unit sun direction in the inertial frame (normalised here), altitude_m sets
    the gravity-gradient gain and the nadir rotation, torque_const_Nm a constant body torque.
    """

    srp: bool = True
    sun_I: np.ndarray = field(default_factory=lambda: np.array(DEFAULT_SUN_I))
    srp_pressure_N_per_m2: float = SOLAR_PRESSURE_1AU_N_PER_M2
    gravity_gradient: bool = False
    altitude_m: float = 500e3
    torque_const_Nm: np.ndarray = field(default_factory=lambda: np.zeros(3))

    def __post_init__(self) -> None:
        sun = np.asarray(self.sun_I, dtype=float).reshape(-1)
        n = float(np.linalg.norm(sun)) if sun.shape == (3,) else 0.0
        if not (np.isfinite(n) and n > 0):
            raise InputError(f"Disturbances: sun_I must be a non-zero 3-vector, got {self.sun_I!r}")
        tc = np.asarray(self.torque_const_Nm, dtype=float).reshape(-1)
        if tc.shape != (3,) or not np.all(np.isfinite(tc)):
            got = self.torque_const_Nm
            raise InputError(f"Disturbances: torque_const_Nm must be 3 finite values, got {got!r}")
        object.__setattr__(self, "sun_I", sun / n)
        object.__setattr__(self, "torque_const_Nm", tc)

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


def read_disturbances(root: TomlReader) -> Disturbances:
    """The optional [disturbances] table."""
    d = root.sub("disturbances", required=False)
    d.unknown_keys(
        {
            "srp",
            "sun_I",
            "srp_pressure_N_per_m2",
            "gravity_gradient",
            "altitude_m",
            "torque_const_Nm",
        }
    )
    D = Disturbances()  # the defaults live in one place
    sun = d.key(KEYS, "disturbances.sun_I", D.sun_I)
    if not np.linalg.norm(sun) >= 1e-6:
        raise d.fail("sun_I", f"must be a non-zero vector, got {sun.tolist()}")
    return Disturbances(
        srp=d.key(KEYS, "disturbances.srp", D.srp),
        sun_I=sun,
        srp_pressure_N_per_m2=d.key(
            KEYS, "disturbances.srp_pressure_N_per_m2", D.srp_pressure_N_per_m2
        ),
        gravity_gradient=d.key(KEYS, "disturbances.gravity_gradient", D.gravity_gradient),
        altitude_m=d.key(KEYS, "disturbances.altitude_m", D.altitude_m),
        torque_const_Nm=d.key(KEYS, "disturbances.torque_const_Nm", D.torque_const_Nm),
    )


def read_mismatch(root: TomlReader, nominal: ModelParams) -> ModelParams:
    """Plant parameters from the optional [mismatch] table (multipliers on nominal values)."""
    m = root.sub("mismatch", required=False)
    m.unknown_keys(
        {
            "force_gain",
            "inertia_scale",
            "alpha_scale",
            "gap_conductance_scale",
            "ted_conductance_scale",
            "sink_temperature_offset_K",
        }
    )
    scale = m.key(KEYS, "mismatch.inertia_scale")
    S = np.diag(np.sqrt(scale))
    sink = nominal.sink_temperature_K + m.key(KEYS, "mismatch.sink_temperature_offset_K")
    if not SINK_RANGE_K[0] <= sink <= SINK_RANGE_K[1]:
        raise m.fail(
            "sink_temperature_offset_K",
            f"puts the plant's sink at {sink:g} K, outside "
            f"[{SINK_RANGE_K[0]:g}, {SINK_RANGE_K[1]:g}] K",
        )
    return nominal.with_(
        force_gain=m.key(KEYS, "mismatch.force_gain"),
        inertia_kgm2=S @ nominal.inertia_kgm2 @ S,
        alpha_scale=m.key(KEYS, "mismatch.alpha_scale"),
        gap_conductance_scale=m.key(KEYS, "mismatch.gap_conductance_scale"),
        ted_conductance_scale=m.key(KEYS, "mismatch.ted_conductance_scale"),
        sink_temperature_K=sink,
    )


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
    for dotted, value in (overrides or {}).items():
        set_dotted(data, dotted, value, fname)
    root = TomlReader(fname, data)
    root.unknown_keys(tables)
    return root, path


def read_initial(root: TomlReader) -> tuple[np.ndarray, np.ndarray]:
    """The optional [initial] table: unit quaternion q (scalar first) and body rate, rad/s."""
    ini = root.sub("initial", required=False)
    ini.unknown_keys({"q", "w_radps"})
    q0 = check_unit_quaternion(f"{root.fname}: initial.q", ini.key(KEYS, "initial.q"))
    return q0, ini.key(KEYS, "initial.w_radps")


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
