"""The environment along a run: orbit, Sun, shadow, atmosphere and field at every sample.

Everything is computed once for the run's time grid (vectorised), then read per step; the
plant takes the truth, the controllers what their own copy of the models says.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import datetime

import numpy as np

from radopt.environment.atmosphere import (
    exponential_density_kg_per_m3,
    nrlmsis_density_kg_per_m3,
)
from radopt.environment.ephemeris import AU_M, sun_position_eci_m
from radopt.environment.frames import (
    GMST_RATE_RADPS,
    OMEGA_EARTH_RADPS,
    ecef_to_eci,
    ecef_to_geodetic,
    eci_to_ecef,
    gmst_rad,
    julian_date,
)
from radopt.environment.geomagnetic import dipole_field_ecef_T, igrf_field_ecef_T
from radopt.environment.orbit import (
    J2_EARTH,
    MU_EARTH_M3_PER_S2,
    elements_to_state,
    propagate_j2,
    propagate_sgp4,
    tle_satrec,
)
from radopt.environment.settings import EnvironmentSettings, OrbitSettings
from radopt.environment.shadow import lit_fraction


@dataclass(frozen=True)
class EnvironmentTimeline:
    """The environment at the times t_s (n,) from the run's start (SI, ECI).

    r_m, v_mps: the orbit (zeros in heliocentric flight); sun_I: unit vector from the
    spacecraft to the Sun; sun_distance_au; lit: the share of the Sun's disc seen (1 lit, 0
    umbra); density_kg_per_m3; wind_I_mps: the spacecraft's velocity relative to the
    co-rotating atmosphere; field_I_T: the geomagnetic field; lat_rad, lon_rad, h_m: geodetic
    sub-satellite point and height.
    """

    start_utc: datetime
    t_s: np.ndarray
    r_m: np.ndarray
    v_mps: np.ndarray
    sun_I: np.ndarray
    sun_distance_au: np.ndarray
    lit: np.ndarray
    density_kg_per_m3: np.ndarray
    wind_I_mps: np.ndarray
    field_I_T: np.ndarray
    lat_rad: np.ndarray
    lon_rad: np.ndarray
    h_m: np.ndarray
    gmst_rad: np.ndarray | None = None  # the Earth's angle, ECI -> ECEF (GMST), rad
    earth: bool = True  # False: heliocentric (no Earth: no shadow, drag, field, gradient)
    settings: dict = field(default_factory=dict)

    def index(self, t_s: float) -> int:
        """The sample at or just before t_s (clamped to the grid)."""
        k = int(np.searchsorted(self.t_s, t_s + 1e-9, side="right") - 1)
        return min(max(k, 0), self.t_s.size - 1)

    def nadir_I(self, k: int) -> np.ndarray:
        """Unit vector from the spacecraft to the Earth's centre at sample k."""
        r = self.r_m[k]
        n = float(np.linalg.norm(r))
        return -r / n if n > 0 else np.array([0.0, 0.0, -1.0])

    def gravity_gradient_gain_per_s2(self, k: int) -> float:
        """3 mu / |r|^3 at sample k, 1/s^2 (0 in heliocentric flight)."""
        if not self.earth:
            return 0.0
        return 3.0 * MU_EARTH_M3_PER_S2 / float(np.linalg.norm(self.r_m[k])) ** 3

    def eclipse_fraction(self, threshold: float = 0.5) -> float:
        """Share of the samples with less than `threshold` of the Sun seen."""
        return float(np.mean(self.lit < threshold))


def sample_times(duration_s: float, dt_s: float) -> np.ndarray:
    """0, dt, ..., duration (n + 1 samples)."""
    n = int(round(duration_s / dt_s))
    return np.arange(n + 1) * dt_s


def build_timeline(
    orbit: OrbitSettings,
    env: EnvironmentSettings,
    t_s: np.ndarray,
    sun_I_fixed: np.ndarray | None = None,
) -> EnvironmentTimeline:
    """The environment at the times t_s (s from the run's start, ascending from 0).

    sun_I_fixed: the Sun's direction in heliocentric flight (there is no ephemeris frame).
    """
    t = np.asarray(t_s, dtype=float)
    start = orbit.start()
    n = t.size
    jd = julian_date(start, t)
    settings = {
        "orbit": orbit.type,
        "shadow": env.shadow,
        "atmosphere": env.atmosphere,
        "magnetic": env.magnetic,
        "density_scale": env.density_scale,
    }
    if orbit.type == "heliocentric":
        s = np.asarray(sun_I_fixed if sun_I_fixed is not None else (1.0, 0.0, 0.0), float)
        s = s / np.linalg.norm(s)
        z3 = np.zeros((n, 3))
        zero = np.zeros(n)
        return EnvironmentTimeline(
            start,
            t,
            z3,
            z3.copy(),
            np.tile(s, (n, 1)),
            np.full(n, orbit.sun_distance_au),
            np.ones(n),
            zero,
            z3.copy(),
            z3.copy(),
            zero.copy(),
            zero.copy(),
            zero.copy(),
            earth=False,
            settings=settings,
        )
    if orbit.type == "tle":
        samples = propagate_sgp4(tle_satrec(orbit.tle_line1, orbit.tle_line2), jd)
    else:
        r0, v0 = elements_to_state(
            orbit.a_m,
            orbit.eccentricity,
            orbit.inclination_rad,
            orbit.raan_rad,
            orbit.arg_perigee_rad,
            orbit.nu_rad,
        )
        samples = propagate_j2(r0, v0, t, J2_EARTH if orbit.j2 else 0.0)
    r, v = samples.r_m, samples.v_mps
    sun = sun_position_eci_m(jd)
    d = sun - r
    dn = np.linalg.norm(d, axis=-1)
    sun_I = d / dn[:, None]
    # from the start's angle at the rate: a Julian date of 2.46e6 days keeps only 4e-5 s
    era = np.mod(gmst_rad(jd[0]) + GMST_RATE_RADPS * t, 2.0 * np.pi)
    r_ecef = eci_to_ecef(r, era)
    lat, lon, h = ecef_to_geodetic(r_ecef)
    if env.atmosphere == "nrlmsis":
        rho = nrlmsis_density_kg_per_m3(start, t, lat, lon, h, env.f107_sfu, env.f107a_sfu, env.ap)
    elif env.atmosphere == "exponential":
        rho = exponential_density_kg_per_m3(h)
    else:
        rho = np.zeros(n)
    rho = rho * env.density_scale
    # the atmosphere turns with the Earth: the wind the spacecraft meets is v - omega x r
    wind = v - np.cross(np.array([0.0, 0.0, OMEGA_EARTH_RADPS]), r)
    if env.magnetic == "igrf":
        b_ecef = igrf_field_ecef_T(start, lat, lon, h)
    elif env.magnetic == "dipole":
        b_ecef = dipole_field_ecef_T(r_ecef)
    else:
        b_ecef = np.zeros((n, 3))
    return EnvironmentTimeline(
        start,
        t,
        r,
        v,
        sun_I,
        dn / AU_M,
        lit_fraction(r, sun, env.shadow),
        rho,
        wind,
        ecef_to_eci(b_ecef, era),
        lat,
        lon,
        h,
        gmst_rad=era,
        earth=True,
        settings=settings,
    )
