"""ECSS pointing indices (radopt.pointing) against values worked by hand, and in the loop."""

import math
import os

import numpy as np
import pytest

import radopt
from radopt.mpc.runner import run_closed_loop
from radopt.mpc.torque_level import spin_axis_error_vector
from radopt.pointing import (
    PointingSettings,
    ensemble_index,
    index_samples,
    los_roll_total,
    pointing_block,
    quantile,
)
from radopt.pointing.errors import AxisErrors
from radopt.units import ARCSEC_RAD

SHORT = os.environ.get("RADOPT_SHORT", "1") != "0"


def _qaxis(axis, angle):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    return np.concatenate([[math.cos(angle / 2)], math.sin(angle / 2) * a])


def _qmul(a, b):
    a0, av, b0, bv = a[0], a[1:], b[0], b[1:]
    return np.concatenate([[a0 * b0 - av @ bv], a0 * bv + b0 * av + np.cross(av, bv)])


# t = 0 .. 9 s at 1 s, e = 1 .. 10 (one axis), observation window [0, 10] s
T = np.arange(10.0)
E = np.arange(1.0, 11.0)[:, None]


def test_ape_is_the_linear_quantile_of_the_magnitudes():
    # sorted |e| = 1..10; level 0.9 -> position (n - 1) 0.9 = 8.1 -> 9 + 0.1 (10 - 9) = 9.1
    assert quantile(index_samples("APE", T, E, span=(0, 10)), 0.9) == pytest.approx(9.1)
    # the sign does not matter: |-e|
    assert quantile(index_samples("APE", T, -E, span=(0, 10)), 0.9) == pytest.approx(9.1)


def test_mpe_rpe_pde_over_two_five_second_windows():
    # windows [0, 5) -> e = 1..5, mean 3; [5, 10) -> 6..10, mean 8
    mpe = index_samples("MPE", T, E, window_s=5.0, span=(0, 10))
    assert mpe.tolist() == pytest.approx([3.0, 8.0])
    # RPE = |e - window mean| = 2, 1, 0, 1, 2 in each window
    rpe = index_samples("RPE", T, E, window_s=5.0, span=(0, 10))
    assert sorted(rpe.tolist()) == pytest.approx([0, 0, 1, 1, 1, 1, 2, 2, 2, 2])
    # level 0.5: position 4.5 of the sorted ten -> between 1 and 1 -> 1
    assert quantile(rpe, 0.5) == pytest.approx(1.0)
    # PDE, windows of 5 s 5 s apart: only s = 0 fits (0 + 5 + 5 <= 10): |8 - 3| = 5
    pde = index_samples("PDE", T, E, window_s=5.0, separation_s=5.0, span=(0, 10))
    assert pde.tolist() == pytest.approx([5.0])
    # an incomplete last window is left out: over [0, 9] only [0, 5) is complete
    assert index_samples("MPE", T, E, window_s=5.0, span=(0, 9)).tolist() == pytest.approx([3.0])


def test_rpe_of_a_constant_offset_is_zero_and_mpe_is_the_offset():
    e = np.tile([[3.0, 4.0]], (60, 1))  # |e| = 5 throughout
    t = np.arange(60.0)
    assert np.allclose(index_samples("RPE", t, e, window_s=10.0, span=(0, 60)), 0.0)
    assert np.allclose(index_samples("MPE", t, e, window_s=10.0, span=(0, 60)), 5.0)
    assert np.allclose(index_samples("PDE", t, e, window_s=10.0, separation_s=20.0), 0.0)


def test_rpe_removes_a_window_mean_but_not_a_ramp():
    # e = t: in a window of D samples at 1 s the RPE is |t - mean| up to (D - 1)/2
    t = np.arange(100.0)
    rpe = index_samples("RPE", t, t[:, None], window_s=10.0, span=(0, 100))
    assert rpe.max() == pytest.approx(4.5)
    # the PDE of a ramp: window means 10 s apart differ by 10
    pde = index_samples("PDE", t, t[:, None], window_s=10.0, separation_s=10.0, span=(0, 100))
    assert np.allclose(pde, 10.0)


