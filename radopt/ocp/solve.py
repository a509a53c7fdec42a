"""Solve an OCP with IPOPT, re-simulate the plan on the plant, diagnose infeasibility."""

from __future__ import annotations

import json
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from radopt.dynamics.plant import Plant
from radopt.dynamics.quaternion import attitude_error_small_rad
from radopt.ocp.problem import OcpProblem, check_problem
from radopt.ocp.transcription import Transcription, build, time_guess_s

ARCSEC_PER_RAD = 180 / np.pi * 3600

IPOPT_DEFAULTS = {
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "max_iter": 1000,
    "print_level": 0,
    "sb": "yes",
    # physical limits are tiny in SI; scaled variables plus no bound relaxation keep them hard
    "bound_relax_factor": 0.0,
    "mu_strategy": "adaptive",
}


@dataclass
class OcpResult:
    """Outcome of `solve_ocp` (SI units; arc-seconds only in the resim summary)."""

    name: str
    status: str
    objective: str
    final_time_s: float
    solve_time_s: float
    iterations: int
    t_s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    resim: dict
    diagnosis: list[str] = field(default_factory=list)
    eigenaxis: dict | None = None
    solver_status: str = ""

    def to_dict(self) -> dict:
        """JSON-ready summary (keys are a public interface)."""
        d = {
            "name": self.name,
            "status": self.status,
            "objective": self.objective,
            "final_time_s": self.final_time_s,
            "solve_time_s": self.solve_time_s,
            "iterations": self.iterations,
            "solver_status": self.solver_status,
            "resim": self.resim,
            "diagnosis": self.diagnosis,
        }
        if self.eigenaxis is not None:
            d["eigenaxis"] = self.eigenaxis
        return d


def _ipopt_options(p: OcpProblem, log_file: Path | None) -> dict:
    opts = dict(IPOPT_DEFAULTS)
    opts.update({k: v for k, v in p.solver_options.items()})
    if log_file is not None:
        opts["output_file"] = str(log_file)
        opts["file_print_level"] = 5
    return opts


def _run(p: OcpProblem, tr: Transcription, log_file: Path | None):
    tr.opti.solver(
        "ipopt", {"print_time": False, "error_on_fail": False}, _ipopt_options(p, log_file)
    )
    t0 = time.perf_counter()
    try:
        sol = tr.opti.solve()
    except RuntimeError:  # IPOPT failed: opti.stats() and opti.debug say how
        sol = None
    wall = time.perf_counter() - t0
    stats = tr.opti.stats()
    return sol, wall, stats


def solve_ocp(
    p: OcpProblem,
    *,
    eigenaxis: bool | None = None,
    log_file: Path | None = None,
    diagnose: bool = True,
) -> OcpResult:
    """Solve p; re-simulate the optimal currents on the plant; diagnose if it fails."""
    check_problem(p)
    eig = p.eigenaxis if eigenaxis is None else eigenaxis
    T_guess = p.final_time_s or time_guess_s(p)
    tr = build(p, T_guess, eigenaxis=eig)
    sol, wall, stats = _run(p, tr, log_file)
    ok = sol is not None and bool(stats.get("success", False))
    status_txt = str(stats.get("return_status", ""))
    iters = int(stats.get("iter_count", 0))
    val = sol.value if ok else tr.opti.debug.value
    T = float(val(tr.T))
    X = np.asarray(val(tr.X)).T
    U = np.asarray(val(tr.U)).T.reshape(p.intervals, p.model.nu)
    t = np.linspace(0.0, T, p.intervals + 1)
    res = OcpResult(
        p.name,
        "solved" if ok else "failed",
        p.objective,
        T,
        wall,
        iters,
        t,
        X,
        U,
        resim={},
        solver_status=status_txt,
    )
    if ok:
        res.resim = resimulate(p, T, U)
    elif diagnose:
        res.status = "infeasible" if "Infeasible" in status_txt else "failed"
        res.diagnosis = diagnose_limits(p, T_guess)
        res.resim = {
            "final_attitude_error_arcsec": None,
            "final_rate_error_radps": None,
            "max_violation_rel": None,
        }
    return res


