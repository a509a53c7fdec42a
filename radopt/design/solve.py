"""The design search: discrete choices enumerated, continuous ones optimised with IPOPT.

For every gas x TED module x pairs per face x grid of those pairs (radopt.design.layout), the
continuous variables (fill pressure, gap, vane length and width, as logs) are optimised by
IPOPT through radopt.design.model, from several starts. With two objectives each discrete
choice contributes its two anchors (each objective minimised, the other as a 1e-3 weighted
tie-break) and `front_points` epsilon-constraint points between them (the first objective
minimised with the second capped); the non-dominated points over all choices are the Pareto
set. An objective that is a largest-over-corners-and-axes value (power_W, dT_hold_K) enters
through an epigraph variable.

A point counts only if every constraint holds to 1e-7 (IPOPT's word is not taken). When no
choice gives a feasible point, the binding constraint is found on an elastic problem (one
slack per constraint group): the groups are hardened one at a time in DIAGNOSIS_ORDER
(geometry, gas, TED, then the torque requirement, then its power) and the first whose slack
cannot be brought to zero with the ones before it held is binding for that choice; over all
choices the one that gets furthest (then misses least) is reported (DesignInfeasible). The
order matters because the groups are coupled: an unattainable torque also needs a hold dT
and a power beyond their limits.
"""

from __future__ import annotations

import sys
import time
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from radopt.design.layout import Layout, arrangements, build_layout
from radopt.design.model import GROUPS, DesignModel, candidate_params
from radopt.design.problem import DesignProblem
from radopt.design.teds import TedModule
from radopt.errors import InputError, RadoptError
from radopt.physics.design import PairDesign
from radopt.physics.gas import Gas
from radopt.physics.regimes import regime_force_per_K_N_per_K

FEAS_TOL = 1e-7
CONTINUOUS = slice(0, 4)  # log pressure, log gap, log vane length, log vane width
"""Largest constraint violation (log ratio, i.e. relative) a design may have."""

_IPOPT = {
    "ipopt.print_level": 0,
    "print_time": False,
    "ipopt.sb": "yes",
    "ipopt.tol": 1e-9,
    "ipopt.constr_viol_tol": 1e-9,
    "ipopt.max_iter": 300,
    "ipopt.mu_strategy": "adaptive",
}


_LINEAR_GROUPS = ("ted_capacity", "leak")  # the groups whose rows are not log ratios

DIAGNOSIS_ORDER = (
    "vane_fit",
    "ted_fits_vane",
    "gap_fits_chamber",
    "leak",
    "knudsen_band",
    "paper_model_validity",
    "ted_capacity",
    "ted_current",
    "ted_power",
    "torque_authority",
    "hold_within_dT_max",
    "power_budget",
)
"""Order in which an infeasible requirement's constraint groups are hardened (the binding
one is the first that cannot hold with those before it)."""
assert set(DIAGNOSIS_ORDER) == set(GROUPS)


class DesignInfeasible(RadoptError):
    """No design meets the requirement; `binding` names the constraint group that stops it."""

    def __init__(self, message: str, binding: str, shortfall: dict[str, float]) -> None:
        super().__init__(message)
        self.binding = binding
        self.shortfall = shortfall


@dataclass(frozen=True)
class Candidate:
    """One discrete choice: gas, TED module and pair layout."""

    gas: Gas
    ted: TedModule
    layout: Layout

    @property
    def label(self) -> str:
        """Short text, e.g. 'He/paper QC-17-1.0-2.5 4 pairs (2x2)'."""
        c, r = self.layout.cells
        return (
            f"{self.gas.symbol}/{self.gas.preset} {self.ted.name} "
            f"{self.layout.pairs_per_face} pairs ({c}x{r})"
        )


