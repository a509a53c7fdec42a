"""Solve an OCP with IPOPT, re-simulate the plan on the plant, diagnose infeasibility."""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from radopt.dynamics.open_loop import write_trajectory_csv
from radopt.dynamics.plant import Plant, Trajectory
from radopt.dynamics.quaternion import attitude_error_small_rad, quat_from_axis_angle, quat_multiply
from radopt.errors import PlantError
from radopt.jsonio import write_json
from radopt.ocp.feasibility import (
    is_null_maneuver,
    time_budget_message,
    time_budget_note,
    time_lower_bound,
)
from radopt.ocp.problem import OcpProblem
from radopt.ocp.progress import SolveProgress, attach_progress, constraint_violation
from radopt.ocp.stagewise import build_stagewise
from radopt.ocp.structured import (
    IntervalDerivatives,
    interval_derivatives,
    nlp_derivative_functions,
)
from radopt.ocp.transcription import (
    Transcription,
    build,
    off_eigenaxis_rad,
    perpendicular_axes,
    symmetry_breaking_guess,
    time_guess_s,
)
from radopt.provenance import provenance
from radopt.scenario import file_limits_report
from radopt.signals import InterruptGuard
from radopt.status import SolveStatus, status_from_fatrop, status_from_ipopt

ARCSEC_PER_RAD = 180 / np.pi * 3600

IPOPT_DEFAULTS: dict[str, Any] = {
    "tol": 1e-8,
    "acceptable_tol": 1e-6,
    "print_level": 0,  # never IPOPT's terminal output (it would corrupt --json)
    "sb": "yes",
    # physical limits are tiny in SI; scaled variables plus no bound relaxation keep them hard
    "bound_relax_factor": 0.0,
    "mu_strategy": "adaptive",
}


def summary_status(status: SolveStatus) -> str:
    """The word summary.json's "status" uses (an interface; see docs/status.md).

    solved (OPTIMAL or INACCURATE: IPOPT's acceptable level), infeasible, failed (the rest).
    """
    if status.usable:
        return "solved"
    return "infeasible" if status is SolveStatus.INFEASIBLE else "failed"


@dataclass(frozen=True)
class Resimulation:
    """The optimal plan flown on the plant (CVODES); all None when there was no plan to fly.

    Errors against the target (attitude in arcsec, rates in rad/s), the worst excess over any
    limit as a fraction of it (0 when all hold) and the margin left on each limit group; then
    a coast of post_coast_s seconds with the currents off (coast_after): the largest attitude
    drift over it (arcsec) and the largest rate error against the target rate (rad/s).
    """

    final_attitude_error_arcsec: float | None = None  # slews only
    final_rate_error_radps: float | None = None
    max_violation_rel: float | None = None
    margin_to_limits_rel: dict[str, float] | None = None
    final_rate_radps: list[float] | None = None
    samples: int | None = None
    final_rate_rel_error: float | None = None  # spin-ups only: |w_f| / |w_target| - 1
    post_coast_s: float | None = None  # length of the coast flown after the final time, s
    post_coast_drift_arcsec: float | None = None
    post_coast_rate_radps: float | None = None
    trajectory: Trajectory | None = None
    coast: Trajectory | None = None  # the coast (currents off) after the final time

    def to_dict(self) -> dict:
        """JSON-ready, with summary.json's "resim" keys (an interface); no trajectory."""
        d: dict[str, Any] = {
            "final_attitude_error_arcsec": self.final_attitude_error_arcsec,
            "final_rate_error_radps": self.final_rate_error_radps,
            "max_violation_rel": self.max_violation_rel,
        }
        if self.trajectory is None:
            return d
        d["margin_to_limits_rel"] = self.margin_to_limits_rel
        d["final_rate_radps"] = self.final_rate_radps
        d["samples"] = self.samples
        if self.final_rate_rel_error is not None:
            d["final_rate_rel_error"] = self.final_rate_rel_error
        d["post_coast_s"] = self.post_coast_s
        d["post_coast_drift_arcsec"] = self.post_coast_drift_arcsec
        d["post_coast_rate_radps"] = self.post_coast_rate_radps
        return d


