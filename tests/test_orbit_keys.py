"""Every [orbit], [environment] and moving-phase key reaches what it configures: set in a
scenario file, it changes the environment or the reference as worked out here."""

from __future__ import annotations

import math

import numpy as np
import pytest

from radopt.dynamics.quaternion import rotation_matrix_body_to_inertial
from radopt.environment.orbit import MU_EARTH_M3_PER_S2, R_EARTH_M
from radopt.errors import InputError
from radopt.mpc.scenario import load_scenario


def _load(duration_s: float = 60.0, **edits):
    return load_scenario("leo_nadir", duration_s=duration_s, estimator="truth", overrides=edits)


def _tl(**edits):
    return _load(**edits).orbit.timeline


def _ra_deg(r) -> float:
    return math.degrees(math.atan2(r[1], r[0])) % 360.0


def test_size_keys_altitude_or_semi_major_axis():
    a = _tl()
    b = _tl(**{"orbit.altitude_km": None, "orbit.semi_major_axis_km": 6878.137})
    np.testing.assert_allclose(a.r_m, b.r_m, atol=1e-6)
    c = _tl(**{"orbit.altitude_km": 600.0})
    assert np.linalg.norm(c.r_m[0]) == pytest.approx(R_EARTH_M + 600e3, rel=1e-12)


def test_eccentricity_perigee_and_anomaly_place_the_spacecraft():
    """e = 0.01, perigee at 90 deg from the node, true anomaly 0: the start is the perigee,
    r = a (1 - e) = 6878.137 x 0.99 = 6809.356 km, at argument of latitude 90 deg."""
    tl = _tl(**{"orbit.eccentricity": 0.01, "orbit.arg_perigee_deg": 90.0})
    assert np.linalg.norm(tl.r_m[0]) == pytest.approx(6809.35563e3, rel=1e-9)
    # at argument of latitude 90 deg on a 97.4 deg orbit the spacecraft is at latitude
    # asin(sin 97.4 sin 90) = 82.6 deg (geocentric)
    lat = math.degrees(math.asin(tl.r_m[0][2] / np.linalg.norm(tl.r_m[0])))
    assert lat == pytest.approx(82.6, abs=1e-6)
    same = _tl(**{"orbit.true_anomaly_deg": None, "orbit.arg_latitude_deg": 90.0})
    lat2 = math.degrees(math.asin(same.r_m[0][2] / np.linalg.norm(same.r_m[0])))
    assert lat2 == pytest.approx(82.6, abs=1e-6)
    t_anom = _tl(**{"orbit.true_anomaly_deg": 90.0})
    np.testing.assert_allclose(t_anom.r_m[0], same.r_m[0], atol=1e-6)


def test_raan_and_inclination_turn_the_plane():
    """RAAN 90 deg starts the spacecraft (at its node) at right ascension 90 deg; an
    inclination of 0 keeps it in the equator."""
    assert _ra_deg(_tl(**{"orbit.raan_deg": 90.0}).r_m[0]) == pytest.approx(90.0, abs=1e-9)
    assert np.all(np.abs(_tl(**{"orbit.inclination_deg": 0.0}).r_m[:, 2]) < 1e-6)


def test_j2_key_switches_the_oblate_earth():
    """Two-body keeps |r| at a on a circular orbit (to under 1 mm over 600 s); J2 moves it by
    kilometres (measured 1.9 km in 600 s: its short-period terms, J2 R_E^2 / a ~ 6 km)."""
    two = _load(600.0, **{"orbit.j2": False}).orbit.timeline
    assert np.ptp(np.linalg.norm(two.r_m, axis=1)) < 1e-3
    j2 = _load(600.0).orbit.timeline
    assert np.ptp(np.linalg.norm(j2.r_m, axis=1)) > 1000.0


def test_epoch_moves_the_sun_and_the_earth():
    """At the June solstice the Sun is at +23.4 deg; an hour's offset turns the Earth under
    the orbit by 360.98564736629 / 24 = 15.041 deg (the orbit is inertial)."""
    a, b = _tl(), _tl(**{"orbit.epoch_utc": "2027-06-21T14:11:00Z"})
    dec = math.degrees(math.asin(b.sun_I[0][2]))
    assert abs(math.degrees(math.asin(a.sun_I[0][2]))) < 0.1 and dec == pytest.approx(23.4, abs=0.1)
    later = _tl(**{"orbit.epoch_offset_s": 3600.0})
    np.testing.assert_allclose(later.r_m, a.r_m, atol=1e-6)
    turn = math.degrees(later.gmst_rad[0] - a.gmst_rad[0]) % 360.0
    assert turn == pytest.approx(15.041, abs=1e-3)
    assert math.degrees(a.lon_rad[0] - later.lon_rad[0]) % 360.0 == pytest.approx(15.041, abs=1e-3)


