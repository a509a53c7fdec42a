"""Faults the plant has, found by the flight software from its own measurements (issue 21).

The closed-loop cases fly hold_srp with the PD (the cheapest controller; the monitor does not
depend on which controller flies) on pairs 5 and 9: the shipped fault scenarios use pair 12,
so no threshold or window was set on the pairs these tests use.
"""

from __future__ import annotations

import dataclasses
import json
import os

import numpy as np
import pytest
from scipy import stats

from radopt.campaign.metrics import metrics_of
from radopt.cli import main
from radopt.errors import InputError
from radopt.estimation.thermal_filter import ThermalFilter
from radopt.fdir.fault_filter import FaultFilter
from radopt.fdir.faults import Fault
from radopt.fdir.injection import PlantFaults
from radopt.fdir.monitor import thresholds
from radopt.mpc.run_log import summarize_log
from radopt.mpc.runner import run_closed_loop
from radopt.mpc.scenario import load_scenario

SHORT = os.environ.get("RADOPT_SHORT") == "1"


def _hold(duration_s: float, *faults: Fault, **fdir) -> object:
    """hold_srp with the faults and the fault monitor on ([fdir] monitor = true)."""
    sc = load_scenario("hold_srp", duration_s=duration_s)
    sc = dataclasses.replace(sc, faults=tuple(faults))
    return dataclasses.replace(sc, fdir=dataclasses.replace(sc.fdir, **{"monitor": True, **fdir}))


# --- the thresholds come from the false-alarm probability, nothing else -------------------


def test_thresholds_follow_from_the_false_alarm_probability():
    """alpha = 1e-9 per test and sample: two-sided normal quantile Phi^-1(1 - 5e-10) = 6.109;
    chi-square with 30 degrees of freedom: lower 1e-9 quantile 3.61, upper 101.7 (tables:
    chi2.ppf / isf, which the monitor calls; checked here against the normal tail by hand:
    P(|N| > 6.109) = 2 * 5.0e-10)."""
    th = thresholds(1e-9, 30)
    assert th["normalised_innovation"] == pytest.approx(6.109, abs=1e-3)
    assert 2 * stats.norm.sf(6.1094) == pytest.approx(1e-9, rel=1e-3)
    assert th["variance_low"] == pytest.approx(stats.chi2.ppf(1e-9, 30))
    assert th["variance_low"] == pytest.approx(3.611, abs=1e-3)
    assert th["variance_high"] == pytest.approx(101.70, abs=1e-2)
    # the mean of chi2_30 is 30: the quiet window sits between the two
    assert th["variance_low"] < 30.0 < th["variance_high"]
    # a looser false-alarm probability lowers every threshold
    loose = thresholds(1e-3, 30)
    assert loose["normalised_innovation"] < th["normalised_innovation"]
    assert (
        loose["variance_high"] < th["variance_high"] and loose["variance_low"] > th["variance_low"]
    )


# --- the plant side -------------------------------------------------------------------------


def test_plant_faults_change_currents_readings_and_gyro_by_hand():
    """open: 0; stuck at 0.02 A whatever is commanded; gain 0.5: half; thermistor stuck at
    293 K, biased by +0.1 K; gyro steps add; before their times nothing changes."""
    f = PlantFaults(
        (
            Fault(10.0, "ted_open", pair=0),
            Fault(10.0, "ted_stuck", pair=1, value=0.02),
            Fault(20.0, "ted_gain", pair=2, value=0.5),
            Fault(5.0, "thermistor_stuck", pair=0, vane="b", value=293.0),
            Fault(5.0, "thermistor_bias", pair=1, vane="a", value=0.1),
            Fault(1.0, "gyro_bias_step", value=(1e-5, 0.0, 0.0)),
            Fault(2.0, "gyro_bias_step", value=(0.0, -2e-5, 0.0)),
            Fault(3.0, "star_tracker_outage", value=4.0),
        ),
        n_pairs=3,
    )
    u = np.array([0.01, -0.03, 0.04])
    assert np.array_equal(f.currents_A(9.9, u), u)
    assert np.allclose(f.currents_A(10.0, u), [0.0, 0.02, 0.04])
    assert np.allclose(f.currents_A(25.0, u), [0.0, 0.02, 0.02])
    T = np.full(6, 300.0)  # [T_a (3), T_b (3)]
    assert np.array_equal(f.thermistor_readings_K(4.0, T), T)
    assert np.allclose(f.thermistor_readings_K(5.0, T), [300, 300.1, 300, 293.0, 300, 300])
    assert np.allclose(f.gyro_bias_step_radps(1.5), [1e-5, 0, 0])
    assert np.allclose(f.gyro_bias_step_radps(2.0), [1e-5, -2e-5, 0])
    assert not f.star_tracker_out(2.9) and f.star_tracker_out(3.0) and f.star_tracker_out(7.0)
    assert not f.star_tracker_out(7.1)


