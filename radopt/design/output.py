"""What `radopt design` writes: a spacecraft file per design, a scenario, JSON and figures.

Each design of the Pareto set becomes a spacecraft TOML (``spacecraft/<name>_NN.toml``): the
design file's spacecraft (envelope, mass, inertia, SRP surface, vane material, x and beta)
with the designed actuators on the design's faces, the design's dT and power limits and the
TED's current rating. It loads with radopt.spacecraft.load_spacecraft as it is, so
`radopt geometry`, `radopt solve` (an OCP file naming it) and `radopt mpc` take it;
``hold_<name>.toml`` is the shipped hold_srp scenario pointed at the chosen design.

The toolkit flies the paper's force model (radopt.physics.forces); the design was sized with
the regime-spanning one. `flown_check` reports the chosen file's authority and hold power
under the flown model beside the design's.
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np

from radopt.allocation import make_allocator, problem_from_spacecraft
from radopt.design.model import DesignModel, candidate_params, to_log_vars
from radopt.design.problem import DesignProblem
from radopt.design.solve import Design, SearchResult, evaluate_point
from radopt.design.teds import CATALOGUE
from radopt.jsonio import write_json
from radopt.physics.gas import get_gas
from radopt.problems import PROBLEMS_DIR
from radopt.provenance import provenance
from radopt.spacecraft import geometry_report, load_spacecraft

PAPER_POINT = {
    "gas": "He/paper",
    "pressure_Pa": 13.52,
    "gap_m": 1e-3,
    "vane_length_m": 0.13,
    "vane_width_m": 0.03,
    "cells": (2, 2),
    "ted": "QC-17-1.0-2.5",
}
"""The source paper's design point (§4): He at 13.52 Pa, 1 mm gap, 13 x 3 cm, 4 pairs a face."""


def _num(v: float) -> str:
    return repr(float(v))


def _vec(v) -> str:
    return "[" + ", ".join(_num(x) for x in np.asarray(v, dtype=float).ravel()) + "]"


def spacecraft_toml(problem: DesignProblem, design: Design, name: str) -> str:
    """The spacecraft file text of `design` (loads with load_spacecraft)."""
    sc = problem.spacecraft
    cand = design.candidate
    lay = cand.layout
    vane = problem.vane
    x_corr, beta = problem.shear_corrections
    ted = cand.ted
    current = ted.current_max_A
    if problem.current_max_A is not None:
        current = min(current, problem.current_max_A)
    J = np.asarray(sc.inertia_kgm2)
    c, r = lay.cells
    lines = [
        f"# Designed by `radopt design` from {Path(problem.source).name}: {cand.label}, "
        f"{design.pressure_Pa:.4g} Pa, {1e3 * design.gap_m:.4g} mm gap, "
        f"{100 * design.vane_length_m:.4g} x {100 * design.vane_width_m:.4g} cm vanes.",
        f"# Sized with the regime-spanning force model (radopt.physics.regimes): torque margin "
        f"{design.torque_margin:.4g}, hold power {design.power_W:.4g} W, actuator mass "
        f"{1e3 * design.actuator_mass_kg:.4g} g. Body, surface and vane material from "
        f"{Path(sc.source).name if sc.source else sc.name}.",
        "",
        "[spacecraft]",
        f'name = "{name}"',
        f"mass_kg = {_num(sc.mass_kg)}",
        "inertia_kgm2 = [" + ", ".join(_vec(row) for row in J) + "]",
        f"com_offset_m = {_vec(sc.com_offset_m)}",
        f"dimensions_m = {_vec(sc.dimensions_m)}",
        "",
        "[surface]",
        f"specular = {_num(sc.surface.specular)}",
        f"diffuse = {_num(sc.surface.diffuse)}",
        f"cp_offset_m = {_vec(sc.surface.cp_offset_m)}",
        "",
        "[limits]",
        f"dT_max_K = {_num(problem.dT_max_K)}",
        f"power_max_W = {_num(problem.power_max_W)}",
        f"current_max_A = {_num(current)}",
        "",
        "[thermal]",
        f"sink_temperature_K = {_num(problem.reference_temperature_K)}",
    ]
    vane_txt = (
        f"{{ length_m = {_num(design.vane_length_m)}, width_m = {_num(design.vane_width_m)}, "
        f"thickness_m = {_num(vane.thickness_m)}, gap_m = {_num(design.gap_m)}, "
        f"density_kg_per_m3 = {_num(vane.density_kg_per_m3)}, "
        f"specific_heat_J_per_kgK = {_num(vane.specific_heat_J_per_kgK)}, "
        f"emissivity = {_num(vane.emissivity)} }}"
    )
    ted_txt = (
        f"{{ seebeck_V_per_K = {_num(ted.seebeck_V_per_K)}, resistance_ohm = "
        f"{_num(ted.resistance_ohm)}, conductance_W_per_K = {_num(ted.conductance_W_per_K)}, "
        f"current_max_A = {_num(ted.current_max_A)} }}"
    )
    for face in lay.faces:
        lines += [
            "",
            f"[[actuators]]  # {ted.name}, {c} x {r} grid",
            f'face = "{face}"',
            f'gas = "{cand.gas.symbol}/{cand.gas.preset}"',
            f"pressure_Pa = {_num(design.pressure_Pa)}",
            f"x = {_num(x_corr)}",
            f"beta = {_num(beta)}",
            f"vane = {vane_txt}",
            f"ted = {ted_txt}",
            "pairs = [",
        ]
        for pos, u, f in zip(lay.positions_m, lay.directions, lay.face_of_pair, strict=True):
            if f == face:
                lines.append(f"  {{ position_m = {_vec(pos)}, direction = {_vec(u)} }},")
        lines.append("]")
    return "\n".join(lines) + "\n"


