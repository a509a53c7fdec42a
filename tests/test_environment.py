"""The orbit's environment (radopt.environment) against independent computations: closed
forms worked by hand, the sgp4 package's own verification vectors, and one model against
another (NRLMSIS against an exponential table, IGRF against its dipole)."""

from __future__ import annotations

import math
from datetime import UTC, datetime
from pathlib import Path

import numpy as np
import pytest

from radopt.dynamics.orbit_disturbances import OrbitDisturbances
from radopt.environment.atmosphere import (
    exponential_density_kg_per_m3,
    nrlmsis_density_kg_per_m3,
)
from radopt.environment.ephemeris import AU_M, ecliptic_longitude_deg, sun_position_eci_m
from radopt.environment.frames import (
    ecef_to_geodetic,
    geodetic_to_ecef,
    gmst_rad,
    julian_date,
    parse_epoch_utc,
)
from radopt.environment.geomagnetic import (
    IGRF14_DIPOLE_2025_NT,
    IGRF_REFERENCE_RADIUS_M,
    dipole_field_ecef_T,
    igrf_field_ecef_T,
)
from radopt.environment.orbit import (
    J2_EARTH,
    MU_EARTH_M3_PER_S2,
    R_EARTH_M,
    elements_to_state,
    propagate_j2,
    state_to_elements,
)
from radopt.environment.settings import EnvironmentSettings, OrbitSettings
from radopt.environment.shadow import lit_fraction
from radopt.environment.timeline import build_timeline, sample_times
from radopt.errors import InputError

EPOCH = "2027-03-20T20:25:00Z"  # the March equinox of 2027 (the example epoch)
R500 = R_EARTH_M + 500e3


def _orbit(**kw) -> OrbitSettings:
    base = {"type": "elements", "epoch_utc": EPOCH, "altitude_m": 500e3}
    return OrbitSettings(**{**base, **kw})


QUIET = EnvironmentSettings(atmosphere="none", magnetic="none")


# -- the Earth's shadow ---------------------------------------------------------------------------
def test_eclipse_fraction_with_the_sun_in_the_orbit_plane_is_the_cylinder_closed_form():
    """An equatorial 500 km orbit at the equinox holds the Sun in its plane: the cylinder's
    shadow takes asin(R_E / r) / pi of each orbit, 1.18715 / pi = 0.37788 (R_E / r =
    6378.137 / 6878.137 = 0.92731). The conical umbra is slightly shorter, and the penumbra
    (the Sun's disc 2a = 9.30e-3 rad wide, the Earth's limb crossing it at about the orbit
    rate n = 1.107e-3 rad/s) lasts 2a / n = 8.4 s at each of the two transitions."""
    period = 2 * math.pi * math.sqrt(R500**3 / MU_EARTH_M3_PER_S2)  # 5677.0 s
    t = sample_times(2 * round(period), 0.5)
    want = math.asin(R_EARTH_M / R500) / math.pi
    assert want == pytest.approx(0.37788, abs=1e-5)
    cyl = build_timeline(_orbit(), EnvironmentSettings(shadow="cylindrical", **_quiet()), t)
    con = build_timeline(_orbit(), EnvironmentSettings(shadow="conical", **_quiet()), t)
    f_cyl = float(np.mean(cyl.lit == 0.0))
    assert f_cyl == pytest.approx(want, rel=5e-3)
    umbra = float(np.mean(con.lit == 0.0))
    penumbra = float(np.mean((con.lit > 0.0) & (con.lit < 1.0)))
    assert umbra < f_cyl < umbra + penumbra
    assert penumbra * period == pytest.approx(2 * 8.4, rel=0.05)  # seconds an orbit
    none = build_timeline(_orbit(), EnvironmentSettings(shadow="none", **_quiet()), t)
    assert np.all(none.lit == 1.0)


def _quiet() -> dict:
    return {"atmosphere": "none", "magnetic": "none"}


def test_conical_shadow_by_hand_at_the_centre_and_in_full_sun():
    """Behind the Earth on the Sun line the Sun is hidden (0); on the Sun's side it is whole
    (1); at the edge of the cylinder (distance R_E from the Sun line) about half is seen."""
    sun = np.array([AU_M, 0.0, 0.0])
    pts = np.array([[-R500, 0, 0], [R500, 0, 0], [-R500, R_EARTH_M, 0]])
    lit = lit_fraction(pts, np.tile(sun, (3, 1)), "conical")
    assert lit[0] == 0.0 and lit[1] == 1.0
    assert 0.3 < lit[2] < 0.7


