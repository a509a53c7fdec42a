"""Parameters that may differ between the controller's model and the plant (model mismatch).

They travel as the vector p of the CasADi model f(x, u, p); ModelParams names each entry.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace

import numpy as np

from radopt.errors import InputError
from radopt.physics.constants import SOLAR_PRESSURE_1AU_N_PER_M2

FACES = ("+x", "-x", "+y", "-y", "+z", "-z")
"""The box's faces in the order of face_sink_offset_K (radopt.dynamics.disturbances.box_facets)."""


@dataclass(frozen=True)
class ModelParams:
    """Model parameters (SI). Scales are dimensionless multipliers on the nominal values.

    inertia_kgm2 (kg m^2; 3 principal values or a 3x3 array) is required and keyword-only:
    nothing assumes a particular spacecraft (AttitudeModel.nominal_params gives the file's).
    """

    force_gain: float = 1.0
    inertia_kgm2: np.ndarray = field(kw_only=True)
    alpha_scale: float = 1.0
    gap_conductance_scale: float = 1.0
    ted_conductance_scale: float = 1.0
    sink_temperature_K: float = 293.15
    sun_I: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    srp_pressure_N_per_m2: float = SOLAR_PRESSURE_1AU_N_PER_M2
    nadir_I: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -1.0]))
    gravity_gradient_gain_per_s2: float = 0.0
    torque_const_Nm: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # in orbit (radopt.environment): the wind the spacecraft meets (unit, inertial) and its
    # dynamic pressure 1/2 C_D rho |v|^2 (N/m^2); the geomagnetic field (T, inertial) and the
    # spacecraft's residual dipole (A m^2, body)
    wind_I: np.ndarray = field(default_factory=lambda: np.array([1.0, 0.0, 0.0]))
    aero_pressure_N_per_m2: float = 0.0
    magnetic_field_I_T: np.ndarray = field(default_factory=lambda: np.zeros(3))
    residual_dipole_Am2: np.ndarray = field(default_factory=lambda: np.zeros(3))
    # each actuator face's housing (sink) above sink_temperature_K, K, in FACES order (in
    # orbit: radopt.environment.housing)
    face_sink_offset_K: np.ndarray = field(default_factory=lambda: np.zeros(6))

    def __post_init__(self) -> None:
        J = np.asarray(self.inertia_kgm2, dtype=float)
        if J.shape == (3,):
            J = np.diag(J)
        if J.shape != (3, 3) or not np.all(np.isfinite(J)):
            raise InputError(
                f"model parameter inertia_kgm2 must be 3 principal values or a 3x3 array, "
                f"got {self.inertia_kgm2!r}"
            )
        object.__setattr__(self, "inertia_kgm2", J)
        for name in (
            "sun_I",
            "nadir_I",
            "torque_const_Nm",
            "wind_I",
            "magnetic_field_I_T",
            "residual_dipole_Am2",
            "face_sink_offset_K",
        ):
            object.__setattr__(self, name, np.asarray(getattr(self, name), dtype=float))
        for name in (
            "force_gain",
            "alpha_scale",
            "gap_conductance_scale",
            "ted_conductance_scale",
            "sink_temperature_K",
        ):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InputError(f"model parameter {name} must be > 0, got {v!r}")
        for name in ("sun_I", "wind_I"):
            s = np.linalg.norm(getattr(self, name))
            if not abs(s - 1.0) < 1e-6:
                raise InputError(f"model parameter {name} must be a unit vector (norm {s:.3g})")
        if not (np.isfinite(self.aero_pressure_N_per_m2) and self.aero_pressure_N_per_m2 >= 0):
            raise InputError(
                f"model parameter aero_pressure_N_per_m2 must be >= 0, got "
                f"{self.aero_pressure_N_per_m2!r}"
            )

    @staticmethod
    def size() -> int:
        """Length of the parameter vector."""
        return len(_template().to_vector())

    def to_vector(self) -> np.ndarray:
        """Flatten in field order (inertia row-major)."""
        parts = [
            np.atleast_1d(np.asarray(getattr(self, f.name), dtype=float)).ravel()
            for f in fields(self)
        ]
        return np.concatenate(parts)

    def with_(self, **kw) -> ModelParams:
        """Copy with some fields replaced."""
        return replace(self, **kw)


def _template() -> ModelParams:
    """Any valid ModelParams: the vector layout does not depend on the values."""
    return ModelParams(inertia_kgm2=np.eye(3))


def unpack(p) -> dict:
    """Slice a parameter vector (NumPy or CasADi) into named pieces, in field order."""
    out = {}
    k = 0
    template = _template()
    for f in fields(ModelParams):
        n = np.atleast_1d(np.asarray(getattr(template, f.name))).size
        out[f.name] = p[k] if n == 1 else p[k : k + n]
        k += n
    return out