def test_tle_orbit_flies():
    l1 = "1 25544U 98067A   27079.85069444  .00016717  00000-0  30000-3 0  9993"
    l2 = "2 25544  51.6400 247.4627 0006703 130.5360 325.0288 15.50000000    09"
    tl = _tl(
        **{
            "orbit": {"type": "tle", "tle_line1": l1, "tle_line2": l2},
        }
    )
    r = np.linalg.norm(tl.r_m, axis=1)
    assert np.all((r > R_EARTH_M + 300e3) & (r < R_EARTH_M + 500e3))
    # the TLE's epoch is the run's start: 2027 day 79.85069444 = 20 March 20:24:59.9996
    from datetime import UTC, datetime

    want = datetime(2027, 3, 20, 20, 25, tzinfo=UTC)
    assert abs((tl.start_utc - want).total_seconds()) < 1e-3


@pytest.mark.parametrize(
    ("key", "value", "check"),
    [
        ("environment.shadow", "cylindrical", lambda tl: set(np.unique(tl.lit)) <= {0.0, 1.0}),
        ("environment.shadow", "none", lambda tl: np.all(tl.lit == 1.0)),
        ("environment.atmosphere", "none", lambda tl: np.all(tl.density_kg_per_m3 == 0.0)),
        ("environment.magnetic", "none", lambda tl: not np.any(tl.field_I_T)),
    ],
)
def test_environment_model_choices(key, value, check):
    # from 110 deg past the node the run crosses the shadow's edge (entry at 111.5 deg)
    edits = {key: value, "orbit.true_anomaly_deg": 110.0}
    if value == "none" and key == "environment.magnetic":
        edits["environment.residual_dipole_Am2"] = None  # no field: the dipole is not read
    assert check(_tl(**edits))


def test_the_shadow_crossing_is_partial_only_in_the_conical_model():
    """Across the edge the cone has a penumbra (part of the disc seen); the cylinder has none,
    and both see the full Sun before and none after."""
    cone = _tl(**{"orbit.true_anomaly_deg": 110.0})
    cyl = _tl(**{"orbit.true_anomaly_deg": 110.0, "environment.shadow": "cylindrical"})
    assert cone.lit[0] == cyl.lit[0] == 1.0 and cone.lit[-1] == cyl.lit[-1] == 0.0
    assert np.any((cone.lit > 0) & (cone.lit < 1))
    assert set(np.unique(cyl.lit)) == {0.0, 1.0}


def test_exponential_and_dipole_models_are_what_their_functions_give():
    from radopt.environment.atmosphere import exponential_density_kg_per_m3
    from radopt.environment.frames import ecef_to_eci, eci_to_ecef
    from radopt.environment.geomagnetic import dipole_field_ecef_T

    tl = _tl(**{"environment.atmosphere": "exponential", "environment.magnetic": "dipole"})
    np.testing.assert_allclose(tl.density_kg_per_m3, exponential_density_kg_per_m3(tl.h_m))
    want = ecef_to_eci(dipole_field_ecef_T(eci_to_ecef(tl.r_m, tl.gmst_rad)), tl.gmst_rad)
    np.testing.assert_allclose(tl.field_I_T, want, rtol=1e-12)