# -- orbit propagation ----------------------------------------------------------------------------
def test_sgp4_reproduces_the_packages_own_verification_vectors():
    """The sgp4 package ships Vallado's verification set (SGP4-VER.TLE, tcppver.out): our
    TLE orbit, started at the TLE's epoch, lands on the listed TEME positions."""
    import sgp4

    here = Path(sgp4.__file__).parent
    tles = (here / "SGP4-VER.TLE").read_text().splitlines()
    out = (here / "tcppver.out").read_text().splitlines()
    for sat in ("00005", "06251"):
        l1 = next(s for s in tles if s.startswith(f"1 {sat}"))[:69]
        l2 = next(s for s in tles if s.startswith(f"2 {sat}"))[:69]
        k = out.index(f"{int(sat)} xx")
        rows = [r.split() for r in out[k + 1 : k + 8]]
        t_s = np.array([float(r[0]) * 60.0 for r in rows])
        orbit = OrbitSettings(type="tle", tle_line1=l1, tle_line2=l2)
        tl = build_timeline(orbit, EnvironmentSettings(shadow="none", **_quiet()), t_s)
        want = np.array([[float(v) for v in r[1:4]] for r in rows]) * 1e3
        np.testing.assert_allclose(tl.r_m, want, atol=1.0)  # m, of 7000 km


def test_j2_turns_the_node_at_the_secular_rate_and_sun_synchronous_at_97_4_deg():
    """dOmega/dt = -3/2 n J2 (R_E / p)^2 cos i (Vallado eq. 9-41): at 500 km and 97.4 deg,
    n = 1.1068e-3 rad/s and the node turns +0.986 deg/day, the Sun's mean motion
    (360 / 365.2422 = 0.9856 deg/day): the issue's inclination is Sun-synchronous."""
    i = math.radians(97.4)
    n = math.sqrt(MU_EARTH_M3_PER_S2 / R500**3)
    rate = -1.5 * n * J2_EARTH * (R_EARTH_M / R500) ** 2 * math.cos(i)
    assert math.degrees(rate) * 86400 == pytest.approx(0.9856, abs=0.01)
    r0, v0 = elements_to_state(R500, 0.0, i, 0.0, 0.0, 0.0)
    day = 86400.0
    s = propagate_j2(r0, v0, [0.0, day])
    # the osculating node wobbles about its secular drift by under 0.03 deg at 500 km
    drift = state_to_elements(s.r_m[1], s.v_mps[1])["raan_rad"]
    assert math.degrees(drift) == pytest.approx(math.degrees(rate) * day, abs=0.03)
    two_body = propagate_j2(r0, v0, [0.0, day], j2=0.0)
    el = state_to_elements(two_body.r_m[1], two_body.v_mps[1])
    assert abs(el["raan_rad"]) < 1e-9 and el["a_m"] == pytest.approx(R500, rel=1e-9)


def test_elements_round_trip():
    r, v = elements_to_state(7000e3, 0.01, 0.9, 1.1, 0.3, 2.0)
    el = state_to_elements(r, v)
    assert el["a_m"] == pytest.approx(7000e3, rel=1e-12)
    assert (el["e"], el["i_rad"], el["raan_rad"]) == pytest.approx((0.01, 0.9, 1.1), abs=1e-12)
    assert (el["argp_rad"], el["nu_rad"]) == pytest.approx((0.3, 2.0), abs=1e-9)


# -- the Sun --------------------------------------------------------------------------------------
def test_sun_ephemeris_at_the_2027_equinox_and_june_solstice():
    """The Astronomical Almanac's formulae: the Sun's longitude is 0 at the March equinox
    (2027-03-20 20:25 UTC; the Sun moves 0.04 deg/h, so 0.02 deg is half an hour), and its
    declination at the June solstice (2027-06-21 14:11 UTC) is the obliquity, 23.436 deg (a
    maximum: flat in time)."""
    t0 = parse_epoch_utc(EPOCH)
    lam = float(ecliptic_longitude_deg(julian_date(t0, 0.0)))
    assert min(lam, 360.0 - lam) < 0.02
    sol = datetime(2027, 6, 21, 14, 11, tzinfo=UTC)
    s = sun_position_eci_m(julian_date(sol, 0.0))
    dec = math.degrees(math.asin(s[2] / np.linalg.norm(s)))
    assert dec == pytest.approx(23.436, abs=0.01)
    # distance: 1.0167 AU at aphelion (early July), 0.9833 AU at perihelion (early January)
    jul = sun_position_eci_m(julian_date(datetime(2027, 7, 5, tzinfo=UTC), 0.0))
    jan = sun_position_eci_m(julian_date(datetime(2027, 1, 3, tzinfo=UTC), 0.0))
    assert np.linalg.norm(jul) / AU_M == pytest.approx(1.0167, abs=2e-4)
    assert np.linalg.norm(jan) / AU_M == pytest.approx(0.9833, abs=2e-4)