@dataclass(frozen=True)
class EigenaxisComparison:
    """The same problem with the attitude held on the eigenaxis, beside the free optimum."""

    status: SolveStatus
    final_time_s: float
    solve_time_s: float
    time_ratio_eigenaxis_over_free: float

    def to_dict(self) -> dict:
        """JSON-ready, with summary.json's "eigenaxis" keys (an interface)."""
        return {
            "status": summary_status(self.status),
            "final_time_s": self.final_time_s,
            "solve_time_s": self.solve_time_s,
            "time_ratio_eigenaxis_over_free": self.time_ratio_eigenaxis_over_free,
            "free_no_better_than_eigenaxis": self.free_no_better,
        }

    @property
    def free_no_better(self) -> bool:
        """The free plan is not faster than the eigenaxis one (NO_BETTER_THAN_EIGENAXIS)."""
        r = self.time_ratio_eigenaxis_over_free
        return bool(self.status.usable and r < 1 + NO_BETTER_THAN_EIGENAXIS)


@dataclass(frozen=True)
class OcpResult:
    """Outcome of `solve_ocp` (SI units; arc-seconds only in the re-simulation).

    t_s (N+1,), x (N+1, nx) and u (N, nu) are the plan; solver_status is IPOPT's own text.
    """

    name: str
    status: SolveStatus
    objective: str
    final_time_s: float
    solve_time_s: float
    iterations: int
    t_s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    resim: Resimulation
    diagnosis: tuple[str, ...] = ()
    eigenaxis: EigenaxisComparison | None = None
    solver_status: str = ""
    starts: tuple[dict, ...] = ()  # every IPOPT start (Start.to_dict), the kept one marked
    notes: tuple[str, ...] = ()  # e.g. the pre-check's tight-time-budget note
    derivatives: str = "casadi"  # "compiled", "interpreted" (structured, no compiler), "casadi"
    compile_time_s: float = 0.0  # code generation (+ C compiler unless cached) time, s
    nlp: str = "ipopt"  # the NLP solver that ran: "ipopt" or "fatrop" ([solver] nlp)

    @property
    def outcome(self) -> str:
        """summary.json's status word: solved, infeasible or failed (summary_status)."""
        return summary_status(self.status)

    def to_dict(self) -> dict:
        """JSON-ready summary (keys are a public interface); no final time: null."""
        d: dict[str, Any] = {
            "name": self.name,
            "status": self.outcome,
            "objective": self.objective,
            "final_time_s": self.final_time_s if np.isfinite(self.final_time_s) else None,
            "solve_time_s": self.solve_time_s,
            "iterations": self.iterations,
            "solver_status": self.solver_status,
            "resim": self.resim.to_dict(),
            "diagnosis": list(self.diagnosis),
        }
        if self.eigenaxis is not None:
            d["eigenaxis"] = self.eigenaxis.to_dict()
        if self.starts:
            d["starts"] = list(self.starts)
        d["notes"] = list(self.notes)
        d["derivatives"] = self.derivatives  # issue 13: which derivative route ran
        d["compile_time_s"] = self.compile_time_s
        d["nlp"] = self.nlp
        return d


FATROP_DEFAULTS: dict[str, Any] = {
    # 1e-7, not IPOPT's 1e-8: no acceptable level through CasADi, and near the optimum of the
    # thermal slews its dual infeasibility creeps (slew_90deg, 6 intervals: 1e-8 stopped on
    # flag 1 after 125 iterations, 1e-7 converged in 97 to 7e-7 of IPOPT's final time)
    "tol": 1e-7,
    "print_level": 0,  # never the terminal (it would corrupt --json); Fatrop writes no log file
}


FATROP_FEASIBLE_TOL = 1e-8
"""Largest scaled constraint violation at which a Fatrop stop on flag 1 counts as inaccurate
(usable) rather than failed; IPOPT's own constr_viol_tol is 1e-4 (its rows are O(1) here)."""


def _fatrop_options(p: OcpProblem) -> dict:
    """Fatrop's options (as "fatrop.<name>"): the defaults and [solver] max_iter."""
    opts = {**FATROP_DEFAULTS, "max_iter": p.solver.max_iter}
    return {f"fatrop.{k}": v for k, v in opts.items()}


