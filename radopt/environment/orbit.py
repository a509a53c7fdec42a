"""Orbit propagation: classical elements under two-body + J2, a TLE under SGP4.

Elements to position and velocity: Vallado, *Fundamentals of Astrodynamics and Applications*,
4th ed., algorithm 10 (COE2RV). Two-body + J2 acceleration (Vallado eq. 8-30, Montenbruck &
Gill 2000 eq. 3.30 with the zonal term alone):

    a = -mu r / |r|^3 - 3/2 J2 mu R_E^2 / |r|^5 [x (1 - 5 z^2/r^2), y (1 - 5 z^2/r^2),
                                                 z (3 - 5 z^2/r^2)]

integrated with scipy's DOP853 (rtol 1e-11). SGP4: Vallado et al., "Revisiting Spacetrack
Report #3" (AIAA 2006-6753), through the `sgp4` package; its TEME frame is taken as ECI.
"""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime

import numpy as np
from scipy.integrate import solve_ivp

from radopt.errors import InputError

MU_EARTH_M3_PER_S2 = 3.986004418e14
"""The Earth's gravitational parameter, m^3/s^2 (WGS 84 / EGM2008)."""

J2_EARTH = 1.08262668e-3
"""The Earth's second zonal harmonic (EGM2008, unnormalised)."""

R_EARTH_M = 6_378_137.0
"""The Earth's equatorial radius, m (WGS 84)."""


def elements_to_state(
    a_m: float,
    e: float,
    i_rad: float,
    raan_rad: float,
    argp_rad: float,
    nu_rad: float,
    mu: float = MU_EARTH_M3_PER_S2,
) -> tuple[np.ndarray, np.ndarray]:
    """ECI position (m) and velocity (m/s) of classical elements (angles in rad)."""
    p = a_m * (1.0 - e**2)
    r_pf = p / (1.0 + e * np.cos(nu_rad)) * np.array([np.cos(nu_rad), np.sin(nu_rad), 0.0])
    v_pf = np.sqrt(mu / p) * np.array([-np.sin(nu_rad), e + np.cos(nu_rad), 0.0])
    R = _rot3(-raan_rad) @ _rot1(-i_rad) @ _rot3(-argp_rad)
    return R @ r_pf, R @ v_pf


def state_to_elements(r_m, v_mps, mu: float = MU_EARTH_M3_PER_S2) -> dict[str, float]:
    """Osculating classical elements of a state: a (m), e, i, raan, argp, nu (rad) (Vallado
    algorithm 9, RV2COE; raan and argp undefined for equatorial or circular orbits are 0)."""
    r, v = np.asarray(r_m, float), np.asarray(v_mps, float)
    h = np.cross(r, v)
    n = np.cross([0.0, 0.0, 1.0], h)
    rn, vn, hn, nn = (float(np.linalg.norm(x)) for x in (r, v, h, n))
    e_vec = ((vn**2 - mu / rn) * r - np.dot(r, v) * v) / mu
    e = float(np.linalg.norm(e_vec))
    a = 1.0 / (2.0 / rn - vn**2 / mu)
    i = float(np.arccos(h[2] / hn))
    raan = float(np.arctan2(n[1], n[0])) % (2 * np.pi) if nn > 1e-9 * hn else 0.0
    if e > 1e-9 and nn > 1e-9 * hn:
        argp = float(np.arccos(np.clip(np.dot(n, e_vec) / (nn * e), -1, 1)))
        argp = 2 * np.pi - argp if e_vec[2] < 0 else argp
    else:
        argp = 0.0
    ref = e_vec / e if e > 1e-9 else (n / nn if nn > 1e-9 * hn else np.array([1.0, 0, 0]))
    nu = float(np.arctan2(np.dot(np.cross(ref, r), h) / hn, np.dot(ref, r)))
    return {
        "a_m": a,
        "e": e,
        "i_rad": i,
        "raan_rad": raan,
        "argp_rad": argp,
        "nu_rad": nu % (2 * np.pi),
    }


def _rot1(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, s], [0.0, -s, c]])


def _rot3(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])