def test_gmst_by_the_published_examples():
    """GMST at J2000.0 is 280.46061837 deg (Meeus eq. 12.4's constant); on 1992 August 20,
    12:14 UT1 it is 152.578787886 deg (Vallado 2013, example 3-5); it turns once a sidereal
    day (86164.0905 s)."""
    assert math.degrees(gmst_rad(2451545.0)) == pytest.approx(280.46061837, abs=1e-8)
    t = datetime(1992, 8, 20, 12, 14, tzinfo=UTC)
    assert math.degrees(gmst_rad(julian_date(t, 0.0))) == pytest.approx(152.578787886, abs=1e-6)
    jd0 = 2461000.25
    a = gmst_rad(np.array([jd0, jd0 + 86164.0905 / 86400.0]))
    # to the float JD's resolution (4e-5 s of 2.46e6 days: 3e-9 rad)
    assert (a[1] - a[0] + math.pi) % (2 * math.pi) - math.pi == pytest.approx(0.0, abs=1e-7)


def test_geodetic_round_trip_at_the_equator_pole_and_between():
    lat = np.radians([0.0, 45.0, 89.999, -60.0])
    lon = np.radians([0.0, 120.0, -30.0, 200.0])
    h = np.array([500e3, 0.0, 1e3, 800e3])
    la, lo, hh = ecef_to_geodetic(geodetic_to_ecef(lat, lon, h))
    np.testing.assert_allclose(la, lat, atol=1e-10)
    np.testing.assert_allclose(np.cos(lo - lon), 1.0, atol=1e-12)
    np.testing.assert_allclose(hh, h, atol=1e-3)


# -- atmosphere and field -------------------------------------------------------------------------
def test_exponential_atmosphere_by_hand():
    """Vallado table 8-4: rho(500 km) = 6.967e-13 kg/m^3 (the band's base), and at 550 km
    6.967e-13 exp(-50 / 63.822) = 6.967e-13 x 0.45686 = 3.1829e-13."""
    rho = exponential_density_kg_per_m3(np.array([500e3, 550e3]))
    assert rho[0] == pytest.approx(6.967e-13, rel=1e-12)
    assert rho[1] == pytest.approx(3.1829e-13, rel=1e-4)


def test_nrlmsis_agrees_with_the_exponential_table_and_follows_solar_activity():
    """Two independent models of the thermosphere at 500 km agree within a factor of 3 at
    moderate activity (F10.7 = 150), and NRLMSIS's density grows with the solar flux."""
    t0 = parse_epoch_utc(EPOCH)
    lat, lon, h = np.radians([0.0, 45.0]), np.radians([0.0, 90.0]), np.array([500e3, 500e3])
    mid = nrlmsis_density_kg_per_m3(t0, [0.0, 0.0], lat, lon, h, 150.0, 150.0, 15.0)
    low = nrlmsis_density_kg_per_m3(t0, [0.0, 0.0], lat, lon, h, 70.0, 70.0, 4.0)
    ratio = mid / exponential_density_kg_per_m3(h)
    assert np.all((ratio > 1 / 3) & (ratio < 3))
    assert np.all(mid > 2 * low)


