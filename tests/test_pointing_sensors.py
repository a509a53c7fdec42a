"""Sensors for arc-second pointing (fine guidance sensor, star-tracker limits, DAC), the
time-based MPC horizon, the error budget's switches and the campaign's pointing indices."""

from __future__ import annotations

import dataclasses
import logging
import math
from pathlib import Path

import numpy as np
import pytest

import radopt
from radopt.campaign import load_campaign, run_campaign
from radopt.campaign.budget import SOURCES, error_budget
from radopt.campaign.metrics import sample_column
from radopt.estimation import AttitudeEstimator, SensorSuite
from radopt.estimation.config import (
    EstimatorConfig,
    FineGuidanceConfig,
    GyroConfig,
    SensorConfig,
    StarTrackerConfig,
)
from radopt.mpc.runner import quantise_command, run_closed_loop
from radopt.pointing import ensemble_index, los_roll_total
from radopt.units import ARCSEC_RAD


def _qaxis(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a])


def _model():
    sc = radopt.load_scenario(radopt.resolve_problem("hold_srp"), duration_s=10.0)
    return sc.model, sc.controller_params, sc.x0


def _knowledge(sensors: SensorConfig, seconds=60, seed=3, target=True, x_true=None):
    """LOS (body z) and roll knowledge RMS (arcsec) of the estimator on a still truth."""
    model, params, x0 = _model()
    x_true = x0 if x_true is None else x_true
    q_t = model.layout.quaternion(x_true)
    suite = SensorSuite(sensors, model.layout, seed, target=(lambda t: q_t) if target else None)
    est = AttitudeEstimator(EstimatorConfig(), sensors, model, params, x_true, t0_s=0.0)
    u = np.zeros(model.nu)
    q_est, q_true = [], []
    for k in range(int(seconds)):
        e = est.update(float(k), suite.sample(float(k), x_true), u)
        if k >= 10:
            q_est.append(model.layout.quaternion(e.x))
            q_true.append(q_t)
    err = los_roll_total(np.array(q_true), np.array(q_est), [0, 0, 1])
    los = math.sqrt(np.mean(np.sum(err.los**2, axis=1))) / ARCSEC_RAD
    roll = math.sqrt(np.mean(err.roll**2)) / ARCSEC_RAD
    return los, roll, suite


# star tracker on the side (x), a good gyro: the fine guidance sensor (z) sets the LOS
ST_SIDE = StarTrackerConfig(boresight_B=(1.0, 0.0, 0.0))
QUIET_GYRO = GyroConfig(arw_rad_per_sqrt_s=1e-7, rrw_rad_per_s_sqrt_s=1e-10)


def _fgs(sigma_arcsec, enabled=True):
    return FineGuidanceConfig(enabled=enabled, sigma_rad=sigma_arcsec * ARCSEC_RAD, latency_s=0.0)


def test_fine_guidance_noise_reaches_the_line_of_sight_knowledge():
    los1, roll1, s1 = _knowledge(SensorConfig(ST_SIDE, QUIET_GYRO, fine_guidance=_fgs(1.0)))
    los3, roll3, _ = _knowledge(SensorConfig(ST_SIDE, QUIET_GYRO, fine_guidance=_fgs(3.0)))
    los_off, _, _ = _knowledge(SensorConfig(ST_SIDE, QUIET_GYRO, fine_guidance=_fgs(1, False)))
    # the FGS dominates the LOS: its noise scales the knowledge error (3x sigma -> ~3x)
    assert 2.3 < los3 / los1 < 3.3, (los1, los3)
    # without it the LOS rests on the side star tracker (6" across, 40" about x): worse
    assert los_off > 2 * los3, (los_off, los3)
    # the FGS tells nothing about the roll about its boresight (the star tracker does)
    assert roll3 == pytest.approx(roll1, rel=0.25)
    assert s1.fine_guidance.n_lost == 0 and s1.fine_guidance._k > 1000  # 20 Hz for 60 s


def test_fine_guidance_loses_a_target_outside_its_field():
    model, _, x0 = _model()
    far = model.layout.with_attitude(x0, _qaxis([1, 0, 0], math.radians(6.0)))  # 6 > 4.5 deg
    q_target = model.layout.quaternion(x0)
    cfg = SensorConfig(ST_SIDE, QUIET_GYRO, fine_guidance=_fgs(1.0))
    suite = SensorSuite(cfg, model.layout, 1, target=lambda t: q_target)
    got = []
    for k in range(5):
        got += [
            m for m in suite.sample(float(k), far) if getattr(m, "source", "") == "fine_guidance"
        ]
    assert got == [] and suite.fine_guidance.n_lost == 4 * 20 + 1  # every exposure, 0 .. 4 s