def scenario_toml(problem: DesignProblem, spacecraft_ref: str, name: str) -> str:
    """The shipped hold_srp scenario pointed at spacecraft_ref, with the design's limits."""
    text = (PROBLEMS_DIR / "hold_srp.toml").read_text(encoding="utf-8")
    subs = (
        (r'(?m)^spacecraft\s*=\s*"[^"]*"', f'spacecraft = "{spacecraft_ref}"'),
        (r'(?m)^name\s*=\s*"hold_srp"', f'name = "{name}"'),
        (r"(?m)^dT_max_K\s*=\s*[0-9.eE+-]+", f"dT_max_K = {_num(problem.dT_max_K)}"),
        (r"(?m)^power_max_W\s*=\s*[0-9.eE+-]+", f"power_max_W = {_num(problem.power_max_W)}"),
    )
    for pat, rep in subs:
        text, n = re.subn(pat, rep, text, count=1)
        if n != 1 and "spacecraft" in rep:
            raise RuntimeError("hold_srp.toml has no [problem] spacecraft line to point")
    head = (
        f"# Inertial hold against SRP flown on the chosen design of {Path(problem.source).name} "
        "(the shipped hold_srp scenario, pointed at it).\n"
        f"# radopt mpc {name}.toml --controller pd --duration 20 --estimator truth\n"
    )
    return head + text


def design_dict(d: Design, problem: DesignProblem, spacecraft_file: str | None) -> dict:
    """One design as JSON (the issue's keys first, then the extras)."""
    lo = np.log(
        [
            problem.pressure_range_Pa[0],
            problem.gap_range_m[0],
            problem.length_range_m[0],
            problem.width_range_m[0],
        ]
    )
    hi = np.log(
        [
            problem.pressure_range_Pa[1],
            problem.gap_range_m[1],
            problem.length_range_m[1],
            problem.width_range_m[1],
        ]
    )
    z = to_log_vars(d.pressure_Pa, d.gap_m, d.vane_length_m, d.vane_width_m)
    names = ("pressure_Pa", "gap_m", "vane_length_m", "vane_width_m")
    active = [f"{n}:lower" for n, zi, a in zip(names, z, lo, strict=True) if zi - a < 1e-6]
    active += [f"{n}:upper" for n, zi, b in zip(names, z, hi, strict=True) if b - zi < 1e-6]
    cand = d.candidate
    return {
        "gas": f"{cand.gas.symbol}/{cand.gas.preset}",
        "pressure_Pa": d.pressure_Pa,
        "gap_m": d.gap_m,
        "vane_length_m": d.vane_length_m,
        "vane_width_m": d.vane_width_m,
        "pairs_per_face": cand.layout.pairs_per_face,
        "ted": cand.ted.name,
        "power_W": d.power_W,
        "actuator_mass_kg": d.actuator_mass_kg,
        "torque_margin": d.torque_margin,
        "kn_range": list(d.kn_range),
        "spacecraft_file": spacecraft_file,
        "grid": list(cand.layout.cells),
        "dT_hold_K": d.dT_hold_K,
        "force_per_K_N": d.force_per_K_N,
        "force_per_K_paper_N": None if math.isnan(d.force_per_K_paper_N) else d.force_per_K_paper_N,
        "active_bounds": active,
    }