def _ipopt_options(p: OcpProblem, log_file: Path | None) -> dict:
    opts = dict(IPOPT_DEFAULTS)
    opts.update(p.solver.options)  # [solver]: max_iter, file_print_level, ... (SolverSettings)
    if p.solver.max_wall_time_s is not None:
        opts["max_wall_time"] = float(p.solver.max_wall_time_s)
    if log_file is not None:
        opts["output_file"] = str(log_file)
    return opts


def _run(
    p: OcpProblem,
    tr: Transcription,
    log_file: Path | None,
    *,
    stage: str = "solve",
    progress: Callable[[SolveProgress], None] | None = None,
    derivs: IntervalDerivatives | None = None,
):
    opts: dict[str, Any] = {"print_time": False, "error_on_fail": False}
    structured = False
    if p.solver.nlp == "fatrop":  # the stage-wise NLP (build_stagewise), SX-expanded
        opts.update({"structure_detection": "auto", "expand": True, **_fatrop_options(p)})
        tr.opti.solver("fatrop", opts)
    else:
        if derivs is not None:  # the structured (compiled) Jacobian and Hessian of the same NLP
            try:
                opts.update(nlp_derivative_functions(p, tr, derivs))
                structured = True
            except ValueError:  # an NLP whose structure they do not cover: CasADi's own
                pass
        tr.opti.solver("ipopt", opts, _ipopt_options(p, log_file))
    last_point = attach_progress(tr, stage, progress) if progress is not None else None
    t0 = time.perf_counter()
    error: Exception | None = None
    guard = InterruptGuard()  # IPOPT swallows Ctrl-C / SIGTERM: note them, raise them after
    with guard:
        try:
            sol = tr.opti.solve()
        except RuntimeError as exc:  # IPOPT failed: opti.stats() and opti.debug say how
            sol, error = None, exc
    wall = time.perf_counter() - t0
    try:
        stats = tr.opti.stats()
    except RuntimeError:  # IPOPT never started (the NLP was rejected before a solve)
        last = str(error).strip().splitlines()[-1] if str(error).strip() else "no detail"
        stats = {"return_status": "Not_Started", "success": False, "error": last.strip()}
    guard.reraise({"iterations": int(stats.get("iter_count", 0)), "solve_time_s": wall})
    if last_point is not None and p.solver.nlp == "fatrop":  # no callbacks: one report at the end
        last_point(int(stats.get("iter_count", 0)))
    return sol, wall, stats, structured


def _result_without_solve(
    p: OcpProblem, status: SolveStatus, T: float, why: str, solver_status: str
) -> OcpResult:
    """A result decided before IPOPT: a null manoeuvre (T = 0) or a time budget too short."""
    x0 = p.model.initial_state(p.q0, p.w0_radps, p.params.sink_temperature_K)
    lay = p.model.layout
    resim = Resimulation()
    if status.usable:  # nothing to fly: the initial state is the target
        att = None
        if p.maneuver == "slew":
            err = attitude_error_small_rad(lay.quaternion(x0), p.q_target)[0]
            att = float(err * ARCSEC_PER_RAD)
        resim = Resimulation(
            final_attitude_error_arcsec=att,
            final_rate_error_radps=float(np.linalg.norm(lay.rate_radps(x0) - p.w_target_radps)),
            max_violation_rel=0.0,
        )
    return OcpResult(
        p.name,
        status,
        p.objective,
        T,
        0.0,
        0,
        np.array([0.0]),
        x0[None, :],
        np.zeros((0, p.model.nu)),
        resim=resim,
        diagnosis=(why,),
        solver_status=solver_status,
    )


ON_EIGENAXIS_RAD = 1e-4
"""A free slew plan whose attitudes stay within this of the eigenaxis path (rad) lies on it."""


@dataclass
class Start:
    """One IPOPT solve of the NLP from one initial guess."""

    guess: str
    status: SolveStatus
    status_txt: str
    stats: dict
    wall: float
    iterations: int
    T: float
    X: np.ndarray  # empty when IPOPT did not start
    U: np.ndarray
    objective: float
    off_eigenaxis_rad: float
    structured: bool = False  # solved with the structured derivative functions

    @property
    def ok(self) -> bool:
        """A usable solution (optimal or IPOPT's acceptable level)."""
        return self.status.usable

    def to_dict(self) -> dict:
        """JSON-ready, summary.json's "starts" entries (an interface)."""
        return {
            "guess": self.guess,
            "status": summary_status(self.status),
            "solver_status": self.status_txt,
            "final_time_s": self.T if np.isfinite(self.T) else None,
            "objective": self.objective if np.isfinite(self.objective) else None,
            "iterations": self.iterations,
            "solve_time_s": self.wall,
            "off_eigenaxis_deg": float(np.degrees(self.off_eigenaxis_rad)),
        }