@dataclass(frozen=True)
class Design:
    """One feasible design: the choices, the variables and what they give (SI).

    power_W: largest steady TED power that holds the required torque about one axis, over the
    corners; torque_margin: smallest authority / requirement over axes and corners;
    kn_range: smallest and largest Kn over the corners; dT_hold_K: largest pair dT holding
    the required torque; force_per_K_N / force_per_K_paper_N: one pair's force per kelvin at
    the fill pressure and the spacecraft's sink temperature, regime-spanning model (the
    design's) and the paper's (the one the toolkit flies; nan where it is undefined).
    """

    candidate: Candidate
    pressure_Pa: float
    gap_m: float
    vane_length_m: float
    vane_width_m: float
    power_W: float
    actuator_mass_kg: float
    dT_hold_K: float
    torque_margin: float
    kn_range: tuple[float, float]
    force_per_K_N: float
    force_per_K_paper_N: float
    metrics: dict = field(repr=False, compare=False, default_factory=dict)

    def objective(self, name: str) -> float:
        """The value of objective `name` (power_W, actuator_mass_kg, dT_hold_K)."""
        return float(getattr(self, name))


@dataclass(frozen=True)
class SearchResult:
    """Pareto set (sorted by the first objective), chosen index, every feasible point."""

    problem: DesignProblem
    designs: tuple[Design, ...]
    chosen: int
    all_points: tuple[Design, ...]
    solve_time_s: float
    n_candidates: int
    n_solves: int
    skipped: dict[str, int]

    @property
    def chosen_design(self) -> Design:
        """The chosen design."""
        return self.designs[self.chosen]


def candidates(problem: DesignProblem) -> tuple[list[Candidate], dict[str, int]]:
    """Every discrete choice, and how many were dropped before any solve, by reason."""
    sc = problem.spacecraft
    out, skipped = [], {}
    lo_l, lo_w = problem.length_range_m[0], problem.width_range_m[0]
    for n in range(problem.pairs_range[0], problem.pairs_range[1] + 1):
        for cells in arrangements(n):
            lay = build_layout(
                problem.faces, cells, sc.dimensions_m, sc.com_offset_m, problem.face_margin_m
            )
            reason = None
            if not lay.full_rank or np.any(lay.authority_per_unit <= 0):
                reason = "torque_authority"  # the layout does not reach all three axes
            elif lay.length_max_m < lo_l or lay.width_max_m < lo_w:
                reason = "vane_fit"
            for gas in problem.gases:
                for ted in problem.teds:
                    why = reason
                    if why is None and ted.side_m > min(lay.width_max_m, problem.width_range_m[1]):
                        why = "ted_fits_vane"
                    if why is None:
                        out.append(Candidate(gas, ted, lay))
                    else:
                        skipped[why] = skipped.get(why, 0) + 1
    return out, skipped


