"""Sensors and attitude estimation (radopt.estimation): truth computed independently here.

Farrenkopf's steady state is derived in the test below and cross-checked against the
discrete Riccati recursion written out in the test; statistical checks use seeded runs with
bounds derived from the sample sizes (arithmetic in the comments).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest
from scipy.stats import chi2

from radopt.config import TomlReader
from radopt.dynamics.layout import StateLayout
from radopt.errors import InputError
from radopt.estimation import (
    EstimatorConfig,
    GyroConfig,
    GyroMeasurement,
    Mekf,
    SensorConfig,
    SensorSuite,
    StarTrackerConfig,
    StarTrackerMeasurement,
    ThermistorConfig,
    knowledge_report,
    read_estimator_config,
    read_sensor_config,
)
from radopt.estimation.mekf import initial_covariance
from radopt.estimation.rotation import (
    attitude_error_rad,
    qmul,
    quat_exp,
    quat_log,
)
from radopt.problems import resolve_problem
from radopt.units import ARCSEC_RAD

LAY = StateLayout(0, thermal=False)  # attitude-only truth for the MEKF tests
Q_ID = np.array([1.0, 0.0, 0.0, 0.0])


# -- helpers --------------------------------------------------------------------------------------
def farrenkopf_steady_state(sigma_n, sigma_v, sigma_u, dt):
    """Post-update steady state (P_att, P_bias, P_cross) of the single-axis filter.

    Single axis, gyro and angle sensor both every dt (Farrenkopf 1978; Markley & Crassidis
    2014, sec. 6.2; Crassidis & Junkins, Optimal Estimation, 2nd ed., sec. 7.2), derived
    here. With Phi = [[1, -dt], [0, 1]], Q = [[s_v^2 dt + s_u^2 dt^3/3, -s_u^2 dt^2/2],
    [-s_u^2 dt^2/2, s_u^2 dt]], H = [1, 0], R = s_n^2: pre-update M = Phi P Phi' + Q,
    s = M11 + R, post-update P = M - M H' H M / s. Stationarity gives
      (bias)   P22 = M22 - M12^2/s = P22 + Q22 - M12^2/s  ->  M12 = -s_u dt^(1/2) s^(1/2)
      (cross)  P12 = M12 R/s  and  M12 = P12 - dt P22 + Q12
      (angle)  P11 = M11 R/s  and  M11 = P11 - 2 dt P12 + dt^2 P22 + Q11
    which combine into (s - R)^2 = s (Q11 + dt Q12) - dt M12 (s + R). In units of R,
    y = s/R = z^2, S_u = s_u dt^(3/2)/s_n, S_v = s_v dt^(1/2)/s_n:
      (z^2 - 1)^2 = z^2 (S_v^2 - S_u^2/6) + S_u z (z^2 + 1);
    divided by z^2, with g = z + 1/z: g^2 - S_u g - (4 + S_v^2 - S_u^2/6) = 0, so
      g = S_u/2 + sqrt(4 + S_v^2 + S_u^2/12),   z = (g + sqrt(g^2 - 4))/2,
      P11 = s_n^2 (1 - z^-2),   P22 = (s_n^2/dt^2) (S_u (z - 1/z) - S_u^2/2),
      P12 = M12 R/s = -s_u s_n dt^(1/2) / z.
    """
    Su = sigma_u * dt**1.5 / sigma_n
    Sv = sigma_v * dt**0.5 / sigma_n
    g = Su / 2 + np.sqrt(4 + Sv**2 + Su**2 / 12)
    z = (g + np.sqrt(g * g - 4)) / 2
    p_att = sigma_n**2 * (1 - z**-2)
    p_bias = sigma_n**2 / dt**2 * (Su * (z - 1 / z) - Su**2 / 2)
    p_cross = -sigma_u * sigma_n * dt**0.5 / z
    return p_att, p_bias, p_cross


def riccati_single_axis(sigma_n, sigma_v, sigma_u, dt, P0, n_max=2_000_000, rtol=1e-13):
    """The 2x2 discrete Riccati recursion in plain floats (independent of the MEKF code).

    Iterates from P0 = (p11, p12, p22) n_max times or until the relative change < rtol;
    returns ((p11, p12, p22), iterations).
    """
    q11 = sigma_v**2 * dt + sigma_u**2 * dt**3 / 3
    q12 = -(sigma_u**2) * dt**2 / 2
    q22 = sigma_u**2 * dt
    r = sigma_n**2
    p11, p12, p22 = P0
    for k in range(n_max):
        m11 = p11 - 2 * dt * p12 + dt * dt * p22 + q11
        m12 = p12 - dt * p22 + q12
        m22 = p22 + q22
        s = m11 + r
        n11, n12, n22 = m11 * r / s, m12 * r / s, m22 - m12 * m12 / s
        done = abs(n11 - p11) < rtol * n11 and abs(n22 - p22) < rtol * n22
        p11, p12, p22 = n11, n12, n22
        if done:
            return (p11, p12, p22), k + 1
    return (p11, p12, p22), n_max


def isotropic(sigma_n, gyro_rate_hz, st_rate_hz, **gyro):
    """SensorConfig with equal cross/roll star-tracker noise (three decoupled single axes)."""
    return SensorConfig(
        star_tracker=StarTrackerConfig(
            rate_hz=st_rate_hz, sigma_cross_rad=sigma_n, sigma_roll_rad=sigma_n
        ),
        gyro=GyroConfig(rate_hz=gyro_rate_hz, **gyro),
    )


def feed(mekf, measurements):
    """Gyro -> propagate, star tracker -> update (in the suite's order)."""
    for m in measurements:
        if isinstance(m, GyroMeasurement):
            mekf.propagate(m.w_radps, m.dt_s)
        else:
            mekf.update_star_tracker(m.q, m.t_meas_s)


def fly(cfg, seed, duration_s, w_true, q_err0, P0, bias_true=None, record=None, dt_s=1.0):
    """Truth at constant body rate q(t) = exp(w t); filter started at q(0) (x) exp(-q_err0)."""
    if bias_true is not None:
        cfg = replace(cfg, gyro=replace(cfg.gyro, bias_initial_radps=tuple(bias_true)))
    suite = SensorSuite(cfg, LAY, seed=seed)
    w_true = np.asarray(w_true, float)
    f = Mekf(cfg, quat_exp(-np.asarray(q_err0, float)), (0.0, 0.0, 0.0), P0)
    rows = []
    n = int(round(duration_s / dt_s))
    for k in range(n + 1):
        t = k * dt_s
        q = quat_exp(w_true * t)
        feed(f, suite.sample(t, LAY.pack(q, w_true)))
        if record is not None:
            record(t, f, suite, q, rows)
    return f, suite, rows


# -- Farrenkopf -----------------------------------------------------------------------------------
@pytest.mark.parametrize(
    "sigma_n_arcsec, sigma_v, sigma_u, dt",
    [(6.0, 4.4e-5, 1e-8, 0.2), (6.0, 4.4e-5, 1e-5, 1.0), (20.0, 1e-6, 1e-7, 0.5)],
)
def test_filter_steady_state_equals_farrenkopf_closed_form(sigma_n_arcsec, sigma_v, sigma_u, dt):
    sn = sigma_n_arcsec * ARCSEC_RAD
    p_att, p_bias, p_cross = farrenkopf_steady_state(sn, sigma_v, sigma_u, dt)
    # 1) the closed form is the fixed point the Riccati recursion converges to
    (r11, r12, r22), _ = riccati_single_axis(sn, sigma_v, sigma_u, dt, (sn**2, 0.0, 1e-10))
    assert (p_att, p_cross, p_bias) == pytest.approx((r11, r12, r22), rel=1e-6)
    # 2) the MEKF (3 axes, w = 0, R = s_n^2 I: three copies of the single axis) runs exactly
    #    that recursion: same P after 50 cycles from the same P0. Its covariance does not
    #    depend on the measured values, so it is fed exact data.
    cfg = isotropic(sn, 1 / dt, 1 / dt, arw_rad_per_sqrt_s=sigma_v, rrw_rad_per_s_sqrt_s=sigma_u)
    P0 = initial_covariance(sn, 1e-5)
    f = Mekf(cfg, Q_ID, (0, 0, 0), P0)
    for _ in range(50):
        f.propagate(np.zeros(3), dt)
        f.update_star_tracker(Q_ID)
    (g11, g12, g22), _ = riccati_single_axis(sn, sigma_v, sigma_u, dt, (sn**2, 0.0, 1e-10), 50)
    P = f.P
    assert np.allclose(np.diag(P), [g11] * 3 + [g22] * 3, rtol=1e-9, atol=0)
    assert np.allclose(np.diag(P[:3, 3:]), [g12] * 3, rtol=1e-9, atol=0)
    # 3) started at the closed form, one MEKF cycle leaves it there (to 1 %; ~1e-12 measured)
    Pss = np.zeros((6, 6))
    Pss[:3, :3] = p_att * np.eye(3)
    Pss[3:, 3:] = p_bias * np.eye(3)
    Pss[:3, 3:] = Pss[3:, :3] = p_cross * np.eye(3)
    f = Mekf(cfg, Q_ID, (0, 0, 0), Pss)
    f.propagate(np.zeros(3), dt)
    f.update_star_tracker(Q_ID)
    assert np.diag(f.P) == pytest.approx([p_att] * 3 + [p_bias] * 3, rel=0.01)


def test_filter_converges_to_the_farrenkopf_steady_state():
    # a case whose bias settles quickly (P22/Q22 ~ 5 steps): run the MEKF itself to steady state
    sn, sv, su, dt = 6 * ARCSEC_RAD, 4.4e-5, 1e-5, 1.0
    p_att, p_bias, _ = farrenkopf_steady_state(sn, sv, su, dt)
    cfg = isotropic(sn, 1.0, 1.0, arw_rad_per_sqrt_s=sv, rrw_rad_per_s_sqrt_s=su)
    f = Mekf(cfg, Q_ID, (0, 0, 0), initial_covariance(60 * ARCSEC_RAD, 1e-4))
    for _ in range(300):
        f.propagate(np.zeros(3), dt)
        f.update_star_tracker(Q_ID)
    assert np.diag(f.P) == pytest.approx([p_att] * 3 + [p_bias] * 3, rel=0.01)


def _batch_ratio(samples, var, n_batches=20):
    """Mean of e^2/var in batches (per axis) and its standard error (batch means method)."""
    x = (samples**2 / var).reshape(n_batches, -1, samples.shape[1]).mean(axis=1).ravel()
    return x.mean(), x.std(ddof=1) / np.sqrt(x.size)


def test_empirical_errors_match_farrenkopf_over_a_long_seeded_run():
    # dt = 1 s for gyro and star tracker, s_n = 6 arcsec on every axis, default ARW and a
    # large bias walk s_u = 1e-5 rad/s^1.5 (S_u = 0.34, so its terms matter and the bias
    # error decorrelates in ~P22/Q22 ~ 5 steps: 12 000 steps x 3 axes are many samples)
    sn, sv, su, dt = 6 * ARCSEC_RAD, 4.4e-5, 1e-5, 1.0
    p_att, p_bias, _ = farrenkopf_steady_state(sn, sv, su, dt)
    cfg = isotropic(sn, 1.0, 1.0, arw_rad_per_sqrt_s=sv, rrw_rad_per_s_sqrt_s=su)

    def rec(t, f, suite, q, rows):
        if t > 0:
            rows.append((attitude_error_rad(f.attitude, q), f.bias_radps - suite.gyro_bias_radps))

    _, _, rows = fly(
        cfg, 11, 12200.0, (0, 0, 0), (0, 0, 0), initial_covariance(sn, 1e-5), None, rec
    )
    e = np.array([r[0] for r in rows][200:])  # drop the first 200 s (transient)
    b = np.array([r[1] for r in rows][200:])
    ra, se_a = _batch_ratio(e, p_att)
    rb, se_b = _batch_ratio(b, p_bias)
    # measured (seed 11): attitude ratio ~1.00 +- 0.01, bias ~1.0 +- 0.03
    assert abs(ra - 1) < max(4 * se_a, 0.02) and abs(ra - 1) < 0.05
    assert abs(rb - 1) < max(4 * se_b, 0.02) and abs(rb - 1) < 0.10


# -- consistency ----------------------------------------------------------------------------------
def test_nees_inside_chi_square_bounds_over_seeded_runs():
    # 20 runs x 150 s, default sensors (star tracker 5 Hz, gyro 10 Hz), truth spinning at
    # ~1.3 deg/s about a tilted axis, initial attitude and bias errors drawn from P0.
    # Mean NEES of N runs ~ chi2(3N)/N: 95 % bounds chi2.ppf(0.025, 60)/20 = 2.02 and
    # chi2.ppf(0.975, 60)/20 = 4.16.
    cfg = SensorConfig()
    n_runs, T = 20, 150
    s_att, s_b = 60 * ARCSEC_RAD, 1e-5
    rng = np.random.default_rng(2024)
    nees = np.zeros((n_runs, T))

    def rec(t, f, suite, q, rows):
        if t > 0:
            e = attitude_error_rad(f.attitude, q)
            rows.append(e @ np.linalg.solve(f.P_attitude_rad2, e))

    for i in range(n_runs):
        err0 = rng.normal(size=3) * s_att
        b0 = rng.normal(size=3) * s_b
        _, _, rows = fly(
            cfg, 100 + i, T, (0.01, -0.02, 0.005), err0, initial_covariance(s_att, s_b), b0, rec
        )
        nees[i] = rows
    lo, hi = chi2.ppf(0.025, 3 * n_runs) / n_runs, chi2.ppf(0.975, 3 * n_runs) / n_runs
    m = nees.mean(axis=0)
    assert lo < m[-1] < hi
    inside = np.mean((m > lo) & (m < hi))
    assert inside > 0.85  # 95 % expected; the 1 s samples are correlated, so loosely
    assert 2.7 < m.mean() < 3.3


# -- outage ---------------------------------------------------------------------------------------
def test_outage_grows_sigma_at_the_gyro_rate_and_recovers():
    # default sensors, truth at rest, star tracker out in [120.1, 180.1]: the last exposure
    # is at 120.0 s, the next at 180.2 s. Without updates, per axis (w ~ 0):
    #   P11(t) = P11 - 2 t P12 + t^2 P22 + s_v^2 t + s_u^2 t^3/3
    cfg = SensorConfig(star_tracker=StarTrackerConfig(outages_s=((120.1, 180.1),)))
    sv, su = cfg.gyro.arw_rad_per_sqrt_s, cfg.gyro.rrw_rad_per_s_sqrt_s
    snaps = {}

    def rec(t, f, suite, q, rows):
        rows.append((t, f.sigma_attitude_rad.copy(), attitude_error_rad(f.attitude, q)))
        if abs(t - 120.0) < 1e-9:
            snaps["P0"] = f.P
        if abs(t - 180.0) < 1e-9:
            snaps["P1"] = f.P

    dt_sample = 0.1
    _, suite, rows = fly(
        cfg,
        7,
        200.0,
        (0, 0, 0),
        (0, 0, 0),
        initial_covariance(60 * ARCSEC_RAD, 1e-5),
        None,
        rec,
        dt_sample,
    )
    assert suite.star_tracker.n_skipped_outage == 300  # 60 s x 5 Hz
    P0, P1 = snaps["P0"], snaps["P1"]
    t = 60.0
    for i in range(3):
        expect = (
            P0[i, i]
            - 2 * t * P0[i, i + 3]
            + t * t * P0[i + 3, i + 3]
            + sv**2 * t
            + su**2 * t**3 / 3
        )
        assert P1[i, i] == pytest.approx(expect, rel=1e-3)  # measured: 2e-8
        # angle random walk s_v^2 t = (4.4e-5)^2 60 = 1.16e-7 rad^2, plus the bias term
        # t^2 P22 (~5e-8 rad^2 at 120 s: the bias 1-sigma is still ~4e-6 rad/s)
        assert P1[i, i] - P0[i, i] > sv**2 * t
    ts = np.array([r[0] for r in rows])
    sig = np.array([r[1] for r in rows])
    err = np.array([r[2] for r in rows])
    pre = sig[np.argmin(abs(ts - 120.0))]
    assert np.all(sig[np.argmin(abs(ts - 180.0))] > 5 * pre)  # 84" against 4.2" and 12.5"
    # P does not depend on the noise draws (w ~ 0), so these are deterministic. Compared
    # just after an update, as pre is: cross-boresight back within 1.1x after 5 updates
    # (181.0 s); about the boresight (40" per update, 84" prior) after 15 updates (183.0 s)
    assert np.all(sig[np.argmin(abs(ts - 181.0))][:2] < 1.1 * pre[:2])
    assert sig[np.argmin(abs(ts - 181.0))][2] > 1.1 * pre[2]
    assert np.all(sig[np.argmin(abs(ts - 183.0))] < 1.1 * pre)
    # errors inside 3 sigma: at the end of the outage, after recovery, and for 99 % of all
    # 6003 axis samples (0.27 % expected outside for a Gaussian)
    for t_chk in (180.0, 183.0, 200.0):
        i = np.argmin(abs(ts - t_chk))
        assert np.all(np.abs(err[i]) < 3 * sig[i])
    assert np.mean(np.abs(err) < 3 * sig) > 0.99


# -- convergence ----------------------------------------------------------------------------------
def test_converges_from_one_degree_and_a_large_bias():
    # default sensors; 1 deg initial attitude error, true bias 1e-4 rad/s per axis, the filter
    # started at bias 0 with P0 that covers both (1 deg, 1e-4 rad/s).
    cfg = SensorConfig()
    err0 = np.deg2rad(1.0) * np.array([1.0, 1.0, 1.0]) / np.sqrt(3)
    P0 = initial_covariance(np.deg2rad(1.0), 1e-4)
    f, suite, _ = fly(cfg, 5, 120.0, (0.01, -0.02, 0.005), err0, P0, (1e-4, -1e-4, 1e-4))
    q = quat_exp(np.array([0.01, -0.02, 0.005]) * 120.0)
    e = attitude_error_rad(f.attitude, q)
    s = f.sigma_attitude_rad
    assert np.all(np.abs(e) < 3 * s)
    # x, y are cross-boresight (1-sigma ~4.2"), z the boresight (~12.5" with 40" roll noise)
    assert np.hypot(e[0], e[1]) < 20 * ARCSEC_RAD
    assert s[0] < 5 * ARCSEC_RAD and s[2] < 15 * ARCSEC_RAD
    db = f.bias_radps - suite.gyro_bias_radps
    assert np.all(np.abs(db) < 3 * f.sigma_bias_radps)


# -- latency --------------------------------------------------------------------------------------
def test_late_measurements_replayed_equal_the_on_time_filter():
    # star tracker at 3 Hz (exposures between the 10 Hz gyro samples) with 0.25 s latency:
    # the late filter must end exactly where a filter that got every exposure on time ends
    st = StarTrackerConfig(rate_hz=3.0, latency_s=0.25)
    cfg = SensorConfig(star_tracker=st)
    suite = SensorSuite(cfg, LAY, seed=3)
    w = np.array([0.02, 0.01, -0.03])
    meas = []
    for k in range(31):
        meas += suite.sample(float(k) * 0.5, LAY.pack(quat_exp(w * k * 0.5), w))
    late = Mekf(cfg, Q_ID)
    feed(late, meas)
    # on time: split each gyro interval at the exposures inside it, update at the exposure
    gyro = [m for m in meas if isinstance(m, GyroMeasurement)]
    sts = sorted(
        (m for m in meas if isinstance(m, StarTrackerMeasurement)), key=lambda m: m.t_meas_s
    )
    assert all(abs(m.t_s - m.t_meas_s - 0.25) < 1e-12 for m in sts)
    ref = Mekf(cfg, Q_ID)
    j = 0
    for g in gyro:
        t = g.t_s - g.dt_s
        while j < len(sts) and sts[j].t_meas_s <= g.t_s + 1e-9:
            if sts[j].t_meas_s > t + 1e-9:
                ref.propagate(g.w_radps, sts[j].t_meas_s - t)
                t = sts[j].t_meas_s
            if sts[j].t_s <= late.t_s + 1e-9:  # the late filter has it too
                ref.update_star_tracker(sts[j].q)
            j += 1
        if g.t_s > t + 1e-9:
            ref.propagate(g.w_radps, g.t_s - t)
    assert late.n_dropped_late == 0 and late.n_updates == ref.n_updates > 30
    assert np.allclose(late.attitude, ref.attitude, atol=1e-13)
    assert np.allclose(late.bias_radps, ref.bias_radps, rtol=1e-9, atol=1e-16)
    assert np.allclose(late.P, ref.P, rtol=1e-9, atol=1e-22)


def test_predict_carries_the_attitude_at_the_bias_corrected_rate():
    # noiseless sensors, constant rate: the prediction 0.5 s ahead is the truth there
    cfg = SensorConfig(
        star_tracker=StarTrackerConfig(sigma_cross_rad=0.0, sigma_roll_rad=0.0),
        gyro=GyroConfig(arw_rad_per_sqrt_s=0.0, rrw_rad_per_s_sqrt_s=0.0),
    )
    w = np.array([0.05, -0.02, 0.1])
    f, _, _ = fly(cfg, 1, 10.0, w, (0, 0, 0), initial_covariance(1e-3, 1e-6))
    q_pred, w_pred = f.predict(0.5)
    assert np.allclose(w_pred, w, atol=1e-12)
    assert np.linalg.norm(attitude_error_rad(q_pred, quat_exp(w * 10.5))) < 1e-9


# -- sensor models --------------------------------------------------------------------------------
def test_star_tracker_noise_covariance_latency_and_outages():
    b = np.array([1.0, 1.0, 0.0]) / np.sqrt(2)
    st = StarTrackerConfig(
        rate_hz=100.0,
        sigma_cross_rad=6 * ARCSEC_RAD,
        sigma_roll_rad=40 * ARCSEC_RAD,
        boresight_B=tuple(b),
        latency_s=0.05,
        outages_s=((10.0, 20.0),),
    )
    suite = SensorSuite(SensorConfig(star_tracker=st), LAY, seed=9)
    q = quat_exp([0.3, -0.2, 0.1])
    x = LAY.pack(q, np.zeros(3))
    ms = []
    for k in range(101):
        ms += [m for m in suite.sample(float(k), x) if isinstance(m, StarTrackerMeasurement)]
    n = np.array([attitude_error_rad(q, m.q) for m in ms])
    # 100 s x 100 Hz, minus the 1001 exposures in [10, 20] s, minus the 5 still in flight
    assert len(n) == 10001 - 1001 - 5
    assert all(not (10.0 <= m.t_meas_s <= 20.0) for m in ms)
    assert all(abs(m.t_s - m.t_meas_s - 0.05) < 1e-12 for m in ms)
    C = np.cov(n.T)
    R = st.covariance_body_rad2()
    # about boresight: 40"; cross: 6" (variance estimates to ~sqrt(2/9000) = 1.5 %)
    assert b @ C @ b == pytest.approx(b @ R @ b, rel=0.06)
    c1 = np.array([0.0, 0.0, 1.0])
    c2 = np.cross(b, c1)
    assert c1 @ C @ c1 == pytest.approx((6 * ARCSEC_RAD) ** 2, rel=0.06)
    assert c2 @ C @ c2 == pytest.approx((6 * ARCSEC_RAD) ** 2, rel=0.06)
    assert abs(c1 @ C @ b) < 0.05 * 6 * 40 * ARCSEC_RAD**2


def test_gyro_farrenkopf_noise_bias_walk_scale_factor_and_quantisation():
    g = GyroConfig(rate_hz=10.0, arw_rad_per_sqrt_s=1e-4, rrw_rad_per_s_sqrt_s=1e-5)
    suite = SensorSuite(SensorConfig(gyro=g), LAY, seed=4)
    w = np.array([0.01, 0.0, -0.02])
    resid, biases = [], []
    for k in range(2001):
        t = k * 1.0
        ms = [
            m
            for m in suite.sample(t, LAY.pack(quat_exp(w * t), w))
            if isinstance(m, GyroMeasurement)
        ]
        biases.append(suite.gyro_bias_radps)
        for m in ms:
            resid.append(m.w_radps - w)
    resid = np.array(resid)
    # white part: sigma_v^2/dt + sigma_u^2 dt/12 = 1e-8/0.1 + 1e-10 0.1/12 ~ 1.0e-7 per sample;
    # the bias (a random walk of 1e-5 rad/s^1.5 over 2000 s) is removed by differencing:
    # var(r_k+1 - r_k) = 2 s^2 + (bias step)^2 terms ~ 2 (1e-7) + 1e-11
    d = np.diff(resid, axis=0)
    var_white = 1e-8 / 0.1 + 1e-10 * 0.1 / 12
    assert np.var(d) / (2 * var_white) == pytest.approx(1.0, rel=0.05)
    steps = np.diff(np.array(biases), axis=0)  # bias change per 1 s = 10 steps of s_u sqrt(0.1)
    assert np.var(steps) == pytest.approx(1e-10 * 1.0, rel=0.1)
    # scale factor (fraction) and quantisation, noiseless
    g2 = GyroConfig(
        arw_rad_per_sqrt_s=0.0,
        rrw_rad_per_s_sqrt_s=0.0,
        scale_factor_error=(1e-3, -2e-3, 0.0),
        quantisation_radps=1e-4,
    )
    s2 = SensorSuite(SensorConfig(gyro=g2), LAY, seed=0)
    s2.sample(0.0, LAY.pack(Q_ID, w))
    m = [m for m in s2.sample(1.0, LAY.pack(quat_exp(w), w)) if isinstance(m, GyroMeasurement)]
    expect = 1e-4 * np.round(w * (1 + np.array([1e-3, -2e-3, 0.0])) / 1e-4)
    assert np.allclose(m[0].w_radps, expect, atol=1e-15)


def test_each_sensor_has_its_own_random_stream():
    w = np.array([0.01, 0.0, 0.0])

    def gyro_out(st_sigma):
        cfg = SensorConfig(star_tracker=StarTrackerConfig(sigma_cross_rad=st_sigma))
        s = SensorSuite(cfg, LAY, seed=np.random.SeedSequence(42))
        out = []
        for k in range(5):
            out += [
                m.w_radps
                for m in s.sample(float(k), LAY.pack(quat_exp(w * k), w))
                if isinstance(m, GyroMeasurement)
            ]
        return np.array(out)

    assert np.array_equal(gyro_out(1e-5), gyro_out(3e-5))


# -- thermal filter -------------------------------------------------------------------------------
def test_thermal_filter_beats_the_raw_thermistor_difference():
    from radopt.dynamics.model import AttitudeModel
    from radopt.dynamics.plant import Plant
    from radopt.estimation import AttitudeEstimator, ThermistorMeasurement
    from radopt.spacecraft.loader import load_spacecraft

    sc = load_spacecraft(resolve_problem("cubesat_3u"))
    model = AttitudeModel(sc)
    plant = Plant(model, model.nominal_params(), dt_s=1.0)
    cfg = SensorConfig()  # thermistors 5 mK at 1 Hz
    suite = SensorSuite(cfg, model.layout, seed=12)
    est = AttitudeEstimator(
        EstimatorConfig(), cfg, model, model.nominal_params(), model.initial_state()
    )
    rng = np.random.default_rng(1)
    phase, freq = rng.uniform(0, 2 * np.pi, 24), rng.uniform(0.01, 0.1, 24)
    x = model.initial_state()
    lay = model.layout
    u = np.zeros(model.nu)
    err, raw = [], []
    for k in range(201):
        t = float(k)
        ms = suite.sample(t, x)
        xe = est.update(t, ms, u).x
        th = [m for m in ms if isinstance(m, ThermistorMeasurement)]
        if k >= 10:  # past the first few updates
            err.append(lay.dT_K(xe) - lay.dT_K(x))
            raw.append(th[-1].T_K[:24] - th[-1].T_K[24:] - lay.dT_K(x))
        u = 0.02 * np.sin(freq * t + phase)  # +-20 mA: dT swings of ~ +-0.7 K
        x, _ = plant.step(x, u)
    err, raw = np.array(err), np.array(raw)
    rms, rms_raw = np.sqrt(np.mean(err**2)), np.sqrt(np.mean(raw**2))
    assert rms_raw == pytest.approx(np.sqrt(2) * 5e-3, rel=0.05)  # 191 x 24 samples
    # measured: ~2 mK against 7.07 mK raw
    assert rms < 0.5 * np.sqrt(2) * 5e-3
    assert np.max(np.abs(lay.dT_K(x))) > 0.3  # the currents did drive the vanes


# -- facade, truth, report ------------------------------------------------------------------------
def test_estimator_truth_passthrough_and_report_keys():
    from radopt.dynamics.model import AttitudeModel
    from radopt.estimation import AttitudeEstimator, EstimationRecorder
    from radopt.spacecraft.loader import load_spacecraft

    model = AttitudeModel(load_spacecraft(resolve_problem("cubesat_3u")), actuator="ideal")
    est = AttitudeEstimator(EstimatorConfig(type="truth"), SensorConfig(), model)
    x = model.layout.pack(quat_exp([0.1, 0, 0]), [0.0, 0.01, 0.0])
    e = est.update(0.0, [], None, x_true=x)
    assert np.array_equal(e.x, x) and e.estimator == "truth"
    with pytest.raises(InputError, match="x_true"):
        est.update(1.0, [])
    rec = EstimationRecorder(model.layout, "truth")
    rec.record(x, e, np.zeros(3))
    r = rec.report()
    assert list(r) == [
        "estimator",
        "knowledge_rms_arcsec",
        "knowledge_max_arcsec",
        "filter_sigma_arcsec",
        "nees_mean",
        "bias_error_rms_radps",
    ]
    assert r["knowledge_rms_arcsec"] == [0.0, 0.0, 0.0] and r["nees_mean"] is None
    # mekf estimator on the ideal model; predict_over_latency integrates f with the command
    est = AttitudeEstimator(EstimatorConfig(), SensorConfig(), model, x0=x)
    suite = SensorSuite(SensorConfig(), model.layout, seed=0)
    e = est.update(0.0, suite.sample(0.0, x), np.zeros(3))
    xp = est.predict_over_latency(0.2, np.zeros(3))
    assert np.allclose(model.layout.rate_radps(xp), model.layout.rate_radps(e.x), atol=1e-7)


def test_estimator_with_latency_and_unaligned_rates_uses_every_exposure():
    # star tracker 3 Hz (exposures between gyro samples) arriving 0.25 s late, gyro 10 Hz,
    # control step 1 s: every exposure is applied (at its exposure time), none dropped, and
    # the estimate at each step is consistent with the truth at that step
    from radopt.dynamics.model import AttitudeModel
    from radopt.estimation import AttitudeEstimator, EstimationRecorder
    from radopt.spacecraft.loader import load_spacecraft

    model = AttitudeModel(load_spacecraft(resolve_problem("cubesat_3u")), actuator="ideal")
    lay = model.layout
    cfg = SensorConfig(star_tracker=StarTrackerConfig(rate_hz=3.0, latency_s=0.25))
    w = np.array([0.01, -0.02, 0.005])
    suite = SensorSuite(cfg, lay, seed=21)
    # this truth spins at a constant rate (not torque-free for this inertia): the rate filter
    # on the model's dynamics is off here (q_w = 0), so the rate shown is the gyro's
    est_cfg = EstimatorConfig(rate_process_noise_radps_per_sqrt_s=0.0)
    est = AttitudeEstimator(est_cfg, cfg, model, x0=lay.pack(Q_ID, w))
    rec = EstimationRecorder(lay, "mekf")
    for k in range(121):
        x = lay.pack(quat_exp(w * k), w)
        e = est.update(float(k), suite.sample(float(k), x), np.zeros(3))
        rec.record(x, e, suite.gyro_bias_radps)
    # exposures at k/3 s up to 120 - 0.25 s arrive by 120 s: 0 .. 359 -> 360
    assert est.mekf.n_updates == 360 and est.mekf.n_dropped_late == 0
    r = rec.report((30.0, 120.0))
    assert 1.5 < r["nees_mean"] < 4.5  # 91 correlated samples: loosely around 3
    assert r["knowledge_max_arcsec"] < 60.0
    assert r["knowledge_rms_arcsec"][0] < 2 * r["filter_sigma_arcsec"][0]
    # the rate shown is the bias-corrected gyro mean over the step: ARW/sqrt(1 s) noise
    assert np.all(np.abs(lay.rate_radps(e.x) - w) < 5 * 4.4e-5)


def test_knowledge_report_arithmetic():
    # errors +a, -a about x on two samples: rms_x = a, max = a; P = diag(a^2, 1, 1) -> NEES 1
    a = 10 * ARCSEC_RAD
    q_true = [quat_exp([a, 0, 0]), quat_exp([-a, 0, 0])]
    q_est = [Q_ID, Q_ID]
    P = np.array([np.diag([a * a, 1.0, 1.0])] * 2)
    r = knowledge_report("mekf", q_true, q_est, P, np.zeros((2, 3)), [[1e-6, 0, 0], [-1e-6, 0, 0]])
    assert r["knowledge_rms_arcsec"] == pytest.approx([10.0, 0.0, 0.0], abs=1e-9)
    assert r["knowledge_max_arcsec"] == pytest.approx(10.0)
    assert r["filter_sigma_arcsec"][0] == pytest.approx(10.0)
    assert r["nees_mean"] == pytest.approx(1.0)
    assert r["bias_error_rms_radps"] == pytest.approx([1e-6, 0, 0])
    assert np.allclose(quat_log(qmul(quat_exp([0.1, 0.2, 0.3]), Q_ID)), [0.1, 0.2, 0.3])


# -- configuration --------------------------------------------------------------------------------
def test_config_defaults_match_the_documented_table():
    s = read_sensor_config(TomlReader("test.toml", {}))
    e = read_estimator_config(TomlReader("test.toml", {}))
    st, g, th = s.star_tracker, s.gyro, s.thermistors
    assert (st.rate_hz, st.boresight_B, st.latency_s, st.outages_s) == (5.0, (0, 0, 1), 0.0, ())
    assert st.sigma_cross_rad / ARCSEC_RAD == pytest.approx(6.0)
    assert st.sigma_roll_rad / ARCSEC_RAD == pytest.approx(40.0)
    assert (g.rate_hz, g.arw_rad_per_sqrt_s, g.rrw_rad_per_s_sqrt_s) == (10.0, 4.4e-5, 1e-8)
    assert g.bias_initial_radps == (0, 0, 0) and g.scale_factor_error == (0, 0, 0)
    assert g.quantisation_radps == 0.0
    assert (th.sigma_K, th.rate_hz, th.quantisation_K) == (0.005, 1.0, 0.0)
    assert e.type == "mekf" and e.initial_bias_sigma_radps == 1e-5
    assert e.initial_attitude_sigma_rad / ARCSEC_RAD == pytest.approx(60.0)
    assert s == SensorConfig() and e == EstimatorConfig()


def test_config_reads_the_documented_keys():
    data = {
        "sensors": {
            "star_tracker": {
                "rate_hz": 8.0,
                "sigma_cross_arcsec": 3.0,
                "sigma_roll_arcsec": 30.0,
                "boresight_B": [0.0, 0.6, 0.8],
                "latency_s": 0.1,
                "outages_s": [[10.0, 20.0], [30, 35]],
            },
            "gyro": {
                "rate_hz": 20.0,
                "arw_rad_per_sqrt_s": 1e-5,
                "rrw_rad_per_s_sqrt_s": 2e-8,
                "bias_initial_radps": [1e-5, 0.0, -1e-5],
                "scale_factor_error": 1e-4,
                "quantisation_radps": 1e-6,
            },
            "thermistors": {"sigma_K": 0.01, "rate_hz": 2.0, "quantisation_K": 0.001},
        },
        "estimator": {
            "type": "truth",
            "initial_attitude_sigma_arcsec": 120.0,
            "initial_bias_sigma_radps": 1e-4,
        },
    }
    s = read_sensor_config(TomlReader("test.toml", data))
    e = read_estimator_config(TomlReader("test.toml", data))
    assert s.star_tracker.sigma_roll_rad == pytest.approx(30 * ARCSEC_RAD)
    assert s.star_tracker.outages_s == ((10.0, 20.0), (30.0, 35.0))
    assert s.star_tracker.boresight_B == pytest.approx((0.0, 0.6, 0.8))
    assert s.gyro.scale_factor_error == (1e-4, 1e-4, 1e-4)
    assert s.thermistors.variance_K2 == pytest.approx(1e-4 + 1e-6 / 12)
    assert e.type == "truth" and e.initial_attitude_sigma_rad == pytest.approx(120 * ARCSEC_RAD)


@pytest.mark.parametrize(
    "table, key, value, match",
    [
        ("star_tracker", "rate_hz", 0.0, "must be > 0"),
        ("star_tracker", "rate_hz", 2000.0, "must be <= 1000"),
        ("star_tracker", "sigma_cross_arcsec", -1.0, "must be >= 0"),
        ("star_tracker", "boresight_B", [0.0, 0.0, 2.0], "unit vector"),
        ("star_tracker", "boresight_B", [0.0, 1.0], "expected 3 numbers"),
        ("star_tracker", "outages_s", [[20.0, 10.0]], "t_end must be > t_start"),
        ("star_tracker", "outages_s", [[10.0, 20.0], [15.0, 30.0]], "ordered"),
        ("star_tracker", "outages_s", [[10.0]], "two finite numbers"),
        ("star_tracker", "latency_s", -0.1, "must be >= 0"),
        ("gyro", "arw_rad_per_sqrt_s", -1e-5, "must be >= 0"),
        ("gyro", "rate_hz", "fast", "expected a number"),
        ("gyro", "bias_initial_radps", [1.0, 0.0, 0.0], "each component must be <= 0.1"),
        ("thermistors", "sigma_K", -0.1, "must be >= 0"),
    ],
)
def test_config_rejects_bad_values_naming_file_and_key(table, key, value, match):
    data = {"sensors": {table: {key: value}}}
    with pytest.raises(InputError, match=match) as ex:
        read_sensor_config(TomlReader("test.toml", data))
    assert "test.toml" in str(ex.value) and f"sensors.{table}.{key}" in str(ex.value)


def test_config_unknown_keys_name_file_and_key():
    with pytest.raises(InputError, match=r"test\.toml: sensors\.gyro\.arw_rad_per_s: unknown key"):
        read_sensor_config(TomlReader("test.toml", {"sensors": {"gyro": {"arw_rad_per_s": 1e-5}}}))
    with pytest.raises(InputError, match=r"test\.toml: sensors\.sun_sensor: unknown key"):
        read_sensor_config(TomlReader("test.toml", {"sensors": {"sun_sensor": {}}}))
    # another reader's key in [sensors] may be allowed explicitly
    read_sensor_config(
        TomlReader("test.toml", {"sensors": {"delay_steps": 0}}), allowed_extra_keys={"delay_steps"}
    )
    with pytest.raises(InputError, match=r"test\.toml: estimator\.kind: unknown key"):
        read_estimator_config(TomlReader("test.toml", {"estimator": {"kind": "mekf"}}))
    with pytest.raises(InputError, match=r"estimator\.type: must be one of"):
        read_estimator_config(TomlReader("test.toml", {"estimator": {"type": "ukf"}}))
    with pytest.raises(InputError, match=r"estimator\.initial_bias_sigma_radps: must be > 0"):
        read_estimator_config(
            TomlReader("test.toml", {"estimator": {"initial_bias_sigma_radps": 0}})
        )


def test_thermistor_config_and_dataclass_validation():
    with pytest.raises(InputError, match="rate_hz"):
        ThermistorConfig(rate_hz=-1.0)
    with pytest.raises(InputError, match="boresight"):
        StarTrackerConfig(boresight_B=(1.0, 1.0, 0.0))
    with pytest.raises(InputError, match="type"):
        EstimatorConfig(type="kalman")


def test_rate_filter_on_the_model_beats_the_raw_gyro_on_a_torque_free_plant():
    # torque-free tumbling of the real inertia (plant = CVODES on the same model f): the rate
    # filter predicts with the model's dynamics, so its rate error is well below the raw
    # bias-corrected gyro mean (sigma_v / sqrt(1 s) = 4.4e-5 rad/s per axis)
    from radopt.dynamics.model import AttitudeModel
    from radopt.dynamics.plant import Plant
    from radopt.estimation import AttitudeEstimator
    from radopt.spacecraft.loader import load_spacecraft

    model = AttitudeModel(load_spacecraft(resolve_problem("cubesat_3u")), actuator="ideal")
    lay = model.layout
    plant = Plant(model, model.nominal_params(), dt_s=1.0)
    cfg = SensorConfig()
    x = lay.pack(Q_ID, [2e-3, -1e-3, 3e-3])
    errs = {}
    for q_w in (0.0, 1e-6):
        est_cfg = EstimatorConfig(rate_process_noise_radps_per_sqrt_s=q_w)
        suite = SensorSuite(cfg, lay, seed=5)
        est = AttitudeEstimator(est_cfg, cfg, model, x0=x)
        xt, e_k = x.copy(), []
        for k in range(400):
            e = est.update(float(k), suite.sample(float(k), xt), np.zeros(3))
            if k >= 200:
                e_k.append(lay.rate_radps(e.x) - lay.rate_radps(xt))
            xt, _ = plant.step(xt, np.zeros(3))
        errs[q_w] = np.sqrt(np.mean(np.square(e_k), axis=0))
    # raw: 4.4e-5 per axis (plus the bias-estimate error); filtered: a few times smaller
    assert np.all(errs[0.0] > 3e-5) and np.all(errs[0.0] < 8e-5)
    assert np.all(errs[1e-6] < errs[0.0] / 3)
