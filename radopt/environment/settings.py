"""The [orbit] and [environment] tables of a scenario, declared once (radopt.settings)."""

from __future__ import annotations

from dataclasses import dataclass
from datetime import datetime
from typing import ClassVar

import numpy as np

from radopt.environment.atmosphere import ATMOSPHERE_MODELS
from radopt.environment.frames import parse_epoch_utc
from radopt.environment.geomagnetic import MAGNETIC_MODELS
from radopt.environment.orbit import R_EARTH_M, tle_epoch, tle_satrec
from radopt.environment.shadow import SHADOW_MODELS
from radopt.errors import InputError
from radopt.settings import Settings, optional_number, setting

ORBIT_TYPES = ("elements", "tle", "heliocentric")

HOUSING_MODELS = ("lumped", "none")

DEG = np.pi / 180.0


@dataclass(frozen=True)
class OrbitSettings(Settings):
    """Where the spacecraft flies (the [orbit] table), SI.

    type "elements": classical elements at epoch_utc, propagated under two-body + J2 (j2 =
    false: two-body); the size as altitude_km (semi-major axis minus the Earth's equatorial
    radius) or semi_major_axis_km, the phase as true_anomaly_deg or arg_latitude_deg.
    type "tle": a two-line element set under SGP4, from epoch_utc (default: the TLE's epoch).
    type "heliocentric": deep space at sun_distance_au, the Sun along [disturbances] sun_I.
    """

    TABLE: ClassVar[str] = "orbit"

    type: str = setting("elements", "orbit model", options=ORBIT_TYPES, dispersible=False)
    epoch_utc: str | None = setting(
        None,
        "start of the run, ISO 8601 UTC (e.g. 2027-03-20T20:25:00Z)",
        kind="string",
        optional=True,
        dispersible=False,
        doc_default="required for elements; a TLE's epoch",
    )
    epoch_offset_s: float = setting(
        0.0,
        "added to epoch_utc (a campaign disperses the start time with it)",
        "s",
        lo=-1e8,
        hi=1e8,
    )
    altitude_m: float | None = optional_number(
        "semi-major axis minus the Earth's equatorial radius (or semi_major_axis_km)",
        "km",
        lo=100.0,
        hi=1e6,
        to_si=1e3,
        toml="altitude_km",
        doc_default="this or semi_major_axis_km (elements)",
    )
    semi_major_axis_m: float | None = optional_number(
        "semi-major axis (or altitude_km)",
        "km",
        lo=6478.137,
        hi=1e7,
        to_si=1e3,
        toml="semi_major_axis_km",
        doc_default="this or altitude_km (elements)",
    )
    eccentricity: float = setting(0.0, "eccentricity", "1", lo=0.0, hi=0.9)
    inclination_rad: float = setting(
        0.0, "inclination", "deg", lo=0.0, hi=180.0, to_si=DEG, toml="inclination_deg"
    )
    raan_rad: float = setting(
        0.0,
        "right ascension of the ascending node",
        "deg",
        lo=-360.0,
        hi=360.0,
        to_si=DEG,
        toml="raan_deg",
    )
    arg_perigee_rad: float = setting(
        0.0, "argument of perigee", "deg", lo=-360.0, hi=360.0, to_si=DEG, toml="arg_perigee_deg"
    )
    true_anomaly_rad: float | None = optional_number(
        "true anomaly at the epoch (or arg_latitude_deg)",
        "deg",
        lo=-360.0,
        hi=360.0,
        to_si=DEG,
        doc_default="0",
        toml="true_anomaly_deg",
    )
    arg_latitude_rad: float | None = optional_number(
        "argument of latitude (perigee + true anomaly) at the epoch, for circular orbits",
        "deg",
        lo=-360.0,
        hi=360.0,
        to_si=DEG,
        toml="arg_latitude_deg",
        doc_default="none (true_anomaly_deg)",
    )
    j2: bool = setting(True, "the Earth's J2 in the propagation (false: two-body)")
    tle_line1: str | None = setting(
        None,
        "first line of the TLE (type tle)",
        kind="string",
        optional=True,
        dispersible=False,
        doc_default="required for tle",
    )
    tle_line2: str | None = setting(
        None,
        "second line of the TLE (type tle)",
        kind="string",
        optional=True,
        dispersible=False,
        doc_default="required for tle",
    )
    sun_distance_au: float = setting(
        1.0, "distance from the Sun (type heliocentric)", "AU", lo=0.05, hi=100.0
    )

    def check(self) -> None:
        given = {
            name
            for name in (
                "altitude_km",
                "semi_major_axis_km",
                "true_anomaly_deg",
                "arg_latitude_deg",
                "tle_line1",
                "tle_line2",
            )
            if getattr(self, _field(name)) is not None
        }
        takes = {
            "elements": {
                "altitude_km",
                "semi_major_axis_km",
                "true_anomaly_deg",
                "arg_latitude_deg",
            },
            "tle": {"tle_line1", "tle_line2"},
            "heliocentric": set(),
        }[self.type]
        for name in sorted(given - takes):
            raise InputError(f"orbit.{name}: is not read by an orbit of type {self.type!r}")
        if self.type == "elements":
            if self.epoch_utc is None:
                raise InputError("orbit.epoch_utc: missing (an orbit of elements starts at it)")
            size = given & {"altitude_km", "semi_major_axis_km"}
            if len(size) != 1:
                raise InputError(
                    "orbit.altitude_km: give altitude_km or semi_major_axis_km (one of them)"
                )
            if {"true_anomaly_deg", "arg_latitude_deg"} <= given:
                raise InputError(
                    "orbit.arg_latitude_deg: give true_anomaly_deg or arg_latitude_deg, not both"
                )
            perigee = self.a_m * (1.0 - self.eccentricity)
            if perigee < R_EARTH_M + 100e3:
                raise InputError(
                    f"orbit.eccentricity: the perigee ({(perigee - R_EARTH_M) / 1e3:.0f} km) is "
                    f"below 100 km; the orbit would decay (a = "
                    f"{self.a_m / 1e3:.1f} km, e = {self.eccentricity:g})"
                )
        if self.type == "tle" and given & {"tle_line1", "tle_line2"} != {"tle_line1", "tle_line2"}:
            raise InputError(
                "orbit.tle_line1: an orbit of type 'tle' needs tle_line1 and tle_line2"
            )
        if self.epoch_utc is not None:
            parse_epoch_utc(self.epoch_utc)
        if self.type == "tle":
            tle_satrec(self.tle_line1, self.tle_line2)
        start = self.start()
        if not 1950 <= start.year < 2050:
            raise InputError(
                f"orbit.epoch_offset_s: the run would start at {start.isoformat()}, outside "
                f"1950-2049 where the Sun ephemeris holds"
            )

    @property
    def a_m(self) -> float:
        """The semi-major axis, m (elements)."""
        if self.semi_major_axis_m is not None:
            return float(self.semi_major_axis_m)
        return R_EARTH_M + float(self.altitude_m or 0.0)

    @property
    def nu_rad(self) -> float:
        """True anomaly at the epoch, rad (from arg_latitude_deg if that is given)."""
        if self.arg_latitude_rad is not None:
            return float(self.arg_latitude_rad) - self.arg_perigee_rad
        return float(self.true_anomaly_rad or 0.0)

    def start(self) -> datetime:
        """The UTC time the run starts: epoch_utc (or the TLE's epoch) + epoch_offset_s."""
        from datetime import timedelta

        if self.epoch_utc is not None:
            t0 = parse_epoch_utc(self.epoch_utc)
        elif self.type == "tle":
            t0 = tle_epoch(tle_satrec(self.tle_line1, self.tle_line2))
        else:
            t0 = parse_epoch_utc("2027-03-20T20:25:00Z")
        return t0 + timedelta(seconds=self.epoch_offset_s)