def test_dipole_field_by_hand_and_igrf_near_it():
    """The dipole's |B| at distance r is B0 (a/r)^3 on its equator and 2 B0 (a/r)^3 on its
    axis, B0 = |(g10, g11, h11)| = sqrt(861422500 + 1988946.09 + 20661570.25) = 29733.37 nT; IGRF-14
    (degree 13) is within 30 % of the dipole at 500 km."""
    g10, g11, h11 = IGRF14_DIPOLE_2025_NT
    b0 = math.sqrt(g10**2 + g11**2 + h11**2)
    assert b0 == pytest.approx(29733.37, abs=0.01)
    axis = -np.array([g11, h11, g10]) / b0  # the dipole's north (the field points down there)
    eq = np.cross(axis, [1.0, 0.0, 0.0])
    eq /= np.linalg.norm(eq)
    r = R500
    k = (IGRF_REFERENCE_RADIUS_M / r) ** 3 * b0 * 1e-9
    b = dipole_field_ecef_T(np.array([axis * r, eq * r]))
    assert np.linalg.norm(b[0]) == pytest.approx(2 * k, rel=1e-12)
    assert np.linalg.norm(b[1]) == pytest.approx(k, rel=1e-12)
    # the same dipole from ppigrf's own IGRF-14 evaluation cut to degree 1 (at 2027.2: the
    # coefficients drift by about 0.05 % a year), and the full field differs from it by the
    # higher degrees (the South Atlantic Anomaly: a third weaker)
    import ppigrf

    t0 = parse_epoch_utc(EPOCH)
    lat = np.radians([0.0, 30.0, -30.0, 70.0, 10.0])
    lon = np.radians([0.0, 100.0, -40.0, 20.0, 170.0])
    h = np.full(5, 500e3)
    from radopt.environment.frames import enu_to_ecef

    be, bn, bu = ppigrf.igrf(
        np.degrees(lon), np.degrees(lat), h / 1e3, t0.replace(tzinfo=None), max_degree=1
    )
    deg1 = enu_to_ecef(*(np.ravel(b) for b in (be, bn, bu)), lat, lon) * 1e-9
    dip = dipole_field_ecef_T(geodetic_to_ecef(lat, lon, h))
    np.testing.assert_allclose(deg1, dip, rtol=0, atol=0.005 * np.linalg.norm(dip, axis=1).max())
    full = igrf_field_ecef_T(t0, lat, lon, h)
    ratio = np.linalg.norm(full, axis=1) / np.linalg.norm(dip, axis=1)
    assert ratio[2] < 0.8 and np.all((ratio > 0.5) & (ratio < 1.5))


# -- the disturbance torques, switched one at a time ----------------------------------------------
@pytest.fixture(scope="module")
def model():
    from radopt.dynamics.model import AttitudeModel
    from radopt.problems import PROBLEMS_DIR
    from radopt.spacecraft.loader import load_spacecraft

    sc = load_spacecraft(PROBLEMS_DIR / "spacecraft" / "cubesat_3u.toml")
    return AttitudeModel(sc, aero=True, magnetic=True)


def _torques(model, **params):
    x = model.initial_state(np.array([1.0, 0, 0, 0]), np.zeros(3))
    p = model.nominal_params().with_(srp_pressure_N_per_m2=0.0, **params)
    return model.evaluate_outputs(x, np.zeros(model.nu), p.to_vector())


def test_gravity_gradient_torque_by_hand(model):
    """tau = 3 mu / r^3 o x (J o): at 500 km 3 mu / r^3 = 1.19580e15 / 3.25395e20 =
    3.6749e-6 1/s^2; the nadir o = (sin 45, 0, cos 45) in body axes with J = diag(0.042,
    0.042, 0.0067) gives o x J o = (0, s c (0.042 - 0.0067), 0) = (0, 0.01765, 0) kg m^2."""
    gain = 3 * MU_EARTH_M3_PER_S2 / R500**3
    assert gain == pytest.approx(3.6749e-6, rel=1e-4)
    o = np.array([math.sqrt(0.5), 0.0, math.sqrt(0.5)])
    y = _torques(model, nadir_I=o, gravity_gradient_gain_per_s2=gain)
    J = np.diag(model.nominal_params().inertia_kgm2)
    want = gain * 0.5 * (J[0] - J[2])
    assert want == pytest.approx(3.6749e-6 * 0.5 * (0.0420 - 0.00667), rel=2e-3)
    np.testing.assert_allclose(y["gravity_gradient_torque_Nm"], [0.0, want, 0.0], atol=1e-20)
    np.testing.assert_allclose(y["disturbance_torque_Nm"], [0.0, want, 0.0], atol=1e-20)


