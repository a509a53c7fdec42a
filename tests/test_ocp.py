"""Trajectory optimisation: analytic optima, re-simulation within limits, diagnosis."""

import dataclasses
import json
import os

import numpy as np
import pytest

from radopt.cli import main
from radopt.ocp import compare_eigenaxis, load_ocp, solve_ocp
from radopt.spacecraft.loader import PROBLEMS_DIR

# CI runs slow scenarios in a short form; RADOPT_SHORT=0 runs the long form.
SHORT = os.environ.get("RADOPT_SHORT", "1") != "0"

IDEAL = """
[problem]
name = "ideal"
actuator = "ideal"
objective = "{objective}"
{extra}
[maneuver]
type = "{kind}"
axis = [0.0, 0.0, 1.0]
{target}
[limits]
torque_max_Nm = [2e-5, 2e-5, 1e-5]
margin = 0.0
[grid]
intervals = {N}
substeps = 4
method = "{method}"
[disturbances]
srp = false
"""
JZ = 0.006667


def ideal(
    tmp_path,
    objective="min_time",
    kind="slew",
    target="angle_deg = 90.0",
    N=40,
    method="multiple_shooting",
    extra="",
):
    f = tmp_path / f"ideal_{objective}_{method}.toml"
    f.write_text(
        IDEAL.format(objective=objective, kind=kind, target=target, N=N, method=method, extra=extra)
    )
    return load_ocp(f)


def test_single_axis_min_time_matches_bang_bang(tmp_path):
    # rest-to-rest about z on the eigenaxis with |tau| <= 1e-5 N m: T* = 2 sqrt(theta J / tau)
    #   = 2 sqrt(1.570796 * 0.006667 / 1e-5) = 64.722 s
    p = ideal(tmp_path)
    res = solve_ocp(p, eigenaxis=True)
    assert res.outcome == "solved"
    T_star = 2 * np.sqrt(np.pi / 2 * JZ / 1e-5)
    # a double integrator whose bang-bang switch (mid-time) lies on the even grid: the
    # transcription can represent the optimum exactly (measured 5e-10 relative)
    assert abs(res.final_time_s / T_star - 1) < 1e-6
    assert res.resim.final_attitude_error_arcsec < 5.0
    assert res.resim.max_violation_rel <= 1e-9
    # free, the x/y torques help (the box is not a ball: the eigenaxis is not time-optimal,
    # Bilimoria & Wie 1993): 64.552 s measured, 0.26 % faster, 8 deg off the eigenaxis
    free = solve_ocp(p)
    assert free.outcome == "solved" and free.resim.final_attitude_error_arcsec < 5.0
    assert T_star * 0.99 < free.final_time_s < T_star * (1 - 1e-3)


def test_collocation_agrees_with_shooting(tmp_path):
    a = solve_ocp(ideal(tmp_path, N=20))
    b = solve_ocp(ideal(tmp_path, N=20, method="collocation"))
    assert b.outcome == "solved"
    assert abs(b.final_time_s / a.final_time_s - 1) < 0.005


def test_min_energy_matches_closed_form_and_ordering(tmp_path):
    # fixed T, min integral of u^2 for a rest-to-rest double integrator:
    # u(t) = 6 theta J / T^2 (1 - 2 t / T); integral u^2 dt = 12 theta^2 J^2 / T^3.
    # At T = 1.5 T* the peak 6 theta J / T^2 = (2/3) tau_max stays inside the box.
    T_star = 2 * np.sqrt(np.pi / 2 * JZ / 1e-5)
    T = 1.5 * T_star
    p = ideal(tmp_path, objective="min_energy", extra=f"final_time_s = {T}")
    res = solve_ocp(p)
    assert res.outcome == "solved"
    h = T / p.grid.intervals
    energy = float(np.sum(res.u[:, 2] ** 2) * h)
    assert energy == pytest.approx(12 * (np.pi / 2) ** 2 * JZ**2 / T**3, rel=0.01)
    # the time-optimal plan spends more: tau_max^2 T* > 12 theta^2 J^2 / T^3
    t_opt = solve_ocp(ideal(tmp_path))
    e_time = float(np.sum(t_opt.u[:, 2] ** 2) * t_opt.final_time_s / p.grid.intervals)
    assert e_time > energy
    assert res.resim.final_attitude_error_arcsec < 5.0


