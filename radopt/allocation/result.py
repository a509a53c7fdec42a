"""Allocation result: one type for every method, able to check itself.

The fields a control loop needs (u_K, status, solve_time_us, ...) are set when the result is
made; the record's extras (achieved torque, objective, true and bound power, active sets,
attainability, violation) are computed on first read from the solve's own data, by the same
expressions the allocator used to evaluate eagerly, and kept. A closed-loop step that reads
only u_K and status never pays for them (the true steady power alone costs tens of us).
"""

from __future__ import annotations

from dataclasses import FrozenInstanceError
from typing import Any, Protocol

import numpy as np

from radopt.status import SolveStatus

Status = SolveStatus
"""The allocation methods' status: radopt's one status vocabulary (native codes mapped)."""

FIELDS = (
    "method",
    "status",
    "u_K",
    "torque_cmd_Nm",
    "torque_Nm",
    "objective",
    "power_W",
    "power_bound_W",
    "active_lower",
    "active_upper",
    "power_active",
    "iterations",
    "solve_time_us",
    "attainable",
    "max_violation_rel",
    "message",
    "solved_by",
)
"""Every field of a result, in order (constructor keywords, repr, equality, pickling)."""

EXTRAS = (
    "torque_Nm",
    "objective",
    "power_bound_W",
    "active_lower",
    "active_upper",
    "power_active",
    "attainable",
    "max_violation_rel",
)
"""The fields a deferred result computes together on the first read of any of them
(power_W, the true steady power, is computed on its own)."""


class Deferred(Protocol):
    """What a lazily made result computes its extras from (the allocator's solve data)."""

    def extras(self) -> dict[str, Any]:
        """The EXTRAS fields, by name."""

    def power_W(self) -> float:
        """The true steady-state power of the allocation, W."""


class _Extra:
    """A field computed on first read from the result's deferred data, then stored."""

    __slots__ = ("name",)

    def __init__(self, name: str) -> None:
        self.name = name

    def __get__(self, obj, cls=None):
        if obj is None:
            return self
        d = obj.__dict__
        if self.name == "power_W":
            d["power_W"] = float(d["_deferred"].power_W())
        else:
            d.update(d["_deferred"].extras())
        return d[self.name]


