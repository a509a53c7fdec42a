"""Spacecraft description: body, surfaces, actuators and vane pairs (validated, frozen)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from radopt.errors import InputError
from radopt.physics.design import PairDesign
from radopt.physics.gas import Gas
from radopt.physics.ted import TedParams
from radopt.settings import REQUIRED, Settings, is_number, optional_number, setting

INERTIA_RANGE_KGM2 = (1e-6, 1e3)
"""Accepted principal moments and |entries| of an inertia, kg m^2 (spacecraft.inertia_kgm2)."""


def check_inertia(name: str, raw: Any) -> np.ndarray:
    """A 3x3 inertia from 3 principal values or a 3x3 array, kg m^2 (read-only): finite,
    entries within +-1e3, symmetric, positive definite, principal moments >= 1e-6 and
    J1 + J2 >= J3 (any rigid body's triangle inequality); else InputError naming `name`."""
    flat = raw if isinstance(raw, list | tuple) else None
    if isinstance(raw, np.ndarray) and raw.dtype != object:
        flat = list(np.ravel(raw))
    elif flat is not None and all(isinstance(row, list | tuple) for row in flat):
        flat = [v for row in flat for v in row]
    if flat is None or not all(is_number(v) for v in flat):
        raise InputError(
            f"{name}: expected 3 principal values or a 3x3 array of numbers, got {raw!r}"
        )
    J = np.asarray(raw, dtype=float) if len(flat) in (3, 9) else np.zeros(0)
    if J.shape == (3,):
        J = np.diag(J)
    if J.shape != (3, 3):
        raise InputError(f"{name}: expected 3 principal values or a 3x3 array, got {raw!r}")
    if not np.all(np.isfinite(J)):
        raise InputError(f"{name}: must be finite, got {raw!r}")
    lo, hi = INERTIA_RANGE_KGM2
    if np.abs(J).max() > hi:
        raise InputError(f"{name}: entries must be within +-{hi:g} kg m^2, got {raw!r}")
    if not np.allclose(J, J.T, rtol=1e-12, atol=1e-15):
        raise InputError(f"{name}: not symmetric")
    eig = np.linalg.eigvalsh(J)
    if eig.min() <= 0:
        raise InputError(f"{name}: not positive definite (eigenvalues {eig.tolist()})")
    if eig.min() < lo:
        raise InputError(f"{name}: principal moments must be >= {lo:g} kg m^2, got {eig.tolist()}")
    if eig[0] + eig[1] < eig[2] * (1 - 1e-9):
        raise InputError(f"{name}: principal moments {eig.tolist()} violate J1 + J2 >= J3")
    J = np.array(J)
    J.flags.writeable = False
    return J


@dataclass(frozen=True)
class Vane(Settings):
    """Geometry and material of the two vanes of a pair (SI; the `vane = { ... }` table)."""

    TABLE: ClassVar[str] = "vane"
    DISPERSIBLE: ClassVar[bool] = False

    length_m: float = setting(REQUIRED, "vane length", "m", lo=1e-3, hi=1.0, kind="number")
    width_m: float = setting(REQUIRED, "vane width", "m", lo=1e-3, hi=1.0, kind="number")
    thickness_m: float = setting(REQUIRED, "vane thickness", "m", lo=1e-6, hi=0.01, kind="number")
    gap_m: float = setting(
        REQUIRED, "gap between the hot and cold vane", "m", lo=1e-6, hi=0.1, kind="number"
    )
    density_kg_per_m3: float = setting(2700.0, "vane density", "kg/m^3", lo=100.0, hi=25000.0)
    specific_heat_J_per_kgK: float = setting(
        900.0, "vane specific heat", "J/(kg K)", lo=10.0, hi=5000.0
    )
    emissivity: float = setting(0.1, "vane emissivity", "1", lo=0.0, hi=1.0)

    @property
    def area_m2(self) -> float:
        """Face area of one vane, m^2."""
        return self.length_m * self.width_m

    @property
    def heat_capacity_J_per_K(self) -> float:
        """Heat capacity of one vane, J/K."""
        return (
            self.length_m * self.width_m * self.thickness_m * self.density_kg_per_m3
        ) * self.specific_heat_J_per_kgK


@dataclass(frozen=True)
class VanePair:
    """One hot/cold vane pair: where it is, which way it pushes, and what it is made of.

    position_m is measured from the body frame origin (geometric centre), direction is the unit
    force direction for dT > 0 (body frame).
    """

    index: int
    actuator: int
    face: str
    position_m: np.ndarray
    direction: np.ndarray
    vane: Vane
    gas: Gas
    pressure_Pa: float
    ted: TedParams
    x: float = 0.5
    beta: float = 0.5

    def design(self, T_gas_K: float) -> PairDesign:
        """The physics design point of this pair at gas temperature T_gas_K."""
        return PairDesign(
            self.gas,
            self.pressure_Pa,
            T_gas_K=T_gas_K,
            length_m=self.vane.length_m,
            width_m=self.vane.width_m,
            gap_m=self.vane.gap_m,
            x=self.x,
            beta=self.beta,
        )


@dataclass(frozen=True)
class Surface(Settings):
    """Optical properties of the outer surface for SRP (fractions of incident light)."""

    TABLE: ClassVar[str] = "surface"
    DISPERSIBLE: ClassVar[bool] = False

    specular: float = setting(0.1, "specular fraction of sunlight", "1", lo=0.0, hi=1.0)
    diffuse: float = setting(0.3, "diffuse fraction (specular + diffuse <= 1)", "1", lo=0.0, hi=1.0)
    cp_offset_m: np.ndarray = setting(
        (0.01, 0.0, 0.0),
        "SRP centre of pressure from the centre of mass",
        "m",
        lo=-1.0,
        hi=1.0,
        array=True,
    )

    def check(self) -> None:
        if self.specular + self.diffuse > 1.0:
            raise InputError(
                f"surface.diffuse: specular + diffuse = {self.specular + self.diffuse:g} exceeds 1"
            )


@dataclass(frozen=True)
class Limits(Settings):
    """Operating limits of the actuators: per-pair |dT| (K), total TED power (W), TED current (A).

    current_max_A None means the TEDs' own ratings (Spacecraft.current_max_A resolves it).
    sources names where each value came from, as (key, source) pairs: "spacecraft file
    <name>" when the file's [limits] sets it, else the default's derivation (LIMIT_DEFAULTS).
    """

    TABLE: ClassVar[str] = "limits"
    DISPERSIBLE: ClassVar[bool] = False

    dT_max_K: float = setting(
        2.0,
        "per-pair |temperature difference| (the TEDs must hold it at the sink)",
        "K",
        lo=1e-3,
        hi=50.0,
    )
    power_max_W: float = setting(0.05, "total TED power", "W", lo=1e-6, hi=100.0)
    current_max_A: float | None = optional_number(
        "operating TED current limit (at most the weakest TED's rating)",
        "A",
        lo=1e-4,
        hi=100.0,
        doc_default="the weakest TED's current_max_A",
    )
    sources: tuple[tuple[str, str], ...] = ()

    def source(self, key: str) -> str:
        """Where the value of key came from ("default ..." when nothing says)."""
        return dict(self.sources).get(key, f"default ({LIMIT_DEFAULTS[key]})")


LIMIT_DEFAULTS = {
    "dT_max_K": "2 K: the force model's validity, paper section 6",
    "power_max_W": "0.05 W: the 3U's TED power budget",
    "current_max_A": "the weakest TED's current rating",
    "torque_max_Nm": "the spacecraft's pure-axis torque authority at dT_max",
}
"""How each limit's default is set when no file gives it (one default per limit; docs/keys.md)."""


@dataclass(frozen=True)
class Spacecraft(Settings):
    """A rigid spacecraft with radiometric actuators (SI, body frame at the geometric centre).

    The body's values are checked on construction as the file's [spacecraft] keys are; the
    inertia is symmetric, positive definite and meets J1 + J2 >= J3 (`check_inertia`).
    """

    TABLE: ClassVar[str] = "spacecraft"
    DISPERSIBLE: ClassVar[bool] = False

    name: str = setting(REQUIRED, "name in outputs", kind="string", doc_default="the file's stem")
    mass_kg: float = setting(REQUIRED, "total mass", "kg", lo=0.01, hi=1000.0, kind="number")
    inertia_kgm2: np.ndarray = setting(
        REQUIRED,
        "inertia about the centre of mass: 3 principal values or a 3x3 array; symmetric, "
        "positive definite, J1 + J2 >= J3; every entry and eigenvalue checked",
        "kg m^2",
        lo=1e-6,
        hi=1e3,
        kind="custom",
        n=3,
    )
    dimensions_m: np.ndarray = setting(
        REQUIRED, "box edge lengths", "m", lo=0.01, hi=10.0, kind="vector", n=3, array=True
    )
    com_offset_m: np.ndarray = setting(
        (0.0, 0.0, 0.0),
        "centre of mass from the geometric centre",
        "m",
        lo=-1.0,
        hi=1.0,
        array=True,
    )
    surface: Surface = Surface()
    limits: Limits = Limits()
    sink_temperature_K: float = setting(
        293.15,
        "structure (sink) and gas temperature",
        "K",
        lo=100.0,
        hi=500.0,
        toml="thermal.sink_temperature_K",
    )
    pairs: tuple[VanePair, ...] = ()
    source: str = ""

    def check(self) -> None:
        object.__setattr__(
            self, "inertia_kgm2", check_inertia(self.name_of("inertia_kgm2"), self.inertia_kgm2)
        )

    @property
    def n_pairs(self) -> int:
        """Number of hot/cold vane pairs."""
        return len(self.pairs)

    @property
    def current_max_A(self) -> float:
        """TED current limit of every pair, A: limits.current_max_A, else the lowest rating.

        The one default of the current limit for the OCP, the MPC and the inner loop.
        """
        if self.limits.current_max_A is not None:
            return float(self.limits.current_max_A)
        return float(min(p.ted.current_max_A for p in self.pairs))

    def positions_m(self) -> np.ndarray:
        """(n, 3) pair positions relative to the centre of mass, m."""
        return np.array([p.position_m for p in self.pairs]) - self.com_offset_m

    def directions(self) -> np.ndarray:
        """(n, 3) unit force directions."""
        return np.array([p.direction for p in self.pairs])

    def faces(self) -> list[str]:
        """Face label of each pair."""
        return [p.face for p in self.pairs]