def _spinning_truth(rate_dps):
    model, _, x0 = _model()
    w = np.array([0.0, 0.0, math.radians(rate_dps)])
    return model, [
        model.layout.with_rate(model.layout.with_attitude(x0, _qaxis([0, 0, 1], w[2] * t)), w)
        for t in range(6)
    ]


@pytest.mark.parametrize(
    "boresight, expect_solutions",
    [((0.0, 0.0, 1.0), True), ((1.0, 0.0, 0.0), False)],
)
def test_star_tracker_rate_limits_across_and_about_the_boresight(boresight, expect_solutions):
    # 6 deg/s about z: about a z boresight (limit 10 deg/s) it tracks; across an x boresight
    # (limit 2 deg/s) it has no solution
    model, xs = _spinning_truth(6.0)
    st = StarTrackerConfig(
        boresight_B=boresight,
        max_rate_cross_radps=math.radians(2.0),
        max_rate_roll_radps=math.radians(10.0),
    )
    suite = SensorSuite(SensorConfig(st), model.layout, 0)
    n = sum(
        1
        for k, x in enumerate(xs)
        for m in suite.sample(float(k), x)
        if type(m).__name__ == "StarTrackerMeasurement"
    )
    assert (n > 0) == expect_solutions
    assert (suite.star_tracker.n_skipped_rate == 0) == expect_solutions


def test_star_tracker_sun_exclusion():
    model, _, x0 = _model()
    st = StarTrackerConfig(sun_exclusion_rad=math.radians(30.0))  # boresight z
    for sun, expect in (([0.1, 0.0, 1.0], 0), ([1.0, 0.0, 0.2], 6)):  # 5.7 deg / 79 deg off
        suite = SensorSuite(SensorConfig(st), model.layout, 0, sun_I=np.array(sun))
        n = sum(
            1
            for k in range(3)  # samples at 0, 0.5 and 1 s
            for m in suite.sample(k * 0.5, x0)
            if type(m).__name__ == "StarTrackerMeasurement"
        )
        assert n == expect, (sun, n)  # 5 Hz over [0, 1] s: 6 exposures when visible


def test_dac_quantises_every_command_to_its_step():
    sc = radopt.load_scenario(
        radopt.resolve_problem("hold_srp"), duration_s=30.0, overrides={"actuator.dac_bits": 6}
    )
    step = 2 * sc.nmpc.current_max_A / 64  # 6 bits over +-0.2 A: 6.25 mA
    assert sc.current_step_A == pytest.approx(step)
    run = run_closed_loop(sc, "pd", progress=False)
    k = run.u / step
    assert np.allclose(k, np.round(k), atol=1e-9) and np.abs(run.u).max() > 0
    # quantise_command by hand at a 6.25 mA step, towards zero (never past a guard's cap):
    # 0.0101 / 0.00625 = 1.62 -> 1 step = 6.25 mA; -0.0040 / 0.00625 = -0.64 -> 0;
    # -0.0130 / 0.00625 = -2.08 -> -2 steps
    from radopt.mpc.supervisor import Command

    c = Command(np.array([0.0101, -0.0040, -0.0130]), None, None, "controller")
    assert quantise_command(c, step).currents_A.tolist() == pytest.approx([0.00625, 0.0, -0.0125])


def test_mpc_horizon_is_a_time_whatever_the_control_rate(caplog):
    for dt in (1.0, 0.5, 0.1):
        sc = radopt.load_scenario(
            radopt.resolve_problem("hold_srp"), duration_s=10.0, overrides={"problem.dt_s": dt}
        )
        assert sc.nmpc.dt_s == pytest.approx(1.0) and sc.nmpc.horizon == 10  # 10 s of 1 s
        assert sc.torque.model_dt_s == pytest.approx(1.0)
    # the file's 10 intervals of a 0.1 s model interval: a 1 s horizon (what dt_s = 0.1
    # alone used to give) is warned about, naming the key
    with caplog.at_level(logging.WARNING, logger="radopt"):
        radopt.load_scenario(
            radopt.resolve_problem("hold_srp"),
            duration_s=10.0,
            overrides={"problem.dt_s": 0.1, "nmpc.dt_s": 0.1},
        )
    msgs = [r.getMessage() for r in caplog.records if "horizon" in r.getMessage()]
    assert msgs and "nmpc.horizon:" in msgs[0] and "is 1 s" in msgs[0], msgs
    caplog.clear()
    with caplog.at_level(logging.WARNING, logger="radopt"):  # 10 s: no warning
        radopt.load_scenario(
            radopt.resolve_problem("hold_srp"), duration_s=10.0, overrides={"problem.dt_s": 0.1}
        )
    assert not [r for r in caplog.records if "horizon" in r.getMessage()]


