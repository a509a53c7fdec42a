"""Spacecraft description: body, surfaces, actuators and vane pairs (validated, frozen)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from radopt.physics.design import PairDesign
from radopt.physics.gas import Gas
from radopt.physics.ted import TedParams


@dataclass(frozen=True)
class Vane:
    """Geometry and material of the two vanes of a pair (SI)."""

    length_m: float
    width_m: float
    thickness_m: float
    gap_m: float
    density_kg_per_m3: float = 2700.0
    specific_heat_J_per_kgK: float = 900.0
    emissivity: float = 0.1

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
class Surface:
    """Optical properties of the outer surface for SRP (fractions of incident light)."""

    specular: float = 0.1
    diffuse: float = 0.3
    cp_offset_m: np.ndarray = field(default_factory=lambda: np.array([0.01, 0.0, 0.0]))


@dataclass(frozen=True)
class Limits:
    """Operating limits of the actuators: per-pair |dT| (K), total TED power (W), TED current (A).

    current_max_A None means the TEDs' own ratings (Spacecraft.current_max_A resolves it).
    sources names where each value came from, as (key, source) pairs: "spacecraft file
    <name>" when the file's [limits] sets it, else the default's derivation (LIMIT_DEFAULTS).
    """

    dT_max_K: float = 2.0
    power_max_W: float = 0.05
    current_max_A: float | None = None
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
class Spacecraft:
    """A rigid spacecraft with radiometric actuators (SI, body frame at the geometric centre)."""

    name: str
    mass_kg: float
    inertia_kgm2: np.ndarray
    com_offset_m: np.ndarray
    dimensions_m: np.ndarray
    surface: Surface
    limits: Limits
    sink_temperature_K: float
    pairs: tuple[VanePair, ...]
    source: str = ""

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