def test_aero_torque_by_hand(model):
    """Wind along body +x: only the +x facet (0.10 x 0.3405 m on the 3U) faces it;
    F = -q A x, applied at the facet centre (0.05, 0, 0) plus the centre-of-pressure offset
    delta: tau = delta x F (the centre's arm is along F). q = C_D rho v^2 / 2 = 2.2 x 1e-12
    x 7600^2 / 2 = 6.354e-5 N/m^2."""
    sc = model.sc
    q = 2.2 * 1e-12 * 7600.0**2 / 2
    assert q == pytest.approx(6.354e-5, rel=1e-3)
    y = _torques(model, wind_I=np.array([1.0, 0, 0]), aero_pressure_N_per_m2=q)
    area = sc.dimensions_m[1] * sc.dimensions_m[2]
    F = np.array([-q * area, 0.0, 0.0])
    delta = sc.surface.cp_offset_m - sc.com_offset_m
    np.testing.assert_allclose(y["aero_torque_Nm"], np.cross(delta, F), atol=1e-22)
    off = _torques(model, wind_I=np.array([1.0, 0, 0]), aero_pressure_N_per_m2=0.0)
    diff = y["disturbance_torque_Nm"] - off["disturbance_torque_Nm"]
    np.testing.assert_allclose(diff, np.cross(delta, F), atol=1e-22)


def test_aero_torque_in_an_oblique_wind_by_hand(model):
    """Wind w = (1, 1, 0) / sqrt(2): the +x and +y facets face it (cos 45 each), the -x and
    -y facets do not. F_i = -q A_i cos45 w at the centres c_+x = (a/2, 0, 0) and c_+y = (0,
    b/2, 0): tau = sum (c_i + delta) x F_i, whose z part c x w / sqrt(2) does not cancel."""
    sc = model.sc
    a, b, c = sc.dimensions_m
    q = 1e-5
    w = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    y = _torques(model, wind_I=w, aero_pressure_N_per_m2=q)
    delta = sc.surface.cp_offset_m - sc.com_offset_m
    cos45 = math.sqrt(0.5)
    F_x = -q * (b * c) * cos45 * w
    F_y = -q * (a * c) * cos45 * w
    want = np.cross(np.array([a / 2, 0, 0]) + delta, F_x) + np.cross(
        np.array([0, b / 2, 0]) + delta, F_y
    )
    np.testing.assert_allclose(y["aero_torque_Nm"], want, rtol=1e-12, atol=1e-22)
    assert abs(want[2]) > 1e-9  # the facets' own arms: wrong facets would change it


def test_magnetic_torque_by_hand(model):
    """m x B with m = (0, 0, 5 mA m^2) and B = (30, 0, -20) uT: (0 x -20e-6 - 5e-3 x 0,
    5e-3 x 30e-6 - 0, 0) = (0, 1.5e-7, 0) N m; a zero dipole gives none."""
    B = np.array([30e-6, 0.0, -20e-6])
    y = _torques(model, magnetic_field_I_T=B, residual_dipole_Am2=np.array([0, 0, 5e-3]))
    np.testing.assert_allclose(y["magnetic_torque_Nm"], [0.0, 1.5e-7, 0.0], atol=1e-20)
    y0 = _torques(model, magnetic_field_I_T=B)
    np.testing.assert_allclose(y0["magnetic_torque_Nm"], 0.0, atol=0)


def test_orbit_disturbances_switch_each_torque_and_scale_srp_by_shadow_and_distance():
    """Off, a torque's parameter is zero; SRP's pressure is P_1AU x lit / d^2."""
    from radopt.dynamics.params import ModelParams

    t = sample_times(3000.0, 10.0)
    tl = build_timeline(_orbit(), EnvironmentSettings(), t)
    base = ModelParams(inertia_kgm2=np.ones(3))
    on = OrbitDisturbances(tl, srp_pressure_1au_N_per_m2=4.56e-6, residual_dipole_Am2=(0, 0, 1))
    off = OrbitDisturbances(
        tl, srp=False, gravity_gradient=False, aero=False, magnetic=False,
        srp_pressure_1au_N_per_m2=4.56e-6,
    )  # fmt: skip
    dark = int(np.argmin(tl.lit))
    lit = int(np.argmax(tl.lit))
    assert tl.lit[dark] == 0.0 and tl.lit[lit] == 1.0
    p_lit, p_dark = on.params_at(base, t[lit]), on.params_at(base, t[dark])
    d = tl.sun_distance_au[lit]
    assert p_lit.srp_pressure_N_per_m2 == pytest.approx(4.56e-6 / d**2, rel=1e-12)
    assert p_dark.srp_pressure_N_per_m2 == 0.0
    assert p_lit.gravity_gradient_gain_per_s2 == pytest.approx(
        3 * MU_EARTH_M3_PER_S2 / np.linalg.norm(tl.r_m[lit]) ** 3
    )
    v = np.linalg.norm(tl.wind_I_mps[lit])
    assert p_lit.aero_pressure_N_per_m2 == pytest.approx(
        0.5 * 2.2 * tl.density_kg_per_m3[lit] * v**2
    )
    p_off = off.params_at(base, t[lit])
    assert p_off.srp_pressure_N_per_m2 == 0.0 and p_off.gravity_gradient_gain_per_s2 == 0.0
    assert p_off.aero_pressure_N_per_m2 == 0.0 and not np.any(p_off.magnetic_field_I_T)
    # what the flight software knows: no dipole, the nominal density
    scaled = build_timeline(_orbit(), EnvironmentSettings(density_scale=2.0), t)
    assert scaled.density_kg_per_m3 == pytest.approx(2.0 * tl.density_kg_per_m3)
    known = OrbitDisturbances(scaled, residual_dipole_Am2=(0, 0, 1)).as_known_to_the_model()
    assert known.timeline.density_kg_per_m3 == pytest.approx(tl.density_kg_per_m3)
    assert known.residual_dipole_Am2 == (0.0, 0.0, 0.0)


