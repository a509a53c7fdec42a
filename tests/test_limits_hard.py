"""Issue 14: limits in closed loop are hard, and come from one place (problem file over
spacecraft file over the derived default)."""

import dataclasses

import numpy as np
import pytest

from radopt.dynamics.plant import Plant
from radopt.mpc.runner import run_closed_loop
from radopt.mpc.scenario import load_scenario
from radopt.spacecraft.loader import PROBLEMS_DIR


def true_power_W(sc, run, substeps=4):
    """Total TED power of the plant at every sample and inside every interval, W: the model's
    power output from the applied currents and the plant's true vane temperatures."""
    plant = Plant(sc.model, sc.plant_params, dt_s=sc.dt_s / substeps)
    p = []
    for k, u in enumerate(run.u):
        params = sc.disturbances.params_at(sc.plant_params, k * sc.dt_s)
        x = run.x[k]
        for _ in range(substeps + 1):
            p.append(float(sc.model.evaluate_outputs(x, u, params.to_vector())["power_W"][0]))
            x = plant.step(x, u, params=params)[0]
    return np.array(p)


@pytest.mark.parametrize("controller", ["torque", "pd"])
def test_power_limit_is_hard_while_saturated(controller):
    # the shipped slew on the MEKF: the 20 deg slew saturates the power limit for minutes
    sc = load_scenario(PROBLEMS_DIR / "slew_settle.toml", duration_s=150.0)
    assert sc.command_latency_s == 0.0
    run = run_closed_loop(sc, controller, progress=False)
    P = true_power_W(sc, run)
    P_max = sc.nmpc.power_max_W
    assert P.max() <= P_max  # hard: at every sample and inside every interval
    # saturated: the limit is reached (within 2 %) over many intervals (torque 37 % of the
    # samples, pd 5 %), not avoided by a guard that stays far below it
    assert np.sum(P > 0.98 * P_max) >= 20


def _copies(tmp_path, sc_limits=None, problem_limits=""):
    """slew_90deg and hold_srp copied beside their spacecraft; the spacecraft's
    power_max_W replaced by sc_limits, problem_limits added to both problem files' [limits]."""
    from radopt.problems import copy_problem

    copy_problem("slew_90deg", tmp_path)
    copy_problem("hold_srp", tmp_path)
    scf = tmp_path / "spacecraft" / "cubesat_3u.toml"
    if sc_limits is not None:
        text = scf.read_text()
        assert "power_max_W = 0.05" in text
        scf.write_text(text.replace("power_max_W = 0.05", f"power_max_W = {sc_limits}", 1))
    for name in ("slew_90deg.toml", "hold_srp.toml"):
        f = tmp_path / name
        text = f.read_text()
        assert text.count("[limits]\n") == 1
        f.write_text(text.replace("[limits]\n", f"[limits]\n{problem_limits}", 1))
    return tmp_path / "slew_90deg.toml", tmp_path / "hold_srp.toml", scf


def _limits_in_force(ocp_file, scen_file):
    """power_max_W as the OCP, the NMPC, both torque-level controllers (inner loop and
    allocator) and the scenario summary see it."""
    from radopt.mpc.runner import make_controller
    from radopt.ocp import load_ocp

    ocp = load_ocp(ocp_file)
    sc = load_scenario(scen_file, duration_s=2.0)
    torque, pd = make_controller(sc, "torque"), make_controller(sc, "pd")
    return {
        "solve": ocp.limits.power_max_W,
        "nmpc": sc.nmpc.power_max_W,
        "torque_inner": torque.inner.power_max_W,
        "torque_alloc": torque.problem.power_max_W,
        "pd_inner": pd.inner.power_max_W,
        "summary": sc.limits["power_max_W"]["value"],
    }, sc


