"""Command-line interface: a thin layer over the library.

Every command prints a human-readable summary, or with --json one JSON object on stdout.
Errors print one line to stderr and exit with status 2 (bad input) or 1 (failure).
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Callable, Sequence
from typing import Any

from radopt.errors import InputError, RadoptError

Handler = Callable[[argparse.Namespace], int]


def _emit_json(obj: Any) -> None:
    json.dump(obj, sys.stdout, indent=2, allow_nan=False)
    sys.stdout.write("\n")


# --- paper -----------------------------------------------------------------------------------


def _cmd_paper_table1(args: argparse.Namespace) -> int:
    from radopt.reproduction.table1 import reproduce_table1

    tab = reproduce_table1(args.temperature)
    if args.json:
        _emit_json(tab.to_dict())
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


def _cmd_paper_figures(args: argparse.Namespace) -> int:
    from radopt.reproduction.figures import write_paper_figures

    paths = write_paper_figures(args.out, args.temperature)
    if args.json:
        _emit_json({"figures": [str(p) for p in paths]})
    else:
        for p in paths:
            print(p)
    return 0


def _add_paper(sub: argparse._SubParsersAction) -> None:
    paper = sub.add_parser("paper", help="reproduce the source paper (Nallapu et al. 2017)")
    psub = paper.add_subparsers(dest="paper_cmd", required=True)
    t1 = psub.add_parser("table1", help="Table 1 side by side with the reproduction")
    t1.add_argument("--temperature", type=float, default=293.15, help="gas temperature, K")
    t1.add_argument("--json", action="store_true", help="print one JSON object")
    t1.set_defaults(func=_cmd_paper_table1)
    fg = psub.add_parser("figures", help="write Figs. 7, 9-11 and a regime map as PNG")
    fg.add_argument("--out", required=True, help="output folder")
    fg.add_argument("--temperature", type=float, default=293.15, help="gas temperature, K")
    fg.add_argument("--json", action="store_true", help="print the written paths as JSON")
    fg.set_defaults(func=_cmd_paper_figures)


# --- entry point -----------------------------------------------------------------------------

_REGISTRARS: list[Callable[[argparse._SubParsersAction], None]] = [_add_paper]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        sys.stderr.write(f"radopt: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The radopt argument parser with every sub-command registered."""
    parser = _Parser(prog="radopt", description=__doc__.splitlines()[0])
    sub = parser.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    for register in _REGISTRARS:
        register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; return the exit status."""
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args))
    except InputError as exc:
        sys.stderr.write(f"radopt: error: {exc}\n")
        return 2
    except (RadoptError, ValueError, OSError) as exc:
        sys.stderr.write(f"radopt: error: {exc}\n")
        return 1
    except KeyboardInterrupt:
        sys.stderr.write("radopt: interrupted\n")
        return 130


if __name__ == "__main__":
    raise SystemExit(main())
