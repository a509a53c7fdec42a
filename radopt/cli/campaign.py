"""`radopt campaign`, `campaign replay` and `budget`: Monte Carlo and error budgets."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from radopt.campaign import load_campaign, replay, run_campaign
from radopt.campaign.budget import INDICES as B_INDICES
from radopt.campaign.budget import SOURCES, error_budget, index_name
from radopt.campaign.runner import workers_cap
from radopt.cli.args import int_list
from radopt.cli.output import emit_json, fmt
from radopt.cli.tables import print_campaign
from radopt.errors import InputError, RadoptError
from radopt.outdir import locked_out_dir
from radopt.problems import resolve_problem


def cmd_campaign(args: argparse.Namespace) -> int:

    if args.target == "replay":
        return cmd_campaign_replay(args)
    if args.rest:
        raise InputError(
            f"campaign: unexpected {' '.join(args.rest)!r} (radopt campaign FILE [options] or "
            "radopt campaign replay DIR RUN_ID)"
        )

    spec = load_campaign(args.target, runs=args.runs, duration_s=args.duration)
    out = Path(args.out or f"results/campaign_{spec.name}")
    if args.workers is not None and args.scheduler is None:
        cap, why = workers_cap()
        if args.workers > cap:  # said where the user looks (the library logs it too)
            print(
                f"radopt: note: --workers {args.workers}: capped at {cap} ({why})", file=sys.stderr
            )
    res = run_campaign(
        spec,
        out,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
        progress=not args.json,
    )
    if args.json:
        emit_json(res.report)
    else:
        print_campaign(res.report)
        print(f"outputs in {out}/ (summary.json, figures/, worst/)")
    rep = res.report
    if rep["runs"] > 0 and rep["completed"] == 0:  # e.g. every worker died: never exit 0
        raise RadoptError(
            f"no run of the campaign completed ({rep['failed']} of {rep['runs']} failed; their "
            f"errors are in {out / 'runs.parquet'} and {out / 'failed'}/)"
        )
    return 0


def cmd_campaign_replay(args: argparse.Namespace) -> int:
    for name in ("runs", "duration", "workers", "scheduler"):
        if getattr(args, name) is not None:
            raise InputError(f"campaign replay: --{name} does not apply to a replay")
    if args.resume:
        raise InputError("campaign replay: --resume does not apply to a replay")
    if len(args.rest) != 2:
        raise InputError("campaign replay: expected DIR RUN_ID")
    folder, rid = args.rest
    try:
        run_id = int(rid, 10)
    except ValueError:
        raise InputError(f"campaign replay: RUN_ID must be a whole number, got {rid!r}") from None
    rep = replay(folder, run_id, args.out)
    if args.json:
        emit_json(rep)
    else:
        same = "matches the table" if rep["matches_table"] else "DIFFERS from the table"
        print(f"run {run_id} re-flown into {rep['out']}: {same}")
        for k, v in rep["metrics"].items():
            if v is not None:
                print(f"  {k:26s} {v:.6g}")
        for k, d in rep["differences"].items():
            print(f"  differs: {k}: table {d['table']!r}, replay {d['replay']!r}")
    return 0 if rep["matches_table"] else 1


def cmd_budget(args: argparse.Namespace) -> int:

    seeds = tuple(int(s) for s in int_list(args.seeds, "--seeds", 0, 2**32 - 1))
    sources = None
    if args.sources is not None:
        sources = tuple(s.strip() for s in args.sources.split(",") if s.strip())
    path = resolve_problem(args.file, kind="scenario")
    out = args.out or f"results/budget_{Path(path).stem}"
    with locked_out_dir(out):
        res = error_budget(
            path,
            controller=args.controller,
            seeds=seeds,
            duration_s=args.duration,
            sources=sources,
            out_dir=out,
            progress=not args.json,
        )
    d = dict(res.to_dict(), out_dir=str(out))
    if args.json:
        emit_json(d)
        return 0
    keys = [index_name(*i) for i in B_INDICES]
    print(
        f"error budget of {res.scenario} ({res.controller}, seeds {list(res.seeds)}, "
        f"{res.duration_s:g} s; indices at {100 * res.level:.4g} %, arcsec; contribution = "
        "sqrt(total^2 - without^2))"
    )
    w = max(len(k) for k in keys) + 1
    print(f"  {'source':<24}" + "".join(f"{k:>{w}}" for k in keys))
    print(f"  {'total':<24}" + "".join(f"{fmt(res.total[k], '.3g'):>{w}}" for k in keys))
    for s, _ in res.ranking() + [(s, 0) for s in res.contributions if s not in dict(res.ranking())]:
        c = res.contributions[s]
        print(f"  {s:<24}" + "".join(f"{fmt(c[k], '.3g'):>{w}}" for k in keys))
    print(f"  {'RSS of the above':<24}" + "".join(f"{fmt(res.rss[k], '.3g'):>{w}}" for k in keys))
    for s, why in res.skipped.items():
        print(f"  ({s}: {why})")
    print(f"  sources: {', '.join(f'{k} = {v[1]}' for k, v in SOURCES.items())}")
    print(f"outputs in {out}/ (budget.json, budget.jsonl, budget.png)")
    return 0
