"""Solve time and iterations of every trajectory-optimisation problem file, every route.

    python benchmarks/bench_ocp.py [--out results/bench_ocp.json] [--only slew_90deg,...]
                                   [--skip-uncompiled]

Each problem is solved through the compiled route (the default: IPOPT with structured
derivatives in C, radopt.ocp.structured), through the uncompiled reference route (CasADi's own
derivatives, `solve_ocp(..., compiled=False)`) and by Fatrop on the same NLP ordered stage by
stage (`[solver] nlp = "fatrop"`, radopt.ocp.stagewise), side by side in the same run.
Targets: each shipped problem >= 5x faster compiled than uncompiled, and every route at the
same optimum (final time within 1e-6 relative, re-simulated). The compiled numbers are taken
after a first compiled solve that fills the library cache (its time and compile time reported);
Fatrop's after a first solve too (CasADi's expansion and set-up are in its first time).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

from radopt.ocp import load_ocp, solve_ocp
from radopt.spacecraft.loader import PROBLEMS_DIR

FILES = ["slew_90deg", "slew_large_angle", "spinup_1rpm", "spinup_4rpm"]
SPEEDUP_TARGET = 5.0
SAME_OPTIMUM_REL = 1e-6


def _timed(p, compiled: bool = True):
    t0 = time.perf_counter()
    res = solve_ocp(p, compiled=compiled)
    return res, time.perf_counter() - t0


def _rel(a: float, b: float) -> float:
    return abs(a / b - 1.0) if b else float("inf")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/bench_ocp.json")
    ap.add_argument("--only", default=None)
    ap.add_argument(
        "--skip-uncompiled", action="store_true", help="only the compiled IPOPT and Fatrop"
    )
    args = ap.parse_args()
    names = args.only.split(",") if args.only else FILES
    rows = []
    for name in names:
        p = load_ocp(PROBLEMS_DIR / f"{name}.toml")
        first, first_wall = _timed(p, True)  # fills the cache when the library is new
        res, wall = _timed(p, True)
        ref, ref_wall = (res, wall) if args.skip_uncompiled else _timed(p, False)
        rel = _rel(res.final_time_s, ref.final_time_s)
        pf = p.with_(nlp="fatrop")
        fa_first, fa_first_wall = _timed(pf)
        fa, fa_wall = _timed(pf)
        row = {
            "problem": name,
            "status": res.outcome,
            "final_time_s": res.final_time_s,
            "solve_time_s": res.solve_time_s,
            "iterations": res.iterations,
            "intervals": p.grid.intervals,
            "resim_attitude_error_arcsec": res.resim.final_attitude_error_arcsec,
            "resim_rate_error_radps": res.resim.final_rate_error_radps,
            "resim_max_violation_rel": res.resim.max_violation_rel,
            "derivatives": res.derivatives,
            "compiled_solve_time_s": res.solve_time_s,
            "compiled_total_time_s": wall,
            "uncompiled_solve_time_s": ref.solve_time_s,
            "uncompiled_total_time_s": ref_wall,
            "uncompiled_status": ref.outcome,
            "uncompiled_final_time_s": ref.final_time_s,
            "uncompiled_iterations": ref.iterations,
            "speedup": ref.solve_time_s / res.solve_time_s,
            "speedup_total": ref_wall / wall,
            "final_time_rel_diff": rel,
            "compile_time_s": first.compile_time_s,
            "first_run_total_time_s": first_wall,
            "fatrop_status": fa.outcome,
            "fatrop_solver_status": fa.solver_status,
            "fatrop_final_time_s": fa.final_time_s,
            "fatrop_solve_time_s": fa.solve_time_s,
            "fatrop_total_time_s": fa_wall,
            "fatrop_first_run_total_time_s": fa_first_wall,
            "fatrop_iterations": fa.iterations,
            "fatrop_final_time_rel_diff": _rel(fa.final_time_s, res.final_time_s),
            "fatrop_resim_max_violation_rel": fa.resim.max_violation_rel,
            "fatrop_resim_attitude_error_arcsec": fa.resim.final_attitude_error_arcsec,
            "ipopt_over_fatrop": res.solve_time_s / fa.solve_time_s,
            "notes": list(res.notes),
        }
        if p.compare_eigenaxis:
            eig = solve_ocp(p, eigenaxis=True)
            row["eigenaxis_final_time_s"] = eig.final_time_s
            row["eigenaxis_solve_time_s"] = eig.solve_time_s
        rows.append(row)
        print(
            f"{name:<18} {res.outcome:<8} T = {res.final_time_s:9.4f} s  uncompiled "
            f"{ref.solve_time_s:7.1f} s ({ref.iterations:4d} it)  compiled "
            f"{res.solve_time_s:6.1f} s "
            f"({res.iterations:4d} it)  x{row['speedup']:5.1f}  dT/T {rel:.1e}  first run "
            f"{first_wall:6.1f} s (compile {first.compile_time_s:5.1f} s)",
            flush=True,
        )
        print(
            f"{'':<18} IPOPT {res.solve_time_s:6.2f} s ({res.iterations:4d} it)  Fatrop "
            f"{fa.outcome} {fa.solve_time_s:6.2f} s ({fa.iterations:4d} it; first run "
            f"{fa_first_wall:5.1f} s)  IPOPT/Fatrop x{row['ipopt_over_fatrop']:4.2f}  dT/T "
            f"{row['fatrop_final_time_rel_diff']:.1e}  resim excess "
            f"{100 * fa.resim.max_violation_rel:.2g} %",
            flush=True,
        )
    ok = all(
        (args.skip_uncompiled or r["speedup"] >= SPEEDUP_TARGET)
        and r["final_time_rel_diff"] <= SAME_OPTIMUM_REL
        and r["fatrop_final_time_rel_diff"] <= SAME_OPTIMUM_REL
        and r["status"] == r["uncompiled_status"] == r["fatrop_status"] == "solved"
        for r in rows
    )
    verdict = {
        "target": f"each problem >= {SPEEDUP_TARGET:g}x faster compiled (solve time), final "
        f"time within {SAME_OPTIMUM_REL:g} relative on every route (Fatrop included)",
        "met": ok,
        "min_speedup": min(r["speedup"] for r in rows),
        "max_final_time_rel_diff": max(r["final_time_rel_diff"] for r in rows),
        "max_fatrop_final_time_rel_diff": max(r["fatrop_final_time_rel_diff"] for r in rows),
        "faster_nlp": {
            r["problem"]: "fatrop" if r["ipopt_over_fatrop"] > 1.0 else "ipopt" for r in rows
        },
    }
    word = "met" if ok else "NOT met"
    print(f"target {verdict['target']}: {word} (min x{verdict['min_speedup']:.1f})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"runs": rows, "verdict": verdict}, indent=2))
    print(f"written {out}")


if __name__ == "__main__":
    main()
