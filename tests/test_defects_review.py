"""Defects from the review (issue #9): each test reproduces one defect and checks its fix."""

import dataclasses
import math
import tomllib

import numpy as np
import pytest

from radopt.cli import main
from radopt.config import TomlReader
from radopt.errors import InputError
from radopt.spacecraft.loader import DEFAULT_SPACECRAFT, PROBLEMS_DIR, load_spacecraft

HOLD = PROBLEMS_DIR / "hold_srp.toml"

IDEAL_SLEW = """
[problem]
name = "ideal_slew"
actuator = "ideal"
objective = "{objective}"
{extra}
[maneuver]
type = "slew"
axis = [0.0, 0.0, 1.0]
angle_deg = 90.0
[limits]
torque_max_Nm = [2e-5, 2e-5, 1e-5]
margin = 0.0
[grid]
intervals = {N}
substeps = 2
{grid}
[disturbances]
srp = false
"""


def ideal_slew(tmp_path, objective="min_time", extra="", N=10, grid=""):
    """A small rest-to-rest slew on the idealised (torque box) actuator, as a loaded problem."""
    from radopt.ocp import load_ocp

    f = tmp_path / "ideal_slew.toml"
    f.write_text(IDEAL_SLEW.format(objective=objective, extra=extra, N=N, grid=grid))
    return load_ocp(f)


def edited_scenario(tmp_path, old: str, new: str, name="edited.toml"):
    """hold_srp.toml with one piece of text replaced, written next to a copy of the spacecraft."""
    text = HOLD.read_text()
    assert old in text
    f = tmp_path / name
    f.write_text(text.replace(old, new))
    (tmp_path / "spacecraft").mkdir(exist_ok=True)
    (tmp_path / "spacecraft" / "cubesat_3u.toml").write_text(DEFAULT_SPACECRAFT.read_text())
    return f


# --- 1 -------------------------------------------------------------------------------------------


def test_sampled_outputs_use_the_disturbance_state():
    """Defect 1: Plant.sample_outputs ignored params_at, so with disturbances on the trajectory
    reported ~6e-13 N m of disturbance torque where ~1.85e-9 N m acted."""
    from radopt.dynamics.open_loop import load_open_loop, run_open_loop

    prob = load_open_loop(PROBLEMS_DIR / "open_loop_step.toml")
    prob = dataclasses.replace(prob, commands=prob.commands[:4])
    _, traj = run_open_loop(prob)
    m = prob.model
    for k in range(len(traj.t_s)):
        pk = prob.disturbances.params_at(prob.plant_params, traj.t_s[k])
        u = traj.u[min(k, len(traj.u) - 1)]
        want = m.evaluate_outputs(traj.x[k], u, pk.to_vector())["disturbance_torque_Nm"]
        np.testing.assert_allclose(
            traj.outputs["disturbance_torque_Nm"][k], want, rtol=1e-9, atol=1e-18
        )
    # the torque that acted in the reviewer's run: 1.85e-9 N m
    assert np.linalg.norm(traj.outputs["disturbance_torque_Nm"][0]) == pytest.approx(
        1.85e-9, rel=0.01
    )


# --- 2 -------------------------------------------------------------------------------------------


def test_elastic_final_time_slack_can_bind(tmp_path):
    """Defect 2: the elastic copy kept the hard bound on the time variable, so its final-time
    slack could never bind and an infeasible request was never blamed on the time."""
    from radopt.ocp import solve_ocp

    # 90 deg about z with |tau| <= 1e-5 N m needs 2 sqrt(theta J / tau) = 64.7 s; allow 50 s
    # (above the hard bang-bang bound of radopt.ocp.feasibility, 37.4 s, which would answer a
    # 30 s request before IPOPT: the elastic copy is what is tested here)
    res = solve_ocp(ideal_slew(tmp_path, extra="max_time_s = 50.0"))
    assert not res.status.usable
    assert res.iterations > 0
    text = " ".join(res.diagnosis)
    assert "binding limit: final time <= 50 s" in text, text


# --- 3 -------------------------------------------------------------------------------------------


