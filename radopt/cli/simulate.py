"""`radopt simulate`: an open-loop command schedule."""

from __future__ import annotations

import argparse
import sys

from radopt.cli.output import emit_json, fmt, interrupted
from radopt.dynamics import open_loop
from radopt.errors import PlantError
from radopt.outdir import locked_out_dir
from radopt.problems import resolve_problem


def cmd_simulate(args: argparse.Namespace) -> int:
    prob = open_loop.load_open_loop(resolve_problem(args.file, kind="open-loop"))
    out = args.out or f"results/{prob.name}"
    with locked_out_dir(out):
        try:
            summary, _ = open_loop.run_open_loop(
                prob, out, progress=not args.json and sys.stderr.isatty()
            )
        except KeyboardInterrupt as exc:
            interrupted(exc, f"summary in {out}/summary.json, the intervals done in log.csv")
            raise
    summary["out_dir"] = str(out)
    failed = summary.get("status") == "plant_failed"
    if args.json:
        emit_json(summary)
    else:
        print(
            f"{summary['name']}: {summary['steps']} steps of {prob.dt_s:g} s "
            f"({summary['actuator']} actuator) in {summary['wall_time_s']:.2f} s wall "
            f"({fmt(summary['realtime_factor'], '.0f')}x real time)"
            + ("; plant failed" if failed else "")
        )
        skip = ("name", "steps", "actuator", "wall_time_s", "realtime_factor", "figures", "error")
        for k, v in summary.items():
            if k not in skip:
                print(f"  {k}: {v}")
        print(
            f"outputs in {out}/ (summary.json, trajectory.npz, trajectory.csv, log.csv, "
            "trajectory.png)"
        )
    if failed:
        raise PlantError(summary["error"])
    return 0