def test_no_unwinding(tmp_path):
    # 350 deg about z is 10 deg the other way: same time as a 10 deg slew
    a = solve_ocp(ideal(tmp_path, target="angle_deg = 350.0", N=20))
    b = solve_ocp(ideal(tmp_path, target="angle_deg = 10.0", N=20))
    assert a.final_time_s == pytest.approx(b.final_time_s, rel=1e-3)
    assert a.final_time_s == pytest.approx(2 * np.sqrt(np.radians(10) * JZ / 1e-5), rel=0.005)


def test_infeasible_request_names_the_binding_limit(tmp_path):
    # 4 RPM about z needs J dw / tau = 0.006667 * 0.41888 / 1e-5 = 279 s, allowed 60 s
    p = ideal(tmp_path, kind="spinup", target="rate_rpm = 4.0", N=15, extra="max_time_s = 60.0")
    res = solve_ocp(p)
    assert res.outcome in ("infeasible", "failed")
    text = " ".join(res.diagnosis)
    assert "binding limit" in text
    assert "final time <= 60 s" in text or "torque box" in text


def test_cli_solve_json_keys(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text(
        IDEAL.format(
            objective="min_time",
            kind="spinup",
            target="rate_rpm = 1.0",
            N=12,
            method="multiple_shooting",
            extra="",
        )
    )
    rc = main(["solve", str(p), "--out", str(tmp_path / "out"), "--json"])
    d = json.loads(capsys.readouterr().out)
    assert rc == 0
    for k in ("status", "objective", "final_time_s", "solve_time_s", "iterations"):
        assert k in d
    assert d["status"] == "solved" and isinstance(d["iterations"], int)
    for k in (
        "final_attitude_error_arcsec",
        "final_rate_error_radps",
        "max_violation_rel",
        "post_coast_s",
        "post_coast_drift_arcsec",
        "post_coast_rate_radps",
    ):
        assert k in d["resim"]
    assert d["resim"]["post_coast_rate_radps"] < 1e-6  # the ideal actuator stops at once
    # spin-up: J dw / tau = 0.006667 * 0.104720 / 1e-5 = 69.81 s
    assert d["final_time_s"] == pytest.approx(JZ * 2 * np.pi / 60 / 1e-5, rel=0.005)
    assert d["resim"]["final_rate_error_radps"] < 1e-3 * 2 * np.pi / 60
    for f in (
        "summary.json",
        "plan.npz",
        "plan_controls.csv",
        "resim.npz",
        "resim.csv",
        "ocp.png",
        "ipopt.log",
    ):
        assert (tmp_path / "out" / f).exists()


@pytest.mark.slow
def test_thermal_slew_resimulation_holds_limits():
    # the shipped 90 deg slew; CI runs it on a coarse grid (short form)
    p = load_ocp(PROBLEMS_DIR / "slew_90deg.toml")
    if SHORT:
        p = p.with_(intervals=12, substeps=2)
    res = solve_ocp(p)
    assert res.outcome == "solved"
    r = res.resim
    assert r.final_attitude_error_arcsec < 5.0
    assert r.max_violation_rel <= 1e-6
    # thermal lag makes it slower than the rigid bang-bang bound with the box authority
    # 2 sqrt(theta J / tau_x) = 2 sqrt(1.5708 * 0.04198 / 2.033e-5) = 113.9 s
    assert res.final_time_s > 113.9
    assert_ends_at_rest(res)


# A plan that ends with the actuator quiescent (every pair's dT = 0) keeps zero torque with the
# currents off. Before, only the net torque was zero at the final instant: slew_90deg drifted
# 25.9 deg (2e-3 rad/s) in the 300 s coast, spinup_1rpm gained 1.4 % of its rate (1.5e-3
# rad/s). Measured now: 0.003 / 0.002 arcsec on the full grids, 0.6 arcsec on the short slew.
COAST_DRIFT_MAX_ARCSEC = 5.0
COAST_RATE_MAX_RADPS = 1e-6


def assert_ends_at_rest(res):
    r = res.resim
    assert r.post_coast_s == 300.0
    d = res.to_dict()["resim"]
    assert d["post_coast_drift_arcsec"] == r.post_coast_drift_arcsec
    assert d["post_coast_rate_radps"] == r.post_coast_rate_radps
    assert r.post_coast_drift_arcsec < COAST_DRIFT_MAX_ARCSEC, r.post_coast_drift_arcsec
    assert r.post_coast_rate_radps < COAST_RATE_MAX_RADPS, r.post_coast_rate_radps
    dT = r.trajectory.outputs["dT_K"][-1]
    assert np.abs(dT).max() < 1e-3  # every pair quiescent at the final time (2 K limit)
    # and (almost) no torque in the coast: 1.2e-10 N m on the short grid, against ~2e-5 N m
    assert np.abs(r.coast.outputs["torque_Nm"]).max() < 1e-9


def test_a_quiescent_pair_stays_quiescent_with_the_currents_off():
    """The terminal condition dT = 0 is enough: the two vanes of a pair are identical, so at
    zero current T_a = T_b stays T_a = T_b even away from the sink temperature (each pair at
    its own common-mode temperature here), and the torque stays exactly zero."""
    from radopt.dynamics.plant import Plant

    p = load_ocp(PROBLEMS_DIR / "slew_90deg.toml")
    lay, n = p.model.layout, p.model.n_pairs
    Tc = p.params.sink_temperature_K + np.random.default_rng(0).uniform(-1.0, 3.0, n)
    x0 = lay.pack([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0], Tc, Tc)
    tr = Plant(p.model, p.params, dt_s=10.0).simulate(x0, np.zeros((30, p.model.nu)))
    assert np.abs(tr.outputs["dT_K"]).max() < 1e-12  # K: rounding only
    assert np.abs(tr.outputs["torque_Nm"]).max() < 1e-16  # N m (authority ~2e-5 N m)
    assert np.abs(tr.x[:, lay.w]).max() < 1e-14  # rad/s


@pytest.mark.slow
def test_thermal_energy_vs_time_ordering():
    p = load_ocp(PROBLEMS_DIR / "spinup_1rpm.toml")
    p = p.with_(intervals=10 if SHORT else 30, substeps=2 if SHORT else 3)
    t_opt = solve_ocp(p)
    assert t_opt.outcome == "solved"
    e_prob = dataclasses.replace(p, objective="min_energy", final_time_s=1.3 * t_opt.final_time_s)
    e_opt = solve_ocp(e_prob)
    assert e_opt.outcome == "solved"
    e_time = t_opt.resim.trajectory.energy_in_J
    e_energy = e_opt.resim.trajectory.energy_in_J
    assert e_energy is not None and e_energy[-1] < e_time[-1]
    assert abs(e_opt.resim.final_rate_rel_error) < 0.01
    assert_ends_at_rest(t_opt)  # at constant rate: the spin-up neither gains nor loses rate
    assert_ends_at_rest(e_opt)


# --- an optimum, not the eigenaxis stationary point ---------------------------------------------

JX, TAU_X = 0.04198, 2e-5  # the 3U's inertia about x, kg m^2; the ideal torque box about x, N m


def ideal_x_slew(tmp_path, angle=180.0, N=20):
    f = tmp_path / "ideal_x.toml"
    text = IDEAL.format(
        objective="min_time",
        kind="slew",
        target=f"angle_deg = {angle}",
        N=N,
        method="multiple_shooting",
        extra="",
    )
    f.write_text(text.replace("axis = [0.0, 0.0, 1.0]", "axis = [1.0, 0.0, 0.0]"))
    return load_ocp(f)


def solve_from_random_start(p, seed=1):
    """The same NLP from a start written here: the eigenaxis path with every node's attitude
    and rate perturbed at random (0.2 rad, 0.2 w_ref), zero controls; IPOPT's T."""
    from radopt.dynamics.quaternion import quat_from_axis_angle, quat_multiply
    from radopt.ocp.transcription import build, eigenaxis_guess, time_guess_s

    T0 = time_guess_s(p)
    X, U = eigenaxis_guess(p, T0, p.grid.intervals)
    lay = p.model.layout
    rng = np.random.default_rng(seed)
    w_ref = 2 * p.rotation_angle_rad / T0
    for k in range(1, p.grid.intervals):
        X[k, lay.q] = quat_multiply(X[k, lay.q], quat_from_axis_angle(rng.normal(size=3), 0.2))
        X[k, lay.w] += 0.2 * w_ref * rng.normal(size=3)
    tr = build(p, T0, guess=(X, U))
    tr.opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "sb": "yes"})
    return float(tr.opti.solve().value(tr.T))