def _start_log(log_file: Path, k: int) -> Path:
    """IPOPT log of start k + 1 beside the first one's: ipopt.log -> ipopt_start2.log."""
    return log_file.with_name(f"{log_file.stem}_start{k + 1}{log_file.suffix}")


def _start(
    p: OcpProblem, tr: Transcription, log_file, guess: str, stage: str, progress, derivs=None
) -> Start:
    """Solve tr once and read its point (the last iterate when IPOPT failed)."""
    sol, wall, stats, structured = _run(
        p, tr, log_file, stage=stage, progress=progress, derivs=derivs
    )
    status_txt = str(stats.get("return_status", ""))
    kept_by_radopt = False  # a Fatrop stop graded inaccurate here (CasADi did not accept it)
    if p.solver.nlp == "fatrop" and status_txt != "Not_Started":
        status, status_txt = status_from_fatrop(stats, p.solver.max_iter)
        if status is SolveStatus.FAILED and stats.get("return_status") == 1:
            # CasADi's Fatrop interface takes no acceptable level (acceptable_tol is refused):
            # on the quiescent phase of the thermal slews its line search fails (flag 1, well
            # before max_iter) at a feasible point whose final time is within 4e-7 of IPOPT's
            # (slew_90deg, 6 intervals). A point feasible to FATROP_FEASIBLE_TOL is graded
            # inaccurate (usable, and re-simulated like every plan); the cap is not_converged.
            viol = constraint_violation(tr.opti)
            if viol <= FATROP_FEASIBLE_TOL:
                status, kept_by_radopt = SolveStatus.INACCURATE, True
                status_txt += f"; feasible to {viol:.1e}: kept as an inaccurate solution"
    else:
        status = status_from_ipopt(status_txt)
    if status.usable and not kept_by_radopt and (sol is None or not stats.get("success", False)):
        status = SolveStatus.FAILED  # CasADi did not accept the point
    nan = float("nan")
    if status_txt == "Not_Started":
        X0, U0 = np.zeros((0, p.model.nx)), np.zeros((0, p.model.nu))
        return Start(guess, status, status_txt, stats, wall, 0, nan, X0, U0, nan, nan, structured)
    val = sol.value if status.usable and sol is not None else tr.opti.debug.value
    T = float(val(tr.T))
    X = np.asarray(val(tr.X)).T
    U = np.asarray(val(tr.U)).T.reshape(p.grid.intervals, p.model.nu)
    off = off_eigenaxis_rad(p, X) if p.maneuver == "slew" else nan
    return Start(
        guess,
        status,
        status_txt,
        stats,
        wall,
        int(stats.get("iter_count", 0)),
        T,
        X,
        U,
        float(val(tr.opti.f)),
        off,
        structured,
    )


def _two_phase(p, T_guess, eig, t_min, guess, log_file, what, stage, progress, derivs) -> Start:
    """One start. The thermal actuator's is solved in two phases: first with only the net
    torque zero at the final instant (the old terminal condition, which IPOPT finds easily),
    then with every pair quiescent (dT = 0) from that point. Asked for directly, the quiescent
    spinup_4rpm wandered (T up to 1700 s, infeasibility 1e7 after 60 iterations); in two phases
    it takes 66 + 20 iterations. Phase 1's IPOPT log is <log stem>_phase1<suffix>."""
    make = build_stagewise if p.solver.nlp == "fatrop" else build
    if p.model.actuator != "thermal":
        tr = make(p, T_guess, eigenaxis=eig, t_min_s=t_min, guess=guess)
        return _start(p, tr, log_file, what, stage, progress, derivs)
    lf1 = (
        None if log_file is None else log_file.with_name(f"{log_file.stem}_phase1{log_file.suffix}")
    )
    tr = make(p, T_guess, eigenaxis=eig, t_min_s=t_min, guess=guess, quiescent=False)
    first = _start(p, tr, lf1, what, f"{stage}, phase 1 (net torque)", progress, derivs)
    if not first.ok:
        return first
    tr = make(p, first.T, eigenaxis=eig, t_min_s=t_min, guess=(first.X, first.U))
    second = _start(p, tr, log_file, what, f"{stage}, phase 2 (quiescent)", progress, derivs)
    return replace(
        second,
        wall=first.wall + second.wall,
        iterations=first.iterations + second.iterations,
        structured=first.structured and second.structured,
    )