def test_spacecraft_limit_reaches_solve_and_mpc(tmp_path):
    from radopt.allocation import problem_from_spacecraft
    from radopt.spacecraft.loader import load_spacecraft

    ocp_f, scen_f, scf = _copies(tmp_path, sc_limits=0.01)
    seen, sc = _limits_in_force(ocp_f, scen_f)
    assert set(seen.values()) == {0.01}, seen
    assert problem_from_spacecraft(load_spacecraft(scf)).power_max_W == 0.01  # allocate
    src = sc.limits["power_max_W"]["source"]
    assert src == "spacecraft file cubesat_3u.toml", src
    # the limits nobody set come from the one default, and say so
    assert sc.limits["dT_max_K"]["source"] == "spacecraft file cubesat_3u.toml"
    assert sc.limits["knudsen"]["source"].startswith("default")


def test_problem_file_limit_wins_over_the_spacecraft(tmp_path):
    ocp_f, scen_f, _ = _copies(tmp_path, sc_limits=0.01, problem_limits="power_max_W = 0.02\n")
    seen, sc = _limits_in_force(ocp_f, scen_f)
    assert set(seen.values()) == {0.02}, seen
    assert sc.limits["power_max_W"]["source"] == "problem file hold_srp.toml"


def test_one_current_limit_for_every_shipped_problem():
    """current_max_A was 2.8 A (the TED rating) from the spacecraft file and 0.2 A from the
    problem files: now the spacecraft's [limits] gives it once, and no shipped problem file
    repeats the spacecraft's limits."""
    from radopt.ocp import load_ocp
    from radopt.problems import list_problems
    from radopt.spacecraft.loader import load_spacecraft

    for p in list_problems():
        if p.kind == "spacecraft":
            assert load_spacecraft(p.path).current_max_A == 0.2
        if p.kind in ("ocp", "scenario"):
            import tomllib

            lim = tomllib.loads(p.path.read_text()).get("limits", {})
            assert not {"dT_max_K", "power_max_W", "current_max_A"} & set(lim), p.name
            if p.kind == "ocp":
                assert load_ocp(p.path).limits.current_max_A == 0.2
            else:
                assert load_scenario(p.path, duration_s=2.0).nmpc.current_max_A == 0.2