def test_nmpc_dt_is_accepted_and_used(tmp_path):
    """Defect 3: `[nmpc] dt_s` was read by the loader but rejected as an unknown key."""
    from radopt.mpc.runner import make_controller
    from radopt.mpc.scenario import load_scenario

    f = edited_scenario(tmp_path, "[nmpc]\nhorizon = 10", "[nmpc]\nhorizon = 10\ndt_s = 2.0")
    sc = load_scenario(f, duration_s=4.0)
    assert sc.dt_s == 1.0 and sc.nmpc.dt_s == 2.0
    ctrl = make_controller(sc, "full")
    # the model interval spans two control steps: the plan shifts every second step, and the
    # observer differentiates rates over the control interval, not the model interval
    assert ctrl.shift_every == 2
    assert ctrl.obs.dt == 1.0
    res = ctrl.step(sc.x0, 0.0, sc.reference_at(0.0))
    assert res.status.usable
    bad = edited_scenario(
        tmp_path, "[nmpc]\nhorizon = 10", "[nmpc]\nhorizon = 10\ndt_s = 1.5", "bad.toml"
    )
    with pytest.raises(InputError, match=r"bad\.toml: nmpc\.dt_s: .*1\.5"):
        load_scenario(bad)


# --- 4 -------------------------------------------------------------------------------------------


def test_min_peak_power_with_ideal_actuator_is_rejected(tmp_path):
    """Defect 4: objective = "min_peak_power" with the ideal actuator was unbounded (IPOPT
    diverged); it is now rejected with the file and key named."""
    with pytest.raises(InputError, match=r"ideal_slew\.toml: problem\.objective: .*ideal"):
        ideal_slew(tmp_path, objective="min_peak_power", extra="final_time_s = 80.0")


# --- 5 -------------------------------------------------------------------------------------------


def test_unknown_spacecraft_keys_are_errors(tmp_path):
    """Defect 5: unknown keys in spacecraft files were silently ignored (`emisivity = 0.9`,
    `power_max_w = 0.01` loaded without error)."""
    from radopt.spacecraft.loader import spacecraft_from_dict

    text = DEFAULT_SPACECRAFT.read_text()
    load_spacecraft()  # the shipped file still loads

    def edit(fn):
        d = tomllib.loads(text)
        fn(d)
        return d

    cases = [
        (
            lambda d: d["actuators"][0]["vane"].update(emisivity=0.9),
            r"actuators\[0\]\.vane\.emisivity",
        ),
        (lambda d: d["limits"].update(power_max_w=0.01), r"limits\.power_max_w"),
        (lambda d: d["spacecraft"].update(mass=4.0), r"spacecraft\.mass"),
        (lambda d: d["surface"].update(specularity=0.1), r"surface\.specularity"),
        (lambda d: d["thermal"].update(sink_temp_K=290.0), r"thermal\.sink_temp_K"),
        (lambda d: d["actuators"][1]["ted"].update(seebeck=1e-3), r"actuators\[1\]\.ted\.seebeck"),
        (lambda d: d["actuators"][2].update(presure_Pa=10.0), r"actuators\[2\]\.presure_Pa"),
        (
            lambda d: d["actuators"][3]["pairs"][1].update(dir=[1.0, 0.0, 0.0]),
            r"actuators\[3\]\.pairs\[1\]\.dir",
        ),
        (
            lambda d: d["actuators"][4]["pairs"][0].update(vane={"length_m": 0.05, "lenght": 1}),
            r"actuators\[4\]\.pairs\[0\]\.vane\.lenght",
        ),
        (lambda d: d.update(limts={"dT_max_K": 1.0}), r"limts"),
    ]
    for fn, key in cases:
        with pytest.raises(InputError, match=rf"^sc\.toml: {key}: unknown key"):
            spacecraft_from_dict(edit(fn), fname="sc.toml")
    f = tmp_path / "typo.toml"
    f.write_text(text.replace("emissivity = 0.1", "emisivity = 0.9", 1))
    with pytest.raises(InputError, match=r"typo\.toml: actuators\[0\]\.vane\.emisivity"):
        load_spacecraft(f)


# --- 6 -------------------------------------------------------------------------------------------


@pytest.mark.parametrize("value", ["0.4", "-5", "0", "nan", "inf"])
@pytest.mark.parametrize("cmd", ["mpc", "compare-controllers"])
def test_duration_is_validated(value, cmd, capsys, tmp_path):
    """Defect 6a: `--duration` was not validated (0.4 gave a matplotlib message, -5 a NumPy
    one); it must be finite and at least one control interval, else a one-line error (exit 2)."""
    rc = main([cmd, str(HOLD), f"--duration={value}", "--out", str(tmp_path), "--json"])
    err = capsys.readouterr().err
    assert rc == 2
    assert err.count("\n") == 1 and "--duration" in err and value in err, err