def _best_start(starts: list[Start]) -> Start:
    """The usable start of the smallest objective (minimum time: the shortest), else the first."""
    usable = [s for s in starts if s.ok]
    return min(usable, key=lambda s: s.objective) if usable else starts[0]


def solve_ocp(
    p: OcpProblem,
    *,
    eigenaxis: bool | None = None,
    log_file: Path | None = None,
    diagnose: bool = True,
    progress: Callable[[SolveProgress], None] | None = None,
    compiled: bool | None = None,
) -> OcpResult:
    """Solve p; re-simulate the optimal currents on the plant; diagnose if it fails.

    A free slew is solved from a guess off the eigenaxis (symmetry_breaking_guess), and once
    more about the other perpendicular axis when that plan lies on the eigenaxis; the better
    is kept (OcpResult.starts). progress, if given, is called at every IPOPT iteration.
    compiled (default: the problem's [solver] compiled, true) evaluates the NLP's Jacobian and
    Hessian by compiled, structure-exploiting functions (radopt.ocp.structured); False keeps
    CasADi's own (the reference route). Same NLP, same optimum.
    """
    if is_null_maneuver(p):
        return _result_without_solve(
            p,
            SolveStatus.OPTIMAL,
            0.0,
            "null manoeuvre: the target attitude and rate are the initial ones; T = 0, "
            "nothing to fly",
            "not_needed: null manoeuvre",
        )
    bound = time_lower_bound(p)
    short = time_budget_message(p, bound)
    if short is not None:
        allowed = p.final_time_s if p.final_time_s is not None else p.max_time_s
        more = 100.0 * (bound.lower_s / allowed - 1.0) if bound is not None else float("inf")
        res = _result_without_solve(
            p, SolveStatus.INFEASIBLE, float("nan"), short, "not_attempted: time bound"
        )
        binding = f"binding limit: final time <= {allowed:g} s (needs at least {more:.4g} % more)"
        return replace(res, diagnosis=(short, binding))
    note = time_budget_note(p, bound)
    eig = p.eigenaxis if eigenaxis is None else eigenaxis
    T_guess = p.final_time_s or time_guess_s(p)
    t_min = None if bound is None else bound.lower_s
    free_slew = p.maneuver == "slew" and not eig
    axes = perpendicular_axes(p) if free_slew else ()
    fatrop = p.solver.nlp == "fatrop"
    if fatrop:  # the structured derivative functions are IPOPT's route (SX expanded here)
        derivs, deriv_note = None, ""
    else:
        derivs, deriv_note = _derivatives(p, p.solver.compiled if compiled is None else compiled)
    starts: list[Start] = []
    for k, axis in enumerate(axes or (None,)):
        # a free slew starts off the eigenaxis (its symmetric guess can be a stationary point);
        # a second start, about the other perpendicular axis, when the first ends on the
        # eigenaxis anyway: the better of the two is kept
        if k and not (starts[0].ok and starts[0].off_eigenaxis_rad < ON_EIGENAXIS_RAD):
            break
        guess = (
            None if axis is None else symmetry_breaking_guess(p, T_guess, p.grid.intervals, axis)
        )
        what = "eigenaxis" if axis is None else f"off-eigenaxis about {np.round(axis, 4).tolist()}"
        stage = ("eigenaxis" if eig else "solve") + (f", start {k + 1}" if axes else "")
        lf = log_file if (k == 0 or log_file is None) else _start_log(log_file, k)
        starts.append(_two_phase(p, T_guess, eig, t_min, guess, lf, what, stage, progress, derivs))
        if starts[0].status_txt == "Not_Started":
            return _result_without_solve(
                p,
                SolveStatus.FAILED,
                float("nan"),
                f"{'Fatrop' if fatrop else 'IPOPT'} did not start: {starts[0].stats['error']}",
                starts[0].status_txt,
            )
    best = _best_start(starts)
    status, status_txt, ok = best.status, best.status_txt, best.ok
    word, fell_back = _derivatives_word(derivs, starts)
    wall = sum(s.wall for s in starts)
    iters = sum(s.iterations for s in starts)
    T, X, U = best.T, best.X, best.U
    t = np.linspace(0.0, T, p.grid.intervals + 1)
    resim, resim_error = Resimulation(), None
    if ok:
        try:
            resim = resimulate(p, T, U)
        except PlantError as exc:  # the plan cannot be flown: never report it as solved
            status, ok, resim_error = SolveStatus.FAILED, False, str(exc)
    timed_out = status_txt in ("Maximum_WallTime_Exceeded", "Maximum_CpuTime_Exceeded")
    if resim_error is not None:
        diagnosis: tuple[str, ...] = (f"re-simulation on the plant failed: {resim_error}",)
    elif timed_out:
        limit = (
            p.solver.max_wall_time_s
            if p.solver.max_wall_time_s is not None
            else p.solver.options.get("max_wall_time")
        )
        diagnosis = (
            f"time limit reached (not_converged): IPOPT stopped after {wall:.3g} s (limit "
            f"{limit} s, [solver] max_wall_time_s or --time-limit) without converging; the last "
            "point is not a solution",
        )
    else:
        diagnosis = tuple(diagnose_limits(p, T_guess)) if (diagnose and not ok) else ()
    return OcpResult(
        p.name,
        status,
        p.objective,
        T,
        wall,
        iters,
        t,
        X,
        U,
        resim=resim,
        diagnosis=diagnosis,
        solver_status=status_txt,
        starts=tuple({**st.to_dict(), "kept": st is best} for st in starts) if axes else (),
        notes=tuple(n for n in (note, deriv_note, fell_back) if n),
        derivatives="expanded" if fatrop else word,
        compile_time_s=0.0 if derivs is None else derivs.compile_time_s,
        nlp=p.solver.nlp,
    )