def test_the_fault_filter_predicts_as_the_thermal_filter_with_no_fault_states():
    """Two routes to one prediction: with b = delta = kappa = g = 0 the fault filter's
    temperatures after 5 s of a command equal the estimator's thermal EKF's (one model)."""
    sc = load_scenario("hold_srp", duration_s=10.0)
    lay = sc.model.layout
    T0 = np.concatenate([lay.T_a_K(sc.x0), lay.T_b_K(sc.x0)])
    u = np.linspace(-0.05, 0.05, sc.model.nu)
    ff = FaultFilter(sc.model, sc.controller_params, T0, 2.5e-5)
    th = ThermalFilter(sc.model, sc.controller_params, T0)
    ff.predict(u, 5.0)
    th.predict(u, 5.0)
    assert np.abs(ff.T_K - T0).max() > 1e-3  # the command moved them
    assert np.allclose(ff.T_K, th.T_K, atol=1e-12, rtol=0)


def test_the_fault_filter_covariance_is_phi_p_phi_plus_q_with_phi_by_differences():
    """Two routes to P+: the filter's block formula with CasADi's Jacobians, against
    Phi P Phi' + Q h with Phi from central differences of its own mean step, at a state with
    every heat bias, current, gain error and the common gain non-zero (so the G columns, the
    h [b; b] term and the blocks all count)."""
    sc = load_scenario("hold_srp", duration_s=10.0)
    lay, n = sc.model.layout, sc.model.layout.n_pairs
    T0 = np.concatenate([lay.T_a_K(sc.x0), lay.T_b_K(sc.x0)])
    ff = FaultFilter(sc.model, sc.controller_params, T0, 2.5e-5)
    rng = np.random.default_rng(3)
    ff._z[2 * n :] = np.concatenate(
        [rng.normal(0, 1e-3, n), rng.normal(0, 1e-3, n), rng.normal(0, 0.1, n), [0.05]]
    )
    L = rng.normal(size=(ff.nz, ff.nz)) * 1e-3
    P0 = L @ L.T + np.diag(np.full(ff.nz, 1e-6))
    ff._P = P0.copy()
    u = np.linspace(-0.05, 0.05, n)

    def step(z):
        f = ff.copy()
        f._z = z.copy()
        f.predict(u, 1.0)
        return f._z

    z0 = ff._z.copy()
    eps = np.maximum(np.abs(z0), 1.0) * 1e-6
    Phi = np.column_stack(
        [(step(z0 + e) - step(z0 - e)) / (2 * e[i]) for i, e in enumerate(np.diag(eps))]
    )
    ff.predict(u, 1.0)
    want = Phi @ P0 @ Phi.T + np.diag(ff._q2 * 1.0)
    assert np.abs(ff._P - want).max() <= 1e-6 * np.abs(want).max()
    assert np.abs(Phi[: 2 * n, 2 * n :]).max() > 0.1  # the parameters do move T


# --- the file -------------------------------------------------------------------------------