def test_zero_phase_axis_names_file_and_key(tmp_path):
    """Defect 6b: a zero `axis` in [[phases]] gave a NaN warning and an error without file or
    key."""
    from radopt.mpc.scenario import load_scenario

    f = edited_scenario(
        tmp_path, 'type = "hold"', 'type = "slew"\nangle_deg = 10.0\naxis = [0.0, 0.0, 0.0]'
    )
    with pytest.raises(InputError, match=r"edited\.toml: phases\[0\]\.axis: .*non-zero"):
        load_scenario(f)


def test_disturbances_defaults_work():
    """Defect 6c: `Disturbances()` with its defaults could not be used (sun_I and
    torque_const_Nm defaulted to None); the defaults now equal the problem-file defaults."""
    from radopt.dynamics.params import ModelParams
    from radopt.scenario import Disturbances, read_disturbances

    base = ModelParams(inertia_kgm2=[0.04198, 0.04198, 0.006667])
    got = Disturbances().params_at(base, 0.0)
    want = read_disturbances(TomlReader("p.toml", {})).params_at(base, 0.0)
    np.testing.assert_array_equal(got.to_vector(), want.to_vector())
    np.testing.assert_array_equal(got.torque_const_Nm, np.zeros(3))


# --- 7 -------------------------------------------------------------------------------------------

SCENARIO_NO_LIMITS = """
[problem]
duration_s = 10.0
[[phases]]
type = "hold"
"""

SLEW_NO_LIMITS = """
[problem]
objective = "min_time"
[maneuver]
type = "slew"
axis = [1.0, 0.0, 0.0]
angle_deg = 10.0
"""


def test_one_current_limit_default(tmp_path):
    """Defect 7a: the same TED current limit had two defaults (0.2 A in the MPC, 2.8 A in the
    OCP); both now come from the spacecraft ([limits] current_max_A, else the TED rating)."""
    from radopt.mpc.inner_loop import InnerLoop
    from radopt.mpc.nmpc import NmpcSettings
    from radopt.mpc.scenario import load_scenario
    from radopt.ocp import load_ocp

    (tmp_path / "s.toml").write_text(SCENARIO_NO_LIMITS)
    (tmp_path / "o.toml").write_text(SLEW_NO_LIMITS)
    sc = load_spacecraft()
    assert sc.current_max_A == sc.limits.current_max_A == 0.2  # the 3U file's [limits]
    ocp, mpc = load_ocp(tmp_path / "o.toml"), load_scenario(tmp_path / "s.toml")
    assert ocp.limits.current_max_A == mpc.nmpc.current_max_A == sc.current_max_A
    assert InnerLoop(sc, 1.0).i_max == sc.current_max_A
    assert NmpcSettings().current_max_A is None  # none of its own: the spacecraft's
    # a spacecraft-level operating limit reaches both
    text = DEFAULT_SPACECRAFT.read_text().replace("current_max_A = 0.2", "current_max_A = 0.3", 1)
    (tmp_path / "sc.toml").write_text(text)
    for name in ("s.toml", "o.toml"):
        f = tmp_path / name
        f.write_text(f.read_text().replace("[problem]", '[problem]\nspacecraft = "sc.toml"', 1))
    sc3 = load_spacecraft(tmp_path / "sc.toml")
    ocp, mpc = load_ocp(tmp_path / "o.toml"), load_scenario(tmp_path / "s.toml")
    assert sc3.current_max_A == ocp.limits.current_max_A == mpc.nmpc.current_max_A == 0.3


def test_model_params_need_an_inertia():
    """Defect 7b: `ModelParams()` silently carried the 3U CubeSat's inertia."""
    from radopt.dynamics.params import ModelParams

    with pytest.raises(TypeError, match="inertia_kgm2"):
        ModelParams()
    p = ModelParams(inertia_kgm2=[1.0, 2.0, 3.0])
    np.testing.assert_array_equal(p.inertia_kgm2, np.diag([1.0, 2.0, 3.0]))
    assert ModelParams.size() == len(p.to_vector())


