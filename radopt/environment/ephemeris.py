"""The Sun's position: the Astronomical Almanac's low-precision formulae.

Astronomical Almanac (US Naval Observatory / HM Nautical Almanac Office), section C "Low
precision formulas for the Sun": 0.01 deg in direction between 1950 and 2050; also Vallado,
*Fundamentals of Astrodynamics and Applications*, 4th ed., algorithm 29. The direction is
geocentric in the mean equator and equinox of date (docs/environment.md).
"""

from __future__ import annotations

import numpy as np

from radopt.environment.frames import J2000_JD

AU_M = 149_597_870_700.0
"""The astronomical unit, m (IAU 2012, exact)."""

R_SUN_M = 6.957e8
"""The Sun's nominal radius, m (IAU 2015 Resolution B3)."""


def sun_position_eci_m(jd) -> np.ndarray:
    """Geocentric position of the Sun (..., 3) in ECI, m, at Julian dates jd.

    n = JD - 2451545.0, L = 280.460 + 0.9856474 n, g = 357.528 + 0.9856003 n (deg),
    lambda = L + 1.915 sin g + 0.020 sin 2g, eps = 23.439 - 4e-7 n,
    R = 1.00014 - 0.01671 cos g - 0.00014 cos 2g (AU).
    """
    n = np.asarray(jd, dtype=float) - J2000_JD
    L = np.radians(np.mod(280.460 + 0.9856474 * n, 360.0))
    g = np.radians(np.mod(357.528 + 0.9856003 * n, 360.0))
    lam = L + np.radians(1.915) * np.sin(g) + np.radians(0.020) * np.sin(2 * g)
    eps = np.radians(23.439 - 4e-7 * n)
    R = (1.00014 - 0.01671 * np.cos(g) - 0.00014 * np.cos(2 * g)) * AU_M
    return np.stack(
        [R * np.cos(lam), R * np.cos(eps) * np.sin(lam), R * np.sin(eps) * np.sin(lam)], axis=-1
    )


def ecliptic_longitude_deg(jd) -> np.ndarray:
    """The Sun's apparent ecliptic longitude lambda, deg in [0, 360) (the same formulae)."""
    n = np.asarray(jd, dtype=float) - J2000_JD
    L = 280.460 + 0.9856474 * n
    g = np.radians(np.mod(357.528 + 0.9856003 * n, 360.0))
    return np.mod(L + 1.915 * np.sin(g) + 0.020 * np.sin(2 * g), 360.0)
