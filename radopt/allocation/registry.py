"""Allocation methods by name: a registry filled from what imports."""

from __future__ import annotations

from collections.abc import Callable
from functools import partial

from radopt.allocation.active_set import ActiveSetAllocator
from radopt.allocation.base import Allocator
from radopt.allocation.heuristics import (
    DirectAllocator,
    PinvClipAllocator,
    RedistributedPinvAllocator,
)
from radopt.allocation.problem import AllocationProblem
from radopt.errors import InputError

DEFAULT_METHOD = "active-set"

Factory = Callable[[AllocationProblem], Allocator]


def _importable(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True


def _build_native() -> dict[str, Factory]:
    """The methods that need no modelling layer (cvxpy is heavy to import: ~3 s with the
    scipy.stats it pulls in, so it loads only when a cvxpy method or the full list is asked)."""
    reg: dict[str, Factory] = {
        "active-set": ActiveSetAllocator,
        "pinv-clip": PinvClipAllocator,
        "rpi": RedistributedPinvAllocator,
        "direct": DirectAllocator,
    }
    if _importable("osqp"):
        from radopt.allocation.osqp_backend import OsqpAllocator

        reg["osqp"] = OsqpAllocator
    if _importable("clarabel"):
        from radopt.allocation.clarabel_backend import ClarabelAllocator

        reg["clarabel"] = ClarabelAllocator
    if _importable("daqp"):
        from radopt.allocation.daqp_backend import DaqpAllocator

        reg["daqp"] = DaqpAllocator
    return reg


def _build() -> dict[str, Factory]:
    reg = dict(_native())
    from radopt.allocation.cvxpy_backend import CvxpyAllocator, cvxpy_solver_names

    for s in cvxpy_solver_names():
        reg[f"cvxpy-{s}"] = partial(CvxpyAllocator, solver_name=s)
    return reg


_REGISTRY: dict[str, Factory] | None = None
_NATIVE: dict[str, Factory] | None = None


def _native() -> dict[str, Factory]:
    global _NATIVE
    if _NATIVE is None:
        _NATIVE = _build_native()
    return _NATIVE


def available_methods() -> list[str]:
    """Names of every allocation method usable on this installation."""
    global _REGISTRY
    if _REGISTRY is None:
        _REGISTRY = _build()
    return list(_REGISTRY)


def exact_methods() -> list[str]:
    """Methods that reach the WLS optimum (SCS is approximate; heuristics are not optimal)."""
    heur = {"pinv-clip", "rpi", "direct", "cvxpy-SCS"}
    return [m for m in available_methods() if m not in heur]


def make_allocator(problem: AllocationProblem, method: str = DEFAULT_METHOD) -> Allocator:
    """Set up allocator `method` for `problem` (once; then call .solve many times)."""
    if _REGISTRY is None and method in _native():  # no cvxpy import for the native methods
        return _native()[method](problem)
    names = available_methods()
    if method not in names:
        raise InputError(f"unknown allocation method {method!r}; installed: {', '.join(names)}")
    assert _REGISTRY is not None
    return _REGISTRY[method](problem)
