"""The keys a campaign may disperse, and the checks that a dispersion acts in its scenario.

A leaf of the campaign package: spec (reading a campaign file), draws and apply use it, and
it imports none of them. The world's keys come from their declarations (the plant mismatch,
the disturbances and the initial rate: radopt.scenario) or are listed here (DISPERSIBLE); the
sensors', the controllers' and the control filter's come from their
settings declarations (radopt.settings), so a setting declared there is dispersible with no
edit here.
"""

from __future__ import annotations

from functools import lru_cache
from typing import TYPE_CHECKING

from radopt.environment.settings import (
    EnvironmentSettings,
    OrbitSettings,
    environment_key_unused,
    orbit_key_unused,
)
from radopt.errors import InputError
from radopt.mpc.registry import readers_of
from radopt.mpc.scenario import load_scenario, settings_tables
from radopt.scenario import Disturbances, Initial, Mismatch

if TYPE_CHECKING:
    from radopt.campaign.spec import CampaignSpec

INITIAL_ERRORS = ("initial.attitude_error_deg", "initial.rate_error_radps")

_TRUTH_SENSOR_KEYS = {"sensors.attitude_noise_arcsec": None, "sensors.rate_noise_radps": None}

DISPERSIBLE: dict[str, int | None | str] = {
    **Mismatch.dispersible(),
    **Disturbances.dispersible(),
    **OrbitSettings.dispersible(),
    **EnvironmentSettings.dispersible(),
    "problem.command_latency_s": None,
    **Initial.dispersible(),
    "initial.attitude_error_deg": None,
    "initial.rate_error_radps": None,
    "failures": "list",
    **_TRUTH_SENSOR_KEYS,
}
"""Dispersible keys of the world the design flies in: None a number, n a vector of n, "list"
a whole value (choice only). The settings tables add theirs (dispersible_keys)."""


def dispersible_keys() -> dict[str, int | None | str]:
    """Every dispersible key: DISPERSIBLE and those the scenario's settings tables declare
    dispersible (radopt.mpc.scenario.settings_tables: controller and filter tuning)."""
    out = dict(DISPERSIBLE)
    for table in settings_tables():
        out.update(table.dispersible())
    return out


def _settings_table(key: str):
    """The settings table (radopt.settings.Settings subclass) that holds key, or None (the
    longest TABLE that prefixes the key: "sensors.gyro" before "sensors")."""
    found = [t for t in settings_tables() if key.startswith(t.TABLE + ".")]
    return max(found, key=lambda t: len(t.TABLE), default=None)


def key_components(key: str) -> int | None:
    """Number of components of a vector key (None: a number or a whole value)."""
    n = dispersible_keys().get(key)
    return n if isinstance(n, int) else None


@lru_cache(maxsize=8)
def _base(path: str, duration_s: float | None, estimator: str | None):
    return load_scenario(path, duration_s=duration_s, estimator=estimator)


def base_scenario(spec: CampaignSpec):
    """The scenario as its file states it (with the campaign's duration and estimator)."""
    return _base(spec.scenario, spec.duration_s, spec.estimator)


def _unused_world_key(key: str, sc, truth: bool) -> str | None:
    """Why a dispersed disturbance key cannot act in this scenario (None: it acts): the Sun's
    direction and pressure with SRP off (the direction also acts through a star tracker's
    Sun exclusion), the altitude with gravity gradient off (it sets only that torque's gain
    and the nadir it points to)."""
    dist = sc.disturbances
    orbit = getattr(sc, "orbit", None)
    if key.startswith(("orbit.", "environment.")):
        return _unused_orbit_key(key, orbit)
    if orbit is not None and key == "disturbances.altitude_m":
        return "the orbit sets the altitude (disperse orbit.altitude_km)"
    if orbit is not None and orbit.timeline.earth and key == "disturbances.sun_I":
        return "the Sun ephemeris sets its direction (disperse orbit.epoch_offset_s)"
    if key == "disturbances.srp_pressure_N_per_m2" and not dist.srp:
        return "the scenario's solar radiation pressure is off (disturbances.srp = false)"
    if key == "disturbances.sun_I" and not dist.srp:
        excluded = not truth and sc.sensors.star_tracker.sun_exclusion_rad > 0
        if not excluded:
            return (
                "the scenario's solar radiation pressure is off (disturbances.srp = false) and "
                "no star tracker excludes the Sun"
            )
    if key == "disturbances.altitude_m" and not dist.gravity_gradient:
        return (
            "the scenario's gravity gradient is off (disturbances.gravity_gradient = false); "
            "the altitude sets only its gain and the nadir"
        )
    return None