def _faults_file(tmp_path, body: str, estimator: str = "mekf"):
    p = tmp_path / "f.toml"
    head = f'[problem]\nbase = "hold_srp.toml"\n[estimator]\ntype = "{estimator}"\n'
    p.write_text(head + ("" if "[fdir]" in body else "[fdir]\nmonitor = true\n") + body)
    return p


@pytest.mark.parametrize(
    "body, match",
    [
        ('[[faults]]\nt_s = 1.0\nkind = "ted_stuck"\npair = 3', r"faults\[0\]\.value: missing"),
        ('[[faults]]\nt_s = 1.0\nkind = "ted_open"\npair = 3\nvane = "a"', r"vane: does nothing"),
        ('[[faults]]\nt_s = 1.0\nkind = "ted_open"\npair = 24', r"pair: must be <= 23"),
        ('[[faults]]\nt_s = 1.0\nkind = "broken"\npair = 3', r"kind: must be one of"),
        ('[[faults]]\nt_s = 1.0\nkind = "leak"\nface = "+x"\nvalue = 100.0', r"not modelled"),
        ('[[faults]]\nt_s = 5000.0\nkind = "ted_open"\npair = 3', r"after the end of the run"),
        ('[[faults]]\nt_s = 1.0\nkind = "ted_gain"\npair = 3\nvalue = -1.0', r"value: must be in"),
        (
            '[[faults]]\nt_s = 1.0\nkind = "gyro_bias_step"\nvalue = [0.0, 0.0, 0.0]',
            r"not all 0",
        ),
        ("[fdir]\nfalse_alarm_probability = 0.5", r"fdir.false_alarm_probability"),
    ],
)
def test_a_bad_fault_is_an_error_naming_the_key(tmp_path, body, match):
    with pytest.raises(InputError, match=match):
        load_scenario(_faults_file(tmp_path, body))


def test_a_sensor_fault_under_the_truth_estimator_is_refused(tmp_path):
    """The truth estimator reads no thermistor: a thermistor fault would do nothing."""
    body = '[[faults]]\nt_s = 1.0\nkind = "thermistor_bias"\npair = 3\nvane = "a"\nvalue = 0.1'
    with pytest.raises(InputError, match=r"faults\[0\]\.kind: 'thermistor_bias' acts on a sensor"):
        load_scenario(_faults_file(tmp_path, body, estimator="truth"))


def test_a_problem_base_gives_the_tables_the_file_does_not_set(tmp_path):
    """A file with [problem] base = "hold_srp.toml" is hold_srp with its own keys on top;
    a base that is not there, and a base chain that loops, are errors naming the key."""
    p = _faults_file(tmp_path, '[[faults]]\nt_s = 100.0\nkind = "ted_open"\npair = 3')
    sc, base = load_scenario(p), load_scenario("hold_srp")
    assert [f.name for f in sc.input_files][:2] == ["f.toml", "hold_srp.toml"]  # provenance
    assert sc.faults == (Fault(100.0, "ted_open", pair=3),) and base.faults == ()
    assert sc.duration_s == base.duration_s and sc.nmpc == base.nmpc
    assert np.allclose(sc.plant_params.to_vector(), base.plant_params.to_vector())
    (tmp_path / "g.toml").write_text('[problem]\nbase = "no_such_file.toml"\n')
    with pytest.raises(InputError, match=r"problem.base: 'no_such_file.toml' is neither"):
        load_scenario(tmp_path / "g.toml")
    (tmp_path / "a.toml").write_text('[problem]\nbase = "b.toml"\n')
    (tmp_path / "b.toml").write_text('[problem]\nbase = "a.toml"\n')
    with pytest.raises(InputError, match=r"problem.base: more than 8 files deep"):
        load_scenario(tmp_path / "a.toml")


# --- closed loop ----------------------------------------------------------------------------


class _Sentinel(tuple):
    """Stands for the scenario's fault lists: any look at it raises."""

    def _no(self, *a, **k):
        raise AssertionError("the flight software read the plant's fault list")

    __iter__ = __len__ = __getitem__ = __bool__ = __contains__ = _no


