"""Closed loops in orbit: the shipped orbit scenarios fly, report their environment, and each
disturbance and the moving reference act by the amounts worked out from the timeline."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from radopt.dynamics.quaternion import rotation_matrix_body_to_inertial
from radopt.errors import InputError
from radopt.mpc import base as mpc_base
from radopt.mpc.runner import run_closed_loop
from radopt.mpc.scenario import load_scenario

ENV_KEYS = {
    "eclipse_fraction",
    "penumbra_fraction",
    "eclipses_s",
    "torque_rms_Nm",
    "torque_max_Nm",
    "sink_temperature_K",
    "knudsen",
}
SOURCES = {"srp", "gravity_gradient", "aero", "magnetic"}


@pytest.fixture(scope="module")
def nadir_run(tmp_path_factory):
    """leo_nadir for 240 s on the truth with the torque-level MPC (cheap to build)."""
    out = tmp_path_factory.mktemp("leo_nadir")
    sc = load_scenario("leo_nadir", duration_s=240.0, estimator="truth")
    return sc, run_closed_loop(sc, "torque", out_dir=out, progress=False), out


def test_leo_nadir_reports_its_environment_and_tracks_nadir(nadir_run):
    sc, run, out = nadir_run
    s = json.loads((out / "summary.json").read_text())
    env = s["environment"]
    assert ENV_KEYS <= set(env) and set(env["torque_rms_Nm"]) == SOURCES
    assert all(env["torque_rms_Nm"][k] > 0 for k in SOURCES)  # all four act
    assert all(env["torque_max_Nm"][k] >= env["torque_rms_Nm"][k] for k in SOURCES)
    assert (out / "environment.png").is_file() and str(out / "environment.png") in s["figures"]
    assert s["limits_violated"] is None and s["status"] == "ok"
    # nadir on the truth: the boresight within 10 arcsec of the Earth's centre throughout
    tl = sc.orbit.timeline
    lay = sc.model.layout
    worst = 0.0
    for k in range(0, len(run.t_s), 10):
        R = np.asarray(rotation_matrix_body_to_inertial(lay.quaternion(run.x[k])), float)
        down = -tl.r_m[tl.index(run.t_s[k])]
        c = R[:, 2] @ (down / np.linalg.norm(down))
        worst = max(worst, math.degrees(math.acos(min(1.0, c))) * 3600)
    assert worst < 10.0
    assert s["pointing"]["los"]["rms_arcsec"] < 5.0


def test_the_magnetic_torque_reported_is_the_dipole_in_the_field_along_the_flight(nadir_run):
    """torque_rms_Nm.magnetic = rms over the samples of |m x R' B| with m the plant's residual
    dipole, B the timeline's field and R the true attitudes (NumPy here, CasADi in the run);
    a 5 mA m^2 dipole in a 20-48 uT field gives 1e-7 to 2.4e-7 N m."""
    sc, run, out = nadir_run
    s = json.loads((out / "summary.json").read_text())
    tl, lay = sc.orbit.timeline, sc.model.layout
    m = np.asarray(sc.orbit.residual_dipole_Am2)
    mags = []
    for k, t in enumerate(run.t_s):
        R = np.asarray(rotation_matrix_body_to_inertial(lay.quaternion(run.x[k])), float)
        mags.append(np.linalg.norm(np.cross(m, R.T @ tl.field_I_T[tl.index(t)])))
    rms = float(np.sqrt(np.mean(np.square(mags))))
    assert s["environment"]["torque_rms_Nm"]["magnetic"] == pytest.approx(rms, rel=1e-9)
    assert 1e-7 < rms < 2.4e-7


def test_switching_a_torque_off_removes_it_and_nothing_else():
    """With magnetic = false the magnetic torque is 0 in the report and the plant, while the
    other three are the same at the first sample (the same attitude and environment)."""
    on = load_scenario("leo_nadir", duration_s=2.0, estimator="truth")
    off = load_scenario(
        "leo_nadir",
        duration_s=2.0,
        estimator="truth",
        # the field's model and the dipole act only through that torque: off, they go too
        overrides={
            "disturbances.magnetic": False,
            "environment.magnetic": None,
            "environment.residual_dipole_Am2": None,
        },
    )
    r_on = run_closed_loop(on, "pd", progress=False).summary["environment"]
    r_off = run_closed_loop(off, "pd", progress=False).summary["environment"]
    assert r_off["torque_rms_Nm"]["magnetic"] == 0.0 < r_on["torque_rms_Nm"]["magnetic"]
    for k in ("srp", "gravity_gradient", "aero"):
        assert r_off["torque_max_Nm"][k] == pytest.approx(r_on["torque_max_Nm"][k], rel=1e-3)
    p_on, p_off = on.plant_params_at(0.0), off.plant_params_at(0.0)
    assert np.any(p_on.magnetic_field_I_T) and not np.any(p_off.magnetic_field_I_T)


def test_a_ground_target_pass_needs_the_references_feedforward(monkeypatch):
    """leo_target on the truth with the PD: the reference turns at up to 0.45 deg/s and
    accelerates at up to 3.7e-5 rad/s^2, about 1.6e-6 N m on the 3U's 0.042 kg m^2. Without
    the feedforward J dw + w x J w the PD lags by tau / (J wn^2) = 1.6e-6 / (0.042 x 0.0225)
    = 1.7e-3 rad (350 arcsec) at the peak; with it the error is a fraction of that."""
    sc = load_scenario("leo_target", duration_s=400.0, estimator="truth")
    with_ff = run_closed_loop(sc, "pd", progress=False).summary
    monkeypatch.setattr(mpc_base.Reference, "feedforward_torque_Nm", lambda self, J: np.zeros(3))
    without = run_closed_loop(sc, "pd", progress=False).summary
    a, b = with_ff["pointing"]["los"]["rms_arcsec"], without["pointing"]["los"]["rms_arcsec"]
    assert b > 3 * a and b > 50.0


def test_deep_space_hold_flies_in_heliocentric_orbit_with_srp_alone():
    sc = load_scenario("deep_space_hold", duration_s=60.0, estimator="truth")
    assert not sc.orbit.timeline.earth
    env = run_closed_loop(sc, "pd", progress=False).summary["environment"]
    assert env["eclipse_fraction"] == 0.0 and env["eclipses_s"] == []
    assert env["torque_rms_Nm"]["srp"] > 0.0
    assert {env["torque_rms_Nm"][k] for k in ("gravity_gradient", "aero", "magnetic")} == {0.0}
    # the pressure at 1.01 AU: 4.56e-6 / 1.01^2 = 4.47e-6 N/m^2
    assert sc.plant_params_at(0.0).srp_pressure_N_per_m2 == pytest.approx(
        4.5605e-6 / 1.01**2, rel=1e-3
    )


def test_a_campaign_disperses_the_orbit_and_the_environment(tmp_path):
    """orbit.* and environment.* are dispersible: a dispersed value reaches the run's
    scenario and reads back as applied; a key that cannot act is refused."""
    from radopt.campaign.apply import applied_value
    from radopt.campaign.keys import check_dispersions, dispersible_keys
    from radopt.campaign.spec import load_campaign

    keys = dispersible_keys()
    for k in (
        "orbit.epoch_offset_s",
        "orbit.altitude_km",
        "orbit.inclination_deg",
        "orbit.raan_deg",
        "environment.density_scale",
        "environment.residual_dipole_Am2",
    ):
        assert k in keys
    camp = tmp_path / "c.toml"
    camp.write_text(
        """