def test_180deg_principal_axis_slew_is_not_left_on_the_eigenaxis(tmp_path):
    """From the symmetric eigenaxis guess the 180 deg slew about x stopped on the eigenaxis
    stationary point, the bang-bang time 2 sqrt(pi J_x / tau_x) = 162.41 s, and reported it
    "solved"; the optimum is 137.6 s (-15 %), found here from a random start as well."""
    p = ideal_x_slew(tmp_path)
    T_eig = 2 * np.sqrt(np.pi * JX / TAU_X)  # closed form on the eigenaxis: 162.41 s
    res = solve_ocp(p)
    assert res.outcome == "solved" and res.resim.final_attitude_error_arcsec < 5.0
    assert res.final_time_s < 0.9 * T_eig  # 137.6 s measured
    assert res.final_time_s == pytest.approx(solve_from_random_start(p), rel=1e-3)
    kept = [s for s in res.to_dict()["starts"] if s["kept"]]
    assert len(kept) == 1 and kept[0]["off_eigenaxis_deg"] > 10.0
    # the eigenaxis comparison agrees: the free plan is better, no warning
    both = compare_eigenaxis(p, res)
    assert both.eigenaxis.final_time_s == pytest.approx(T_eig, rel=1e-4)
    assert not both.eigenaxis.free_no_better
    assert not any("no better than the eigenaxis" in m for m in both.diagnosis)