def test_residual_torque_observer_time_constant_is_the_same_at_any_rate():
    from radopt.mpc.observer import ResidualTorqueObserver

    # gain per second 0.05: after 20 s of a constant residual both rates reach
    # 1 - 0.95^20 = 0.6415 of it
    for dt in (1.0, 0.1):
        o = ResidualTorqueObserver(np.eye(3), dt, 0.05)
        w = np.zeros(3)
        for _ in range(int(round(20 / dt)) + 1):
            o.update(w, np.zeros(3))
            w = w + dt * np.array([1e-9, 0, 0])  # J = I: a residual of 1e-9 N m
        assert o.estimate_Nm[0] == pytest.approx(0.6415e-9, rel=2e-3), dt


@pytest.mark.parametrize("source", sorted(SOURCES))
def test_each_budget_switch_turns_its_source_off(source):
    """Every switch, applied to telescope_hold, leaves the scenario with that source at 0."""
    path = radopt.resolve_problem("telescope_hold")
    base = radopt.load_scenario(path, duration_s=10.0)
    over = SOURCES[source][0](base)
    assert over, f"{source} is present in telescope_hold"
    sc = radopt.load_scenario(path, duration_s=10.0, overrides=over)
    s = sc.sensors
    off = {
        "star_tracker_noise": s.star_tracker.sigma_cross_rad == 0 == s.star_tracker.sigma_roll_rad,
        "fine_guidance_noise": s.fine_guidance.sigma_rad == 0,
        "gyro_arw": s.gyro.arw_rad_per_sqrt_s == 0,
        "gyro_rrw": s.gyro.rrw_rad_per_s_sqrt_s == 0 and not any(s.gyro.bias_initial_radps),
        "thermistor_noise": s.thermistors.sigma_K == 0,
        "thermistor_quantisation": s.thermistors.quantisation_K == 0,
        "dac_quantisation": sc.dac_bits == 0 and sc.current_step_A == 0,
        "model_mismatch": np.array_equal(
            sc.plant_params.to_vector(), sc.controller_params.to_vector()
        ),
        "srp": not sc.disturbances.srp,
        "latency": s.fine_guidance.latency_s == 0 and s.star_tracker.latency_s == 0,
        "initial_errors": sc.estimator.initial_attitude_sigma_rad < 1e-8,
    }[source]
    assert off, source
    # and it changes something: the source was on in the file (the model is the same object
    # kind, its repr an address: compare the rest)
    assert repr(dataclasses.replace(sc, model=base.model)) != repr(base)


def test_budget_contributions_by_hand(tmp_path):
    """Two sources on hold_srp (pd, 120 s, one seed): the star tracker's noise is the LOS
    knowledge error (with it off the knowledge error nearly vanishes), so its contribution
    sqrt(total^2 - without^2) is nearly the total; SRP does not touch knowledge at all."""
    res = error_budget(
        "hold_srp",
        controller="pd",
        seeds=(1,),
        duration_s=120.0,
        sources=("star_tracker_noise", "srp"),
        out_dir=tmp_path,
        progress=False,
    )
    k = "los knowledge_rms_arcsec"
    tot, wo = res.total[k], res.without["star_tracker_noise"][k]
    assert wo < 0.2 * tot
    assert res.contributions["star_tracker_noise"][k] == pytest.approx(
        math.sqrt(tot**2 - wo**2), rel=1e-12
    )
    assert res.contributions["srp"][k] < 0.01 * tot  # sqrt(2 tot d) of a tiny d
    d = res.to_dict()
    assert d["top_sources_los_APE"][0] == "star_tracker_noise"
    assert (tmp_path / "budget.png").is_file() and (tmp_path / "budget.json").is_file()
    assert len((tmp_path / "budget.jsonl").read_text().splitlines()) == 3  # all, 2 sources