[campaign]
scenario = "leo_nadir"
controller = "pd"
runs = 2
duration_s = 4.0
estimator = "truth"
[[dispersions]]
key = "environment.density_scale"
dist = "uniform"
low = 0.5
high = 2.0
[[dispersions]]
key = "orbit.epoch_offset_s"
dist = "uniform"
low = 0.0
high = 3600.0
"""
    )
    spec = load_campaign(camp)
    check_dispersions(spec)
    sc = load_scenario(
        "leo_nadir",
        duration_s=4.0,
        estimator="truth",
        overrides={"environment.density_scale": 1.7, "orbit.epoch_offset_s": 600.0},
    )
    assert applied_value(spec, sc, "environment.density_scale") == pytest.approx(1.7)
    assert applied_value(spec, sc, "orbit.epoch_offset_s") == pytest.approx(600.0)
    base = load_scenario("leo_nadir", duration_s=4.0, estimator="truth")
    assert sc.orbit.timeline.start_utc > base.orbit.timeline.start_utc
    bad = dataclasses.replace(
        spec, dispersions=(dataclasses.replace(spec.dispersions[0], key="orbit.sun_distance_au"),)
    )
    with pytest.raises(InputError, match=r"orbit\.sun_distance_au.*type 'elements'"):
        check_dispersions(bad)


@pytest.mark.parametrize(
    ("edit", "match"),
    [
        ({"orbit": None}, r"disturbances\.aero: needs an \[orbit\]"),
        ({"disturbances.altitude_m": 400e3}, r"disturbances\.altitude_m: is not read with an"),
        (
            {"disturbances.sun_I": [1.0, 0.0, 0.0]},
            r"disturbances\.sun_I: is not read with an orbit",
        ),
        ({"phases": [{"type": "nadir", "angle_deg": 3.0}]}, r"angle_deg: is not read by a nadir"),
        ({"initial.q": [1.0, 0.0, 0.0, 0.0]}, r"initial\.q: is not read with on_reference"),
        ({"orbit.type": "heliocentric"}, r"orbit\.altitude_km: is not read by an orbit of type"),
    ],
)
def test_orbit_scenario_errors_name_the_key(edit, match):
    with pytest.raises(InputError, match=match):
        load_scenario("leo_nadir", duration_s=2.0, overrides=edit)


def test_the_full_nmpc_carries_the_nadir_reference_over_its_horizon(monkeypatch):
    """Nadir turns 1.1e-3 rad/s: over the 10 s horizon the reference moves 0.011 rad (2300
    arcsec). Scored per stage on the reference carried to that stage, the full NMPC holds
    nadir to a few arcsec on the truth; scored on the reference of now at every stage, it
    fights its own rate term and loses nadir by thousands of arcsec (measured 2.6 against
    4074 arcsec over 150 s). The CasADi VM runs the stage (no compile)."""
    sc = load_scenario(
        "leo_nadir", duration_s=150.0, estimator="truth", overrides={"nmpc.codegen": False}
    )
    carried = run_closed_loop(sc, "full", progress=False).summary["pointing"]["los"]
    monkeypatch.setattr(mpc_base.Reference, "propagated", lambda self, tau: self)
    frozen = run_closed_loop(sc, "full", progress=False).summary["pointing"]["los"]
    assert carried["rms_arcsec"] < 10.0
    assert frozen["rms_arcsec"] > 100 * carried["rms_arcsec"]


def test_the_dense_nmpc_flies_the_moving_reference_and_environment_as_the_structured_one():
    """Two routes to one NLP in orbit: the dense reference NMPC (one SX rollout, condensed
    QP) and the structured one (compiled stage, Riccati) both score each stage on the nadir
    carried to it and take this moment's environment; they command the same currents to
    1e-9 of the largest (measured 1.9e-10 here, 30 s at horizon 4; 3.7e-11 over 40 s at
    horizon 10). With the dense one frozen on the reference of now they part by 2.0x the
    largest current, on its build-time environment by 1.2e-3 of it (both measured)."""
    sc = load_scenario(
        "leo_nadir",
        duration_s=30.0,
        estimator="truth",
        overrides={"nmpc.codegen": False, "nmpc.horizon": 4},
    )
    u = {c: run_closed_loop(sc, c, progress=False).u for c in ("full-dense", "full")}
    scale = np.abs(u["full"]).max()
    assert scale > 1e-4  # the loop commands (nadir turns, gravity gradient acts)
    assert np.abs(u["full-dense"] - u["full"]).max() <= 1e-9 * scale


def test_the_housings_set_each_faces_sink_by_the_heat_balance_worked_by_hand():
    """leo_nadir starts at the March equinox on the ascending node at right ascension 0:
    the Sun is at the zenith. The zenith face (-z, 0.10 x 0.10 m) takes a_s A S = 0.3 x 0.01
    x 1367 / d^2 (d = 0.99591 AU: 4.135 W) and settles where 0.8 sigma A T^4 + 0.2 (T -
    293.65) = 4.135 W (293.65 K: the plant's structure, the sink + its 0.5 K mismatch): at
    296.74 K the two are 3.517 + 0.618 W. The along-track faces (+-x, 0.10 x 0.3405 m) see
    neither Sun nor Earth: 0 = 0.8 sigma A T^4 + 0.2 (T - 293.65) at 258.93 K, the coldest.
    Off, every sink is the structure's."""
    from scipy.optimize import brentq

    sig = 5.670374419e-8

    def settle(q_W, area):
        return brentq(lambda T: q_W - 0.8 * sig * area * T**4 - 0.2 * (T - 293.65), 100, 500)

    on = load_scenario("leo_nadir", duration_s=2.0, estimator="truth")
    d = float(on.orbit.timeline.sun_distance_au[0])
    assert d == pytest.approx(0.99591, abs=1e-4)
    zenith = settle(0.3 * 0.01 * 1367.0 / d**2, 0.01)
    side = settle(0.0, 0.1 * 0.3405)
    assert zenith == pytest.approx(296.74, abs=0.01) and side == pytest.approx(258.93, abs=0.01)
    run = run_closed_loop(on, "pd", progress=False)
    lo, hi = run.summary["environment"]["sink_temperature_K"]
    assert lo == pytest.approx(side, abs=0.02)
    assert hi == pytest.approx(zenith, abs=0.02)  # the zenith face is the warmest
    off = load_scenario(
        "leo_nadir", duration_s=2.0, estimator="truth", overrides={"environment.housing": "none"}
    )
    lo, hi = run_closed_loop(off, "pd", progress=False).summary["environment"]["sink_temperature_K"]
    assert lo == hi == pytest.approx(293.65)