def test_heliocentric_srp_falls_as_the_inverse_square_of_the_distance():
    from radopt.dynamics.params import ModelParams

    t = sample_times(10.0, 1.0)
    orbit = OrbitSettings(type="heliocentric", sun_distance_au=2.0)
    tl = build_timeline(orbit, EnvironmentSettings(), t, np.array([0.0, 3.0, 4.0]))
    assert not tl.earth and np.allclose(tl.sun_I, [0.0, 0.6, 0.8])
    p = OrbitDisturbances(tl, srp_pressure_1au_N_per_m2=4.56e-6).params_at(
        ModelParams(inertia_kgm2=np.ones(3)), 5.0
    )
    assert p.srp_pressure_N_per_m2 == pytest.approx(4.56e-6 / 4.0)
    assert p.gravity_gradient_gain_per_s2 == 0.0 and p.aero_pressure_N_per_m2 == 0.0


# -- references that move -------------------------------------------------------------------------
def test_nadir_reference_points_the_boresight_down_and_turns_at_the_orbit_rate():
    """LVLH: boresight on -r, the second axis along v (circular: v is across r), and the
    body rate n = sqrt(mu / a^3) = 1.1068e-3 rad/s about -y (the orbit normal is -y_LVLH)."""
    from radopt.dynamics.quaternion import rotation_matrix_body_to_inertial
    from radopt.mpc.guidance import NadirGuidance

    t = sample_times(600.0, 1.0)
    tl = build_timeline(_orbit(inclination_rad=math.radians(97.4)), QUIET, t)
    g = NadirGuidance(tl, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0))
    n = math.sqrt(MU_EARTH_M3_PER_S2 / R500**3)
    assert n == pytest.approx(1.1068e-3, rel=1e-4)
    for ts in (0.0, 250.0, 600.0):
        ref = g.at(ts)
        R = np.asarray(rotation_matrix_body_to_inertial(ref.q), float)
        k = tl.index(ts)
        r, v = tl.r_m[k], tl.v_mps[k]
        assert R[:, 2] @ (-r / np.linalg.norm(r)) == pytest.approx(1.0, abs=1e-12)
        assert R[:, 0] @ (v / np.linalg.norm(v)) == pytest.approx(1.0, abs=1e-5)
        np.testing.assert_allclose(ref.w_radps, [0.0, -n, 0.0], atol=2e-6)
    # carried over a 10 s horizon by its own rate, the reference is where the guidance says
    ref = g.at(100.0)
    from radopt.mpc.base import Reference

    rate_only = Reference(ref.q, ref.w_radps, True).propagated(10.0)
    err = 2 * math.acos(min(1.0, abs(float(rate_only.q @ g.at(110.0).q))))
    assert math.degrees(err) * 3600 < 0.1


