"""A small shipped catalogue of thermoelectric (TED) modules for the design search.

``QC-17-1.0-2.5`` carries the toolkit's default TED (radopt.physics.ted.TedParams, a 17-couple
module of the QC-17-1.0-2.5AS class: S 6.3 mV/K, R 0.52 Ohm, K 0.027 W/K, I_max 2.8 A). The
``TEC-*`` entries are *not datasheets*: they are the same couple scaled by couple count N and
leg side a (leg height fixed), the standard module scaling S ~ N, R ~ N / a^2, K ~ N a^2,
I_max ~ a^2 (Rowe, CRC Handbook of Thermoelectrics, 1995, ch. 11 / 54). Check any module you
buy against its datasheet and give it as a ``[[teds]]`` table of the design file.

Ratings: V_max = S T_h at T_h = 300 K (the standard relation between a module's S and V_max);
the electrical power limit is I_max V_max. Footprint side sqrt(2 N) * 1.4 a (leg pitch 1.4 a);
mass: two 0.6 mm alumina plates (3900 kg/m^3) over that footprint plus 2 N Bi2Te3 legs
(7700 kg/m^3) of a x a x 1.5 mm; solder and wires are left out (an estimate, about 0.7 g for
the QC-17 class).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from radopt.errors import InputError
from radopt.physics.ted import TedParams
from radopt.settings import REQUIRED, Settings, setting, setting_like

_BASE = TedParams()  # the QC-17-1.0-2.5AS class default of the toolkit
_BASE_COUPLES = 17
_BASE_LEG_M = 1.0e-3
_LEG_HEIGHT_M = 1.5e-3
_PLATE_M = 0.6e-3
_RHO_ALUMINA = 3900.0
_RHO_BI2TE3 = 7700.0
_T_HOT_RATING_K = 300.0


@dataclass(frozen=True)
class TedModule(Settings):
    """One TED module: the electrical/thermal parameters, ratings, mass and footprint (SI).

    A `[[teds]]` table of a design file; its parameters are declared as TedParams' are.
    """

    TABLE: ClassVar[str] = "teds"
    DISPERSIBLE: ClassVar[bool] = False

    name: str = setting(REQUIRED, "module name (used in [space] ted)", kind="string")
    seebeck_V_per_K: float = setting_like(
        TedParams, "seebeck_V_per_K", default=REQUIRED, meaning="Seebeck coefficient"
    )
    resistance_ohm: float = setting_like(
        TedParams, "resistance_ohm", default=REQUIRED, meaning="electrical resistance"
    )
    conductance_W_per_K: float = setting_like(
        TedParams, "conductance_W_per_K", default=REQUIRED, meaning="thermal conductance"
    )
    current_max_A: float = setting_like(
        TedParams, "current_max_A", default=REQUIRED, meaning="current rating"
    )
    voltage_max_V: float = setting(
        REQUIRED, "voltage rating", "V", lo=1e-4, hi=100.0, kind="number"
    )
    mass_kg: float = setting(REQUIRED, "module mass", "kg", lo=1e-6, hi=1.0, kind="number")
    side_m: float = setting(
        REQUIRED,
        "footprint side (must fit under the vane width)",
        "m",
        lo=1e-4,
        hi=0.1,
        kind="number",
    )
    source: str = ""

    @property
    def power_max_W(self) -> float:
        """Electrical power rating I_max V_max, W."""
        return self.current_max_A * self.voltage_max_V

    @property
    def params(self) -> TedParams:
        """The module as the toolkit's TedParams (the physics functions read these)."""
        return TedParams(
            seebeck_V_per_K=self.seebeck_V_per_K,
            resistance_ohm=self.resistance_ohm,
            conductance_W_per_K=self.conductance_W_per_K,
            current_max_A=self.current_max_A,
        )


def scaled_module(name: str, couples: int, leg_m: float, source: str) -> TedModule:
    """A module of `couples` couples with legs of side leg_m, scaled from the QC-17 class."""
    n = couples / _BASE_COUPLES
    g = (leg_m / _BASE_LEG_M) ** 2  # leg area ratio (height fixed)
    side = math.sqrt(2 * couples) * 1.4 * leg_m
    mass = 2 * side**2 * _PLATE_M * _RHO_ALUMINA + 2 * couples * leg_m**2 * _LEG_HEIGHT_M * (
        _RHO_BI2TE3
    )
    S = _BASE.seebeck_V_per_K * n
    return TedModule(
        name=name,
        seebeck_V_per_K=S,
        resistance_ohm=_BASE.resistance_ohm * n / g,
        conductance_W_per_K=_BASE.conductance_W_per_K * n * g,
        current_max_A=_BASE.current_max_A * g,
        voltage_max_V=S * _T_HOT_RATING_K,
        mass_kg=mass,
        side_m=side,
        source=source,
    )


_SCALED = "scaled from the QC-17 class by couple count and leg side (not a datasheet)"

CATALOGUE: dict[str, TedModule] = {
    m.name: m
    for m in (
        scaled_module(
            "QC-17-1.0-2.5", 17, 1.0e-3, "toolkit default TED (QC-17-1.0-2.5AS class, DESIGN.md)"
        ),
        scaled_module("TEC-7-1.0", 7, 1.0e-3, _SCALED),
        scaled_module("TEC-31-1.0", 31, 1.0e-3, _SCALED),
        scaled_module("TEC-17-0.6", 17, 0.6e-3, _SCALED),
    )
}
"""The shipped TED modules by name."""


def get_ted(name: str, extra: dict[str, TedModule] | None = None) -> TedModule:
    """The module called `name` (from `extra` first, then the shipped catalogue)."""
    table = {**CATALOGUE, **(extra or {})}
    if name not in table:
        raise InputError(f"unknown TED module {name!r}; known: {', '.join(table)}")
    return table[name]


__all__ = ["CATALOGUE", "TedModule", "get_ted", "scaled_module"]
