"""The closed-loop runner is its parts: a loop written by hand from them flies the same run."""

from __future__ import annotations

import dataclasses
import logging

import numpy as np
import pytest

from radopt.dynamics.plant import Plant
from radopt.fdir.faults import Fault
from radopt.mpc.base import Reference, StepResult, StepStatus
from radopt.mpc.runner import (
    FailureSchedule,
    apply_command,
    make_plant_faults,
    make_supervisor,
    run_closed_loop,
)
from radopt.mpc.scenario import load_scenario
from radopt.mpc.sensing import Sensing, make_sensing


def _hand_loop(sc, controller):
    sup = make_supervisor(sc, controller)
    faults = make_plant_faults(sc)  # the plant's (its sensors act them out)
    sensing = make_sensing(sc, faults)
    monitor = getattr(sensing, "monitor", None)  # the flight software's fault monitor
    plant = Plant(sc.model, sc.plant_params, dt_s=sc.dt_s)
    told = FailureSchedule(faults.ted_onsets()) if monitor is None else None  # the oracle
    x, u_sent = sc.x0.copy(), np.zeros(sc.model.nu)
    X = [x]
    for k in range(int(round(sc.duration_s / sc.dt_s))):
        t = k * sc.dt_s
        if told is not None and told.due(t):  # the truth estimator's oracle
            carried = faults.currents_A(t, np.zeros(sc.model.nu))
            sup.set_failed(told.failed, {j: carried[j] for j in told.failed})
        x_seen = sensing.observe(t, x, u_sent)
        if monitor is not None and monitor.changed:
            monitor.changed = False
            sup.set_failed(monitor.failed_pairs, monitor.known_currents_A)
        cmd = sup.step(x_seen, t, sc.reference_at(t), sc.model.nu)
        i_held = faults.currents_A(t, u_sent)  # what the TEDs carry, faults included
        i_new = faults.currents_A(t, cmd.currents_A)
        params = sc.disturbances.params_at(sc.plant_params, t)
        x = apply_command(plant, x, i_held, i_new, sc.command_latency_s, params)
        u_sent = cmd.currents_A
        X.append(x)
    return np.array(X)


@pytest.mark.parametrize(
    ("estimator", "latency_s", "fault"),
    [
        ("truth", 0.0, None),
        ("mekf", 0.3, None),
        ("mekf", 0.0, Fault(5.0, "thermistor_bias", pair=3, vane="b", value=0.1)),
        ("mekf", 0.0, Fault(5.0, "ted_stuck", pair=3, value=0.03)),
    ],
)
def test_hand_written_loop_equals_run_closed_loop(estimator, latency_s, fault):
    """The runner is its parts, faults included: a thermistor dropped at once (the bias is
    20 sigma), a stuck TED dropped within seconds, both found by the monitor alone."""
    dur = 20.0 if fault is None else 40.0  # a TED's mode is decided 20 s after its detection
    sc = load_scenario("problems/hold_srp.toml", duration_s=dur, estimator=estimator)
    sc = dataclasses.replace(
        sc,
        command_latency_s=latency_s,
        faults=() if fault is None else (fault,),
        fdir=dataclasses.replace(sc.fdir, monitor=fault is not None),
    )
    run = run_closed_loop(sc, "torque", progress=False)
    X = _hand_loop(sc, "torque")
    np.testing.assert_array_equal(X, run.x)
    assert (run.summary["estimation"] is None) == (estimator == "truth")
    if fault is not None:  # found and isolated (so the loops agree on a run where it acted)
        assert run.summary["fdir"]["isolated_correctly"] == [True], run.summary["fdir"]
    if latency_s > 0:  # the latency really acts: without it the trajectory differs
        run0 = run_closed_loop(
            dataclasses.replace(sc, command_latency_s=0.0), "torque", progress=False
        )
        assert not np.allclose(run0.x, run.x, rtol=0, atol=1e-12)
        assert np.any(run.knowledge_arcsec != 0)


def test_command_latency_holds_the_previous_command_first():
    # with latency L the interval is u_sent over [0, L] then u_new over [L, dt]: the same as
    # two plant steps by hand, and different from applying u_new at once
    sc = load_scenario("problems/hold_srp.toml", duration_s=5.0, estimator="truth")
    plant = Plant(sc.model, sc.plant_params, dt_s=1.0)
    p = sc.plant_params
    u0, u1 = np.full(sc.model.nu, 0.05), np.full(sc.model.nu, -0.05)
    x_l = apply_command(plant, sc.x0, u0, u1, 0.4, p)
    x_a = plant.step(plant.step(sc.x0, u0, dt_s=0.4, params=p)[0], u1, dt_s=0.6, params=p)[0]
    np.testing.assert_allclose(x_l, x_a, rtol=0, atol=1e-15)
    x_0 = apply_command(plant, sc.x0, u0, u1, 0.0, p)
    assert not np.allclose(x_l, x_0, rtol=0, atol=1e-9)


def test_sensing_delay_returns_the_state_k_samples_ago():
    sc = load_scenario("problems/hold_srp.toml", duration_s=5.0)
    s = Sensing(sc.model.layout, delay_steps=2)
    xs = [sc.model.layout.with_rate(sc.x0, [k, 0, 0]) for k in range(5)]
    seen = []
    for x in xs:
        s.record(x)
        seen.append(sc.model.layout.rate_radps(s.measure())[0])
    assert seen == [0, 0, 0, 1, 2]  # sample k sees the state of sample max(0, k - 2)


class _Failing:
    name = "flaky"

    def __init__(self, nu, fail_at):
        self.nu, self.fail_at, self.k = nu, fail_at, 0

    def set_failed(self, failed):
        pass

    def step(self, x, t, ref):
        k, self.k = self.k, self.k + 1
        if k in self.fail_at:
            raise RuntimeError("boom")
        plan = np.tile(np.arange(3.0)[:, None] + 10 * k, (1, self.nu))
        return StepResult(plan[0], StepStatus.OK, 0.0, plan=plan)


def test_supervisor_falls_back_to_the_shifted_plan_then_the_baseline(caplog):
    sc = load_scenario("problems/hold_srp.toml", duration_s=5.0)
    nu = sc.model.nu
    sup = make_supervisor(sc, _Failing(nu, fail_at={1, 2, 3}))
    ref = Reference(np.array([1.0, 0, 0, 0]), np.zeros(3))
    with caplog.at_level(logging.WARNING, logger="radopt"):
        cmds = [sup.step(sc.x0, 0.0, ref, nu) for _ in range(5)]
    assert [c.used for c in cmds] == [
        "controller",
        "shifted_plan",
        "shifted_plan",
        "baseline",
        "controller",
    ]
    assert cmds[1].currents_A[0] == 1.0 and cmds[2].currents_A[0] == 2.0  # plan rows 1, 2
    assert cmds[1].fallback == "exception" and "boom" in caplog.text
    sup.set_failed([0, 5])
    assert sup.step(sc.x0, 0.0, ref, nu).currents_A[[0, 5]].tolist() == [0.0, 0.0]