class AllocationResult:
    """Outcome of one allocation (SI units; u in K, torques in N m, power in W).

    Frozen. Made eagerly with every field as a keyword (as a dataclass), or by an allocator
    through ``deferred`` with the extras computed on first read; both read the same.
    ``message`` says why a solve failed (the exception or the native status), or which
    backend solved it after the method itself did not converge; else it is empty.
    ``solved_by`` names the method that produced u_K (the method itself, or its fallback).
    """

    method: str
    status: Status
    u_K: np.ndarray
    torque_cmd_Nm: np.ndarray
    iterations: int
    solve_time_us: float
    message: str
    solved_by: str
    torque_Nm: np.ndarray = _Extra("torque_Nm")  # type: ignore[assignment]
    objective: float = _Extra("objective")  # type: ignore[assignment]
    power_W: float = _Extra("power_W")  # type: ignore[assignment]
    power_bound_W: float = _Extra("power_bound_W")  # type: ignore[assignment]
    active_lower: tuple[int, ...] = _Extra("active_lower")  # type: ignore[assignment]
    active_upper: tuple[int, ...] = _Extra("active_upper")  # type: ignore[assignment]
    power_active: bool = _Extra("power_active")  # type: ignore[assignment]
    attainable: bool = _Extra("attainable")  # type: ignore[assignment]
    max_violation_rel: float = _Extra("max_violation_rel")  # type: ignore[assignment]

    def __init__(
        self,
        method: str,
        status: Status,
        u_K: np.ndarray,
        torque_cmd_Nm: np.ndarray,
        torque_Nm: np.ndarray,
        objective: float,
        power_W: float,
        power_bound_W: float,
        active_lower: tuple[int, ...],
        active_upper: tuple[int, ...],
        power_active: bool,
        iterations: int,
        solve_time_us: float,
        attainable: bool,
        max_violation_rel: float,
        message: str = "",
        solved_by: str = "",
    ) -> None:
        self.__dict__.update(
            method=method,
            status=status,
            u_K=u_K,
            torque_cmd_Nm=torque_cmd_Nm,
            torque_Nm=torque_Nm,
            objective=objective,
            power_W=power_W,
            power_bound_W=power_bound_W,
            active_lower=active_lower,
            active_upper=active_upper,
            power_active=power_active,
            iterations=iterations,
            solve_time_us=solve_time_us,
            attainable=attainable,
            max_violation_rel=max_violation_rel,
            message=message,
            solved_by=solved_by or method,
        )

    @classmethod
    def deferred(
        cls,
        data: Deferred,
        method: str,
        status: Status,
        u_K: np.ndarray,
        torque_cmd_Nm: np.ndarray,
        iterations: int,
        solve_time_us: float,
        message: str = "",
        solved_by: str = "",
    ) -> AllocationResult:
        """A result whose extras (EXTRAS and power_W) data computes on first read."""
        obj = cls.__new__(cls)
        obj.__dict__.update(
            method=method,
            status=status,
            u_K=u_K,
            torque_cmd_Nm=torque_cmd_Nm,
            iterations=iterations,
            solve_time_us=solve_time_us,
            message=message,
            solved_by=solved_by or method,
            _deferred=data,
        )
        return obj

    def __setattr__(self, name, value):
        raise FrozenInstanceError(f"cannot assign to field {name!r}")

    def __delattr__(self, name):
        raise FrozenInstanceError(f"cannot delete field {name!r}")

    def _values(self) -> tuple:
        return tuple(getattr(self, f) for f in FIELDS)

    def __eq__(self, other):
        if other.__class__ is not self.__class__:
            return NotImplemented
        return self._values() == other._values()

    def __hash__(self):
        return hash(self._values())

    def __repr__(self) -> str:
        inner = ", ".join(f"{f}={getattr(self, f)!r}" for f in FIELDS)
        return f"{type(self).__name__}({inner})"

    def __reduce__(self):
        # pickled with every field computed (the deferred data holds the allocator)
        return (_rebuild, (type(self), self._values()))

    @property
    def torque_error_Nm(self) -> float:
        """|B u - tau|, N m."""
        return float(np.linalg.norm(self.torque_Nm - self.torque_cmd_Nm))

    @property
    def magnitude_lost(self) -> float:
        """1 - |B u| / |tau| projected on tau's direction (0 when met; 1 when nothing)."""
        t = np.linalg.norm(self.torque_cmd_Nm)
        if t == 0:
            return 0.0
        return float(1.0 - self.torque_Nm @ self.torque_cmd_Nm / t**2)

    @property
    def direction_error_rad(self) -> float | None:
        """Angle between achieved and commanded torque, rad; None (undefined) if either is 0."""
        a, b = np.linalg.norm(self.torque_Nm), np.linalg.norm(self.torque_cmd_Nm)
        if a == 0 or b == 0:
            return None
        return float(np.arccos(np.clip(self.torque_Nm @ self.torque_cmd_Nm / (a * b), -1, 1)))

    @property
    def ok(self) -> bool:
        """True if u_K may be applied (optimal, inaccurate or saturated)."""
        return self.status.usable

    def to_dict(self) -> dict:
        """JSON-ready dictionary (keys are a public interface)."""
        return {
            "method": self.method,
            "status": self.status.value,
            "u_K": self.u_K.tolist(),
            "torque_Nm": self.torque_Nm.tolist(),
            "torque_cmd_Nm": self.torque_cmd_Nm.tolist(),
            "torque_error_Nm": self.torque_error_Nm,
            "power_W": self.power_W,
            "power_bound_W": self.power_bound_W,
            "attainable": self.attainable,
            "magnitude_lost": self.magnitude_lost,
            "direction_error_rad": self.direction_error_rad,
            "active_lower": list(self.active_lower),
            "active_upper": list(self.active_upper),
            "power_active": self.power_active,
            "objective": self.objective,
            "iterations": self.iterations,
            "solve_time_us": self.solve_time_us,
            "max_violation_rel": self.max_violation_rel,
            "message": self.message,
            "solved_by": self.solved_by,
        }


def _rebuild(cls, values):
    return cls(**dict(zip(FIELDS, values, strict=True)))