def test_no_part_of_the_flight_software_reads_the_plant_fault_list():
    """The scenario's faults and failures are sentinels that raise when looked at; the plant
    gets the faults from the runner's argument. The run still finds the stuck TED (so the
    finding came from the readings)."""
    truth = (Fault(60.0, "ted_stuck", pair=5, value=0.02),)
    sc = _hold(120.0)
    object.__setattr__(sc, "faults", _Sentinel())
    object.__setattr__(sc, "failures", _Sentinel())
    plant = PlantFaults(truth, sc.model.layout.n_pairs, seed=sc.seed)
    s = run_closed_loop(sc, "pd", progress=False, plant_faults=plant).summary["fdir"]
    assert [(d["pair"], d["mode"]) for d in s["detections"]] == [(5, "ted_stuck")]
    assert s["isolated_correctly"] == [True] and s["false_alarms"] == 0


CASES = {
    # kind: (fault, run length s, longest detection delay s)
    "ted_open": (Fault(150.0, "ted_open", pair=5), 320.0, 60.0),
    "ted_stuck": (Fault(150.0, "ted_stuck", pair=9, value=0.01), 320.0, 15.0),
    "thermistor_bias": (  # 40 mK is 8 sigma: the jump test finds it at its first reading
        Fault(150.0, "thermistor_bias", pair=5, vane="a", value=0.04),
        320.0,
        0.0,
    ),
    "thermistor_stuck": (
        Fault(150.0, "thermistor_stuck", pair=9, vane="b", value=293.2),
        320.0,
        40.0,
    ),
    "thermistor_noise": (
        Fault(150.0, "thermistor_noise", pair=5, vane="b", value=0.05),
        320.0,
        30.0,
    ),
    "star_tracker_outage": (Fault(150.0, "star_tracker_outage", value=60.0), 320.0, 12.0),
}


@pytest.mark.parametrize("kind", list(CASES))
def test_each_fault_is_found_isolated_and_flown_through(kind):
    """Detected within its delay bound, isolated to the right pair, vane and mode, no false
    alarm; a failed TED is no longer commanded after its detection (and the estimator flies
    it at the current it was found to carry); pointing after recovery within 1.5x of before."""
    fault, dur, delay_max = CASES[kind]
    run = run_closed_loop(_hold(dur, fault), "pd", progress=False)
    s = run.summary["fdir"]
    assert s["monitor"] == "monitor" and s["false_alarms"] == 0, s["false_alarm_decisions"]
    (row,) = s["faults"]
    assert row["isolated_as"] == kind and s["isolated_correctly"] == [True], s["detections"]
    assert 0.0 <= s["detection_delay_s"][0] <= delay_max, s["detection_delay_s"]
    (d,) = s["detections"]
    assert d.get("pair") == fault.pair and d.get("vane") == fault.vane
    if fault.is_ted:  # dropped from its detection on: the supervisor sends it nothing
        k = int(round(d["t_s"] / run.summary["dt_s"])) + 1
        assert np.all(run.u[k:, fault.pair] == 0.0)
        assert np.any(run.u[: int(fault.t_s), fault.pair] != 0.0)
    if kind == "ted_stuck":  # the current it was found to carry: within 20 % (mismatch)
        assert d["value"] == pytest.approx(0.01, rel=0.2)
    (p,) = s["pointing"]
    assert p["recovered"] is True, p


def test_a_nominal_run_raises_no_alarm_and_a_loose_monitor_fires_on_noise():
    """No fault: no decision at 1e-9. The same run with false_alarm_probability 1e-2 (a
    threshold of 2.6 sigma on 48 thermistors and 48 current and gain errors a second) fires:
    the quiet run is quiet because of its threshold, not because the tests are blind."""
    dur = 300.0 if SHORT else 1200.0
    s = run_closed_loop(_hold(dur), "pd", progress=False).summary["fdir"]
    assert s["detections"] == [] and s["false_alarms"] == 0
    loose = run_closed_loop(_hold(200.0, false_alarm_probability=1e-2), "pd", progress=False)
    assert loose.summary["fdir"]["false_alarms"] > 0


