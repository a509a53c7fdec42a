"""Trajectory optimisation of slews and spin-ups on the thermal model (CasADi + IPOPT)."""

from radopt.ocp.problem import OcpLimits, OcpProblem, load_ocp
from radopt.ocp.solve import OcpResult, resimulate, solve_ocp, write_outputs

__all__ = [
    "OcpLimits",
    "OcpProblem",
    "OcpResult",
    "load_ocp",
    "resimulate",
    "solve_ocp",
    "write_outputs",
]
