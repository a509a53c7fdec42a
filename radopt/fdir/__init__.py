"""Fault detection, isolation and recovery (FDIR): faults the plant has, found by the flight
software from its own measurements.

Plant side: ``Fault`` (a scenario's ``[[faults]]``) and ``PlantFaults``, the only reader of
the fault list, which changes the TED currents, the thermistor readings and the sensors.
Flight-software side: ``FaultFilter`` (vane temperatures plus each TED's current error) and
``FaultMonitor`` (tests with thresholds from a stated false-alarm probability, isolation to
the pair and the mode, recovery decisions). docs/fdir.md gives the tests and the numbers.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from radopt._lazy import lazy_exports

if TYPE_CHECKING:
    from radopt.fdir.fault_filter import FaultFilter
    from radopt.fdir.faults import FAULT_KINDS, Fault
    from radopt.fdir.injection import PlantFaults
    from radopt.fdir.monitor import FaultMonitor, thresholds
    from radopt.fdir.report import fdir_report
    from radopt.fdir.settings import FdirSettings

_EXPORTS = {
    "FaultFilter": "radopt.fdir.fault_filter",
    "FAULT_KINDS": "radopt.fdir.faults",
    "Fault": "radopt.fdir.faults",
    "PlantFaults": "radopt.fdir.injection",
    "FaultMonitor": "radopt.fdir.monitor",
    "thresholds": "radopt.fdir.monitor",
    "fdir_report": "radopt.fdir.report",
    "FdirSettings": "radopt.fdir.settings",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "FAULT_KINDS",
    "Fault",
    "FaultFilter",
    "FaultMonitor",
    "FdirSettings",
    "PlantFaults",
    "fdir_report",
    "thresholds",
]