def test_ground_target_reference_has_the_rate_and_acceleration_of_its_attitude():
    """The boresight stays on the target; the rate is the attitude's derivative (checked by
    a finite difference over 2 s) and the acceleration feeds J dw + w x J w forward."""
    from radopt.dynamics.quaternion import rotation_matrix_body_to_inertial
    from radopt.mpc.guidance import GroundTargetGuidance, _rate_between

    t = sample_times(900.0, 1.0)
    tl = build_timeline(_orbit(inclination_rad=math.radians(97.4)), QUIET, t)
    g = GroundTargetGuidance(tl, math.radians(37.4275), math.radians(-122.1697), 30.0)
    ref = g.at(575.0)
    R = np.asarray(rotation_matrix_body_to_inertial(ref.q), float)
    los = g.target_I(575.0) - g._state(575.0)[0]
    assert R[:, 2] @ (los / np.linalg.norm(los)) == pytest.approx(1.0, abs=1e-12)
    # independently of the quaternion route: skew(w) = R' dR/dt from the rotation matrices
    Rm = np.asarray(rotation_matrix_body_to_inertial(g.attitude(575.0 - 0.05)), float)
    Rp = np.asarray(rotation_matrix_body_to_inertial(g.attitude(575.0 + 0.05)), float)
    W = R.T @ (Rp - Rm) / 0.1
    np.testing.assert_allclose(W, -W.T, atol=1e-9)
    w_mat = np.array([W[2, 1], W[0, 2], W[1, 0]])
    np.testing.assert_allclose(ref.w_radps, w_mat, rtol=2e-3, atol=1e-9)
    w_fd = _rate_between(g.attitude(574.0), g.attitude(576.0), 2.0)
    np.testing.assert_allclose(ref.w_radps, w_fd, rtol=1e-3, atol=1e-9)
    dw_fd = (g.at(575.25).w_radps - g.at(574.75).w_radps) / 0.5
    np.testing.assert_allclose(ref.dw_radps2, dw_fd, rtol=5e-2, atol=1e-8)
    J = np.diag([0.042, 0.042, 0.0067])
    ff = ref.feedforward_torque_Nm(J)
    np.testing.assert_allclose(
        ff, J @ ref.dw_radps2 + np.cross(ref.w_radps, J @ ref.w_radps), rtol=1e-12
    )
    assert 20.0 < g.elevation_deg(575.0) < 30.0  # the pass peaks at 25 deg


# -- input errors ---------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("kw", "match"),
    [
        ({"altitude_m": None}, r"orbit\.altitude_km: give altitude_km or semi_major_axis_km"),
        ({"semi_major_axis_m": 7e6}, r"orbit\.altitude_km: give altitude_km or semi_major"),
        ({"epoch_utc": None}, r"orbit\.epoch_utc: missing"),
        ({"epoch_utc": "2027-03-20 20:25"}, r"orbit\.epoch_utc: give the time zone"),
        ({"epoch_utc": "yesterday"}, r"orbit\.epoch_utc: not an ISO 8601 time"),
        ({"eccentricity": 0.2}, r"orbit\.eccentricity: the perigee .* is below 100 km"),
        ({"tle_line1": "1 00005U"}, r"orbit\.tle_line1: is not read by an orbit of type"),
        (
            {"true_anomaly_rad": 0.1, "arg_latitude_rad": 0.2},
            r"orbit\.arg_latitude_deg: give true_anomaly_deg or arg_latitude_deg, not both",
        ),
    ],
)
def test_bad_orbits_are_named(kw, match):
    with pytest.raises(InputError, match=match):
        _orbit(**kw)


def test_a_bad_tle_is_named():
    with pytest.raises(InputError, match=r"orbit\.tle_line1: expected line 1 of a TLE"):
        OrbitSettings(type="tle", tle_line1="nonsense", tle_line2="2 " + "0" * 67)


# -- the actuator faces' housings ---------------------------------------------------------------
def test_housing_equilibrium_in_sunlight_and_in_shade_by_hand():
    """A 0.10 x 0.34 m face (A = 0.034 m^2) facing the Sun at 1 AU far from any planet takes
    a_s A S = 0.3 x 0.034 x 1367 = 13.94 W; it settles where e sigma A T^4 + G (T - 293.15)
    = 13.94 W: at 300 K the two are 12.49 + 1.37 = 13.86 W, short by 0.08 W at a slope of
    4 x 12.49 / 300 + 0.2 = 0.367 W/K, so T = 300.22 K. In the shade it loses e sigma A T^4
    to space and gains G (293.15 - T): 7.05 against 6.63 W at 260 K, 6.83 against 7.03 W at
    258 K, so T = 258.6 K.
    Integrated in time from 293.15 K it reaches the same (two routes: the root, the ODE)."""
    from radopt.environment.housing import HousingModel

    normals = np.array([[1.0, 0, 0], [-1.0, 0, 0]])
    h = HousingModel(normals, np.array([0.034, 0.034]), 293.15, solar_W_per_m2=1367.0)
    q = h.absorbed_W(np.eye(3), np.array([1.0, 0, 0]), 1.0, 1.0, np.zeros(3))
    assert q == pytest.approx([0.3 * 0.034 * 1367.0, 0.0])
    T_eq = h.equilibrium_K(q)
    assert T_eq[0] == pytest.approx(300.22, abs=0.01)
    assert T_eq[1] == pytest.approx(258.64, abs=0.01)
    T = np.full(2, 293.15)
    for _ in range(200):  # 200 x 60 s: many time constants (C / (G + 4 e sigma A T^3) ~ 400 s)
        T = h.step(T, q, 60.0)
    np.testing.assert_allclose(T, T_eq, atol=1e-6)
    # half the Sun's disc, half the heat; 2 AU, a quarter
    assert h.absorbed_W(np.eye(3), np.array([1.0, 0, 0]), 0.5, 2.0, np.zeros(3))[0] == (
        pytest.approx(q[0] / 8)
    )


