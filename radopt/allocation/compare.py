"""Side-by-side comparison of allocation methods on random torques."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from tqdm import tqdm

from radopt.allocation.attainable import attainable_set
from radopt.allocation.problem import AllocationProblem
from radopt.allocation.registry import (
    DEFAULT_METHOD,
    available_methods,
    exact_methods,
    make_allocator,
)
from radopt.errors import InputError
from radopt.spacecraft.geometry import force_per_kelvin_N_per_K
from radopt.spacecraft.thermal import power_coefficients_W_per_K2


@dataclass(frozen=True)
class MethodStats:
    """Per-method figures over the test torques."""

    name: str
    exact: bool
    median_us: float
    p99_us: float
    success_rate: float
    max_rel_torque_error: float
    max_rel_objective_excess: float
    max_violation: float
    mean_power_W: float
    max_power_W: float

    def to_dict(self) -> dict:
        """JSON-ready dictionary."""
        return dict(self.__dict__)


@dataclass(frozen=True)
class Comparison:
    """Result of compare_allocators."""

    default_method: str
    n_torques: int
    share_outside: float
    reference_method: str
    methods: tuple[MethodStats, ...]
    power_max_W: float

    def to_dict(self) -> dict:
        """JSON-ready dictionary (keys are a public interface)."""
        return {
            "default_method": self.default_method,
            "n_torques": self.n_torques,
            "share_outside": self.share_outside,
            "reference_method": self.reference_method,
            "power_max_W": self.power_max_W,
            "methods": [m.to_dict() for m in self.methods],
        }


def random_torques(
    problem: AllocationProblem, n: int, share_outside: float = 0.3, seed: int = 0
) -> np.ndarray:
    """n torques (n, 3), N m: random directions, magnitudes up to 0.9x the attainable boundary
    for a (1 - share_outside) share and 1.2-3x beyond it for the rest."""
    rng = np.random.default_rng(seed)
    ams = attainable_set(problem, power=True, n_dirs=800)
    d = rng.normal(size=(n, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    # distance to the hull boundary along d: min over facets of -offset / (normal . d)
    eq = ams.hull.equations
    nd = d @ eq[:, :3].T
    with np.errstate(divide="ignore"):
        dist = np.where(nd > 0, -eq[:, 3][None, :] / nd, np.inf).min(axis=1)
    outside = rng.random(n) < share_outside
    scale = np.where(outside, rng.uniform(1.2, 3.0, n), rng.uniform(0.05, 0.9, n))
    return d * (dist * scale)[:, None]


def split_pairs_problem(sc, k: int) -> AllocationProblem:
    """The allocation problem of spacecraft sc with every pair split into k side-by-side pairs.

    A scale test for the allocators (24 k pairs on the default 3U): pair i becomes k pairs of
    vanes 1/k as long, centred along the face's in-plane axis across the force direction
    (normal x u_i) over the vane's length, each with 1/k of the pair's force and quadratic
    power coefficient (both taken as proportional to the vane length), the same dT limit, the
    same total power limit. Power is reported as the quadratic bound (no true steady model).
    """

    if int(k) != k or k < 1:
        raise InputError(f"k must be an integer >= 1, got {k!r}")
    k = int(k)
    r, u = sc.positions_m(), sc.directions()
    f, c = force_per_kelvin_N_per_K(sc), power_coefficients_W_per_K2(sc)
    cols, coeff = [], []
    for i, pair in enumerate(sc.pairs):
        normal = np.zeros(3)
        normal["xyz".index(pair.face[1])] = 1.0 if pair.face[0] == "+" else -1.0
        e = np.cross(normal, u[i])
        e /= np.linalg.norm(e)
        for j in range(k):
            off = ((j + 0.5) / k - 0.5) * pair.vane.length_m
            cols.append(np.cross(r[i] + off * e, u[i]) * f[i] / k)
            coeff.append(c[i] / k)
    return AllocationProblem(
        B_Nm_per_K=np.array(cols).T,
        dT_max_K=np.full(len(cols), sc.limits.dT_max_K),
        power_coeff_W_per_K2=np.array(coeff),
        power_max_W=sc.limits.power_max_W,
    )


def check_methods(names: list[str]) -> None:
    """Raise InputError (starting "methods: ") unless names are installed, distinct methods
    that include an exact one (the reference the errors are measured against)."""
    installed, exact = available_methods(), set(exact_methods())
    for name in names:
        if name not in installed:
            raise InputError(
                f"methods: unknown allocation method {name!r}; installed: {', '.join(installed)}"
            )
    if len(set(names)) != len(names):
        raise InputError(f"methods: a method is listed twice in {','.join(names)!r}")
    if not any(m in exact for m in names):
        raise InputError(
            f"methods: {','.join(names)!r} has no exact method to measure errors against; "
            f"add one of {', '.join(sorted(exact))}"
        )


def compare_allocators(
    problem: AllocationProblem,
    n: int = 200,
    methods=None,
    seed: int = 0,
    share_outside: float = 0.3,
    repeats: int = 1,
    progress: bool = True,
) -> Comparison:
    """Run every method on the same n torques; errors are relative to the exact optimum."""
    names = list(methods) if methods else available_methods()
    check_methods(names)
    exact = set(exact_methods())
    ref_name = DEFAULT_METHOD if DEFAULT_METHOD in names else next(m for m in names if m in exact)
    taus = random_torques(problem, n, share_outside, seed)
    results: dict[str, list] = {}
    times: dict[str, np.ndarray] = {}
    bar = tqdm(total=len(names) * n * repeats, desc="allocators", disable=not progress, leave=False)
    for name in names:
        alloc = make_allocator(problem, name)
        alloc.solve(taus[0])  # warm-up: JIT caches, first factorisation
        res, t = [], np.zeros((repeats, n))
        for r in range(repeats):
            for k, tau in enumerate(taus):
                out = alloc.solve(tau)
                t[r, k] = out.solve_time_us
                if r == 0:
                    res.append(out)
                bar.update(1)
        results[name] = res
        times[name] = t.min(axis=0)
    bar.close()
    ref = results[ref_name]
    stats = []
    for name in names:
        res = results[name]
        tnorm = np.array([max(np.linalg.norm(r.torque_cmd_Nm), 1e-30) for r in res])
        err_excess = (
            np.array(
                [abs(r.torque_error_Nm - q.torque_error_Nm) for r, q in zip(res, ref, strict=True)]
            )
            / tnorm
        )
        obj_excess = np.array(
            [
                (r.objective - q.objective) / max(q.objective, 1e-12)
                for r, q in zip(res, ref, strict=True)
            ]
        )
        ok = np.array([r.ok for r in res])
        stats.append(
            MethodStats(
                name=name,
                exact=name in exact,
                median_us=float(np.median(times[name])),
                p99_us=float(np.percentile(times[name], 99)),
                success_rate=float(ok.mean()),
                max_rel_torque_error=float(err_excess.max()),
                max_rel_objective_excess=float(obj_excess.max()),
                max_violation=float(max(r.max_violation_rel for r in res)),
                mean_power_W=float(np.mean([r.power_W for r in res])),
                max_power_W=float(np.max([r.power_W for r in res])),
            )
        )
    return Comparison(DEFAULT_METHOD, n, share_outside, ref_name, tuple(stats), problem.power_max_W)