class _GasSolver:
    """IPOPT solvers on one gas's model: the main (weighted + capped) and the elastic one."""

    def __init__(self, problem: DesignProblem, gas: Gas) -> None:
        self.model = m = DesignModel(problem, gas)
        self.objectives = problem.objectives
        k = len(self.objectives)
        eta = ca.SX.sym("eta", k)
        wts = ca.SX.sym("w", k)
        cap = ca.SX.sym("cap")
        g_rows = [m.g]
        for i, name in enumerate(self.objectives):
            g_rows.append(eta[i] - m.objective_terms[name])
        if k == 2:
            g_rows.append(cap - eta[1])
        x = ca.vertcat(m.z, eta)
        p = ca.vertcat(m.par, wts, cap)
        self.n_g = int(m.g.shape[0])
        self.g_len = int(ca.vertcat(*g_rows).shape[0])
        self.solver = ca.nlpsol(
            "design",
            "ipopt",
            {"x": x, "p": p, "f": ca.dot(wts, eta), "g": ca.vertcat(*g_rows)},
            _IPOPT,
        )
        self.k = k
        # elastic: one slack per group present, weighted sum minimised (weights a parameter)
        groups = [gname for gname in DIAGNOSIS_ORDER if gname in m.row_groups]
        self.elastic_groups = groups
        s = ca.SX.sym("s", len(groups))
        cost = ca.SX.sym("c", len(groups))
        idx = {gname: i for i, gname in enumerate(groups)}
        sel = ca.vertcat(*[s[idx[gname]] for gname in m.row_groups])
        self.elastic = ca.nlpsol(
            "elastic",
            "ipopt",
            {
                "x": ca.vertcat(m.z, s),
                "p": ca.vertcat(m.par, cost),
                "f": ca.dot(cost, s),
                "g": m.g + sel,
            },
            _IPOPT,
        )
        self.funcs = {
            name: ca.Function(f"obj_{name}", [m.z, m.par], [ca.mmax(m.objective_terms[name])])
            for name in self.objectives
        }

    def objective_logs(self, z: np.ndarray, par: np.ndarray) -> np.ndarray:
        """The log of each objective at z."""
        return np.array([float(self.funcs[n](z, par)) for n in self.objectives])

    def solve(
        self,
        z0: np.ndarray,
        par: np.ndarray,
        bounds: tuple[np.ndarray, np.ndarray],
        weights: np.ndarray,
        cap: float = 1e20,
    ) -> np.ndarray | None:
        """Solve from z0; the variables if every constraint holds, else None."""
        eta0 = self.objective_logs(z0, par)
        lbx = np.concatenate([bounds[0], np.full(self.k, -1e20)])
        ubx = np.concatenate([bounds[1], np.full(self.k, 1e20)])
        x0 = np.concatenate([z0, eta0])
        if self.k == 2:
            x0[-1] = min(x0[-1], cap)
        p = np.concatenate([par, weights, [cap]])
        res = self.solver(x0=x0, p=p, lbx=lbx, ubx=ubx, lbg=0.0, ubg=np.inf)
        x = np.asarray(res["x"].full()).ravel()
        z = np.clip(x[CONTINUOUS], bounds[0], bounds[1])
        g = np.asarray(self.model.metrics_fn(z, par)[-1].full()).ravel()
        if not np.all(np.isfinite(g)) or g.min() < -FEAS_TOL:
            return None
        if self.k == 2 and self.objective_logs(z, par)[1] > cap + 1e-7:
            return None
        return z

    def binding_group(
        self, z0: np.ndarray, par: np.ndarray, bounds: tuple[np.ndarray, np.ndarray]
    ) -> tuple[int, str, float, dict[str, float]]:
        """Harden the groups in DIAGNOSIS_ORDER one by one from z0: (how many held, the first
        that cannot, its least violation, every group's violation there). All held: (n, "",
        0, {})."""
        groups = self.elastic_groups
        ns = len(groups)
        z = z0
        for k, name in enumerate(groups):
            ub = np.concatenate([bounds[1], np.zeros(k), np.full(ns - k, 1e20)])
            # The later groups' slacks only keep the problem bounded: each costs at most
            # 1e-6 in all, whatever its size (a leak missed by 2.6e6 at cost 1e-6 per unit
            # outweighed the group under test and made it yield, which was then blamed).
            g0 = np.asarray(self.model.metrics_fn(z, par)[-1].full()).ravel()
            start = self.model.violations(g0)
            cost = np.array([1e-6 / max(1.0, start.get(n, 0.0)) for n in groups])
            cost[k] = 1.0
            res = self.elastic(
                x0=np.concatenate([z, np.ones(ns)]),
                p=np.concatenate([par, cost]),
                lbx=np.concatenate([bounds[0], np.zeros(ns)]),
                ubx=ub,
                lbg=0.0,
                ubg=np.inf,
            )
            x = np.asarray(res["x"].full()).ravel()
            z = np.clip(x[CONTINUOUS], bounds[0], bounds[1])
            g = np.asarray(self.model.metrics_fn(z, par)[-1].full()).ravel()
            viol = self.model.violations(g)
            held = all(viol.get(n, 0.0) <= 1e-6 for n in groups[:k])
            if not held or viol.get(name, 0.0) > 1e-6:
                return k, name, float(viol.get(name, 0.0)), viol
        return ns, "", 0.0, {}


def _bounds(problem: DesignProblem) -> tuple[np.ndarray, np.ndarray]:
    rng = (
        problem.pressure_range_Pa,
        problem.gap_range_m,
        problem.length_range_m,
        problem.width_range_m,
    )
    lo = np.log([r[0] for r in rng])
    hi = np.log([r[1] for r in rng])
    return lo, hi


