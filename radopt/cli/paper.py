"""`radopt paper table1 | figures`: the source paper reproduced."""

from __future__ import annotations

import argparse

from radopt.cli.output import emit_json
from radopt.reproduction.figures import write_paper_figures
from radopt.reproduction.table1 import reproduce_table1


def cmd_paper_table1(args: argparse.Namespace) -> int:
    tab = reproduce_table1(args.temperature)
    if args.json:
        emit_json(tab.to_dict())
        return 0
    print(f"Paper Table 1 reproduced at T = {tab.temperature_K:g} K (paper preset)\n")
    hdr = (
        f"{'gas':<4}{'p paper':>9}{'p(λ=1mm)':>10}{'diff':>8}{'λ col':>9}{'λ rebuilt':>10}"
        f"{'F/K pair':>11}{'dT paper':>10}{'dT design':>11}"
    )
    print(hdr)
    print(
        f"{'':<4}{'[Pa]':>9}{'[Pa]':>10}{'[%]':>8}{'[nm]':>9}{'[nm]':>10}{'[N/K]':>11}"
        f"{'[K]':>10}{'[K]':>11}"
    )
    for r in tab.rows:
        print(
            f"{r.gas:<4}{r.paper_pressure_Pa:>9.2f}{r.pressure_for_lambda_1mm_Pa:>10.3f}"
            f"{100 * r.pressure_rel_diff:>8.2f}{1e9 * r.paper_lambda_column_m:>9.1f}"
            f"{1e9 * r.lambda_column_reconstructed_m:>10.1f}{r.force_per_K_per_pair_N:>11.3e}"
            f"{r.paper_dT_K:>10.3f}{r.dT_for_design_force_K:>11.4f}"
        )
    print("\nNotes:")
    for n in tab.notes:
        print(f"- {n}")
    return 0


def cmd_paper_figures(args: argparse.Namespace) -> int:
    paths = write_paper_figures(args.out, args.temperature)
    if args.json:
        emit_json({"figures": [str(p) for p in paths]})
    else:
        for p in paths:
            print(p)
    return 0
