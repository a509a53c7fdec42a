"""Physical constants (SI, CODATA 2018 exact values where defined)."""

BOLTZMANN_J_PER_K = 1.380649e-23
"""Boltzmann constant k, J/K (exact, SI 2019)."""

SPEED_OF_LIGHT_M_PER_S = 299_792_458.0
"""Speed of light c, m/s (exact)."""

SOLAR_FLUX_1AU_W_PER_M2 = 1367.0
"""Solar constant at 1 AU used by the paper's SRP estimate, W/m^2."""

SOLAR_PRESSURE_1AU_N_PER_M2 = SOLAR_FLUX_1AU_W_PER_M2 / SPEED_OF_LIGHT_M_PER_S
"""Solar radiation pressure on a perfect absorber at 1 AU, N/m^2 (about 4.56e-6)."""

STEFAN_BOLTZMANN_W_PER_M2_K4 = 5.670374419e-8
"""Stefan-Boltzmann constant sigma, W/(m^2 K^4)."""
