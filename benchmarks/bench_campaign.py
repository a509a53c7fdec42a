"""Campaign throughput: 1 vs 2 Dask workers, and the per-run overhead against a bare loop.

Three measurements in one run, on the shipped problems/campaign_hold.toml shortened to
--duration s per run and --runs runs (defaults 12 runs of 300 s):

1. bare loop: the same runs flown in this process by run_closed_loop, the controllers built
   once and each run's scenario built beforehand (the flight time and nothing else);
2. the campaign on a LocalCluster with 1 worker (--runs/2 and --runs runs); 3. with 2 workers.

Reports the throughput ratio (2 workers / 1 worker, whole campaigns: target >= 1.7 on 2
cores), the per-run overhead of the campaign (the marginal cost of a run on one worker, the
slope between --runs/2 and --runs runs, minus its flight time in the bare loop: scenario
set-up, controller restore, scheduling, table writing), that overhead as a share of one 600 s
hold run's flight time (target < 5 %), and the campaign's fixed cost (cluster start,
validation, one controller build). Writes results/bench_campaign.json. Run it on an
otherwise idle machine.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import shutil
import tempfile
import time
from pathlib import Path


def bare_loop(spec) -> dict:
    from radopt.campaign.apply import scenario_for_run
    from radopt.campaign.worker import controllers_for, single_threaded
    from radopt.mpc.runner import run_closed_loop

    scs = [scenario_for_run(spec, i) for i in range(spec.runs)]
    with single_threaded():
        t0 = time.perf_counter()
        ctrl, backup, build_s = controllers_for(spec, scs[0])
        flights = []
        for sc in scs:
            ctrl, backup, _ = controllers_for(spec, sc)
            t1 = time.perf_counter()
            run_closed_loop(sc, ctrl, progress=False, backup=backup)
            flights.append(time.perf_counter() - t1)
        wall = time.perf_counter() - t0
    return {"wall_s": wall, "build_s": build_s, "flight_s": flights}


def campaign(spec, workers: int) -> dict:
    from radopt.campaign import run_campaign

    tmp = Path(tempfile.mkdtemp(prefix="radopt-bench-campaign-"))
    try:
        t0 = time.perf_counter()
        res = run_campaign(spec, tmp / "c", workers=workers, progress=False, plots=False)
        wall = time.perf_counter() - t0
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    assert res.report["failed"] == 0, res.report
    return {"workers": workers, "wall_s": wall, "runs_per_s": spec.runs / wall}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=12)
    ap.add_argument("--duration", type=float, default=300.0, help="seconds per run")
    ap.add_argument("--out", default="results/bench_campaign.json")
    args = ap.parse_args()
    from radopt.campaign import load_campaign

    spec = load_campaign("campaign_hold.toml", runs=args.runs, duration_s=args.duration)
    spec = dataclasses.replace(spec, keep_worst=0)
    n = spec.runs
    half = dataclasses.replace(spec, runs=n // 2)
    bare = bare_loop(spec)
    one_half = campaign(half, 1)
    one = campaign(spec, 1)
    two = campaign(spec, 2)
    flight = sum(bare["flight_s"])
    # marginal cost of a run on one worker (the slope between n/2 and n runs), minus its
    # flight: what the campaign adds per run (scenario set-up, restore, scheduling, writing)
    marginal = (one["wall_s"] - one_half["wall_s"]) / (n - n // 2)
    overhead = marginal - flight / n
    fixed = one["wall_s"] - n * marginal  # cluster start, validation, one controller build
    per_600 = flight / n * 600.0 / args.duration  # one 600 s run's flight time, s
    out = {
        "runs": n,
        "duration_s": args.duration,
        "bare_loop_wall_s": bare["wall_s"],
        "controller_build_s": bare["build_s"],
        "mean_flight_s": flight / n,
        "campaign_1_worker_half_runs_wall_s": one_half["wall_s"],
        "campaign_1_worker_wall_s": one["wall_s"],
        "campaign_2_workers_wall_s": two["wall_s"],
        "throughput_ratio_2_over_1": one["wall_s"] / two["wall_s"],
        "campaign_fixed_cost_s": fixed,
        "per_run_overhead_s": overhead,
        "flight_s_of_a_600_s_run": per_600,
        "overhead_share_of_a_600_s_run": overhead / per_600,
    }
    print(f"{n} runs of {args.duration:g} s (campaign_hold, full NMPC, MEKF)")
    print(f"  bare loop            {bare['wall_s']:8.1f} s  (build {bare['build_s']:.1f} s)")
    print(
        f"  campaign, 1 worker   {one['wall_s']:8.1f} s  "
        f"({n // 2} runs: {one_half['wall_s']:.1f} s)"
    )
    print(f"  campaign, 2 workers  {two['wall_s']:8.1f} s")
    print(f"  fixed cost of a campaign {fixed:.1f} s (cluster, validation, controller build)")
    print(f"  throughput 2 / 1 workers: {out['throughput_ratio_2_over_1']:.2f}x (target >= 1.7)")
    print(
        f"  per-run overhead {overhead:.2f} s = {100 * out['overhead_share_of_a_600_s_run']:.1f} "
        f"% of a 600 s run ({per_600:.1f} s of flight; target < 5 %)"
    )
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
