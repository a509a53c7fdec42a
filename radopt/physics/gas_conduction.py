"""Heat conduction through the rarefied gas between the two vanes of a pair.

Free-molecular limit between parallel plates (Kennard, *Kinetic Theory of Gases*, 1938, §8):
``h_fm = alpha_eff (gamma + 1) / (2 (gamma - 1)) p sqrt(k / (2 pi m T))`` W/(m^2 K), with
``alpha_eff = alpha / (2 - alpha)`` for two plates of equal accommodation. Continuum limit:
``h_c = kappa / d``. Transition regime by Sherman's interpolation (Sherman 1963, Rarefied Gas
Dynamics II): ``h = h_fm / (1 + h_fm / h_c)``.
"""

from __future__ import annotations

from typing import Any

from radopt.physics import _backend as bk
from radopt.physics.constants import BOLTZMANN_J_PER_K
from radopt.physics.gas import Gas


def free_molecular_htc_W_per_m2K(gas: Gas, p_Pa: Any, T_K: Any, alpha: Any | None = None) -> Any:
    """Free-molecular plate-to-plate heat transfer coefficient, W/(m^2 K).

    alpha overrides gas.alpha (it may be a CasADi symbol, e.g. a mismatch parameter).
    """
    bk.require_positive("p_Pa", p_Pa)
    bk.require_positive("T_K", T_K)
    a = gas.alpha if alpha is None else alpha
    a_eff = a / (2.0 - a)
    energy = (gas.gamma + 1.0) / (2.0 * (gas.gamma - 1.0))
    m = gas.molecular_mass_kg
    return bk.as_output(
        a_eff * energy * p_Pa * bk.sqrt(BOLTZMANN_J_PER_K / (2.0 * bk.PI * m * T_K))
    )


def gap_conductance_W_per_K(
    gas: Gas, p_Pa: Any, T_K: Any, gap_m: Any, area_m2: Any, alpha: Any | None = None
) -> Any:
    """Gas conductance across a gap of area area_m2, W/K (Sherman interpolation)."""
    bk.require_positive("gap_m", gap_m)
    bk.require_positive("area_m2", area_m2)
    h_fm = free_molecular_htc_W_per_m2K(gas, p_Pa, T_K, alpha)
    h_c = gas.thermal_conductivity_W_per_mK / gap_m
    return bk.as_output(area_m2 * h_fm / (1.0 + h_fm / h_c))
