"""Allocator speed and accuracy, side by side in one run (ratios, not absolute times).

Runs every installed method on N random torques (30 % outside the attainable set) twice: with
the box and power limits, and with the box only. Prints the table and the target ratios and
writes results/bench_allocators.json.

    python benchmarks/bench_allocators.py [--n 1000] [--out results/bench_allocators.json]
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

from radopt.allocation import DEFAULT_METHOD, problem_from_spacecraft
from radopt.allocation.compare import compare_allocators
from radopt.spacecraft.loader import load_spacecraft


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
    ap.add_argument("--out", default="results/bench_allocators.json")
    args = ap.parse_args()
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
    fastest_cvx = min(cvx, key=lambda m: m.median_us)
    ratios = {
        "default_method": DEFAULT_METHOD,
        "default_full_median_us": med(full, DEFAULT_METHOD),
        "fastest_cvxpy": fastest_cvx.name,
        "fastest_cvxpy_over_default_full": fastest_cvx.median_us / med(full, DEFAULT_METHOD),
        "default_box_median_us": med(box, DEFAULT_METHOD),
        "default_box_over_pinv_clip": med(box, DEFAULT_METHOD) / med(box, "pinv-clip"),
    }
    print(
        "\ntargets: default (box + power) median <= 15 us and >= 50x faster than the fastest "
        "cvxpy route; box only <= 5 us and within 2x of pinv-clip"
    )
    for k, v in ratios.items():
        print(f"  {k}: {v:.3g}" if isinstance(v, float) else f"  {k}: {v}")
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(
        json.dumps(
            {
                "machine": {
                    "python": platform.python_version(),
                    "processor": platform.processor(),
                    "machine": platform.machine(),
                },
                "n": args.n,
                "box_and_power": full.to_dict(),
                "box_only": box.to_dict(),
                "ratios": ratios,
            },
            indent=2,
        )
    )
    print(f"\nwritten {out}")


if __name__ == "__main__":
    main()
