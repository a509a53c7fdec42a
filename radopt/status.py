"""One status vocabulary for every solve in radopt: allocation, OCP and MPC steps.

Each backend's native status is mapped onto `SolveStatus` by one function here (see
docs/status.md for the table). `usable` tells whether the returned point may be applied.
"""

from __future__ import annotations

import enum


class SolveStatus(enum.Enum):
    """Outcome of a solve, common to every solver and method."""

    OPTIMAL = "optimal"
    INACCURATE = "inaccurate"  # solved to a looser tolerance than asked
    SATURATED = "saturated"  # heuristic allocation hit limits: feasible, not optimal
    INFEASIBLE = "infeasible"  # the solver proved (or detected) infeasibility
    NOT_CONVERGED = "not_converged"  # iteration or time limit reached
    FAILED = "failed"  # anything else: numerical failure, exception, no point
    # aliases of the old vocabularies (same members)
    OK = "optimal"  # mpc.base.StepStatus.OK
    MAX_ITER = "not_converged"

    @property
    def usable(self) -> bool:
        """True if the returned point may be applied (optimal, inaccurate or saturated)."""
        return self in _USABLE

    def __str__(self) -> str:
        return self.value


_USABLE = frozenset({SolveStatus.OPTIMAL, SolveStatus.INACCURATE, SolveStatus.SATURATED})
_SEVERITY = (
    SolveStatus.OPTIMAL,
    SolveStatus.SATURATED,
    SolveStatus.INACCURATE,
    SolveStatus.NOT_CONVERGED,
    SolveStatus.INFEASIBLE,
    SolveStatus.FAILED,
)


def worst(*statuses: SolveStatus) -> SolveStatus:
    """The most severe of the given statuses (OPTIMAL if none)."""
    return max(statuses, key=_SEVERITY.index, default=SolveStatus.OPTIMAL)


def status_from_osqp(status: str) -> SolveStatus:
    """OSQP's `info.status` text ("solved", "solved inaccurate", ...)."""
    s = str(status).strip().lower()
    if s == "solved":
        return SolveStatus.OPTIMAL
    if s == "solved inaccurate":
        return SolveStatus.INACCURATE
    if "infeasible" in s:
        return SolveStatus.INFEASIBLE
    if "maximum iterations" in s or "time limit" in s:
        return SolveStatus.NOT_CONVERGED
    return SolveStatus.FAILED


def status_from_cvxpy(status: str | None) -> SolveStatus:
    """cvxpy's `Problem.status` ("optimal", "optimal_inaccurate", "infeasible", ...)."""
    s = str(status).lower()
    if s == "optimal":
        return SolveStatus.OPTIMAL
    if s == "optimal_inaccurate":
        return SolveStatus.INACCURATE
    if s.startswith("infeasible"):
        return SolveStatus.INFEASIBLE
    if s == "user_limit":
        return SolveStatus.NOT_CONVERGED
    return SolveStatus.FAILED  # unbounded*, solver_error, None


def status_from_clarabel(status) -> SolveStatus:
    """Clarabel's `solution.status` ("Solved", "AlmostSolved", "PrimalInfeasible", ...)."""
    s = str(status).split(".")[-1]
    if s == "Solved":
        return SolveStatus.OPTIMAL
    if s == "AlmostSolved":
        return SolveStatus.INACCURATE
    if "Infeasible" in s:
        return SolveStatus.INFEASIBLE
    if s.startswith("Max"):
        return SolveStatus.NOT_CONVERGED
    return SolveStatus.FAILED


def status_from_daqp(flag: int) -> SolveStatus:
    """DAQP's exit flag: 1 optimal, 2 soft optimal, -1 infeasible, -4 iteration limit."""
    flag = int(flag)
    if flag == 1:
        return SolveStatus.OPTIMAL
    if flag == 2:
        return SolveStatus.INACCURATE
    if flag == -1:
        return SolveStatus.INFEASIBLE
    if flag == -4:
        return SolveStatus.NOT_CONVERGED
    return SolveStatus.FAILED  # -2 cycling, -3 unbounded, -5 nonconvex, -6 overdetermined


def status_from_fatrop(stats: dict, max_iter: int) -> tuple[SolveStatus, str]:
    """Fatrop's outcome from CasADi's stats: (status, text for summary.json's solver_status).

    CasADi reports Fatrop's integer return flag (0 converged; 1 the iteration cap or a failed
    line search) and a unified word (SOLVER_RET_SUCCESS, _UNKNOWN, _EXCEPTION). Flag 1 with
    the iteration count at max_iter is the cap (not_converged, as IPOPT's
    Maximum_Iterations_Exceeded); a flag 1 before it is returned as failed here, and the
    caller may grade it further (radopt.ocp.solve keeps a feasible one as inaccurate)."""
    word = str(stats.get("unified_return_status", "SOLVER_RET_UNKNOWN"))
    flag = stats.get("return_status")
    its = int(stats.get("iter_count", 0))
    if stats.get("success") and word == "SOLVER_RET_SUCCESS":
        return SolveStatus.OPTIMAL, f"Fatrop converged (return flag {flag})"
    if flag == 1 and its >= max_iter:
        return SolveStatus.NOT_CONVERGED, f"Fatrop stopped at max_iter = {max_iter} (flag 1)"
    if flag == 1:
        return SolveStatus.FAILED, f"Fatrop stopped after {its} iterations, line search (flag 1)"
    return SolveStatus.FAILED, f"Fatrop {word.removeprefix('SOLVER_RET_').lower()} (flag {flag})"


def status_from_ipopt(return_status: str) -> SolveStatus:
    """IPOPT's `return_status` (CasADi stats) such as "Solve_Succeeded"."""
    s = str(return_status)
    if s == "Solve_Succeeded":
        return SolveStatus.OPTIMAL
    if s in ("Solved_To_Acceptable_Level", "Feasible_Point_Found"):
        return SolveStatus.INACCURATE
    if s == "Infeasible_Problem_Detected":
        return SolveStatus.INFEASIBLE
    if s.startswith("Maximum_"):
        return SolveStatus.NOT_CONVERGED
    return SolveStatus.FAILED