def resimulate(p: OcpProblem, T: float, U: np.ndarray) -> dict:
    """Fly the optimal command on the plant (CVODES) at resim_substeps per interval."""
    N, S = p.intervals, p.resim_substeps
    plant = Plant(p.model, p.params, dt_s=T / N / S, quadratures=True)
    Uf = np.repeat(U, S, axis=0)
    x0 = p.model.initial_state(p.q0, p.w0_radps, p.params.sink_temperature_K)
    traj = plant.simulate(x0, Uf)
    xf = traj.x[-1]
    lim = p.limits
    viol = {}
    if p.model.actuator == "thermal":
        y = traj.outputs
        viol["dT"] = float(np.abs(y["dT_K"]).max() / lim.dT_max_K - 1)
        viol["power"] = float(y["power_W"].max() / lim.power_max_W - 1)
        viol["current"] = float(np.abs(U).max() / lim.current_max_A - 1)
        kn = y["knudsen"]
        viol["knudsen"] = float(max(kn.max() / lim.knudsen[1] - 1, 1 - kn.min() / lim.knudsen[0]))
    else:
        viol["torque"] = float(np.max(np.abs(U) / lim.torque_max_Nm[None, :]) - 1)
    if p.maneuver == "slew":
        att = float(attitude_error_small_rad(xf[:4], p.q_target)[0] * ARCSEC_PER_RAD)
    else:
        att = None
    rate_err = float(np.linalg.norm(xf[4:7] - p.w_target_radps))
    worst = max(viol.values())
    out = {
        "final_attitude_error_arcsec": att,
        "final_rate_error_radps": rate_err,
        "max_violation_rel": max(0.0, worst),
        "margin_to_limits_rel": {k: -v for k, v in viol.items()},
        "final_rate_radps": xf[4:7].tolist(),
        "samples": int(len(traj.t_s)),
    }
    if p.maneuver == "spinup":
        w_t = np.linalg.norm(p.w_target_radps)
        out["final_rate_rel_error"] = float(np.linalg.norm(xf[4:7]) / w_t - 1)
    out["_trajectory"] = traj
    return out


def diagnose_limits(p: OcpProblem, T_guess: float) -> list[str]:
    """Solve the elastic problem (one relative slack per limit group) and name the binding ones.

    Each message says how much the limit would have to grow for the request to be feasible.
    """
    tr = build(p, T_guess, elastic=True)
    opts = dict(IPOPT_DEFAULTS)
    opts["max_iter"] = 3000
    tr.opti.solver("ipopt", {"print_time": False, "error_on_fail": False}, opts)
    try:
        value = tr.opti.solve().value
    except RuntimeError:
        value = tr.opti.debug.value
    msgs = []
    lim = p.limits
    names = {
        "dT": f"pair |dT| <= {lim.dT_max_K:g} K",
        "power": f"total TED power <= {lim.power_max_W:g} W",
        "current": f"TED current <= {lim.current_max_A:g} A",
        "knudsen": f"Knudsen band {lim.knudsen[0]:g}..{lim.knudsen[1]:g}",
        "time": f"final time <= {p.max_time_s:g} s",
        "torque": f"torque box {lim.torque_max_Nm.tolist()} N m",
    }
    for k, s in tr.slacks.items():
        v = float(value(s))
        if v > 1e-4:
            msgs.append(f"binding limit: {names.get(k, k)} (needs about {100 * v:.1f} % more)")
    if not msgs:
        msgs.append(
            "no single limit group explains the failure: the solver did not converge "
            "(try more intervals, a longer max_time_s, or another initial guess)"
        )
    if p.final_time_s is not None:
        msgs.append(f"the final time is fixed at {p.final_time_s:g} s; a longer time may help")
    return msgs


def write_outputs(p: OcpProblem, res: OcpResult, out_dir: str | Path) -> list[Path]:
    """summary.json, plan and re-simulation (npz, CSV) and plots in out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    summary = res.to_dict()
    summary["resim"] = {k: v for k, v in res.resim.items() if not k.startswith("_")}
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    paths.append(out / "summary.json")
    np.savez(out / "plan.npz", t_s=res.t_s, x=res.x, u=res.u)
    header = "t_s," + ",".join(f"u{i}" for i in range(res.u.shape[1]))
    np.savetxt(
        out / "plan_controls.csv",
        np.column_stack([res.t_s[:-1], res.u]),
        delimiter=",",
        header=header,
        comments="",
    )
    paths += [out / "plan.npz", out / "plan_controls.csv"]
    traj = res.resim.get("_trajectory")
    if traj is not None:
        traj.save_npz(out / "resim.npz")
        from radopt.dynamics.open_loop import write_trajectory_csv

        write_trajectory_csv(traj, p.model, out / "resim.csv")
        from radopt.ocp.plots import plot_ocp

        paths += plot_ocp(p, res, traj, out)
    return paths