def test_ocp_threads_is_an_option(tmp_path, monkeypatch):
    """Defect 7c: the OCP mapped its intervals over exactly 2 threads, whatever the machine."""
    import radopt.ocp.transcription as tr

    assert ideal_slew(tmp_path).grid.threads == 1
    p = ideal_slew(tmp_path, grid="threads = 3")
    assert p.grid.workers == 3
    seen = []
    real = tr.interval_function

    class Spy:
        def __init__(self, fun):
            self.fun = fun

        def map(self, *args):
            seen.append(args)
            return self.fun.map(*args)

    def spy(*a, **kw):
        fun, npts, degree = real(*a, **kw)
        return Spy(fun), npts, degree

    monkeypatch.setattr(tr, "interval_function", spy)
    tr.build(p, 60.0)
    assert seen and seen[-1][-1] == 3
    with pytest.raises(InputError, match=r"ideal_slew\.toml: grid\.threads"):
        ideal_slew(tmp_path, grid="threads = 0.5")


def test_thermal_lag_comes_from_the_spacecraft():
    """Defect 7d: a 120 s thermal lag was hard-coded into the OCP's time guess."""
    from radopt.ocp import load_ocp
    from radopt.ocp.transcription import time_guess_s
    from radopt.spacecraft.loader import spacecraft_from_dict

    p = load_ocp(PROBLEMS_DIR / "slew_90deg.toml")
    d = tomllib.loads(DEFAULT_SPACECRAFT.read_text())
    for act in d["actuators"]:
        act["vane"]["thickness_m"] *= 2  # twice the heat capacity, the same forces
    thick = dataclasses.replace(p, spacecraft=spacecraft_from_dict(d, fname="thick.toml"))
    lag, lag2 = time_guess_s(p), time_guess_s(thick)
    assert lag2 > lag + 30.0
    # the lag of the default spacecraft stays near the 120 s the docs' numbers were taken with
    rigid = time_guess_s(p.with_(thermal_lag_s=0.0))
    assert lag - rigid == pytest.approx(120.0, abs=1.0)
    # and [grid] thermal_lag_s sets it by hand
    assert time_guess_s(p.with_(thermal_lag_s=30.0)) == pytest.approx(rigid + 30)


# --- 8 -------------------------------------------------------------------------------------------


def test_one_status_vocabulary_and_native_mappings():
    """Defect 8a: allocation (Status), MPC (StepStatus) and OCP (strings) had three status
    vocabularies, and OSQP's "solved inaccurate" and cvxpy's "optimal_inaccurate" were taken
    as solved."""
    from radopt.allocation.result import Status
    from radopt.mpc.base import StepStatus
    from radopt.status import (
        SolveStatus,
        status_from_clarabel,
        status_from_cvxpy,
        status_from_daqp,
        status_from_ipopt,
        status_from_osqp,
    )

    assert Status is SolveStatus and StepStatus is SolveStatus
    assert StepStatus.OK is SolveStatus.OPTIMAL
    S = SolveStatus
    assert status_from_osqp("solved") is S.OPTIMAL
    assert status_from_osqp("solved inaccurate") is S.INACCURATE
    assert status_from_osqp("maximum iterations reached") is S.NOT_CONVERGED
    assert status_from_osqp("primal infeasible") is S.INFEASIBLE
    assert status_from_osqp("primal infeasible inaccurate") is S.INFEASIBLE
    assert status_from_osqp("run time limit reached") is S.NOT_CONVERGED
    assert status_from_osqp("unsolved") is S.FAILED
    assert status_from_cvxpy("optimal") is S.OPTIMAL
    assert status_from_cvxpy("optimal_inaccurate") is S.INACCURATE
    assert status_from_cvxpy("infeasible") is S.INFEASIBLE
    assert status_from_cvxpy("user_limit") is S.NOT_CONVERGED
    assert status_from_cvxpy("solver_error") is S.FAILED
    assert status_from_clarabel("Solved") is S.OPTIMAL
    assert status_from_clarabel("AlmostSolved") is S.INACCURATE
    assert status_from_clarabel("PrimalInfeasible") is S.INFEASIBLE
    assert status_from_clarabel("MaxIterations") is S.NOT_CONVERGED
    assert status_from_daqp(1) is S.OPTIMAL
    assert status_from_daqp(-1) is S.INFEASIBLE
    assert status_from_daqp(-4) is S.NOT_CONVERGED
    assert status_from_daqp(-3) is S.FAILED
    assert status_from_ipopt("Solve_Succeeded") is S.OPTIMAL
    assert status_from_ipopt("Solved_To_Acceptable_Level") is S.INACCURATE
    assert status_from_ipopt("Infeasible_Problem_Detected") is S.INFEASIBLE
    assert status_from_ipopt("Maximum_Iterations_Exceeded") is S.NOT_CONVERGED
    assert status_from_ipopt("Restoration_Failed") is S.FAILED
    usable = {s for s in S if s.usable}
    assert usable == {S.OPTIMAL, S.INACCURATE, S.SATURATED}