def test_a_free_plan_no_better_than_the_eigenaxis_is_reported(tmp_path):
    """A plan stuck on the eigenaxis (here: the eigenaxis-constrained one passed as the free
    result) is flagged by the comparison instead of passing silently."""
    p = ideal_x_slew(tmp_path)
    stuck = solve_ocp(p, eigenaxis=True)
    both = compare_eigenaxis(p, stuck)
    assert both.eigenaxis.free_no_better
    assert both.to_dict()["eigenaxis"]["free_no_better_than_eigenaxis"] is True
    assert any("no better than the eigenaxis" in m for m in both.diagnosis)


@pytest.mark.slow
def test_thermal_180deg_x_slew_finds_the_non_eigenaxis_optimum():
    """The 3U on its thermal model, 180 deg about x: the symmetric guess stopped on the eigenaxis
    stationary point (229.7 s; 194.2 s existed, old terminal condition). Measured now: 196.6 s
    free on the full grid; short form (12 x 2) 199.2 s free against 206.2 s on the eigenaxis."""
    p = load_ocp(PROBLEMS_DIR / "slew_90deg.toml")
    ang = np.pi
    from radopt.dynamics.quaternion import quat_from_axis_angle, quat_multiply

    p = dataclasses.replace(
        p, q_target=quat_multiply(p.q0, quat_from_axis_angle([1.0, 0.0, 0.0], ang))
    )
    if SHORT:
        p = p.with_(intervals=12, substeps=2)
    res = solve_ocp(p)
    assert res.outcome == "solved"
    assert 185.0 < res.final_time_s < (203.0 if SHORT else 215.0), res.final_time_s
    assert res.resim.max_violation_rel <= 1e-6
    # quiescent at the end; the short grid's RK4 error leaves ~1e-6 rad/s (63 arcsec in the
    # coast measured), the full grid far less
    assert np.abs(res.resim.trajectory.outputs["dT_K"][-1]).max() < 1e-3
    assert res.resim.post_coast_drift_arcsec < (200.0 if SHORT else COAST_DRIFT_MAX_ARCSEC)


# --- progress and the pre-check ------------------------------------------------------------------


def test_progress_reports_every_iteration(tmp_path):
    from radopt.ocp.progress import SolveProgress

    seen: list[SolveProgress] = []
    res = solve_ocp(ideal(tmp_path, N=12), progress=seen.append)
    assert res.outcome == "solved"
    assert len(seen) >= res.iterations and seen[-1].iteration >= 1
    last = seen[-1]
    assert last.final_time_s == pytest.approx(res.final_time_s, rel=1e-6)
    assert last.infeasibility < 1e-6 and seen[0].stage.startswith("solve")
    assert "iter" in last.line() and "infeasibility" in last.line()