def start_points(bounds: tuple[np.ndarray, np.ndarray], n: int) -> list[np.ndarray]:
    """n deterministic starts in the log box: its centre, then a Halton sequence (bases 2-7)."""
    lo, hi = bounds
    pts = [0.5 * (lo + hi)]
    primes = (2, 3, 5, 7)
    i = 1
    while len(pts) < n:
        u = []
        for b in primes:
            f, r, k = 1.0, 0.0, i
            while k > 0:
                f /= b
                r += f * (k % b)
                k //= b
            u.append(r)
        pts.append(lo + (hi - lo) * (0.1 + 0.8 * np.array(u)))
        i += 1
    return pts


def _snap(v: float, rng: tuple[float, float]) -> float:
    """v, or the bound of rng it is within 1e-12 (relative) of."""
    for b in rng:
        if abs(v - b) <= 1e-12 * abs(b):
            return b
    return v


def make_design(model: DesignModel, cand: Candidate, par: np.ndarray, z: np.ndarray) -> Design:
    """The Design record of the point z of candidate `cand` (metrics from the model)."""
    ev = model.evaluate(z, par)
    pr = model.problem
    rng = (pr.pressure_range_Pa, pr.gap_range_m, pr.length_range_m, pr.width_range_m)
    # exp(log(bound)) may land an ulp outside the range: report the bound itself
    p, d, l, w = (_snap(float(v), r) for v, r in zip(np.exp(z), rng, strict=True))
    T = pr.reference_temperature_K
    f_nom = regime_force_per_K_N_per_K(
        cand.gas,
        pressure_Pa=p,
        T_gas_K=T,
        gap_m=d,
        length_m=l,
        width_m=w,
        knudsen_peak=pr.knudsen_peak,
        peak_length_m=w if pr.knudsen_peak_length == "vane_width" else None,
    )
    x_corr, beta = pr.shear_corrections
    try:
        f_paper = PairDesign(
            cand.gas, p, T_gas_K=T, length_m=l, width_m=w, gap_m=d, x=x_corr, beta=beta
        ).force_per_K_N
    except InputError:  # the paper model has no meaning there (w' <= 0)
        f_paper = float("nan")
    return Design(
        candidate=cand,
        pressure_Pa=float(p),
        gap_m=float(d),
        vane_length_m=float(l),
        vane_width_m=float(w),
        power_W=float(ev["hold_power"].max()),
        actuator_mass_kg=float(ev["mass"][0]),
        dT_hold_K=float(ev["hold_dT"].max()),
        torque_margin=float(ev["authority"].min() / model.problem.torque_required_Nm),
        kn_range=(float(ev["kn"].min()), float(ev["kn"].max())),
        force_per_K_N=float(f_nom),
        force_per_K_paper_N=float(f_paper),
        metrics=ev,
    )


def evaluate_point(
    problem: DesignProblem,
    gas: Gas,
    ted: TedModule,
    cells: tuple[int, int],
    *,
    pressure_Pa: float,
    gap_m: float,
    vane_length_m: float,
    vane_width_m: float,
) -> tuple[Design, dict[str, float]]:
    """One given design point evaluated by the design model: its Design record (whether or
    not it is feasible) and the violation of each constraint group (0 where met)."""
    sc = problem.spacecraft
    lay = build_layout(
        problem.faces, cells, sc.dimensions_m, sc.com_offset_m, problem.face_margin_m
    )
    model = DesignModel(problem, gas)
    par = candidate_params(problem, ted, lay)
    z = np.log([pressure_Pa, gap_m, vane_length_m, vane_width_m])
    d = make_design(model, Candidate(gas, ted, lay), par, z)
    return d, model.violations(d.metrics["g"])


PARETO_RTOL = 1e-3
"""Objective values within this relative difference count as equal when testing dominance
(a design 1 ug lighter through its gas fill is not a different trade)."""


def _dominated(v: np.ndarray, vals: np.ndarray, rtol: float = PARETO_RTOL) -> bool:
    """True if some row of vals is no worse than v in every objective (within rtol) and
    better by more than rtol in one."""
    no_worse = np.all(vals <= v * (1 + rtol), axis=1)
    better = np.any(vals < v * (1 - rtol), axis=1)
    return bool(np.any(no_worse & better))