CAMPAIGN = """
[campaign]
scenario = "hold_srp"
controller = "pd"
runs = 3
seed = 5
duration_s = 40.0

[[dispersions]]
key = "mismatch.force_gain"
dist = "uniform"
low = 1.0
high = 1.2

[[requirements]]
index = "APE"
axis = "los"
max_arcsec = 1000.0
level = 0.9
interpretation = "mixed"

[[requirements]]
index = "RPE"
axis = "roll"
window_s = 5.0
max_arcsec = 0.001
level = 0.9
interpretation = "ensemble"
"""


def test_campaign_pointing_requirements_from_the_runs_samples(tmp_path):
    from dask.distributed import Client

    p = tmp_path / "c.toml"
    p.write_text(CAMPAIGN)
    spec = load_campaign(p)
    with Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as c:
        res = run_campaign(spec, tmp_path / "out", client=c, progress=False)
    rows = [res.rows[i] for i in sorted(res.rows)]
    figs = {Path(f).name for f in res.report["figures"]}
    assert {"index_los_APE.png", "index_roll_RPE_5.png"} <= figs
    ape = [np.asarray(r[sample_column("los", "APE", None)]) for r in rows]
    rpe = [np.asarray(r[sample_column("roll", "RPE", 5.0)]) for r in rows]
    # the samples are each run's over the hold window [0, 40] s at 1 s: 41 APE samples,
    # 8 complete 5 s windows of 5 samples = 40 RPE samples
    assert [a.size for a in ape] == [41] * 3 and [a.size for a in rpe] == [40] * 3
    # the run's own APE (temporal, its pointing block at 0.9973) is its samples' quantile
    for r, a in zip(rows, ape, strict=True):
        assert r["pointing.los.APE_arcsec"] == pytest.approx(np.quantile(a, 0.9973), rel=1e-5)
    r0, r1 = res.report["requirements"][:2]
    # mixed: the 0.9 quantile of all 123 samples pooled; ensemble: the worst time's quantile
    assert r0["value"] == pytest.approx(np.quantile(np.concatenate(ape), 0.9), rel=1e-5)
    assert r0["passed"] is True
    assert r1["value"] == pytest.approx(ensemble_index(rpe, 0.9, "ensemble"), rel=1e-5)
    assert r1["value"] == pytest.approx(np.max(np.quantile(np.vstack(rpe), 0.9, axis=0)), 1e-5)
    assert r1["passed"] is False  # 1 milliarcsec of roll stability: not with this star tracker
    pt = res.report["pointing"]
    assert set(pt["los APE"]["0.9973"]) == {"temporal", "ensemble", "mixed"}


def test_pointing_requirement_keys_are_checked(tmp_path):
    from radopt.errors import InputError

    bad = CAMPAIGN.replace(
        'index = "APE"\naxis = "los"', 'index = "APE"\naxis = "los"\nwindow_s = 3.0'
    )
    p = tmp_path / "c.toml"
    p.write_text(bad)
    with pytest.raises(InputError, match="window_s.*APE has no window"):
        load_campaign(p)
    p.write_text(CAMPAIGN.replace('interpretation = "mixed"', 'interpretation = "average"'))
    with pytest.raises(InputError, match="interpretation"):
        load_campaign(p)
    p.write_text(CAMPAIGN.replace("max_arcsec = 1000.0", "max_arcsec = 1000.0\nquantile = 0.9"))
    with pytest.raises(InputError, match="quantile.*metric requirement"):
        load_campaign(p)


def test_shipped_telescope_campaign_reads():
    spec = load_campaign("campaign_telescope")
    assert spec.runs == 1000 and spec.duration_s == 600.0
    idx = [(r.index, r.axis, r.window_s, r.max_arcsec, r.interpretation) for r in spec.requirements]
    assert ("APE", "los", None, 1.0, "mixed") in idx and ("RPE", "los", 10.0, 1.0, "mixed") in idx
    assert Path(spec.scenario).name == "telescope_hold.toml"


