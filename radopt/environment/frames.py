"""Time scales and Earth frames at the accuracy the attitude environment needs.

ECI is the mean equator and equinox of date: the frame of the Sun's low-precision formulae
and (to the equation of the equinoxes, under 1.2 arcmin) of SGP4's TEME. ECEF turns from it by
the Greenwich mean sidereal time (IAU 1982, Vallado eq. 3-47 / Meeus eq. 12.4); nutation and
polar motion are left out. UTC stands in for UT1 and TT (their differences, under 1 s and
about 69 s, turn the Earth by under 4 arcsec and move the Sun by under 0.001 deg:
docs/environment.md).
"""

from __future__ import annotations

from datetime import UTC, datetime

import numpy as np

from radopt.errors import InputError

J2000_JD = 2451545.0
"""Julian date of the J2000 epoch (2000-01-01 12:00 TT), days."""

UNIX_EPOCH_JD = 2440587.5
"""Julian date of 1970-01-01 00:00 UTC, days."""

SECONDS_PER_DAY = 86400.0

OMEGA_EARTH_RADPS = 7.292115e-5
"""The Earth's rotation rate, rad/s (WGS 84)."""

WGS84_A_M = 6_378_137.0
"""WGS 84 equatorial radius, m."""

WGS84_F = 1.0 / 298.257223563
"""WGS 84 flattening."""


def parse_epoch_utc(text: str, what: str = "orbit.epoch_utc") -> datetime:
    """An ISO 8601 UTC time ("2027-03-20T20:25:00Z") as an aware datetime; InputError naming
    `what` otherwise."""
    if not isinstance(text, str):
        raise InputError(f"{what}: expected an ISO 8601 UTC time as a string, got {text!r}")
    s = text.strip()
    if s.endswith(("Z", "z")):
        s = s[:-1] + "+00:00"
    try:
        t = datetime.fromisoformat(s)
    except ValueError:
        raise InputError(
            f"{what}: not an ISO 8601 time (e.g. 2027-03-20T20:25:00Z), got {text!r}"
        ) from None
    if t.tzinfo is None:
        raise InputError(f"{what}: give the time zone (UTC: a trailing Z), got {text!r}")
    t = t.astimezone(UTC)
    if not 1950 <= t.year < 2050:
        raise InputError(
            f"{what}: {text!r} is outside 1950-2049, where the Sun ephemeris holds (0.01 deg)"
        )
    return t


def julian_date(epoch: datetime, t_s) -> np.ndarray:
    """Julian date (days) of epoch + t_s seconds (t_s scalar or array)."""
    return UNIX_EPOCH_JD + (epoch.timestamp() + np.asarray(t_s, dtype=float)) / SECONDS_PER_DAY


GMST_RATE_RADPS = np.radians(360.98564736629) / SECONDS_PER_DAY
"""The rate of GMST, rad/s (7.2921159e-5: one turn a sidereal day)."""


def gmst_rad(jd) -> np.ndarray:
    """Greenwich mean sidereal time, rad in [0, 2 pi): 280.46061837 + 360.98564736629 d +
    0.000387933 T^2 - T^3 / 38710000 deg, d = JD - 2451545.0, T = d / 36525 (IAU 1982;
    Meeus, *Astronomical Algorithms*, eq. 12.4; UT1 ~ UTC)."""
    d = np.asarray(jd, dtype=float) - J2000_JD
    T = d / 36525.0
    # the whole days' turns first: 360.98564736629 d = 360 d + 0.98564736629 d
    deg = 280.46061837 + 0.98564736629 * d + 360.0 * np.mod(d, 1.0)
    deg = deg + 0.000387933 * T**2 - T**3 / 38710000.0
    return np.radians(np.mod(deg, 360.0))


def eci_to_ecef(r_eci, angle_rad) -> np.ndarray:
    """Rotate vectors (..., 3) from ECI to ECEF by the Earth's angle (GMST, (..., )) about z."""
    r = np.asarray(r_eci, dtype=float)
    c, s = np.cos(angle_rad), np.sin(angle_rad)
    out = np.empty_like(r)
    out[..., 0] = c * r[..., 0] + s * r[..., 1]
    out[..., 1] = -s * r[..., 0] + c * r[..., 1]
    out[..., 2] = r[..., 2]
    return out


def ecef_to_eci(r_ecef, angle_rad) -> np.ndarray:
    """The inverse of eci_to_ecef."""
    return eci_to_ecef(r_ecef, -np.asarray(angle_rad, dtype=float))


def ecef_to_geodetic(r_ecef) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """WGS 84 geodetic (latitude rad, longitude rad, height m) of ECEF positions (..., 3) m.

    Bowring's method with three fixed-point refinements (Bowring 1976; sub-millimetre in LEO).
    """
    r = np.asarray(r_ecef, dtype=float)
    x, y, z = r[..., 0], r[..., 1], r[..., 2]
    a, f = WGS84_A_M, WGS84_F
    b = a * (1.0 - f)
    e2 = f * (2.0 - f)
    ep2 = e2 / (1.0 - e2)
    p = np.hypot(x, y)
    lon = np.arctan2(y, x)
    beta = np.arctan2(z * a, p * b)
    for _ in range(3):
        lat = np.arctan2(z + ep2 * b * np.sin(beta) ** 3, p - e2 * a * np.cos(beta) ** 3)
        beta = np.arctan2((1.0 - f) * np.sin(lat), np.cos(lat))
    # h = p cos(lat) + z sin(lat) - a sqrt(1 - e^2 sin^2 lat): no division, poles and
    # equator alike
    h = p * np.cos(lat) + z * np.sin(lat) - a * np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
    return lat, lon, h


def geodetic_to_ecef(lat_rad, lon_rad, h_m) -> np.ndarray:
    """ECEF position (..., 3) m of a WGS 84 geodetic latitude, longitude (rad) and height (m)."""
    lat, lon, h = (np.asarray(v, dtype=float) for v in (lat_rad, lon_rad, h_m))
    e2 = WGS84_F * (2.0 - WGS84_F)
    n = WGS84_A_M / np.sqrt(1.0 - e2 * np.sin(lat) ** 2)
    return np.stack(
        [
            (n + h) * np.cos(lat) * np.cos(lon),
            (n + h) * np.cos(lat) * np.sin(lon),
            (n * (1.0 - e2) + h) * np.sin(lat),
        ],
        axis=-1,
    )


def enu_to_ecef(east, north, up, lat_rad, lon_rad) -> np.ndarray:
    """Vectors (..., 3) in ECEF from their local east, north, up components at a geodetic
    latitude and longitude (rad)."""
    sl, cl = np.sin(lat_rad), np.cos(lat_rad)
    so, co = np.sin(lon_rad), np.cos(lon_rad)
    return np.stack(
        [
            -so * east - sl * co * north + cl * co * up,
            co * east - sl * so * north + cl * so * up,
            cl * north + sl * up,
        ],
        axis=-1,
    )