def pareto_filter(points: list[Design], objectives: tuple[str, ...]) -> list[Design]:
    """The non-dominated points (all objectives minimised, PARETO_RTOL), sorted by the first
    objective; of points equal within PARETO_RTOL in every objective the first is kept."""
    vals = np.array([[d.objective(o) for o in objectives] for d in points])
    front = [points[i] for i, v in enumerate(vals) if not _dominated(v, vals)]
    uniq: list[Design] = []
    for d in sorted(front, key=lambda d: tuple(d.objective(o) for o in objectives)):
        if uniq and all(
            abs(d.objective(o) / uniq[-1].objective(o) - 1) < PARETO_RTOL for o in objectives
        ):
            continue
        uniq.append(d)
    return uniq


def thin_front(front: list[Design], objectives: tuple[str, ...], n: int) -> list[Design]:
    """At most n points of a front, evenly spaced in log of the first objective (ends kept)."""
    if len(front) <= n:
        return front
    x = np.log([d.objective(objectives[0]) for d in front])
    targets = np.linspace(x[0], x[-1], n)
    idx = sorted({int(np.argmin(np.abs(x - t))) for t in targets})
    return [front[i] for i in idx]


def choose(front: list[Design], objectives: tuple[str, ...], how: str) -> int:
    """Index of the chosen design: the knee (closest to the utopia point in normalised logs),
    or the best in the first / second objective."""
    if how == "first" or len(objectives) == 1 or len(front) == 1:
        return int(np.argmin([d.objective(objectives[0]) for d in front]))
    if how == "second":
        return int(np.argmin([d.objective(objectives[1]) for d in front]))
    v = np.log([[d.objective(o) for o in objectives] for d in front])
    span = v.max(axis=0) - v.min(axis=0)
    span[span == 0] = 1.0
    u = (v - v.min(axis=0)) / span
    return int(np.argmin(np.hypot(u[:, 0], u[:, 1])))


INTERRUPTED_KEYS = ("candidates", "candidates_done", "n_solves", "points_found", "stopped_in")
"""What a design search stopped by a signal had done (``radopt_partial`` on the interruption;
null where the stop came first); stopped_in is "build" (the candidates and their NLPs),
"search" or "diagnosis" (the elastic solves that name the binding constraint)."""


def search(problem: DesignProblem, *, progress: bool = False) -> SearchResult:
    """Run the design search; raise DesignInfeasible (naming the binding group) if nothing fits.

    Stopped by a signal, the KeyboardInterrupt goes on with ``radopt_partial`` holding
    INTERRUPTED_KEYS (what was done, and where it stopped).
    """
    state: dict = {"stopped_in": "build"}
    try:
        return _search(problem, progress, state)
    except KeyboardInterrupt as exc:
        exc.radopt_partial = {**dict.fromkeys(INTERRUPTED_KEYS), **state}  # type: ignore[attr-defined]
        raise


