"""Closed loop: full thermal NMPC, torque-level MPC, PD baseline, the runner and its logs.

``load_scenario`` reads a scenario file, ``run_closed_loop`` flies it against the mismatched
plant. Names are imported on first use (the modules load CasADi and the allocators).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from radopt._lazy import lazy_exports

if TYPE_CHECKING:
    from radopt.mpc.base import Controller, Reference, StepResult, StepStatus
    from radopt.mpc.nmpc import FullNMPC
    from radopt.mpc.registry import CONTROLLERS, REGISTRY
    from radopt.mpc.runner import RunOutput, make_controller, run_closed_loop, summarize_log
    from radopt.mpc.scenario import MpcScenario, load_scenario
    from radopt.mpc.settings import NmpcSettings
    from radopt.mpc.torque_level import PDController, TorqueMPC

_EXPORTS = {
    "Controller": "radopt.mpc.base",
    "Reference": "radopt.mpc.base",
    "StepResult": "radopt.mpc.base",
    "StepStatus": "radopt.mpc.base",
    "FullNMPC": "radopt.mpc.nmpc",
    "NmpcSettings": "radopt.mpc.settings",
    "PDController": "radopt.mpc.torque_level",
    "TorqueMPC": "radopt.mpc.torque_level",
    "CONTROLLERS": "radopt.mpc.registry",
    "REGISTRY": "radopt.mpc.registry",
    "MpcScenario": "radopt.mpc.scenario",
    "load_scenario": "radopt.mpc.scenario",
    "RunOutput": "radopt.mpc.runner",
    "make_controller": "radopt.mpc.runner",
    "run_closed_loop": "radopt.mpc.runner",
    "summarize_log": "radopt.mpc.runner",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "CONTROLLERS",
    "Controller",
    "FullNMPC",
    "MpcScenario",
    "NmpcSettings",
    "PDController",
    "REGISTRY",
    "Reference",
    "RunOutput",
    "StepResult",
    "StepStatus",
    "TorqueMPC",
    "load_scenario",
    "make_controller",
    "run_closed_loop",
    "summarize_log",
]