def test_osqp_solved_inaccurate_is_reported_inaccurate():
    """Defect 8b: an OSQP allocation that ended "solved inaccurate" was reported OPTIMAL."""
    from radopt.allocation import make_allocator, problem_from_spacecraft
    from radopt.status import SolveStatus

    prob = problem_from_spacecraft(load_spacecraft()).with_power_max(np.inf)
    alloc = make_allocator(prob, "osqp")
    alloc.solver.update_settings(eps_abs=1e-3, eps_rel=1e-3, check_termination=1)
    raw: list[str] = []
    solve = alloc.solver.solve

    def recording_solve(**kw):
        r = solve(**kw)
        raw.append(r.info.status)
        return r

    alloc.solver.solve = recording_solve
    # near the box (the allocator returns an unconstrained solution strictly inside the
    # limits without calling the solver): OSQP must iterate
    tau = np.array([1.8e-5, -9e-6, 4.5e-6])
    seen = set()
    for max_iter in range(1, 80):
        alloc.solver.update_settings(max_iter=max_iter, warm_starting=False)
        res = alloc.solve(tau)
        seen.add((raw[-1], res.status))
    assert ("solved inaccurate", SolveStatus.INACCURATE) in seen, seen
    assert ("solved", SolveStatus.OPTIMAL) in seen
    assert all(st is not SolveStatus.OPTIMAL for r, st in seen if r != "solved")


def test_allocator_exception_keeps_its_message(monkeypatch):
    """Defect 8c: an allocator exception was swallowed; the result now carries its message."""
    from radopt.allocation import make_allocator, problem_from_spacecraft
    from radopt.status import SolveStatus

    alloc = make_allocator(problem_from_spacecraft(load_spacecraft()), "active-set")

    def boom(*a, **kw):
        raise RuntimeError("kernel exploded")

    monkeypatch.setattr(alloc, "_solve_tau", boom)
    res = alloc.solve([1e-6, 0.0, 0.0])
    assert res.status is SolveStatus.FAILED and not res.ok
    assert "kernel exploded" in res.message and "RuntimeError" in res.message
    assert res.to_dict()["message"] == res.message
    ok = make_allocator(problem_from_spacecraft(load_spacecraft()), "active-set")
    assert ok.solve([1e-6, 0.0, 0.0]).message == ""


def test_ocp_result_has_typed_fields(tmp_path):
    """Defect 8d: OcpResult held the re-simulation as a dict with private entries
    (`_trajectory`) and its status as a free string; the summary keys stay as they were."""
    from radopt.dynamics.plant import Trajectory
    from radopt.ocp import solve_ocp
    from radopt.ocp.solve import Resimulation
    from radopt.status import SolveStatus

    res = solve_ocp(ideal_slew(tmp_path))
    assert res.status in (SolveStatus.OPTIMAL, SolveStatus.INACCURATE)
    assert isinstance(res.resim, Resimulation)
    assert isinstance(res.resim.trajectory, Trajectory)
    assert math.isfinite(res.resim.final_attitude_error_arcsec)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.final_time_s = 0.0  # type: ignore[misc]
    d = res.to_dict()
    assert list(d) == [
        "name",
        "status",
        "objective",
        "final_time_s",
        "solve_time_s",
        "iterations",
        "solver_status",
        "resim",
        "diagnosis",
        "starts",  # issue 14: the IPOPT starts of a free slew, and the pre-check's notes
        "notes",
        "derivatives",  # issue 13: compiled / interpreted / casadi, and the compile time
        "compile_time_s",
        "nlp",  # issue 24: which NLP solver ran, ipopt or fatrop ([solver] nlp)
    ]
    assert d["status"] == "solved"
    assert list(d["resim"]) == [
        "final_attitude_error_arcsec",
        "final_rate_error_radps",
        "max_violation_rel",
        "margin_to_limits_rel",
        "final_rate_radps",
        "samples",
        "post_coast_s",  # issue 14: the coast after the final time
        "post_coast_drift_arcsec",
        "post_coast_rate_radps",
    ]
    import json

    json.dumps(d)  # JSON-ready: no private entries, no arrays