def _field(key: str) -> str:
    """The field of an [orbit] key: its SI name."""
    return {
        "altitude_km": "altitude_m",
        "semi_major_axis_km": "semi_major_axis_m",
        "true_anomaly_deg": "true_anomaly_rad",
        "arg_latitude_deg": "arg_latitude_rad",
    }.get(key, key)


@dataclass(frozen=True)
class EnvironmentSettings(Settings):
    """What of the orbit's environment acts (the [environment] table), SI.

    Defaults: moderate solar activity, F10.7 = F10.7a = 150 sfu and Ap = 15 (the middle of the
    range of ISO 14222:2013 table 2's activity levels), the flat-plate drag coefficient 2.2
    (Vallado 2013, section 8.6.2), no residual dipole; housings (radopt.environment.housing)
    off, and when on: 150 J/K (about 170 g of aluminium), a white-paint-like a_s = 0.3 and
    e = 0.8, 0.2 W/K to the structure, the Earth's 237 W/m^2 and 0.30 (Gilmore 2002).
    """

    TABLE: ClassVar[str] = "environment"

    shadow: str = setting("conical", "Earth shadow model", options=SHADOW_MODELS, dispersible=False)
    atmosphere: str = setting(
        "nrlmsis", "upper-atmosphere density model", options=ATMOSPHERE_MODELS, dispersible=False
    )
    magnetic: str = setting(
        "igrf", "geomagnetic field model", options=MAGNETIC_MODELS, dispersible=False
    )
    residual_dipole_Am2: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0),
        "the spacecraft's residual magnetic dipole, body axes",
        "A m^2",
        lo=-10.0,
        hi=10.0,
    )
    density_scale: float = setting(
        1.0, "multiplier on the atmosphere model's density", "1", lo=0.01, hi=100.0
    )
    f107_sfu: float = setting(150.0, "F10.7 solar flux, daily (NRLMSIS)", "sfu", lo=50.0, hi=400.0)
    f107a_sfu: float = setting(
        150.0, "F10.7 solar flux, 81-day mean (NRLMSIS)", "sfu", lo=50.0, hi=400.0
    )
    ap: float = setting(15.0, "geomagnetic Ap index (NRLMSIS)", "1", lo=0.0, hi=400.0)
    drag_coefficient: float = setting(
        2.2, "drag coefficient of each facet (flat plate)", "1", lo=0.5, hi=5.0
    )
    housing: str = setting(
        "none",
        "actuator housings' (sinks') temperatures: one lumped node per face in sunlight, "
        "Earth infrared and albedo (none: the spacecraft's sink throughout)",
        options=HOUSING_MODELS,
        dispersible=False,
    )
    housing_heat_capacity_J_per_K: float = setting(
        150.0, "heat capacity of a face's housing", "J/K", lo=1.0, hi=1e5
    )
    housing_absorptivity: float = setting(
        0.3, "solar absorptivity of a housing's outer surface", "1", lo=0.0, hi=1.0
    )
    housing_emissivity: float = setting(
        0.8, "infrared emissivity of a housing's outer surface", "1", lo=0.01, hi=1.0
    )
    housing_conductance_W_per_K: float = setting(
        0.2,
        "conductance from a housing to the structure (at the sink temperature)",
        "W/K",
        lo=0.0,
        hi=100.0,
    )
    earth_ir_W_per_m2: float = setting(
        237.0, "the Earth's outgoing infrared (Gilmore 2002 table 2.3)", "W/m^2", lo=0.0, hi=500.0
    )
    albedo: float = setting(
        0.30, "the Earth's albedo (Gilmore 2002 table 2.3)", "1", lo=0.0, hi=1.0
    )


