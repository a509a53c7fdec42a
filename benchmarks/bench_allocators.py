"""Allocator speed and accuracy, side by side in one run (ratios, not absolute times).

Runs every installed method on N random torques (30 % outside the attainable set) twice: with
the box and power limits, and with the box only. Then the default method as users call it:
the whole ``solve()`` call, result record included, timed from outside (beside the same call
with every field of the record read, which is what an eager record cost). Then the pair
sweep: the 3U pairs each split into 1, 2, 4, 8 (24 / 48 / 96 / 192 pairs), the default's
kernel and whole-call medians, its success rate and fallbacks, against DAQP on the same
torques. Prints the tables and the target ratios and writes results/bench_allocators.json.

    python benchmarks/bench_allocators.py [--n 1000] [--sweep-n 1000] [--sweep-ref 100]
        [--out results/bench_allocators.json]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

from radopt.allocation import (
    DEFAULT_METHOD,
    available_methods,
    make_allocator,
    problem_from_spacecraft,
)
from radopt.allocation.compare import compare_allocators, random_torques, split_pairs_problem
from radopt.allocation.result import FIELDS
from radopt.spacecraft.loader import load_spacecraft

SPLITS = (1, 2, 4, 8)  # 24, 48, 96, 192 pairs


def whole_calls(alloc, taus, repeats: int, read_all: bool = False):
    """Per torque, the shortest of `repeats` whole solve() calls timed from outside (us), with
    (read_all) or without reading every field of the result; and the last results."""
    t = np.empty((repeats, len(taus)))
    res = []
    clock = time.perf_counter
    for r in range(repeats):
        res = []
        for k, tau in enumerate(taus):
            t0 = clock()
            out = alloc.solve(tau)
            if read_all:
                for f in FIELDS:
                    getattr(out, f)
            t[r, k] = (clock() - t0) * 1e6
            res.append(out)
    return t.min(axis=0), res


def pair_sweep(sc, n: int, n_ref: int, repeats: int) -> list[dict]:
    """The default method on 24 k pairs (k in SPLITS), DAQP as the exact reference."""
    ref_name = "daqp" if "daqp" in available_methods() else None
    rows = []
    for k in SPLITS:
        p = split_pairs_problem(sc, k)
        taus = random_torques(p, n, seed=1)
        alloc = make_allocator(p)
        alloc.solve(taus[0])
        whole, res = whole_calls(alloc, taus, repeats)
        kern = np.array([r.solve_time_us for r in res])
        row = {
            "pairs": p.n,
            "n_torques": n,
            "kernel_median_us": float(np.median(kern)),
            "kernel_p99_us": float(np.percentile(kern, 99)),
            "whole_call_median_us": float(np.median(whole)),
            "whole_call_p99_us": float(np.percentile(whole, 99)),
            "success_rate": float(np.mean([r.status.value == "optimal" for r in res])),
            "fallbacks": int(sum(r.solved_by != r.method for r in res)),
            "iteration_cap": int(alloc.qp.max_iter),
        }
        if ref_name is not None:
            ref = make_allocator(p, ref_name)
            sub = taus[:n_ref]
            ref.solve(sub[0])
            t_ref, q = whole_calls(ref, sub, 1)
            kq = np.array([x.solve_time_us for x in q])
            row.update(
                reference=ref_name,
                reference_n=len(sub),
                reference_kernel_median_us=float(np.median(kq)),
                reference_over_default_kernel=float(np.median(kq) / np.median(kern[:n_ref])),
                max_rel_objective_diff=float(
                    max(
                        abs(a.objective - b.objective) / (1 + b.objective)
                        for a, b in zip(res, q, strict=False)
                    )
                ),
            )
        rows.append(row)
    for a, b in zip(rows[:-1], rows[1:], strict=True):
        b["kernel_growth_exponent"] = float(
            np.log(b["kernel_median_us"] / a["kernel_median_us"]) / np.log(b["pairs"] / a["pairs"])
        )
    return rows


def table(title: str, cmp) -> None:
    print(f"\n{title}")
    print(
        f"{'method':<16}{'median us':>11}{'p99 us':>10}{'success':>9}{'rel err':>10}"
        f"{'violation':>11}"
    )
    for m in cmp.methods:
        print(
            f"{m.name:<16}{m.median_us:>11.1f}{m.p99_us:>10.1f}{100 * m.success_rate:>8.0f}%"
            f"{m.max_rel_torque_error:>10.1e}{m.max_violation:>11.1e}"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=1000)
    ap.add_argument("--repeats", type=int, default=3, help="time each solve this often, keep min")
    ap.add_argument("--sweep-n", type=int, default=1000, help="torques per size of the sweep")
    ap.add_argument(
        "--sweep-ref", type=int, default=100, help="of those, solved by DAQP (slow at 192 pairs)"
    )
    ap.add_argument("--out", default="results/bench_allocators.json")
    args = ap.parse_args()
    load = os.getloadavg()
    sc = load_spacecraft()
    prob = problem_from_spacecraft(sc)
    bar = sys.stderr.isatty()
    full = compare_allocators(prob, n=args.n, repeats=args.repeats, seed=1, progress=bar)
    box = compare_allocators(
        prob.with_power_max(np.inf), n=args.n, repeats=args.repeats, seed=1, progress=bar
    )
    table(f"box + power limit ({prob.power_max_W:g} W), N = {args.n}", full)
    table(f"box only, N = {args.n}", box)

    def med(c, name):
        return next(m.median_us for m in c.methods if m.name == name)

    cvx = [m for m in full.methods if m.name.startswith("cvxpy-")]
    fastest_cvx = min(cvx, key=lambda m: m.median_us) if cvx else None

    # the whole call as users make it: default method, 24 pairs, box + power, same torques
    taus = random_torques(prob, args.n, seed=1)
    alloc = make_allocator(prob)
    alloc.solve(taus[0])
    whole, res = whole_calls(alloc, taus, args.repeats)
    read_all, _ = whole_calls(alloc, taus, args.repeats, read_all=True)
    kern = np.array([r.solve_time_us for r in res])
    whole_call = {
        "pairs": prob.n,
        "n_torques": args.n,
        "whole_call_median_us": float(np.median(whole)),
        "whole_call_p99_us": float(np.percentile(whole, 99)),
        "kernel_median_us": float(np.median(kern)),
        "whole_call_every_field_read_median_us": float(np.median(read_all)),
    }
    print(f"\nwhole solve() call, {DEFAULT_METHOD}, {prob.n} pairs, box + power, N = {args.n}")
    for k, v in whole_call.items():
        print(f"  {k}: {v:.3g}")

    sweep = pair_sweep(sc, args.sweep_n, args.sweep_ref, args.repeats)
    print(f"\npair sweep ({DEFAULT_METHOD}; pairs split 1/2/4/8 ways), N = {args.sweep_n}")
    print(
        f"{'pairs':>6}{'kernel med':>12}{'p99':>9}{'whole med':>11}{'success':>9}"
        f"{'fallbk':>8}{'ref med':>10}{'ref/def':>9}{'dJ max':>9}{'exp':>6}"
    )
    for r in sweep:
        print(
            f"{r['pairs']:>6}{r['kernel_median_us']:>12.1f}{r['kernel_p99_us']:>9.0f}"
            f"{r['whole_call_median_us']:>11.1f}{100 * r['success_rate']:>8.1f}%{r['fallbacks']:>8}"
            f"{r.get('reference_kernel_median_us', float('nan')):>10.0f}"
            f"{r.get('reference_over_default_kernel', float('nan')):>9.0f}"
            f"{r.get('max_rel_objective_diff', float('nan')):>9.1e}"
            f"{r.get('kernel_growth_exponent', float('nan')):>6.2f}"
        )
    at192 = next(r for r in sweep if r["pairs"] == 192)
    ratios = {
        "default_method": DEFAULT_METHOD,
        "default_full_median_us": med(full, DEFAULT_METHOD),
        "fastest_cvxpy": fastest_cvx.name if fastest_cvx else None,
        "fastest_cvxpy_over_default_full": (
            fastest_cvx.median_us / med(full, DEFAULT_METHOD) if fastest_cvx else None
        ),
        "default_box_median_us": med(box, DEFAULT_METHOD),
        "default_box_over_pinv_clip": med(box, DEFAULT_METHOD) / med(box, "pinv-clip"),
        "whole_call_median_us": whole_call["whole_call_median_us"],
        "whole_call_over_kernel": whole_call["whole_call_median_us"]
        / whole_call["kernel_median_us"],
        "every_field_read_over_whole_call": whole_call["whole_call_every_field_read_median_us"]
        / whole_call["whole_call_median_us"],
        "kernel_median_us_192": at192["kernel_median_us"],
        "success_rate_192": at192["success_rate"],
    }
    print(
        "\ntargets: default (box + power) median <= 15 us and >= 50x faster than the fastest "
        "cvxpy route; box only <= 5 us and within 2x of pinv-clip; whole solve() call <= 15 us "
        "at 24 pairs; at 192 pairs 100 % success and kernel median <= 25 us"
    )
    for k, v in ratios.items():
        print(f"  {k}: {v:.3g}" if isinstance(v, float) else f"  {k}: {v}")
    print(f"  load average at start (1, 5, 15 min): {load[0]:.2f} {load[1]:.2f} {load[2]:.2f}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "machine": {
                    "python": platform.python_version(),
                    "processor": platform.processor(),
                    "machine": platform.machine(),
                    "cpus": os.cpu_count(),
                    "load_average_at_start": list(load),
                    "load_average_at_end": list(os.getloadavg()),
                },
                "n": args.n,
                "box_and_power": full.to_dict(),
                "box_only": box.to_dict(),
                "whole_call": whole_call,
                "pair_sweep": sweep,
                "ratios": ratios,
            },
            indent=2,
        )
    )
    print(f"\nwritten {out}")


if __name__ == "__main__":
    main()
