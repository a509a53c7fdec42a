"""Pieces shared by every problem file: spacecraft reference, disturbances, plant mismatch."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radopt.config import TomlReader, read_toml
from radopt.dynamics.disturbances import gravity_gradient_gain_per_s2, nadir_inertial
from radopt.dynamics.params import ModelParams
from radopt.dynamics.quaternion import check_unit_quaternion
from radopt.physics.constants import SOLAR_PRESSURE_1AU_N_PER_M2
from radopt.spacecraft.loader import PROBLEMS_DIR, load_spacecraft
from radopt.spacecraft.model import Spacecraft


def resolve_spacecraft(r: TomlReader, base_dir: Path) -> Spacecraft:
    """Load `spacecraft` (relative to the problem file, then to problems/), default cubesat_3u."""
    name = r.string("spacecraft", "spacecraft/cubesat_3u.toml")
    for cand in (base_dir / name, PROBLEMS_DIR / name):
        if cand.exists():
            return load_spacecraft(cand)
    raise r.fail("spacecraft", f"file {name!r} not found next to the problem or in problems/")


@dataclass(frozen=True)
class Disturbances:
    """Disturbance settings of a scenario."""

    srp: bool = True
    sun_I: np.ndarray = None  # type: ignore[assignment]
    srp_pressure_N_per_m2: float = SOLAR_PRESSURE_1AU_N_PER_M2
    gravity_gradient: bool = False
    altitude_m: float = 500e3
    torque_const_Nm: np.ndarray = None  # type: ignore[assignment]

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
    sun = d.vector("sun_I", 3, [0.6, 0.8, 0.0])
    n = np.linalg.norm(sun)
    if n == 0:
        raise d.fail("sun_I", "must be a non-zero vector")
    return Disturbances(
        srp=d.boolean("srp", True),
        sun_I=sun / n,
        srp_pressure_N_per_m2=d.number(
            "srp_pressure_N_per_m2", SOLAR_PRESSURE_1AU_N_PER_M2, lo=0.0
        ),
        gravity_gradient=d.boolean("gravity_gradient", False),
        altitude_m=d.number("altitude_m", 500e3, positive=True),
        torque_const_Nm=d.vector("torque_const_Nm", 3, [0.0, 0.0, 0.0]),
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
    scale = m.vector("inertia_scale", 3, [1.0, 1.0, 1.0])
    if np.any(scale <= 0):
        raise m.fail("inertia_scale", f"must be > 0, got {scale.tolist()}")
    S = np.diag(np.sqrt(scale))
    return nominal.with_(
        force_gain=m.number("force_gain", 1.0, positive=True),
        inertia_kgm2=S @ nominal.inertia_kgm2 @ S,
        alpha_scale=m.number("alpha_scale", 1.0, positive=True),
        gap_conductance_scale=m.number("gap_conductance_scale", 1.0, positive=True),
        ted_conductance_scale=m.number("ted_conductance_scale", 1.0, positive=True),
        sink_temperature_K=nominal.sink_temperature_K + m.number("sink_temperature_offset_K", 0.0),
    )


def open_problem(path: str | Path, tables: set[str]) -> tuple[TomlReader, Path]:
    """Parse a problem file and reject unknown top-level tables (typos)."""
    path = Path(path)
    data, fname = read_toml(path)
    root = TomlReader(fname, data)
    root.unknown_keys(tables)
    return root, path


def read_initial(root: TomlReader) -> tuple[np.ndarray, np.ndarray]:
    """The optional [initial] table: unit quaternion q (scalar first) and body rate, rad/s."""
    ini = root.sub("initial", required=False)
    ini.unknown_keys({"q", "w_radps"})
    q0 = check_unit_quaternion(f"{root.fname}: initial.q", ini.vector("q", 4, [1, 0, 0, 0]))
    return q0, ini.vector("w_radps", 3, [0.0, 0.0, 0.0])