def test_cli_budget_json_and_its_options(tmp_path, capsys):
    import json

    from radopt.cli import main

    out = tmp_path / "b"
    rc = main(
        ["budget", "hold_srp", "--controller", "pd", "--seeds", "3", "--duration", "40",
         "--sources", "srp,latency", "--out", str(out), "--json"]
    )  # fmt: skip
    assert rc == 0
    d = json.loads(capsys.readouterr().out)
    assert d["controller"] == "pd" and d["seeds"] == [3] and d["duration_s"] == 40.0
    assert set(d["contributions"]) == {"srp"}  # hold_srp has no latency: skipped, said so
    assert "latency" in d["skipped"] and (out / "budget.json").is_file()
    assert set(d["total"]) == set(d["indices"]) and d["top_sources_los_APE"] == ["srp"]
    for bad, needle in ((["--seeds", "a,b"], "--seeds"), (["--sources", "sun"], "--sources")):
        rc = main(["budget", "hold_srp", "--out", str(tmp_path / "x"), *bad])
        assert rc != 0 and needle in capsys.readouterr().err


def test_control_filter_keys_reach_the_filter_and_change_the_run():
    path = radopt.resolve_problem("hold_srp")
    over = {
        "control_filter.rate_noise_radps_per_sqrt_s": 3e-6,
        "control_filter.disturbance_noise_radps2_per_sqrt_s": 2e-9,
        "control_filter.attitude_covariance_inflation": 2.0,
    }
    sc = radopt.load_scenario(path, duration_s=60.0, overrides=over)
    cf = sc.control_filter
    assert (cf.rate_noise_radps_per_sqrt_s, cf.disturbance_noise_radps2_per_sqrt_s) == (3e-6, 2e-9)
    assert cf.attitude_covariance_inflation == 2.0 and cf.enabled
    base = radopt.load_scenario(path, duration_s=60.0)
    off = radopt.load_scenario(path, duration_s=60.0, overrides={"control_filter.enabled": False})
    s0, s1, s2 = (run_closed_loop(s, "pd", progress=False).summary for s in (base, sc, off))
    p = [s["pointing"]["los"]["rms_arcsec"] for s in (s0, s1, s2)]
    assert len(set(p)) == 3, p  # each setting changes what the controller flew on
    assert "control_filter" in s0["estimation"] and "control_filter" not in s2["estimation"]
    # the knowledge (the MEKF's) does not depend on what the controller is shown... nearly:
    # the attitude flown differs, the star tracker's noise is drawn in the same stream
    k = [s["pointing"]["los"]["knowledge_rms_arcsec"] for s in (s0, s1, s2)]
    assert max(k) < 1.05 * min(k), k


def test_pointing_keys_reach_the_summary():
    over = {
        "pointing.level": 0.95,
        "pointing.windows_s": [5.0, 20.0],
        "pointing.pde_window_s": 5.0,
        "pointing.pde_separation_s": 20.0,
        "pointing.boresight_B": [1.0, 0.0, 0.0],
    }
    sc = radopt.load_scenario(radopt.resolve_problem("hold_srp"), duration_s=60.0, overrides=over)
    s = run_closed_loop(sc, "pd", progress=False).summary
    p, e = s["pointing"], s["estimation"]
    assert p["level"] == 0.95 and p["windows_s"] == [5.0, 20.0]
    assert (p["pde_window_s"], p["pde_separation_s"]) == (5.0, 20.0)
    assert set(p["los"]["RPE_arcsec"]) == {"5", "20"}
    # boresight x: the LOS knowledge is the y and z axes', the roll the x axis's
    kx, ky, kz = e["knowledge_rms_arcsec"]
    assert p["los"]["knowledge_rms_arcsec"] == pytest.approx(math.hypot(ky, kz), rel=1e-6)
    assert p["roll"]["knowledge_rms_arcsec"] == pytest.approx(kx, rel=1e-6)
    from radopt.errors import InputError

    with pytest.raises(InputError, match="pointing.level"):
        radopt.load_scenario(
            radopt.resolve_problem("hold_srp"), duration_s=10.0, overrides={"pointing.level": 1.0}
        )
    with pytest.raises(InputError, match="pointing.boresight_B.*unit"):
        radopt.load_scenario(
            radopt.resolve_problem("hold_srp"),
            duration_s=10.0,
            overrides={"pointing.boresight_B": [1.0, 1.0, 0.0]},
        )