def _unused_orbit_key(key: str, orbit) -> str | None:
    """Why a dispersed [orbit] / [environment] key cannot act (None: it acts): the scenario
    file's own rules (radopt.environment.settings), and an anomaly or size the orbit does
    not give (it gives the other of the pair)."""
    if orbit is None:
        return "the scenario has no [orbit]"
    table, name = key.split(".", 1)
    o = orbit.orbit_settings
    if table == "orbit":
        why = orbit_key_unused(name, o)
        if why:
            return why
        pairs = {
            "semi_major_axis_km": "altitude_km",
            "altitude_km": "semi_major_axis_km",
            "arg_latitude_deg": "true_anomaly_deg",
        }
        other = pairs.get(name)
        if other is not None and o.toml_value(name) is None:
            return f"the orbit gives {other}, not {name} (disperse that)"
        if name == "true_anomaly_deg" and o.toml_value("arg_latitude_deg") is not None:
            return "the orbit gives arg_latitude_deg, not true_anomaly_deg (disperse that)"
        return None
    return environment_key_unused(
        name,
        orbit.environment_settings,
        earth=orbit.timeline.earth,
        aero=orbit.aero,
        magnetic=orbit.magnetic,
    )


def check_dispersions(spec: CampaignSpec) -> None:
    """Every dispersion names a dispersible key that acts in this scenario (InputError)."""
    sc = base_scenario(spec)
    truth = sc.estimator.type == "truth"
    dispersible = dispersible_keys()
    for i, d in enumerate(spec.dispersions):
        where = f"{spec.source}: dispersions[{i}].key"
        if d.key not in dispersible:
            hint = ""
            if d.key.startswith(("limits.", "estimator.")):
                hint = " (the limits and the estimator are the design under test)"
            elif d.key.startswith("spacecraft"):
                hint = " (the spacecraft is the controllers' model: disperse the plant, mismatch.*)"
            elif d.key in ("initial.q", "problem.seed"):
                hint = (
                    " (initial.q is the reference too: use initial.attitude_error_deg; the "
                    "seed is drawn per run)"
                )
            raise InputError(
                f"{where}: {d.key!r} is not dispersible{hint}; dispersible keys: "
                f"{', '.join(dispersible)}"
            )
        table = _settings_table(d.key)
        users = readers_of(table.TABLE) if table is not None else ()
        if users and spec.controller not in users:
            raise InputError(
                f"{where}: {d.key!r} does nothing here: the campaign flies the "
                f"{spec.controller!r} controller, which reads no [{table.TABLE}] "
                f"(that table is {', '.join(users)}'s)"
            )
        if table is not None and table.TABLE == "control_filter" and truth:
            raise InputError(
                f"{where}: {d.key!r} does nothing here: the scenario flies on the truth "
                f"(estimator type 'truth'), which has no control filter"
            )
        if table is not None and table.TABLE == "control_filter" and not sc.control_filter.enabled:
            raise InputError(
                f"{where}: {d.key!r} does nothing here: the scenario's control filter is off "
                "(control_filter.enabled = false)"
            )
        if table is not None and table.TABLE.startswith("sensors.") and truth:
            raise InputError(
                f"{where}: {d.key!r} does nothing here: the scenario flies on the truth "
                f"(estimator type 'truth'); disperse sensors.attitude_noise_arcsec / "
                f"sensors.rate_noise_radps, or fly the estimator"
            )
        if d.key in _TRUTH_SENSOR_KEYS and not truth:
            raise InputError(
                f"{where}: {d.key!r} is for the truth sensing only; this scenario flies the "
                f"'{sc.estimator.type}' estimator on [sensors.star_tracker/gyro/thermistors]"
            )
        why = _unused_world_key(d.key, sc, truth)
        if why is not None:
            raise InputError(f"{where}: {d.key!r} does nothing here: {why}")
        if dispersible[d.key] == "list" and d.dist != "choice":
            raise InputError(f"{where}: {d.key!r} takes dist = 'choice' (whole values)")
        if d.key in INITIAL_ERRORS and d.dist == "choice":
            raise InputError(f"{where}: {d.key!r} takes a numeric distribution, not 'choice'")