def paper_design(problem: DesignProblem) -> tuple[Design, dict[str, float]]:
    """The paper's design point under this problem's requirement (Design, group violations)."""
    pt = PAPER_POINT
    return evaluate_point(
        problem,
        get_gas(str(pt["gas"])),
        CATALOGUE[str(pt["ted"])],
        pt["cells"],  # type: ignore[arg-type]
        pressure_Pa=float(pt["pressure_Pa"]),  # type: ignore[arg-type]
        gap_m=float(pt["gap_m"]),  # type: ignore[arg-type]
        vane_length_m=float(pt["vane_length_m"]),  # type: ignore[arg-type]
        vane_width_m=float(pt["vane_width_m"]),  # type: ignore[arg-type]
    )


def margin_curves(problem: DesignProblem, d: Design, n: int = 21) -> dict:
    """Torque and power margins of design d over the sink-temperature range (at beginning and
    end of life) and over the mission (at the cold and hot sink), from the design model."""
    lo, hi = problem.sink_range_K
    T = np.linspace(lo, hi, n)
    t = np.linspace(0.0, problem.mission_s, n)
    corners = [(float(Ti), 0.0) for Ti in T] + [(float(Ti), problem.mission_s) for Ti in T]
    corners += [(lo, float(ti)) for ti in t] + [(hi, float(ti)) for ti in t]
    model = DesignModel(problem, d.candidate.gas, corners=tuple(corners))
    par = candidate_params(problem, d.candidate.ted, d.candidate.layout)
    ev = model.evaluate(to_log_vars(d.pressure_Pa, d.gap_m, d.vane_length_m, d.vane_width_m), par)
    tm = ev["authority"].min(axis=1) / problem.torque_required_Nm
    pm = problem.power_max_W / ev["hold_power"].max(axis=1)
    kn = ev["kn"]
    out = {
        "sink_temperature_K": T.tolist(),
        "mission_time_s": t.tolist(),
        "T_cold_K": lo,
        "T_hot_K": hi,
    }
    for key, v in (("torque_margin", tm), ("power_margin", pm), ("kn", kn)):
        out[f"{key}_vs_T_bol"] = v[:n].tolist()
        out[f"{key}_vs_T_eol"] = v[n : 2 * n].tolist()
        out[f"{key}_vs_t_cold"] = v[2 * n : 3 * n].tolist()
        out[f"{key}_vs_t_hot"] = v[3 * n :].tolist()
    return out


def flown_check(problem: DesignProblem, spacecraft_path: Path) -> dict:
    """The written file under the toolkit's own (paper) model: loaded, its pure-axis
    authority (geometry_report), and the true steady power the default allocator needs to
    hold the required torque about each axis."""

    sc = load_spacecraft(spacecraft_path)
    rep = geometry_report(sc)
    alloc = make_allocator(problem_from_spacecraft(sc), "active-set")
    tau = problem.torque_required_Nm
    hold = []
    for e in np.eye(3):
        res = alloc.solve(tau * e)
        hold.append(
            {
                "power_W": float(res.power_W),
                "attainable": bool(res.attainable),
                "max_abs_dT_K": float(np.max(np.abs(res.u_K))),
            }
        )
    auth = rep.axis_authority_Nm
    return {
        "spacecraft": sc.name,
        "n_pairs": sc.n_pairs,
        "force_model": "paper eqs. 1-12 (radopt.physics.forces), as flown by radopt",
        "axis_authority_Nm": auth.tolist(),
        "torque_margin": float(np.min(auth) / tau),
        "hold": hold,
        "hold_power_W": float(max(h["power_W"] for h in hold)),
    }