ORBIT_READS = {
    "elements": {
        "type",
        "epoch_utc",
        "epoch_offset_s",
        "altitude_km",
        "semi_major_axis_km",
        "eccentricity",
        "inclination_deg",
        "raan_deg",
        "arg_perigee_deg",
        "true_anomaly_deg",
        "arg_latitude_deg",
        "j2",
    },
    "tle": {"type", "epoch_utc", "epoch_offset_s", "tle_line1", "tle_line2"},
    "heliocentric": {"type", "sun_distance_au"},
}
"""The [orbit] keys each orbit type reads (any other is an error, never ignored)."""

_HOUSING_KEYS = {
    "housing_heat_capacity_J_per_K",
    "housing_absorptivity",
    "housing_emissivity",
    "housing_conductance_W_per_K",
    "earth_ir_W_per_m2",
    "albedo",
}


def orbit_key_unused(key: str, orbit: OrbitSettings) -> str | None:
    """Why an [orbit] key does nothing in this orbit (None: it acts)."""
    if key not in ORBIT_READS[orbit.type]:
        return f"is not read by an orbit of type {orbit.type!r}"
    return None


def environment_key_unused(
    key: str, env: EnvironmentSettings, *, earth: bool, aero: bool, magnetic: bool
) -> str | None:
    """Why an [environment] key does nothing (None: it acts): earth False in heliocentric
    flight; aero and magnetic the [disturbances] switches. The atmosphere's and the field's
    choices are reported (the density range) or act through their torque."""
    if not earth:
        return "is not read in a heliocentric orbit (no Earth: no shadow, air or field)"
    if key in ("density_scale", "drag_coefficient", "f107_sfu", "f107a_sfu", "ap"):
        if not aero:
            return "acts through the aerodynamic torque, which is off (disturbances.aero)"
        if env.atmosphere == "none":
            return "is not read with atmosphere = 'none'"
        if key in ("f107_sfu", "f107a_sfu", "ap") and env.atmosphere != "nrlmsis":
            return f"is an NRLMSIS input, not read by atmosphere = {env.atmosphere!r}"
    if key in ("magnetic", "residual_dipole_Am2") and not magnetic:
        return "acts through the magnetic torque, which is off (disturbances.magnetic)"
    if key == "residual_dipole_Am2" and env.magnetic == "none":
        return "is not read with magnetic = 'none' (no field to turn it)"
    if key in _HOUSING_KEYS and env.housing != "lumped":
        return "is a housing property, not read with housing = 'none'"
    return None
