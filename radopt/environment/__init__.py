"""The environment a spacecraft meets in orbit: the orbit, the Sun, the Earth's shadow, the
upper atmosphere and the geomagnetic field, sampled along a run (``build_timeline``).

Frames: ECI is the Earth-centred inertial frame of the run (mean equator and equinox; at the
accuracy of these models J2000, GCRF and SGP4's TEME are not told apart); ECEF turns from it
by the Earth rotation angle. SI inside. Models, sources and limits: docs/environment.md.
Names are imported on first use (the propagator loads SciPy).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from radopt._lazy import lazy_exports

if TYPE_CHECKING:
    from radopt.environment.settings import EnvironmentSettings, OrbitSettings
    from radopt.environment.timeline import EnvironmentTimeline, build_timeline, sample_times

_EXPORTS = {
    "EnvironmentSettings": "radopt.environment.settings",
    "OrbitSettings": "radopt.environment.settings",
    "EnvironmentTimeline": "radopt.environment.timeline",
    "build_timeline": "radopt.environment.timeline",
    "sample_times": "radopt.environment.timeline",
}

__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)

__all__ = [
    "EnvironmentSettings",
    "EnvironmentTimeline",
    "OrbitSettings",
    "build_timeline",
    "sample_times",
]