def test_campaign_interpretations_by_hand():
    # two runs, three samples each: run a = [1, 2, 3], run b = [5, 0, 0]; level 0.5
    a, b = np.array([1.0, 2.0, 3.0]), np.array([5.0, 0.0, 0.0])
    # temporal: max of each run's median = max(2, 0) = 2
    assert ensemble_index([a, b], 0.5, "temporal") == pytest.approx(2.0)
    # mixed: median of [0, 0, 1, 2, 3, 5] = (1 + 2)/2 = 1.5
    assert ensemble_index([a, b], 0.5, "mixed") == pytest.approx(1.5)
    # ensemble: per time the median over the two runs = [3, 1, 1.5], worst time 3
    assert ensemble_index([a, b], 0.5, "ensemble") == pytest.approx(3.0)
    with pytest.raises(ValueError, match="interpretation"):
        ensemble_index([a], 0.5, "average")


def test_los_roll_total_of_exact_rotations():
    z = [0.0, 0.0, 1.0]
    # a 30 deg swing about x moves the z boresight by exactly 30 deg, no roll
    e = los_roll_total(_qaxis([1, 0, 0], math.radians(30)), [1, 0, 0, 0], z)
    assert np.linalg.norm(e.los[0]) == pytest.approx(math.radians(30), rel=1e-12)
    assert e.los[0] / np.linalg.norm(e.los[0]) == pytest.approx([1, 0, 0])
    assert e.roll[0, 0] == pytest.approx(0.0, abs=1e-15)
    # a 50 deg twist about z: the boresight stays, the roll is 50 deg
    e = los_roll_total(_qaxis([0, 0, 1], math.radians(50)), [1, 0, 0, 0], z)
    assert np.linalg.norm(e.los[0]) == pytest.approx(0.0, abs=1e-15)
    assert e.roll[0, 0] == pytest.approx(math.radians(50))
    # swing 20 deg about y after a twist of -40 deg about z: q = swing (x) twist
    q = _qmul(_qaxis([0, 1, 0], math.radians(20)), _qaxis([0, 0, 1], math.radians(-40)))
    e = los_roll_total(q, [1, 0, 0, 0], z)
    assert np.linalg.norm(e.los[0]) == pytest.approx(math.radians(20), rel=1e-12)
    assert e.roll[0, 0] == pytest.approx(math.radians(-40), rel=1e-12)
    # total: the whole angle of the composed rotation, 2 acos(q0)
    assert np.linalg.norm(e.total[0]) == pytest.approx(2 * math.acos(q[0]), rel=1e-12)
    # against a reference that is not the identity: only the relative rotation counts
    qr = _qaxis([1, 1, 0], 0.7)
    e2 = los_roll_total(_qmul(qr, q), qr, z)
    assert np.allclose(e2.los, e.los, atol=1e-14) and np.allclose(e2.roll, e.roll, atol=1e-14)


def test_undefined_roll_rows_are_left_out():
    e = los_roll_total(
        np.tile(_qaxis([0, 0, 1], 1e-4), (4, 1)), [1, 0, 0, 0], [0, 0, 1], roll_defined=False
    )
    assert np.all(np.isnan(e.roll)) and np.all(np.isnan(e.total))
    assert index_samples("APE", np.arange(4.0), e.roll).size == 0


def test_spin_axis_error_vector_is_the_attitude_error_across_the_axis():
    # q = 10 arcsec about x, spin about z: the spin axis leans by +10 arcsec about x
    th = 10 * ARCSEC_RAD
    e = spin_axis_error_vector(_qaxis([1, 0, 0], th), np.array([1.0, 0, 0, 0]), [0, 0, 0.1])
    assert e == pytest.approx([math.sin(th), 0.0, 0.0], abs=1e-18)
    # a twist about the spin axis is no error (the phase is free)
    e = spin_axis_error_vector(_qaxis([0, 0, 1], 1.0), np.array([1.0, 0, 0, 0]), [0, 0, 0.1])
    assert np.allclose(e, 0.0, atol=1e-16)


def test_pointing_block_keys_and_window():
    t = np.arange(0.0, 121.0)
    rng = np.random.default_rng(0)
    los = np.zeros((t.size, 3))
    los[:, :2] = rng.normal(size=(t.size, 2)) * 2 * ARCSEC_RAD
    err = AxisErrors(los=los, roll=np.zeros((t.size, 1)), total=los.copy())
    s = PointingSettings(windows_s=(1.0, 10.0, 60.0))
    b = pointing_block(t, err, s, (20.0, 120.0), knowledge_t_s=t, knowledge=err)
    assert b["level"] == 0.9973 and b["interpretation"] == "temporal"
    for axis in ("los", "roll", "total"):
        a = b[axis]
        for k in ("rms_arcsec", "max_arcsec", "APE_arcsec", "PDE_arcsec"):
            assert k in a
        assert set(a["RPE_arcsec"]) == {"1", "10", "60"} == set(a["RKE_arcsec"])
    w = (t >= 20) & (t <= 120)
    rms = math.sqrt(np.mean(np.sum(los[w] ** 2, axis=1))) / ARCSEC_RAD
    assert b["los"]["rms_arcsec"] == pytest.approx(rms)
    assert b["los"]["knowledge_rms_arcsec"] == pytest.approx(rms)
    assert b["los"]["RPE_arcsec"]["1"] is None  # one sample per 1 s window: nothing to score
    assert b["roll"]["rms_arcsec"] == 0.0


