"""Radiometric force physics: gas data, mean free path, Knudsen regimes and forces.

Every function accepts floats, NumPy arrays (broadcasting) and CasADi SX/MX symbols.
"""

from radopt.physics.constants import BOLTZMANN_J_PER_K, SOLAR_PRESSURE_1AU_N_PER_M2
from radopt.physics.design import PairDesign
from radopt.physics.forces import (
    actuator_force_N,
    effective_length_m,
    force_per_kelvin_N_per_K,
    gradient_width_m,
    normal_force_N,
    pair_force_N,
    phi_N_per_K_m,
    shear_force_corrected_N,
    shear_force_uncorrected_N,
    total_force_eq6_N,
)
from radopt.physics.gas import GAS_NAMES, PRESETS, Gas, get_gas, list_presets
from radopt.physics.knudsen import (
    Regime,
    RegimeBounds,
    classify_regime,
    knudsen_number,
)
from radopt.physics.mean_free_path import (
    mean_free_path_hard_sphere_m,
    mean_free_path_m,
    mean_free_path_vhs_m,
    pressure_for_mean_free_path_Pa,
)

__all__ = [
    "BOLTZMANN_J_PER_K",
    "SOLAR_PRESSURE_1AU_N_PER_M2",
    "GAS_NAMES",
    "PRESETS",
    "Gas",
    "PairDesign",
    "Regime",
    "RegimeBounds",
    "actuator_force_N",
    "classify_regime",
    "effective_length_m",
    "force_per_kelvin_N_per_K",
    "get_gas",
    "gradient_width_m",
    "knudsen_number",
    "list_presets",
    "mean_free_path_hard_sphere_m",
    "mean_free_path_m",
    "mean_free_path_vhs_m",
    "normal_force_N",
    "pair_force_N",
    "phi_N_per_K_m",
    "pressure_for_mean_free_path_Pa",
    "shear_force_corrected_N",
    "shear_force_uncorrected_N",
    "total_force_eq6_N",
]
