"""Solve time and iterations of every trajectory-optimisation problem file, both routes.

    python benchmarks/bench_ocp.py [--out results/bench_ocp.json] [--only slew_90deg,...]

Each problem is solved through the compiled route (the default: structured derivatives in C,
radopt.ocp.structured) and through the uncompiled reference route (CasADi's own derivatives,
`solve_ocp(..., compiled=False)`) in the same run. Target: each shipped problem >= 5x faster
compiled, to the same optimum (final time within 1e-6 relative). The compiled numbers are taken
after a first compiled solve that fills the library cache (its time and compile time reported).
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


def _timed(p, compiled: bool):
    t0 = time.perf_counter()
    res = solve_ocp(p, compiled=compiled)
    return res, time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="results/bench_ocp.json")
    ap.add_argument("--only", default=None)
    args = ap.parse_args()
    names = args.only.split(",") if args.only else FILES
    rows = []
    for name in names:
        p = load_ocp(PROBLEMS_DIR / f"{name}.toml")
        first, first_wall = _timed(p, True)  # fills the cache when the library is new
        res, wall = _timed(p, True)
        ref, ref_wall = _timed(p, False)
        rel = abs(res.final_time_s / ref.final_time_s - 1.0)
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
    ok = all(
        r["speedup"] >= SPEEDUP_TARGET
        and r["final_time_rel_diff"] <= SAME_OPTIMUM_REL
        and r["status"] == r["uncompiled_status"] == "solved"
        for r in rows
    )
    verdict = {
        "target": f"each problem >= {SPEEDUP_TARGET:g}x faster compiled (solve time), final "
        f"time within {SAME_OPTIMUM_REL:g} relative",
        "met": ok,
        "min_speedup": min(r["speedup"] for r in rows),
        "max_final_time_rel_diff": max(r["final_time_rel_diff"] for r in rows),
    }
    word = "met" if ok else "NOT met"
    print(f"target {verdict['target']}: {word} (min x{verdict['min_speedup']:.1f})")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"runs": rows, "verdict": verdict}, indent=2))
    print(f"written {out}")


if __name__ == "__main__":
    main()