@pytest.mark.parametrize(
    ("C", "G", "dt"), [(1.0, 0.2, 10.0), (150.0, 100.0, 10.0), (5.0, 100.0, 1.0)]
)
def test_housing_steps_are_stable_at_the_ends_of_the_declared_ranges(C, G, dt):
    """The smallest heat capacity and the largest conductance the keys allow give time
    constants under a second: the step must settle, not oscillate or overflow."""
    from radopt.environment.housing import HousingModel

    h = HousingModel(np.array([[1.0, 0, 0]]), np.array([0.034]), 293.15,
                     heat_capacity_J_per_K=C, conductance_W_per_K=G)  # fmt: skip
    q = np.array([13.94])
    T = np.array([293.15])
    for _ in range(500):
        T = h.step(T, q, dt)
        assert np.all(np.isfinite(T)) and 250.0 < T[0] < 350.0
    np.testing.assert_allclose(T, h.equilibrium_K(q), atol=1e-6)


def test_housing_sees_the_earths_infrared_and_albedo_by_hand():
    """A face looking straight down from 500 km: F = (R_E / r)^2 = 0.85989; infrared e A q_IR F
    = 0.8 x 0.034 x 237 x 0.85989 = 5.543 W; with the Sun overhead the albedo adds a_s A S a
    F = 0.3 x 0.034 x 1367 x 0.30 x 0.85989 = 3.597 W; a face looking up sees neither."""
    from radopt.environment.housing import HousingModel

    normals = np.array([[0, 0, -1.0], [0, 0, 1.0]])  # -z down (r along +z), +z up
    h = HousingModel(normals, np.array([0.034, 0.034]), 293.15, solar_W_per_m2=1367.0)
    r = np.array([0.0, 0.0, R500])
    F = (R_EARTH_M / R500) ** 2
    assert F == pytest.approx(0.85989, abs=1e-5)
    night = h.absorbed_W(np.eye(3), np.array([0, 0, -1.0]), 0.0, 1.0, r)  # Sun below: shade
    assert night == pytest.approx([0.8 * 0.034 * 237 * F, 0.0])
    day = h.absorbed_W(np.eye(3), np.array([0, 0, 1.0]), 1.0, 1.0, r)  # Sun overhead
    assert day[0] == pytest.approx(5.543 + 3.597, abs=2e-3)
    assert day[1] == pytest.approx(0.3 * 0.034 * 1367.0)  # the up face: the Sun only


def test_a_faces_sink_moves_only_its_own_vanes(model):
    """Vanes at rest (no current) settle at their sink: with the +x housing 5 K warmer, the
    +x pairs' vanes at the old sink warm (dT_v/dt > 0) and every other pair's stay put; the
    rate is K (T_s - T_v) / C plus the radiation to the wall, positive."""
    lay = model.layout
    x = model.initial_state(np.array([1.0, 0, 0, 0]), np.zeros(3))  # vanes at the sink
    base = model.nominal_params().with_(srp_pressure_N_per_m2=0.0)
    off = np.zeros(6)
    off[0] = 5.0
    xdot0 = np.asarray(model.f(x, np.zeros(model.nu), base.to_vector())).ravel()
    xdot = np.asarray(
        model.f(x, np.zeros(model.nu), base.with_(face_sink_offset_K=off).to_vector())
    ).ravel()
    np.testing.assert_allclose(xdot0[lay.T_a], 0.0, atol=1e-12)
    on_x = np.array([p.face == "+x" for p in model.sc.pairs])
    assert on_x.any() and not on_x.all()
    assert np.all(xdot[lay.T_a][on_x] > 0) and np.all(xdot[lay.T_b][on_x] > 0)
    np.testing.assert_allclose(xdot[lay.T_a][~on_x], 0.0, atol=1e-12)