def result_dict(result: SearchResult, files: list[str | None]) -> dict:
    """The JSON of a search: {"designs": [...], "chosen": int, "solve_time_s": float, ...}."""
    pr = result.problem
    return {
        "designs": [design_dict(d, pr, f) for d, f in zip(result.designs, files, strict=True)],
        "chosen": result.chosen,
        "solve_time_s": result.solve_time_s,
        "problem": pr.name,
        "objectives": list(pr.objectives),
        "force_model": (
            "regime-spanning (radopt.physics.regimes): free-molecular limit derived, continuum "
            "1/p decay and harmonic join assumed, maximum at Kn = "
            f"{pr.knudsen_peak:g} referred to the {pr.knudsen_peak_length.replace('_', ' ')} "
            "(Selden et al. 2009)"
        ),
        "n_candidates": result.n_candidates,
        "n_solves": result.n_solves,
        "skipped_candidates": result.skipped,
    }


def write_outputs(result: SearchResult, out_dir: str | Path, *, check: bool = True) -> dict:
    """Write every design's spacecraft file, the scenario, design.json and the figures;
    return the JSON dictionary (with the chosen design's margins and flown check)."""
    from radopt.design.plots import fig_force_models, fig_force_vs_pressure, fig_margins, fig_pareto
    from radopt.plotting.style import save_figure

    out = Path(out_dir)
    (out / "spacecraft").mkdir(parents=True, exist_ok=True)
    pr = result.problem
    files: list[str | None] = []
    for i, d in enumerate(result.designs):
        name = f"{pr.name}_{i:02d}"
        path = out / "spacecraft" / f"{name}.toml"
        path.write_text(spacecraft_toml(pr, d, name), encoding="utf-8")
        load_spacecraft(path)  # every file the design writes must load as it is
        files.append(str(path))
    chosen = result.chosen_design
    chosen_ref = f"spacecraft/{pr.name}_{result.chosen:02d}.toml"
    scen_name = f"hold_{pr.name}"
    scen = out / f"{scen_name}.toml"
    scen.write_text(scenario_toml(pr, chosen_ref, scen_name), encoding="utf-8")
    d = result_dict(result, files)
    paper, paper_viol = paper_design(pr)
    d["paper_design"] = {
        **{k: v for k, v in design_dict(paper, pr, None).items() if k != "spacecraft_file"},
        "feasible": not any(v > 1e-7 for v in paper_viol.values()),
        "violations": {k: v for k, v in paper_viol.items() if v > 1e-7},
    }
    curves = margin_curves(pr, chosen)
    d["chosen_margins"] = {
        "torque_margin": chosen.torque_margin,
        "power_margin": pr.power_max_W / chosen.power_W,
        "dT_margin": pr.dT_max_K / chosen.dT_hold_K,
        "kn_range": list(chosen.kn_range),
        "knudsen_band": list(pr.knudsen_band),
        "ted_current_margin": float(
            candidate_params(pr, chosen.candidate.ted, chosen.candidate.layout)[3]
            / np.abs(chosen.metrics["currents"]).max()
        ),
        "torque_margin_vs_sink_temperature_bol": curves["torque_margin_vs_T_bol"],
        "torque_margin_vs_mission_time_cold": curves["torque_margin_vs_t_cold"],
    }
    d["scenario_file"] = str(scen)
    if check:
        d["flown_check"] = flown_check(pr, out / chosen_ref)
    figs = {
        "pareto.png": fig_pareto(result, paper),
        "force_vs_pressure.png": fig_force_vs_pressure(result),
        "margins.png": fig_margins(curves),
        "force_models.png": fig_force_models(
            pr.reference_temperature_K, knudsen_peak=pr.knudsen_peak
        ),
    }
    d["figures"] = [str(save_figure(f, out / name)) for name, f in figs.items()]
    d["out_dir"] = str(out)
    d["provenance"] = provenance([pr.source, pr.spacecraft.source], None)
    d = _plain(d)
    write_json(out / "design.json", d)
    return d


def _plain(obj):
    """obj with NumPy values made plain and non-finite floats made None (JSON-safe)."""
    if isinstance(obj, dict):
        return {k: _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    if isinstance(obj, np.generic | np.ndarray):
        return _plain(obj.tolist())
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj


__all__ = [
    "PAPER_POINT",
    "design_dict",
    "flown_check",
    "margin_curves",
    "paper_design",
    "result_dict",
    "scenario_toml",
    "spacecraft_toml",
    "write_outputs",
]
