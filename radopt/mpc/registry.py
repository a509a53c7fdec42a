"""The closed-loop controllers by name: the one list the CLI, the campaign, the bench, the
docs and `make_controller` read.

Each entry says what the controller is, which settings table of a scenario file it reads
(radopt.mpc.settings) and how it is built from a scenario. The builders import the
controller classes when called, so listing the controllers (the CLI's parser, a campaign
file's check) loads none of them.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from radopt.mpc.settings import NmpcSettings, PdSettings, TorqueSettings
from radopt.settings import Settings

if TYPE_CHECKING:
    from radopt.mpc.base import Controller
    from radopt.mpc.scenario import MpcScenario


@dataclass(frozen=True)
class ControllerEntry:
    """One controller: its name, what it is, the settings table it reads ([pd] is also
    every controller's last-resort backup), and its builder (scenario, the torque-level
    controllers' common keyword arguments) -> Controller."""

    name: str
    description: str
    settings: type[Settings]
    build: Callable[[MpcScenario, dict[str, Any]], Controller]


def _full(sc: MpcScenario, common: dict[str, Any]) -> Controller:
    from radopt.mpc.nmpc_structured import StructuredNMPC

    return StructuredNMPC(sc.model, sc.controller_params, sc.nmpc, control_dt_s=sc.dt_s)


def _full_variant(mode: str) -> Callable[[MpcScenario, dict[str, Any]], Controller]:
    def build(sc: MpcScenario, common: dict[str, Any]) -> Controller:
        from radopt.mpc.nmpc import FullNMPC

        return FullNMPC(sc.model, sc.controller_params, sc.nmpc, mode=mode, control_dt_s=sc.dt_s)

    return build


def _torque(sc: MpcScenario, common: dict[str, Any]) -> Controller:
    from radopt.mpc.torque_level import TorqueMPC

    return TorqueMPC(sc.model, sc.controller_params, sc.dt_s, **_fields(sc.torque), **common)


def _pd(sc: MpcScenario, common: dict[str, Any]) -> Controller:
    from radopt.mpc.torque_level import PDController

    return PDController(sc.model, sc.controller_params, sc.dt_s, **_fields(sc.pd), **common)


def _fields(settings: Settings) -> dict[str, Any]:
    return {f.name: getattr(settings, f.name) for f in dataclasses.fields(settings)}


REGISTRY: dict[str, ControllerEntry] = {
    e.name: e
    for e in (
        ControllerEntry(
            "full",
            "the thermal NMPC (RTI) on pair currents: stage-wise compiled derivatives and a "
            "structured QP",
            NmpcSettings,
            _full,
        ),
        ControllerEntry(
            "full-dense",
            "the same NLP and RTI through one dense Jacobian and the condensed QP (the "
            "reference route)",
            NmpcSettings,
            _full_variant("rti"),
        ),
        ControllerEntry(
            "full-ipopt",
            "the same NLP solved by IPOPT to convergence every step (the slow reference)",
            NmpcSettings,
            _full_variant("ipopt"),
        ),
        ControllerEntry(
            "torque",
            "torque-level MPC on a first-order model of the dT loop, through the allocator",
            TorqueSettings,
            _torque,
        ),
        ControllerEntry(
            "pd",
            "quaternion PD through the allocator (also every controller's last-resort backup)",
            PdSettings,
            _pd,
        ),
    )
}
"""Every controller a scenario can be flown with, by name (docs/mpc.md)."""

CONTROLLERS = tuple(REGISTRY)
"""The controllers' names, in the registry's order."""
COMPARED_CONTROLLERS = ("full", "torque", "pd")
"""The ones `compare-controllers` flies unless told otherwise (full-ipopt is the slow reference)."""


def readers_of(table: str) -> tuple[str, ...]:
    """The controllers that read a settings table ("nmpc", "torque", "pd"): [pd] is every
    controller's, the PD being everyone's last-resort backup."""
    if table == PdSettings.TABLE:
        return CONTROLLERS
    return tuple(e.name for e in REGISTRY.values() if e.settings.TABLE == table)