def test_solar_activity_and_drag_coefficient_scale_the_drag():
    """q = C_D rho v^2 / 2: C_D 4.4 doubles it; a higher F10.7 and Ap thicken the air."""
    base = _load()
    q0 = base.plant_params_at(0.0).aero_pressure_N_per_m2
    assert _load(**{"environment.drag_coefficient": 4.4}).plant_params_at(
        0.0
    ).aero_pressure_N_per_m2 == pytest.approx(2 * q0, rel=1e-12)
    hot = _load(**{"environment.f107_sfu": 250.0, "environment.f107a_sfu": 250.0})
    assert hot.plant_params_at(0.0).aero_pressure_N_per_m2 > 2 * q0
    storm = _load(**{"environment.ap": 200.0})
    assert storm.plant_params_at(0.0).aero_pressure_N_per_m2 > 1.2 * q0


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        ({"orbit.sun_distance_au": 1.0}, r"orbit\.sun_distance_au: is not read by an orbit of"),
        ({"environment.housing": "none", "environment.albedo": 0.3}, r"albedo: is a housing"),
        (
            {"environment.atmosphere": "exponential", "environment.ap": 4.0},
            r"environment\.ap: is an NRLMSIS input",
        ),
        ({"disturbances.aero": False, "environment.density_scale": 2.0}, r"density_scale: acts"),
        (
            {"environment.magnetic": "none"},
            r"environment\.residual_dipole_Am2: is not read with magnetic = 'none'",
        ),
        (
            {"orbit.epoch_utc": "2048-06-01T00:00:00Z", "orbit.epoch_offset_s": 1e8},
            r"orbit\.epoch_offset_s: the run would start at 2051",
        ),
        ({"orbit.epoch_utc": "2051-01-01T00:00:00Z"}, r"outside 1950-2049"),
    ],
)
def test_keys_that_would_do_nothing_are_errors(edit, match):
    with pytest.raises(InputError, match=match):
        _load(**edit)


def test_later_holds_after_an_on_reference_start_hold_that_start():
    """on_reference starts on the nadir attitude; a hold phase after it holds that attitude
    (not the identity the file no longer gives)."""
    sc = _load(**{"phases": [{"type": "nadir"}, {"type": "hold", "t_s": 2.0}]})
    np.testing.assert_allclose(sc.reference_at(5.0).q, sc.x0[:4], atol=1e-15)


def test_residual_dipole_reaches_the_plant_not_the_model():
    sc = _load(**{"environment.residual_dipole_Am2": [0.01, 0.0, 0.0]})
    assert sc.plant_params_at(0.0).residual_dipole_Am2.tolist() == [0.01, 0.0, 0.0]
    assert not np.any(sc.model_params_at(0.0).residual_dipole_Am2)


def test_phase_axes_sun_and_target_phases():
    """boresight_B and second_axis_B choose the body axes; a sun phase points at the Sun, a
    target phase at target_I; a ground target's height moves the line of sight."""
    sc = _load(**{"phases": [{"type": "nadir", "boresight_B": [1.0, 0.0, 0.0],
                              "second_axis_B": [0.0, 0.0, 1.0]}]})  # fmt: skip
    ref = sc.reference_at(10.0)
    R = np.asarray(rotation_matrix_body_to_inertial(ref.q), float)
    tl = sc.orbit.timeline
    assert R[:, 0] @ tl.nadir_I(10) == pytest.approx(1.0, abs=1e-12)
    sun = _load(**{"phases": [{"type": "sun"}]})
    R = np.asarray(rotation_matrix_body_to_inertial(sun.reference_at(0.0).q), float)
    assert R[:, 2] @ sun.orbit.timeline.sun_I[0] == pytest.approx(1.0, abs=1e-12)
    tgt = _load(**{"phases": [{"type": "target", "target_I": [0.0, 3.0, 4.0]}]})
    R = np.asarray(rotation_matrix_body_to_inertial(tgt.reference_at(5.0).q), float)
    np.testing.assert_allclose(R[:, 2], [0.0, 0.6, 0.8], atol=1e-12)
    ground = {"type": "ground_target", "lat_deg": 37.4, "lon_deg": -122.2}
    low = _load(**{"phases": [ground]}).reference_at(0.0)
    high = _load(**{"phases": [{**ground, "height_m": 5000.0}]}).reference_at(0.0)
    ang = 2 * math.acos(min(1.0, abs(float(low.q @ high.q))))
    assert ang > 1e-5


def test_orbit_period_of_the_shipped_scenario_is_three_orbits():
    """duration_s = 17031 s is three periods 2 pi sqrt(a^3 / mu) of a = 6878.137 km."""
    a = R_EARTH_M + 500e3
    period = 2 * math.pi * math.sqrt(a**3 / MU_EARTH_M3_PER_S2)
    sc = load_scenario("leo_nadir", estimator="truth", duration_s=10.0)
    assert period == pytest.approx(5677.0, abs=0.5)
    assert sc.orbit.orbit_settings.toml_value("altitude_km") == 500.0
    import tomllib

    from radopt.problems import PROBLEMS_DIR

    dur = tomllib.loads((PROBLEMS_DIR / "leo_nadir.toml").read_text())["problem"]["duration_s"]
    assert dur == pytest.approx(3 * period, abs=1.0)