def _derivatives(p: OcpProblem, compiled: bool) -> tuple[IntervalDerivatives | None, str]:
    """The structured derivative functions (None: CasADi's own) and a note when the compiled
    route could not be had (no compiler: the same functions interpreted)."""
    if not compiled:
        return None, ""
    d = interval_derivatives(p, compiled=True)
    if d.compiled:
        return d, ""
    return d, f"derivatives not compiled ({d.note}): structured functions interpreted (slower)"


def _derivatives_word(d: IntervalDerivatives | None, starts: list[Start]) -> tuple[str, str]:
    """summary.json's "derivatives" and, when the structured functions were asked for but did
    not cover the NLP (so CasADi's own ran), the note that says so."""
    if d is None:
        return "casadi", ""
    if not all(st.structured for st in starts):
        return "casadi", (
            "derivatives: the structured functions do not cover this NLP's form; "
            "CasADi's own derivatives were used"
        )
    return ("compiled" if d.compiled else "interpreted"), ""


NO_BETTER_THAN_EIGENAXIS = 1e-3
"""The free plan is "no better than the eigenaxis" when T_eigenaxis / T_free < 1 + this."""


def compare_eigenaxis(
    p: OcpProblem,
    res: OcpResult,
    log_file: Path | None = None,
    progress: Callable[[SolveProgress], None] | None = None,
) -> OcpResult:
    """res with the eigenaxis-constrained solve of the same slew beside it (not for T = 0).

    When the free plan is no faster than the eigenaxis one (ratio < 1 + NO_BETTER_THAN_EIGENAXIS)
    a note in the diagnosis says so: the free optimum may be a stationary point on the eigenaxis.
    """
    if not res.final_time_s > 0:
        return res  # a null manoeuvre: nothing to compare
    eig = solve_ocp(p, eigenaxis=True, log_file=log_file, diagnose=False, progress=progress)
    ratio = eig.final_time_s / res.final_time_s
    diagnosis = res.diagnosis
    if eig.status.usable and ratio < 1 + NO_BETTER_THAN_EIGENAXIS:
        diagnosis = (
            *diagnosis,
            f"eigenaxis comparison: the free plan ({res.final_time_s:.4g} s) is no better than "
            f"the eigenaxis manoeuvre ({eig.final_time_s:.4g} s, ratio {ratio:.4f}): it may be "
            "the eigenaxis stationary point rather than the optimum (try another initial guess "
            "or more intervals)",
        )
    return replace(
        res,
        eigenaxis=EigenaxisComparison(eig.status, eig.final_time_s, eig.solve_time_s, ratio),
        diagnosis=diagnosis,
    )


