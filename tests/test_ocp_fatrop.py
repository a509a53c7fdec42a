"""Fatrop beside IPOPT on the same transcription (issue 24): same optimum, same outputs.

Three routes to one NLP: IPOPT on the vectorised build (the default), IPOPT on the stage-wise
build (the same NLP reordered: the check that the reordering changed nothing), and Fatrop on
the stage-wise build. Each optimum is re-simulated on the plant.
"""

import json

import numpy as np
import pytest

from radopt.cli import main
from radopt.errors import InputError
from radopt.ocp import load_ocp, solve_ocp
from radopt.ocp.stagewise import build_stagewise
from radopt.ocp.transcription import build, time_guess_s
from radopt.spacecraft.loader import PROBLEMS_DIR

IDEAL = """
[problem]
name = "ideal_f"
actuator = "ideal"
objective = "{objective}"
{final}
[maneuver]
type = "slew"
axis = [0.3, 0.2, 1.0]
angle_deg = 60.0
[limits]
torque_max_Nm = [2e-5, 2e-5, 1e-5]
margin = 0.0
[grid]
intervals = 12
substeps = 2
method = "{method}"
[solver]
{solver}
[disturbances]
srp = false
"""


def ideal(tmp_path, method="multiple_shooting", solver="", objective="min_time", final=""):
    f = tmp_path / f"ideal_{method}_{objective}.toml"
    f.write_text(IDEAL.format(method=method, solver=solver, objective=objective, final=final))
    return load_ocp(f)


def _ipopt_T(tr) -> float:
    tr.opti.solver("ipopt", {"expand": True, "print_time": False}, {"print_level": 0, "tol": 1e-10})
    return float(tr.opti.solve().value(tr.T))


@pytest.mark.parametrize("method", ["multiple_shooting", "collocation"])
def test_the_stagewise_nlp_is_the_same_nlp(tmp_path, method):
    """IPOPT on both orderings: the same minimum time to 1e-8 relative (an ordering that
    dropped, doubled or moved a constraint to the wrong node would move the optimum)."""
    p = ideal(tmp_path, method)
    Tg = time_guess_s(p)
    a = _ipopt_T(build(p, Tg))
    b = _ipopt_T(build_stagewise(p, Tg))
    assert b == pytest.approx(a, rel=1e-8)
    tr_a, tr_b = build(p, Tg), build_stagewise(p, Tg)
    N = p.grid.intervals
    assert tr_b.opti.nx == tr_a.opti.nx + N  # the final time carried at every node
    assert tr_b.opti.ng == tr_a.opti.ng + N  # and its N gap rows tz_{k+1} = tz_k


@pytest.mark.slow
def test_the_stagewise_nlp_is_the_same_nlp_on_the_thermal_model():
    """The thermal path rows (dT, power, Kn at every sub-step), the quiescent end and the
    min_energy objective in both orderings: IPOPT's optimal objective equal to 1e-8."""
    p = _thermal(4).with_(objective="min_energy", final_time_s=400.0)
    Tg = time_guess_s(p)
    vals = []
    for make in (build, build_stagewise):
        tr = make(p, Tg)
        tr.opti.solver(
            "ipopt",
            {"expand": True, "print_time": False},
            {"print_level": 0, "tol": 1e-10, "bound_relax_factor": 0.0},
        )
        vals.append(float(tr.opti.solve().value(tr.opti.f)))
    assert vals[1] == pytest.approx(vals[0], rel=1e-8)


@pytest.mark.parametrize("method", ["multiple_shooting", "collocation"])
def test_fatrop_reaches_ipopts_minimum_time(tmp_path, method):
    p = ideal(tmp_path, method)
    ip = solve_ocp(p)
    seen = []
    fa = solve_ocp(p.with_(nlp="fatrop"), progress=seen.append)
    assert ip.outcome == fa.outcome == "solved"
    assert (ip.nlp, fa.nlp) == ("ipopt", "fatrop")
    assert fa.final_time_s == pytest.approx(ip.final_time_s, rel=1e-6)
    assert fa.resim.max_violation_rel <= 1e-6
    assert fa.resim.final_attitude_error_arcsec < 5.0
    assert fa.to_dict()["nlp"] == "fatrop" and fa.to_dict()["derivatives"] == "expanded"
    # Fatrop calls no iteration callback: one progress report per solve, at its end
    assert len(seen) == 1 and seen[0].iteration == fa.iterations
    assert seen[0].final_time_s == pytest.approx(fa.final_time_s, rel=1e-12)


def _thermal(intervals: int = 6):
    """slew_90deg on a coarse grid (6 intervals of 1 RK4 step): Fatrop's set-up (CasADi's
    expansion of every stage) grows with the grid, ~6 s a phase here."""
    return load_ocp(PROBLEMS_DIR / "slew_90deg.toml").with_(intervals=intervals, substeps=1)


def _energy_and_peak(res) -> tuple[float, float]:
    """Electrical energy (J, trapezoid) and peak power (W) of the re-simulated plan: the two
    fixed-time objectives, measured on the plant, not read from either solver."""
    tr = res.resim.trajectory
    pw = np.asarray(tr.outputs["power_W"]).ravel()
    return float(np.trapezoid(pw, tr.t_s)), float(pw.max())