def test_settings_check_themselves():
    with pytest.raises(ValueError, match="level"):
        PointingSettings(level=1.0)
    with pytest.raises(ValueError, match="windows_s"):
        PointingSettings(windows_s=(10.0, -1.0))
    with pytest.raises(ValueError, match="boresight_B"):
        PointingSettings(boresight_B=(1.0, 1.0, 0.0))


def test_loop_pointing_block_knowledge_agrees_with_the_estimation_report():
    """Two routes to the knowledge error: the pointing block's LOS knowledge RMS (exact
    boresight angle, z) equals the estimation report's x and y RMS combined (small angles)."""
    sc = radopt.load_scenario(radopt.resolve_problem("hold_srp"), duration_s=120.0)
    run = run_closed_loop(sc, "pd", progress=False)
    p, e = run.summary["pointing"], run.summary["estimation"]
    kx, ky, kz = e["knowledge_rms_arcsec"]
    assert p["los"]["knowledge_rms_arcsec"] == pytest.approx(math.hypot(kx, ky), rel=1e-6)
    assert p["roll"]["knowledge_rms_arcsec"] == pytest.approx(kz, rel=1e-6)
    assert p["total"]["rms_arcsec"] == pytest.approx(run.summary["pointing_rms_arcsec"], 1e-6)
    assert p["level"] == 0.9973 and p["los_axis"] == "boresight"


@pytest.mark.slow
@pytest.mark.parametrize("name", ["hold_srp", "slew_settle", "spinup_hold"])
def test_controllers_add_nothing_to_line_of_sight_knowledge(name):
    """Every controller on the shipped sensors: LOS pointing RMS <= LOS knowledge RMS over the
    hold window, no fallbacks, limits held (the whole scenarios; CI: hold_srp 300 s, the
    others whole, since their windows start late). Takes about 30-60 s per scenario."""
    dur = 300.0 if (SHORT and name == "hold_srp") else None
    sc = radopt.load_scenario(radopt.resolve_problem(name), duration_s=dur)
    lim = sc.model.sc.limits
    for c in ("full", "torque", "pd"):
        s = run_closed_loop(sc, c, progress=False).summary
        los = s["pointing"]["los"]
        assert los["rms_arcsec"] <= los["knowledge_rms_arcsec"], (c, los)
        assert s["fallbacks"] == 0, (c, s["fallback_reasons"])
        assert s["max_abs_dT_K"] <= lim.dT_max_K, (c, s["max_abs_dT_K"])
        assert s["peak_power_W"] <= lim.power_max_W, (c, s["peak_power_W"])


@pytest.mark.slow
def test_ten_hertz_control_with_latency_holds_with_every_controller():
    """hold_srp with [problem] dt_s = 0.1 and a 0.1 s star-tracker latency, nothing else
    changed: every controller holds, LOS pointing within LOS knowledge (once a 1 s horizon
    made the NMPC diverge to 4 100 arcsec). CI: 120 s (1 200 steps per controller, ~40 s)."""
    # late_fraction 100: whether a step counts as late is a wall-clock matter (a 10 Hz step
    # past 100 ms beside other work fell back once in a CI run); this test is about control
    over = {
        "problem.dt_s": 0.1,
        "sensors.star_tracker.latency_s": 0.1,
        "problem.late_fraction": 100.0,
    }
    sc = radopt.load_scenario(
        radopt.resolve_problem("hold_srp"), duration_s=120.0 if SHORT else 600.0, overrides=over
    )
    assert sc.nmpc.horizon * sc.nmpc.dt_s == pytest.approx(10.0)
    for c in ("full", "torque", "pd"):
        s = run_closed_loop(sc, c, progress=False).summary
        los = s["pointing"]["los"]
        assert los["rms_arcsec"] <= los["knowledge_rms_arcsec"], (c, los)
        assert s["fallbacks"] == 0, (c, s["fallback_reasons"])
