"""The disturbance parameters along an orbit: the environment timeline as ModelParams.

From radopt.environment's samples at the step times: the Sun's direction and its pressure
(P_1AU / d^2 times the lit share of its disc), the nadir and the gravity-gradient gain
3 mu / r^3, the wind and its dynamic pressure C_D rho |v|^2 / 2, the geomagnetic field and
the residual dipole. Each torque is switched on or off by the scenario ([disturbances]).
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from functools import cached_property
from typing import Any

import numpy as np

from radopt.dynamics.params import ModelParams
from radopt.environment.timeline import EnvironmentTimeline

TORQUE_SOURCES = ("srp", "gravity_gradient", "aero", "magnetic")
"""The disturbance torques an orbit brings, as named in summary.json's environment block."""


@dataclass(frozen=True)
class OrbitDisturbances:
    """Which torques act and with what (SI): the timeline and the spacecraft's own terms."""

    timeline: EnvironmentTimeline
    srp: bool = True
    gravity_gradient: bool = True
    aero: bool = True
    magnetic: bool = True
    srp_pressure_1au_N_per_m2: float = 0.0
    drag_coefficient: float = 2.2
    residual_dipole_Am2: tuple[float, float, float] = (0.0, 0.0, 0.0)
    torque_const_Nm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    # the tables they were read from (a campaign reads its dispersed values back from them)
    orbit_settings: Any = field(default=None, compare=False, repr=False)
    environment_settings: Any = field(default=None, compare=False, repr=False)

    def params_at(self, base: ModelParams, t_s: float) -> ModelParams:
        """base with the environment of the sample at (or just before) t_s."""
        tl = self.timeline
        k = tl.index(t_s)
        srp = 0.0
        if self.srp:
            srp = (
                self.srp_pressure_1au_N_per_m2
                * float(tl.lit[k])
                / float(tl.sun_distance_au[k]) ** 2
            )
        wind = tl.wind_I_mps[k]
        speed = float(np.linalg.norm(wind))
        q_aero = 0.0
        if self.aero and tl.earth and speed > 0:
            q_aero = 0.5 * self.drag_coefficient * float(tl.density_kg_per_m3[k]) * speed**2
        return replace(
            base,
            sun_I=tl.sun_I[k],
            srp_pressure_N_per_m2=srp,
            nadir_I=tl.nadir_I(k),
            gravity_gradient_gain_per_s2=(
                tl.gravity_gradient_gain_per_s2(k) if self.gravity_gradient else 0.0
            ),
            torque_const_Nm=np.asarray(self.torque_const_Nm, float),
            wind_I=wind / speed if speed > 0 else np.array([1.0, 0.0, 0.0]),
            aero_pressure_N_per_m2=q_aero,
            magnetic_field_I_T=tl.field_I_T[k] if self.magnetic else np.zeros(3),
            residual_dipole_Am2=np.asarray(self.residual_dipole_Am2, float),
        )

    @cached_property
    def known(self) -> OrbitDisturbances:
        """as_known_to_the_model(), made once."""
        return self.as_known_to_the_model()

    def as_known_to_the_model(self) -> OrbitDisturbances:
        """What the flight software's copy of the models knows: the orbit, the Sun and the
        field (from its own ephemerides), the nominal density, no residual dipole (it is
        what the disturbance observer learns)."""
        tl = self.timeline
        scale = float(tl.settings.get("density_scale", 1.0)) or 1.0
        known = replace(tl, density_kg_per_m3=tl.density_kg_per_m3 / scale)
        return replace(self, timeline=known, residual_dipole_Am2=(0.0, 0.0, 0.0))
