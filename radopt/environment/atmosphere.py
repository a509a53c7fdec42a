"""Upper-atmosphere mass density: NRLMSIS 2.1 (through `pymsis`) or an exponential table.

NRLMSIS 2.1: Emmert et al., "NRLMSIS 2.1: An Empirical Model of Nitric Oxide Incorporated
Into MSIS" (JGR Space Physics, 2022), evaluated by the `pymsis` package with the solar and
geomagnetic indices given here (F10.7, its 81-day mean, Ap): nothing is downloaded.
Exponential: rho = rho0 exp(-(h - h0) / H) on the band of Vallado, *Fundamentals of
Astrodynamics and Applications*, 4th ed., table 8-4 (the CIRA-72 based fit) holding h.
"""

from __future__ import annotations

from datetime import datetime

import numpy as np

ATMOSPHERE_MODELS = ("nrlmsis", "exponential", "none")

# Vallado (2013) table 8-4: base altitude h0 (km), density at h0 (kg/m^3), scale height (km)
_EXPONENTIAL = np.array(
    [
        (0, 1.225, 7.249),
        (25, 3.899e-2, 6.349),
        (30, 1.774e-2, 6.682),
        (40, 3.972e-3, 7.554),
        (50, 1.057e-3, 8.382),
        (60, 3.206e-4, 7.714),
        (70, 8.770e-5, 6.549),
        (80, 1.905e-5, 5.799),
        (90, 3.396e-6, 5.382),
        (100, 5.297e-7, 5.877),
        (110, 9.661e-8, 7.263),
        (120, 2.438e-8, 9.473),
        (130, 8.484e-9, 12.636),
        (140, 3.845e-9, 16.149),
        (150, 2.070e-9, 22.523),
        (180, 5.464e-10, 29.740),
        (200, 2.789e-10, 37.105),
        (250, 7.248e-11, 45.546),
        (300, 2.418e-11, 53.628),
        (350, 9.518e-12, 53.298),
        (400, 3.725e-12, 58.515),
        (450, 1.585e-12, 60.828),
        (500, 6.967e-13, 63.822),
        (600, 1.454e-13, 71.835),
        (700, 3.614e-14, 88.667),
        (800, 1.170e-14, 124.64),
        (900, 5.245e-15, 181.05),
        (1000, 3.019e-15, 268.00),
    ]
)


def exponential_density_kg_per_m3(h_m) -> np.ndarray:
    """rho0 exp(-(h - h0) / H) of Vallado's table 8-4, kg/m^3 (h_m geodetic height, m;
    below 0 the sea-level row, above 1000 km the last row extended)."""
    h_km = np.asarray(h_m, dtype=float) / 1e3
    k = np.clip(np.searchsorted(_EXPONENTIAL[:, 0], h_km, side="right") - 1, 0, None)
    h0, rho0, H = _EXPONENTIAL[k, 0], _EXPONENTIAL[k, 1], _EXPONENTIAL[k, 2]
    return rho0 * np.exp(-(np.maximum(h_km, 0.0) - h0) / H)


def nrlmsis_density_kg_per_m3(
    epoch: datetime, t_s, lat_rad, lon_rad, h_m, f107_sfu: float, f107a_sfu: float, ap: float
) -> np.ndarray:
    """Total mass density of NRLMSIS 2.1 (pymsis), kg/m^3, at the samples (n,): time from the
    epoch (s), geodetic latitude and longitude (rad), height (m); the indices constant."""
    import pymsis

    t = np.asarray(t_s, dtype=float)
    base = np.datetime64(epoch.replace(tzinfo=None), "ms")
    dates = base + np.round(t * 1e3).astype("timedelta64[ms]")
    n = t.size
    out = pymsis.calculate(
        dates,
        np.degrees(np.asarray(lon_rad, float)),
        np.degrees(np.asarray(lat_rad, float)),
        np.asarray(h_m, float) / 1e3,
        f107s=np.full(n, f107_sfu),
        f107as=np.full(n, f107a_sfu),
        aps=np.full((n, 7), ap),
        version=2.1,
    )
    return np.asarray(out[..., pymsis.Variable.MASS_DENSITY], dtype=float).reshape(n)