def test_a_star_tracker_gap_the_flight_software_expects_is_no_outage():
    """A configured outage (the flight software knows its schedule) longer than the 10 s
    patience raises nothing; the same gap injected as a fault is an outage."""
    over = {"sensors.star_tracker.outages_s": [[30.0, 60.0]], "fdir.monitor": True}
    sc = load_scenario("hold_srp", duration_s=80.0, overrides=over)
    s = run_closed_loop(sc, "pd", progress=False).summary["fdir"]
    assert s["detections"] == [] and s["false_alarms"] == 0
    s = run_closed_loop(
        _hold(80.0, Fault(30.0, "star_tracker_outage", value=30.0)), "pd", progress=False
    ).summary["fdir"]
    assert [d["mode"] for d in s["detections"]] == ["star_tracker_outage"]
    assert s["detection_delay_s"] == [pytest.approx(11.0)]


def test_with_the_monitor_off_the_supervisor_is_told_at_the_fault():
    """[fdir] monitor = false (the default for now, docs/fdir.md): no decision is made, the
    supervisor is told of the stuck TED at its step, as under the truth estimator."""
    fault = Fault(60.0, "ted_stuck", pair=5, value=0.02)
    run = run_closed_loop(_hold(120.0, fault, monitor=False), "pd", progress=False)
    s = run.summary["fdir"]
    assert s["monitor"] == "oracle" and s["detections"] == [] and s["detection_delay_s"] == [None]
    assert np.all(run.u[60:, 5] == 0.0) and np.any(run.u[:60, 5] != 0.0)


def test_under_the_truth_estimator_the_supervisor_is_told_at_the_fault():
    """estimator truth: the controllers see the plant's true state, its TEDs included (the
    oracle); the pair is dropped at the fault's step."""
    sc = load_scenario("hold_srp", duration_s=40.0, estimator="truth")
    sc = dataclasses.replace(sc, faults=(Fault(20.0, "ted_stuck", pair=5, value=0.02),))
    run = run_closed_loop(sc, "pd", progress=False)
    assert run.summary["fdir"]["monitor"] == "oracle"
    assert np.all(run.u[20:, 5] == 0.0) and np.any(run.u[:20, 5] != 0.0)


def test_the_cli_reports_the_fdir_block_and_logs_each_decision(tmp_path, capsys):
    """radopt mpc on a file with a fault: summary.json's fdir block and the log's events."""
    p = _faults_file(
        tmp_path,
        '[[faults]]\nt_s = 40.0\nkind = "thermistor_bias"\npair = 5\nvane = "a"\nvalue = 0.05',
    )
    out = tmp_path / "o"
    args = ["mpc", str(p), "--controller", "pd", "--duration", "80", "--out", str(out), "--json"]
    assert main(args) == 0
    d = json.loads(capsys.readouterr().out)
    f = d["fdir"]
    assert set(f) >= {"detections", "detection_delay_s", "isolated_correctly", "false_alarms"}
    assert f["isolated_correctly"] == [True] and f["detection_delay_s"] == [0.0]
    rows = [json.loads(line) for line in (out / "log.jsonl").read_text().splitlines()]
    events = [r["fdir"] for r in rows if "fdir" in r]
    assert [e["event"] for e in events] == ["detected", "isolated"]
    assert events[0]["pair"] == 5 and events[0]["vane"] == "a" and events[0]["t_s"] == 40.0
    assert str(out / "fdir.png") in d["figures"] and (out / "fdir.png").stat().st_size > 0
    assert summarize_log(out / "log.jsonl")["fdir_events"] == events  # the log alone says it
    # a campaign's table columns of the run
    m = metrics_of(d)
    assert (m["fdir.false_alarms"], m["fdir.decisions"], m["fdir.missed"]) == (0.0, 1.0, 0.0)
    assert m["fdir.isolated_share"] == 1.0 and m["fdir.detection_delay_max_s"] == 0.0