POST_COAST_S = 300.0
"""Coast flown after the final time with the currents off (zero torque for the ideal actuator),
s: a plan that really ends at rest (every pair's dT = 0) neither drifts nor changes its rate."""
POST_COAST_STEP_S = 5.0
"""Sample interval of that coast, s."""


def rotation_angle_rad(q: np.ndarray, q_ref: np.ndarray) -> np.ndarray:
    """Angle of the rotation from q_ref to q (sign-invariant, accurate at 0 and 180 deg), rad.

    2 atan2(|vec(q_ref* (x) q)|, |scalar(q_ref* (x) q)|); q and q_ref (..., 4), scalar first.
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    qr = np.broadcast_to(np.asarray(q_ref, dtype=float), q.shape)
    r0, rv = qr[:, 0], -qr[:, 1:]
    q0, qv = q[:, 0], q[:, 1:]
    vec = r0[:, None] * qv + q0[:, None] * rv + np.cross(rv, qv)
    sca = r0 * q0 - np.sum(rv * qv, axis=1)
    return 2.0 * np.arctan2(np.linalg.norm(vec, axis=1), np.abs(sca))


def coast_after(
    p: OcpProblem, plant: Plant, xf: np.ndarray, coast_s: float = POST_COAST_S
) -> tuple[Trajectory, float, float]:
    """Fly coast_s seconds from xf with the currents off; (coast, drift arcsec, rate rad/s).

    The drift is the largest rotation angle over the coast between the attitude flown and the
    one of a body turning at exactly the target rate from the attitude at the final time
    (q(T) (x) exp(w_target t); for a slew: q(T) itself), in arcsec; the rate is the largest
    |w(t) - w_target| over the coast, rad/s. Disturbance torques act during the coast.
    """

    lay = p.model.layout
    n = max(1, int(np.ceil(coast_s / POST_COAST_STEP_S)))
    h = coast_s / n
    X = np.empty((n + 1, xf.size))
    X[0] = xf
    u0 = np.zeros(p.model.nu)
    for j in range(n):
        X[j + 1], _ = plant.step(X[j], u0, dt_s=h)
    t = np.arange(n + 1) * h
    wt = np.asarray(p.w_target_radps, dtype=float)
    rate = float(np.linalg.norm(wt))
    q_end = lay.quaternion(xf)
    ref = np.array(
        [
            quat_multiply(q_end, quat_from_axis_angle(wt, rate * tk)) if rate > 0 else q_end
            for tk in t
        ]
    )
    drift = rotation_angle_rad(X[:, lay.q], ref) * ARCSEC_PER_RAD
    w_err = np.linalg.norm(X[:, lay.w] - wt[None, :], axis=1)
    coast = Trajectory(t, X, np.zeros((n, p.model.nu)))
    coast.outputs = plant.sample_outputs(X, coast.u)
    return coast, float(drift.max()), float(w_err.max())


def resimulate(
    p: OcpProblem, T: float, U: np.ndarray, coast_s: float = POST_COAST_S
) -> Resimulation:
    """Fly the optimal command on the plant (CVODES) at resim_substeps per interval, then
    coast_s seconds with the currents off (coast_after; 0: no coast)."""
    N, S = p.grid.intervals, p.grid.resim_substeps
    plant = Plant(p.model, p.params, dt_s=T / N / S, quadratures=True)
    Uf = np.repeat(U, S, axis=0)
    x0 = p.model.initial_state(p.q0, p.w0_radps, p.params.sink_temperature_K)
    traj = plant.simulate(x0, Uf)
    xf = traj.x[-1]
    lim = p.limits
    lay = p.model.layout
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
        att = float(attitude_error_small_rad(lay.quaternion(xf), p.q_target)[0] * ARCSEC_PER_RAD)
    else:
        att = None
    rate_err = float(np.linalg.norm(lay.rate_radps(xf) - p.w_target_radps))
    worst = max(viol.values())
    rel = None
    if p.maneuver == "spinup":
        w_t = np.linalg.norm(p.w_target_radps)
        rel = float(np.linalg.norm(lay.rate_radps(xf)) / w_t - 1)
    coast, drift, w_coast = None, None, None
    if coast_s > 0:
        coast, drift, w_coast = coast_after(p, plant, xf, coast_s)
    return Resimulation(
        final_attitude_error_arcsec=att,
        final_rate_error_radps=rate_err,
        max_violation_rel=max(0.0, worst),
        margin_to_limits_rel={k: -v for k, v in viol.items()},
        final_rate_radps=lay.rate_radps(xf).tolist(),
        samples=int(len(traj.t_s)),
        final_rate_rel_error=rel,
        post_coast_s=float(coast_s) if coast_s > 0 else None,
        post_coast_drift_arcsec=drift,
        post_coast_rate_radps=w_coast,
        trajectory=traj,
        coast=coast,
    )


def diagnose_limits(p: OcpProblem, T_guess: float) -> list[str]:
    """Solve the elastic problem (one relative slack per limit group) and name the binding ones.

    Each message says how much the limit would have to grow for the request to be feasible.
    """
    tr = build(p, T_guess, elastic=True)
    opts = dict(IPOPT_DEFAULTS)
    opts["max_iter"] = 3000
    if p.solver.max_wall_time_s is not None:
        opts["max_wall_time"] = float(p.solver.max_wall_time_s)
    tr.opti.solver("ipopt", {"print_time": False, "error_on_fail": False}, opts)
    guard = InterruptGuard()
    with guard:
        try:
            value = tr.opti.solve().value
        except RuntimeError:
            value = tr.opti.debug.value
    guard.reraise({"diagnosis": ["interrupted while the binding limits were diagnosed"]})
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


def summary_extras(prob: OcpProblem) -> dict:
    """summary.json's "limits" (in force, with where each came from) and "provenance" of an
    OCP (problem file over spacecraft file over the one default; docs/keys.md); empty for a
    problem built without a file (source "")."""

    if not prob.source:
        return {}
    path = prob.source

    L = prob.limits
    values: dict = {
        "dT_max_K": L.dT_max_K,
        "power_max_W": L.power_max_W,
        "current_max_A": L.current_max_A,
        "knudsen": list(L.knudsen),
        "margin": L.margin,
    }
    if prob.model.actuator == "ideal":
        values["torque_max_Nm"] = L.torque_max_Nm
    defaults = {
        "knudsen": "the transitional regime",
        "margin": "0.5 %",
        "torque_max_Nm": "the spacecraft's pure-axis authority at dT_max_K (radopt geometry)",
    }
    sc_file = prob.spacecraft.source or None
    return {
        "limits": file_limits_report(path, prob.spacecraft, values, defaults),
        "provenance": provenance([path, sc_file], None),
    }


def write_outputs(p: OcpProblem, res: OcpResult, out_dir: str | Path) -> list[Path]:
    """summary.json, plan and re-simulation (npz, CSV) and plots in out_dir."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    summary = {**res.to_dict(), **summary_extras(p)}
    write_json(out / "summary.json", summary)
    paths.append(out / "summary.json")
    np.savez(out / "plan.npz", t_s=res.t_s, x=res.x, u=res.u)
    # units in the names (t_s, I_03_A, ...; radopt.dynamics.layout), 9 significant digits;
    # the file is a schedule_csv an open-loop problem can fly
    header = ",".join(["t_s", *p.model.control_layout.column_names()])
    np.savetxt(
        out / "plan_controls.csv",
        np.column_stack([res.t_s[:-1], res.u]),
        delimiter=",",
        header=header,
        comments="",
        fmt="%.9g",
    )
    paths += [out / "plan.npz", out / "plan_controls.csv"]
    traj = res.resim.trajectory
    if traj is not None:
        traj.save_npz(out / "resim.npz")

        write_trajectory_csv(traj, p.model, out / "resim.csv")
        from radopt.ocp.plots import plot_ocp

        paths += plot_ocp(p, res, traj, out)
    return paths
