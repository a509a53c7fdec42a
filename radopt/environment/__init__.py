"""The environment a spacecraft meets in orbit: the orbit, the Sun, the Earth's shadow, the
upper atmosphere and the geomagnetic field, sampled along a run (``build_timeline``).

Frames: ECI is the Earth-centred inertial frame of the run, the mean equator and equinox of
date (SGP4's TEME to within the equation of the equinoxes, under 1.2 arcmin); ECEF turns from
it by GMST. SI inside. Models, sources and limits: docs/environment.md.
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