def test_solve_summary_states_the_limits_and_their_source(tmp_path, capsys):
    from radopt.cli import main

    f = tmp_path / "ideal.toml"
    f.write_text(
        '[problem]\nname = "ideal"\nactuator = "ideal"\nobjective = "min_time"\n'
        '[maneuver]\ntype = "slew"\naxis = [0.0, 0.0, 1.0]\nangle_deg = 10.0\n'
        "[limits]\npower_max_W = 0.03\n[grid]\nintervals = 10\n[disturbances]\nsrp = false\n"
    )
    out = tmp_path / "out"
    assert main(["solve", str(f), "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "power_max_W = 0.03 (problem file ideal.toml)" in text, text
    import json

    s = json.loads((out / "summary.json").read_text())
    assert s["limits"]["power_max_W"] == {"value": 0.03, "source": "problem file ideal.toml"}
    assert s["limits"]["dT_max_K"]["source"] == "spacecraft file cubesat_3u.toml"
    assert "torque_max_Nm" in s["limits"]


def test_ideal_torque_box_is_the_spacecrafts_own_authority(tmp_path):
    """Without [limits] torque_max_Nm the ideal actuator is as strong as the spacecraft's vanes
    at dT_max (radopt geometry's pure-axis authority), not the 3U's box for every spacecraft;
    a 6U (more pairs, longer vanes) gets its own, and a file's value still wins."""
    from radopt.ocp import load_ocp
    from radopt.spacecraft.geometry import geometry_report
    from radopt.spacecraft.loader import load_spacecraft

    body = '[maneuver]\ntype = "slew"\naxis = [0.0, 0.0, 1.0]\nangle_deg = 10.0\n'
    boxes = {}
    for name in ("cubesat_3u", "cubesat_6u"):
        f = tmp_path / f"{name}.toml"
        f.write_text(
            f'[problem]\nspacecraft = "spacecraft/{name}.toml"\nactuator = "ideal"\n' + body
        )
        boxes[name] = load_ocp(f).limits.torque_max_Nm
        auth = geometry_report(load_spacecraft(name)).axis_authority_Nm
        np.testing.assert_allclose(boxes[name], auth, rtol=1e-12)
    assert not np.allclose(boxes["cubesat_3u"], boxes["cubesat_6u"])
    f = tmp_path / "given.toml"
    f.write_text(
        '[problem]\nactuator = "ideal"\n' + body + "[limits]\ntorque_max_Nm = [1e-5, 1e-5, 1e-5]\n"
    )
    np.testing.assert_array_equal(load_ocp(f).limits.torque_max_Nm, [1e-5, 1e-5, 1e-5])


def test_nmpc_dT_bound_allows_for_what_the_thermistors_miss():
    """The NMPC bounds the estimated dT by dT_max - dT_uncertainty, so the true dT holds the
    limit: on hold_srp's thermistors (sigma 5 mK, no quantisation) the allowance is
    4 sqrt(2) * 0.005 = 0.02828 K; the truth sensing needs none. Once it was 0 and
    spinup_hold's full NMPC reached 2.005 K against 2 K."""
    import casadi as ca

    from radopt.mpc.nmpc import FullNMPC, stage_terms
    from radopt.problems import resolve_problem

    sc = load_scenario(resolve_problem("hold_srp"))
    th = sc.sensors.thermistors
    assert (th.sigma_K, th.quantisation_K) == (0.005, 0.0)
    assert sc.nmpc.dT_uncertainty_K == pytest.approx(4 * np.sqrt(2) * 0.005)
    truth = load_scenario(resolve_problem("hold_srp"), estimator="truth")
    assert truth.nmpc.dT_uncertainty_K == 0.0
    # the stage's dT rows are dT / (dT_max - dT_uncertainty): at dT = 1.98 K on pair 0
    m, s = sc.model, sc.nmpc
    x = m.initial_state(np.array([1.0, 0, 0, 0]), np.zeros(3))
    lay = m.layout
    x = np.asarray(x, float).copy()
    x[lay.T_a.start] += 0.99
    x[lay.T_b.start] -= 0.99
    dT0 = float(np.asarray(lay.dT_K(x)).ravel()[0])
    assert abs(dT0) == pytest.approx(1.98, abs=1e-9)  # pair 0 started at dT = 0
    phi = lambda x, u, p, dt: (x, None)  # noqa: E731 (no step: the constraint at x itself)
    v = ca.DM.zeros(m.nu)
    pv = ca.DM(sc.controller_params.to_vector())
    q = ca.DM([1.0, 0, 0, 0])
    _, _, g, _, ubg = stage_terms(m, s, phi, ca.DM(x), v, v, pv, q, ca.DM.zeros(3), 1.0)
    assert float(g[0][0]) == pytest.approx(dT0 / (2.0 - 0.028284271), rel=1e-9)
    assert float(g[0][0]) > ubg[0]  # 1.98 K breaks the tightened bound (0.995 x 1.9717 K)
    with pytest.raises(ValueError, match="sensors.thermistors.sigma_K"):
        FullNMPC(m, sc.controller_params, dataclasses.replace(s, dT_uncertainty_K=1.0))
    # thermistors too poor for the NMPC: the scenario still loads and flies the PD, its dT
    # guard keeping the allowance (4 sqrt(2) 0.2 = 1.13 K of the 2 K)
    from radopt.mpc.runner import make_controller

    noisy = load_scenario(
        resolve_problem("hold_srp"), overrides={"sensors.thermistors.sigma_K": 0.2}
    )
    assert noisy.nmpc.dT_uncertainty_K == pytest.approx(4 * np.sqrt(2) * 0.2)
    assert make_controller(noisy, "pd").name == "pd"
    # past the whole limit (4 sqrt(2) 0.5 = 2.83 K) the PD would command nothing: refused
    worse = load_scenario(
        resolve_problem("hold_srp"), overrides={"sensors.thermistors.sigma_K": 0.5}
    )
    with pytest.raises(ValueError, match=r"dT guard: .*sensors\.thermistors\.sigma_K"):
        make_controller(worse, "pd")
    with pytest.raises(ValueError, match="limits.dT_max_K = 2 K less"):
        make_controller(noisy, "full")