def test_progress_line_in_place_on_a_terminal_and_throttled_elsewhere():
    import io

    from radopt.ocp.progress import ProgressLine, SolveProgress

    def info(i, stage="solve"):
        return SolveProgress(stage, i, 1.0 / (i + 1), 1e-3, 100.0, 0.1 * i)

    tty = io.StringIO()
    bar = ProgressLine(tty, tty=True)
    for i in range(3):
        bar(info(i))
    bar.close()
    assert tty.getvalue().count("\r") == 3 and tty.getvalue().endswith("\n")
    log = io.StringIO()
    bar = ProgressLine(log, tty=False, min_interval_s=60.0)
    for i in range(5):
        bar(info(i))
    bar(info(0, "eigenaxis"))  # a new stage always shows
    lines = log.getvalue().splitlines()
    assert len(lines) == 2 and lines[0].startswith("solve: iter 0") and "\r" not in log.getvalue()


def test_cli_solve_progress_and_tight_budget_precheck(tmp_path, capfd):
    """A barely feasible budget (2 RPM: bound 2356 s against 2400 s) ran > 13 min without a
    word. Now the pre-check says how tight the budget is and --progress streams iterations.
    Here: the ideal 4 RPM spin-up about z, hard bound 93.09 s, allowed 100 s (1.07x)."""
    f = tmp_path / "p.toml"
    f.write_text(
        IDEAL.format(
            objective="min_time",
            kind="spinup",
            target="rate_rpm = 4.0",
            N=12,
            method="multiple_shooting",
            extra="max_time_s = 100.0",
        )
    )
    code = main(["solve", str(f), "--out", str(tmp_path / "o"), "--progress", "--time-limit", "20"])
    cap = capfd.readouterr()
    assert code == 1
    assert "pre-check: tight time budget: problem.max_time_s = 100 s is only 1.07x" in cap.out
    assert "bang-bang bound 93.09 s" in cap.out and "bang-bang time 279.3 s" in cap.out
    rows = [ln for ln in cap.err.splitlines() if ": iter " in ln]
    assert rows and "objective" in rows[0] and "infeasibility" in rows[0]
    code = main(["solve", str(f), "--out", str(tmp_path / "o2"), "--json", "--time-limit", "20"])
    cap = capfd.readouterr()
    d = json.loads(cap.out)
    assert "tight time budget" in d["notes"][0]
    assert ": iter " not in cap.err  # not a terminal, not asked for: quiet


# --- Ctrl-C during solve --------------------------------------------------------------------------


def test_ctrl_c_during_solve_stops_now_and_exits_130(tmp_path):
    """Ctrl-C used to be taken as a failed solve: a second (diagnosis) solve ran and the command
    exited 104 s later with "did not converge". Interrupt means: stop, say "interrupted", keep
    what was written, exit 130. ~55 s on a cold cache: the suite's first solve of the shipped
    slew_90deg compiles its OCP library (substeps 3) before IPOPT's first iteration; the
    later solves of it load the library."""
    import signal
    import subprocess
    import sys
    import time
    from pathlib import Path

    exe = Path(sys.executable).with_name("radopt")
    cmd = [str(exe)] if exe.exists() else [sys.executable, "-m", "radopt.cli"]
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [*cmd, "solve", "slew_90deg", "--out", str(out), "--progress"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )

    def iterating():  # IPOPT is iterating once a log (ipopt_phase1.log first) shows iteration 2
        logs = sorted(out.glob("ipopt*.log")) if out.exists() else []
        return any(ln.lstrip().startswith("2 ") for f in logs for ln in f.read_text().splitlines())

    try:
        # wait for the event (IPOPT's second iteration in its log), however long a cold
        # compile takes first; the process ending first fails the test below
        while not iterating() and proc.poll() is None:
            time.sleep(0.05)
        assert proc.poll() is None, "the solve ended before the signal"
        proc.send_signal(signal.SIGINT)
        stdout, err = proc.communicate()
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, err
    assert err.strip().splitlines()[-1].startswith("radopt: interrupted")
    assert "binding limit" not in stdout + err and "did not converge" not in stdout + err
    s = json.loads((out / "summary.json").read_text())
    assert s["status"] == "interrupted" and s["iterations"] >= 2
    # stopped in IPOPT, and no second, diagnosis solve ran after it (it took ~100 s)
    assert s["stopped_in"] == "ipopt" and s["diagnosis"] is None
    logs = list(out.glob("ipopt*.log"))
    assert logs and all(f.stat().st_size > 0 for f in logs)  # what was written is kept
    assert not (out / ".radopt.lock").exists()
