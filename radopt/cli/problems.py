"""`radopt problems list | copy`: the shipped files."""

from __future__ import annotations

import argparse

from radopt.cli.output import emit_json
from radopt.problems import PROBLEMS_DIR, copy_problem, list_problems


def cmd_problems_list(args: argparse.Namespace) -> int:
    infos = list_problems()
    if args.json:
        emit_json({"dir": str(PROBLEMS_DIR), "problems": [p.to_dict() for p in infos]})
        return 0
    width = max(len(p.name) for p in infos)
    for p in infos:
        print(f"{p.name:<{width}}  {p.kind:<10}  {p.description}")
    print(f"(files in {PROBLEMS_DIR}; `radopt problems copy NAME DIR` copies one)")
    return 0


def cmd_problems_copy(args: argparse.Namespace) -> int:
    paths = copy_problem(args.name, args.dir, overwrite=args.force)
    if args.json:
        emit_json({"name": args.name, "files": [str(p) for p in paths]})
    else:
        for p in paths:
            print(p)
    return 0