def _search(problem: DesignProblem, progress: bool, state: dict) -> SearchResult:
    t0 = time.perf_counter()
    cands, skipped = candidates(problem)
    bounds = _bounds(problem)
    solvers = {g.symbol + "/" + g.preset: _GasSolver(problem, g) for g in problem.gases}
    state.update(stopped_in="search", candidates=len(cands), candidates_done=0, n_solves=0)
    state["points_found"] = 0
    starts = start_points(bounds, problem.starts)
    objectives = problem.objectives
    k = len(objectives)
    points: list[Design] = []
    n_solves = 0
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(
            total=len(cands),
            desc=f"design {problem.name}",
            leave=False,
            file=sys.stderr,
            disable=None,
        )
    try:
        for cand in cands:
            sv = solvers[cand.gas.symbol + "/" + cand.gas.preset]
            par = candidate_params(problem, cand.ted, cand.layout)
            anchors = []
            for i in range(k):
                wts = np.full(k, 1e-3)
                wts[i] = 1.0
                best, best_val = None, np.inf
                for z0 in ([anchors[0]] if anchors else []) + starts:
                    n_solves += 1
                    z = sv.solve(z0, par, bounds, wts)
                    if z is not None:
                        val = sv.objective_logs(z, par) @ wts
                        if val < best_val - 1e-9:
                            best, best_val = z, val
                if best is None:
                    break
                anchors.append(best)
                points.append(make_design(sv.model, cand, par, best))
            # the choice's own ideal point (its two anchors' bests) already dominated by a
            # point found before: so is every point between its anchors, skip the sweep
            sweep = len(anchors) == 2 and problem.front_points > 0
            if sweep and len(points) > 2:
                ideal = np.array(
                    [points[-2].objective(objectives[0]), points[-1].objective(objectives[1])]
                )
                prior = np.array([[d.objective(o) for o in objectives] for d in points[:-2]])
                sweep = not _dominated(ideal, prior)
            if sweep:
                hi = sv.objective_logs(anchors[0], par)[1]
                lo = sv.objective_logs(anchors[1], par)[1]
                z_prev = anchors[0]
                if hi - lo > 1e-6:
                    for cap in np.linspace(hi, lo, problem.front_points + 2)[1:-1]:
                        n_solves += 1
                        z = sv.solve(z_prev, par, bounds, np.array([1.0, 1e-3]), cap=float(cap))
                        if z is not None:
                            points.append(make_design(sv.model, cand, par, z))
                            z_prev = z
            state.update(
                candidates_done=state["candidates_done"] + 1,
                n_solves=n_solves,
                points_found=len(points),
            )
            if bar is not None:
                bar.update(1)
    finally:
        if bar is not None:
            bar.close()
    if not points:
        state["stopped_in"] = "diagnosis"
        raise _infeasible(problem, cands, skipped, solvers, bounds)
    front = thin_front(pareto_filter(points, objectives), objectives, problem.max_designs)
    return SearchResult(
        problem=problem,
        designs=tuple(front),
        chosen=choose(front, objectives, problem.choose),
        all_points=tuple(points),
        solve_time_s=time.perf_counter() - t0,
        n_candidates=len(cands),
        n_solves=n_solves,
        skipped=skipped,
    )


def _infeasible(problem, cands, skipped, solvers, bounds) -> DesignInfeasible:
    """The DesignInfeasible error: binding group of the least-infeasible candidate."""
    if not cands:
        binding = max(skipped, key=lambda k: skipped[k]) if skipped else "vane_fit"
        return DesignInfeasible(
            f"{problem.name}: no design meets the requirement: every discrete choice fails "
            f"'{binding}' before any solve ({skipped})",
            binding,
            {},
        )
    best = None
    centre = 0.5 * (bounds[0] + bounds[1])
    for cand in cands:
        sv = solvers[cand.gas.symbol + "/" + cand.gas.preset]
        par = candidate_params(problem, cand.ted, cand.layout)
        k, name, miss, viol = sv.binding_group(centre, par, bounds)
        key = (-k, miss)
        if name and (best is None or key < best[0]):
            best = (key, name, viol, cand)
    if best is None:  # every group held on every choice: the strict tolerance, not a group
        return DesignInfeasible(
            f"{problem.name}: no design meets the requirement to the tolerance {FEAS_TOL:g}",
            "",
            {},
        )
    _, binding, viol, cand = best
    short = {k: v for k, v in viol.items() if v > FEAS_TOL}
    miss = (
        f"by {viol[binding]:.3g}"
        if binding in _LINEAR_GROUPS
        else f"by a factor {float(np.exp(viol[binding])):.3g}"
    )
    return DesignInfeasible(
        f"{problem.name}: no design meets the requirement; binding constraint: {binding} "
        f"(the closest design, {cand.label}, misses it {miss}; all shortfalls: "
        f"{', '.join(f'{k} {v:.3g}' for k, v in short.items())})",
        binding,
        short,
    )


__all__ = [
    "DIAGNOSIS_ORDER",
    "FEAS_TOL",
    "INTERRUPTED_KEYS",
    "PARETO_RTOL",
    "Candidate",
    "Design",
    "DesignInfeasible",
    "SearchResult",
    "candidates",
    "choose",
    "evaluate_point",
    "make_design",
    "pareto_filter",
    "search",
    "start_points",
    "thin_front",
]