def test_control_filter_takes_the_same_information_per_second_at_any_rate():
    """Fusing the MEKF's attitude ten times at 0.1 s apart gives what once at 1 s gives (its
    covariance is inflated by 1 s / interval): with no process noise and a still state the
    information adds, 10 x 1/(10 R) = 1/R."""
    from radopt.estimation.control_filter import ControlFilter, ControlFilterConfig

    model, params, x0 = _model()
    cfg = ControlFilterConfig(
        rate_noise_radps_per_sqrt_s=0.0, disturbance_noise_radps2_per_sqrt_s=0.0
    )
    P0 = np.eye(3) * (60 * ARCSEC_RAD) ** 2
    R = np.eye(3) * (5 * ARCSEC_RAD) ** 2
    q = model.layout.quaternion(x0)
    u = np.zeros(model.nu)
    sig = []
    for dt, n in ((1.0, 1), (0.1, 10)):
        f = ControlFilter(model, params, x0, P0, 1e-12, cfg)
        for _ in range(n):
            f.predict(x0, u, dt)
            f.update_attitude(q, R, dt)
        sig.append(f.sigma_attitude_rad[0])
    assert sig[1] == pytest.approx(sig[0], rel=0.02), sig
    # 1/P = 1/P0 + 1/R: sigma = (1/60^2 + 1/5^2)^-1/2 arcsec
    assert sig[0] / ARCSEC_RAD == pytest.approx((1 / 60**2 + 1 / 5**2) ** -0.5, rel=1e-3)


def test_knowledge_outside_the_window_and_runs_cut_short_are_scored_without_crashing():
    from radopt.pointing import PointingSettings, pointing_block
    from radopt.pointing.errors import AxisErrors

    t = np.arange(0.0, 16.0)  # data to 15 s, window configured to 100 s
    e = np.zeros((t.size, 3))
    e[:, 0] = np.arange(t.size) * ARCSEC_RAD
    err = AxisErrors(los=e, roll=np.zeros((t.size, 1)), total=e)
    s = PointingSettings(windows_s=(10.0,))
    # knowledge samples all before the window: null knowledge, no crash
    b = pointing_block(t, err, s, (5.0, 100.0), knowledge_t_s=t[:3], knowledge=AxisErrors(
        los=e[:3], roll=np.zeros((3, 1)), total=e[:3]))  # fmt: skip
    assert b["los"]["knowledge_rms_arcsec"] is None and b["los"]["AKE_arcsec"] is None
    # the window ends with the data: one complete 10 s window [5, 15), not a partial second
    assert b["window_s"] == [5.0, 15.0]
    assert b["los"]["MPE_arcsec"]["10"] == pytest.approx(9.5)  # mean of 5 .. 14


def test_a_spin_at_zero_rpm_scores_the_boresight():
    over = {"phases": [{"t_s": 0.0, "type": "spin", "axis": [0.0, 0.0, 1.0], "rate_rpm": 0.0}]}
    sc = radopt.load_scenario(radopt.resolve_problem("hold_srp"), duration_s=5.0, overrides=over)
    s = run_closed_loop(sc, "pd", progress=False).summary
    assert s["pointing"]["los_axis"] == "boresight"  # the axis scored, so labelled
    assert s["pointing"]["los"]["rms_arcsec"] is not None
    assert s["pointing"]["roll"]["rms_arcsec"] is None  # a spin's phase is free
    # the headline figure scores the same axis (it once divided by |w| = 0: 324 000 arcsec)
    assert s["pointing_rms_arcsec"] == pytest.approx(s["pointing"]["los"]["rms_arcsec"], rel=1e-6)


def test_the_fine_guidance_boresight_is_the_default_line_of_sight():
    sc = radopt.load_scenario(
        radopt.resolve_problem("telescope_hold"), duration_s=10.0, overrides={"pointing": None}
    )
    assert sc.pointing.boresight_B == sc.sensors.fine_guidance.boresight_B == (0.0, 0.0, 1.0)
    assert sc.sensors.star_tracker.boresight_B == (1.0, 0.0, 0.0)


def test_old_campaign_fingerprints_are_kept():
    """A metric requirement's fingerprint does not see the pointing-index fields added later
    (a campaign.json written before them can be resumed)."""
    from radopt.campaign.spec import CampaignSpec, Requirement

    req = (Requirement("pointing_rms_arcsec", 30.0, 0.997),)
    spec = CampaignSpec(scenario=str(radopt.resolve_problem("hold_srp")), requirements=req)
    old = spec.to_json()
    old["requirements"] = [{"metric": "pointing_rms_arcsec", "max": 30.0, "quantile": 0.997}]
    assert CampaignSpec.from_json(old).fingerprint() == spec.fingerprint()