def j2_acceleration(r_m: np.ndarray, j2: float = J2_EARTH) -> np.ndarray:
    """Two-body + J2 acceleration (m/s^2) at ECI positions r_m (3,)."""
    x, y, z = r_m
    r2 = x * x + y * y + z * z
    r = np.sqrt(r2)
    a = -MU_EARTH_M3_PER_S2 / (r2 * r) * r_m
    if j2:
        k = -1.5 * j2 * MU_EARTH_M3_PER_S2 * R_EARTH_M**2 / r2**2 / r
        zz = 5.0 * z * z / r2
        a = a + k * np.array([x * (1.0 - zz), y * (1.0 - zz), z * (3.0 - zz)])
    return a


@dataclass(frozen=True)
class OrbitSamples:
    """Position (n, 3) m and velocity (n, 3) m/s in ECI at the times t_s (n,) from the epoch."""

    t_s: np.ndarray
    r_m: np.ndarray
    v_mps: np.ndarray


def propagate_j2(r0_m, v0_mps, t_s, j2: float = J2_EARTH) -> OrbitSamples:
    """Propagate (two-body + J2; j2 = 0: two-body) to the times t_s (ascending, from 0), s."""
    t = np.asarray(t_s, dtype=float)
    if t.size == 0 or t[0] < 0 or np.any(np.diff(t) < 0):
        raise ValueError("t_s: ascending times from 0 s")

    def rhs(_t, y):
        return np.concatenate([y[3:], j2_acceleration(y[:3], j2)])

    y0 = np.concatenate([np.asarray(r0_m, float), np.asarray(v0_mps, float)])
    if t[-1] == 0.0:
        Y = np.tile(y0, (t.size, 1))
    else:
        sol = solve_ivp(
            rhs, (0.0, float(t[-1])), y0, method="DOP853", t_eval=t, rtol=1e-11, atol=1e-6
        )
        if not sol.success:  # never expected on a bound orbit above the atmosphere
            raise RuntimeError(f"orbit propagation failed: {sol.message}")
        Y = sol.y.T
    return OrbitSamples(t, Y[:, :3].copy(), Y[:, 3:].copy())


_SGP4_ERRORS = {
    1: "mean eccentricity out of range",
    2: "mean motion below zero",
    3: "perturbed eccentricity out of range",
    4: "semi-latus rectum below zero",
    6: "the orbit has decayed",
}
"""SGP4's error codes (Vallado et al. 2006; the sgp4 package's documentation)."""


def tle_satrec(line1: str, line2: str, what: str = "orbit"):
    """An sgp4 Satrec of a two-line element set (InputError naming the keys if it is bad)."""
    from sgp4.api import Satrec

    for name, line, num in (("tle_line1", line1, "1"), ("tle_line2", line2, "2")):
        if not isinstance(line, str) or len(line.rstrip()) < 69 or not line.startswith(num):
            raise InputError(
                f"{what}.{name}: expected line {num} of a TLE (69 characters starting with "
                f"{num!r}), got {line!r}"
            )
    sat = Satrec.twoline2rv(line1, line2)
    if sat.error:
        raise InputError(
            f"{what}.tle_line1: the TLE (tle_line1, tle_line2) does not initialise SGP4 "
            f"(SGP4 error {sat.error}: {_SGP4_ERRORS.get(sat.error, 'unknown')})"
        )
    return sat


def tle_epoch(sat) -> datetime:
    """The epoch of an sgp4 Satrec as an aware UTC datetime."""
    from datetime import UTC, timedelta

    jd = sat.jdsatepoch + sat.jdsatepochF
    return datetime(1970, 1, 1, tzinfo=UTC) + timedelta(days=jd - 2440587.5)


def propagate_sgp4(sat, jd) -> OrbitSamples:
    """SGP4 positions and velocities at Julian dates jd (n,) (TEME taken as ECI), SI."""
    jd = np.asarray(jd, dtype=float)
    whole = np.floor(jd)
    err, r_km, v_kmps = sat.sgp4_array(whole, jd - whole)
    if np.any(err):
        k = int(np.argmax(err != 0))
        e = int(err[k])
        raise InputError(
            f"orbit.tle_line1: SGP4 cannot propagate the TLE {(jd[k] - jd[0]) * 86400:g} s into "
            f"the run (SGP4 error {e}: {_SGP4_ERRORS.get(e, 'unknown')})"
        )
    t = (jd - jd[0]) * 86400.0
    return OrbitSamples(t, np.asarray(r_km) * 1e3, np.asarray(v_kmps) * 1e3)
