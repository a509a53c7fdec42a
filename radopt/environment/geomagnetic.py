"""The geomagnetic field: IGRF-14 (through `ppigrf`) or its tilted dipole.

IGRF-14: Alken et al., "International Geomagnetic Reference Field: the fourteenth generation"
(IAGA Working Group V-MOD, 2024), evaluated to degree 13 by the `ppigrf` package from the
coefficient file it ships. Tilted dipole: the degree-1 terms alone (g10, g11, h11 of IGRF-14
at 2025.0), B = R^3 [3 (m . r) r - r^2 m] / r^5 with m = (g11, h11, g10) in ECEF (Wertz 1978,
appendix H): the potential V = R^3 (m . r) / r^3 and B = -grad V.
"""

from __future__ import annotations

from datetime import datetime

import numpy as np

from radopt.environment.frames import WGS84_A_M, enu_to_ecef

MAGNETIC_MODELS = ("igrf", "dipole", "none")

IGRF14_DIPOLE_2025_NT = (-29350.0, -1410.3, 4545.5)
"""IGRF-14 degree-1 Gauss coefficients g10, g11, h11 at 2025.0, nT."""

IGRF_REFERENCE_RADIUS_M = 6_371_200.0
"""The IGRF's reference radius a, m."""


def dipole_field_ecef_T(r_ecef_m) -> np.ndarray:
    """Tilted-dipole field (..., 3) in ECEF, T, at ECEF positions (..., 3) m."""
    g10, g11, h11 = IGRF14_DIPOLE_2025_NT
    m = np.array([g11, h11, g10]) * 1e-9
    r = np.asarray(r_ecef_m, dtype=float)
    rn = np.linalg.norm(r, axis=-1, keepdims=True)
    a3 = IGRF_REFERENCE_RADIUS_M**3
    return a3 * (3.0 * np.sum(m * r, axis=-1, keepdims=True) * r - rn**2 * m) / rn**5


def igrf_field_ecef_T(epoch: datetime, lat_rad, lon_rad, h_m) -> np.ndarray:
    """IGRF-14 field (n, 3) in ECEF, T, at geodetic latitude, longitude (rad) and height (m)
    (the coefficients at the epoch: their drift over a run of hours is under 0.01 %)."""
    import ppigrf

    lat = np.asarray(lat_rad, float).ravel()
    lon = np.asarray(lon_rad, float).ravel()
    h = np.asarray(h_m, float).ravel()
    be, bn, bu = ppigrf.igrf(np.degrees(lon), np.degrees(lat), h / 1e3, epoch.replace(tzinfo=None))
    be, bn, bu = (np.asarray(b, float).reshape(-1) for b in (be, bn, bu))
    return enu_to_ecef(be, bn, bu, lat, lon) * 1e-9


_ = WGS84_A_M  # the geodetic heights given here are above the WGS 84 ellipsoid