@pytest.mark.slow
@pytest.mark.parametrize("objective", ["min_energy"])
def test_fatrop_and_ipopt_agree_on_the_fixed_time_objectives(objective):
    """Fixed final time (400 s, 4 intervals): both solvers solve it, and the objective
    measured on the plant (the energy; the peak power for min_peak_power) agrees to 1e-4.
    ~17-25 s: Fatrop evaluates the expanded NLP in CasADi's virtual machine and takes several
    times IPOPT's iterations."""
    p = _thermal(4).with_(objective=objective, final_time_s=400.0)
    ip = solve_ocp(p, diagnose=False)
    fa = solve_ocp(p.with_(nlp="fatrop"), diagnose=False)
    assert ip.outcome == fa.outcome == "solved", (ip.solver_status, fa.solver_status)
    assert fa.resim.max_violation_rel <= 1e-6
    e_i, pk_i = _energy_and_peak(ip)
    e_f, pk_f = _energy_and_peak(fa)
    if objective == "min_energy":
        assert e_f == pytest.approx(e_i, rel=1e-4)
    else:
        assert pk_f == pytest.approx(pk_i, rel=1e-4)


@pytest.mark.slow
def test_fatrop_on_the_thermal_slew_matches_ipopt():
    """slew_90deg (6 intervals): both phases (net torque, then quiescent), both starts.

    The coarse grid is re-simulated as coarse (255 arcsec, 0.79 % over a limit between nodes
    for IPOPT's plan too): the two plans are compared with each other on the plant. Fatrop
    stops on flag 1 in the quiescent phase (feasible to 7e-14, kept as inaccurate). ~40 s:
    Fatrop takes ~1370 iterations over the four solves (IPOPT 100) and CasADi expands every
    stage for it, which is why this is the coarsest grid that has both phases."""
    p = _thermal()
    ip = solve_ocp(p)
    fa = solve_ocp(p.with_(nlp="fatrop"))
    assert ip.outcome == fa.outcome == "solved", fa.solver_status
    assert fa.final_time_s == pytest.approx(ip.final_time_s, rel=1e-6)
    assert fa.resim.max_violation_rel == pytest.approx(ip.resim.max_violation_rel, rel=1e-2)
    assert fa.resim.final_attitude_error_arcsec == pytest.approx(
        ip.resim.final_attitude_error_arcsec, rel=1e-3
    )


def test_ipopt_only_settings_with_fatrop_are_errors(tmp_path):
    with pytest.raises(InputError, match=r"solver\.mu_init: an IPOPT option, but solver\.nlp"):
        ideal(tmp_path, solver='nlp = "fatrop"\nmu_init = 0.1')
    with pytest.raises(InputError, match=r"solver\.max_wall_time_s: .*Fatrop has none"):
        ideal(tmp_path, solver='nlp = "fatrop"\nmax_wall_time_s = 10.0')
    with pytest.raises(InputError, match=r"solver\.compiled: false selects IPOPT's"):
        ideal(tmp_path, solver='nlp = "fatrop"\ncompiled = false')
    with pytest.raises(InputError, match=r"solver\.file_print_level: 8 sets ipopt\.log"):
        ideal(tmp_path, solver='nlp = "fatrop"\nfile_print_level = 8')
    with pytest.raises(InputError, match=r"solver\.nlp"):
        ideal(tmp_path, solver='nlp = "snopt"')


def test_cli_nlp_flag_reaches_the_summary(tmp_path, capsys):
    p = ideal(tmp_path)
    f = tmp_path / "ideal_multiple_shooting_min_time.toml"
    assert main(["solve", str(f), "--nlp", "fatrop", "--out", str(tmp_path / "o"), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["nlp"] == "fatrop"
    s = json.loads((tmp_path / "o" / "summary.json").read_text())
    assert s["nlp"] == "fatrop" and s["final_time_s"] == d["final_time_s"]
    assert d["final_time_s"] == pytest.approx(solve_ocp(p).final_time_s, rel=1e-6)
    for flags in (["--time-limit", "5"], ["--uncompiled"]):
        code = main(["solve", str(f), "--nlp", "fatrop", *flags, "--out", str(tmp_path / "x")])
        err = capsys.readouterr().err
        assert code == 2 and f"radopt: error: {flags[0]}: IPOPT's" in err, err


def test_fatrop_on_the_eigenaxis_matches_ipopt(tmp_path):
    """The eigenaxis rows sit at nodes 1..N-1 in both orderings: the same constrained time."""
    p = ideal(tmp_path).with_(eigenaxis=True)
    ip = solve_ocp(p, diagnose=False)
    fa = solve_ocp(p.with_(nlp="fatrop"), diagnose=False)
    assert ip.outcome == fa.outcome == "solved"
    assert fa.final_time_s == pytest.approx(ip.final_time_s, rel=1e-6)
    free = solve_ocp(ideal(tmp_path), diagnose=False)
    assert fa.final_time_s > free.final_time_s * (1 + 1e-4)  # the constraint binds


def test_fatrop_at_its_iteration_cap_is_not_converged(tmp_path):
    """Flag 1 is both the cap and a failed line search: at max_iter it is not_converged (as
    IPOPT's Maximum_Iterations_Exceeded), never kept as an inaccurate solution."""
    p = ideal(tmp_path, solver='nlp = "fatrop"\nmax_iter = 3')
    res = solve_ocp(p, diagnose=False)
    assert res.status.value == "not_converged" and res.outcome == "failed"
    assert res.solver_status == "Fatrop stopped at max_iter = 3 (flag 1)"
