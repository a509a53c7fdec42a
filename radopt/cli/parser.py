"""The argument parser of every command; each handler is imported when its command runs,
so `radopt --help` and a bad argument stay quick.

A command's handler is `radopt.cli.<module>.<function>` (`command(module, function)`): the
module holds the command and imports what it needs at its top.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Callable

from radopt import __version__
from radopt.cli.args import (
    BENCH_STEPS_MAX,
    COMPARE_N_MAX,
    SPACECRAFT_HELP,
    TEMPERATURE,
    float_arg,
    folder_arg,
    int_arg,
    plot_arg,
)
from radopt.estimation.config import ESTIMATOR_TYPES
from radopt.mpc.registry import CONTROLLERS, REGISTRY

DESCRIPTION = "Command-line interface: a thin layer over the library."


def command(module: str, function: str) -> Callable[[argparse.Namespace], int]:
    """The handler radopt.cli.<module>.<function>, imported when the command runs."""

    def run(args: argparse.Namespace) -> int:
        mod = importlib.import_module(f"radopt.cli.{module}")
        return getattr(mod, function)(args)

    run.__qualname__ = f"radopt.cli.{module}.{function}"
    return run


def _add_paper(sub: argparse._SubParsersAction) -> None:
    paper = sub.add_parser("paper", help="reproduce the source paper (Nallapu et al. 2017)")
    psub = paper.add_subparsers(dest="paper_cmd", required=True)
    t1 = psub.add_parser("table1", help="Table 1 side by side with the reproduction")
    t1.add_argument("--temperature", type=TEMPERATURE, default=293.15, help="gas temperature, K")
    t1.add_argument("--json", action="store_true", help="print one JSON object")
    t1.set_defaults(func=command("paper", "cmd_paper_table1"))
    fg = psub.add_parser("figures", help="write Figs. 7, 9-11 and a regime map as PNG")
    fg.add_argument("--out", type=folder_arg, required=True, help="output folder")
    fg.add_argument("--temperature", type=TEMPERATURE, default=293.15, help="gas temperature, K")
    fg.add_argument("--json", action="store_true", help="print the written paths as JSON")
    fg.set_defaults(func=command("paper", "cmd_paper_figures"))


def _add_allocation(sub: argparse._SubParsersAction) -> None:
    g = sub.add_parser("geometry", help="effectiveness matrix, singular values, 3-D picture")
    g.add_argument("--spacecraft", default=None, help=SPACECRAFT_HELP)
    g.add_argument("--json", action="store_true")
    g.add_argument("--plot", type=plot_arg, default=None, metavar="FILE.png")
    g.set_defaults(func=command("allocation", "cmd_geometry"))
    a = sub.add_parser("allocate", help="map a body torque onto the vane pairs")
    a.add_argument("--torque", required=True, metavar="TX,TY,TZ", help="N m, one argument")
    a.add_argument("--method", default="active-set")
    a.add_argument("--failed", default=None, metavar="I,J", help="failed pair indices (held 0)")
    a.add_argument("--spacecraft", default=None, help=SPACECRAFT_HELP)
    a.add_argument("--json", action="store_true")
    a.set_defaults(func=command("allocation", "cmd_allocate"))
    al = sub.add_parser("allocators", help="allocation methods")
    alsub = al.add_subparsers(dest="allocators_cmd", required=True)
    c = alsub.add_parser("compare", help="all methods side by side on random torques")
    c.add_argument(
        "--n", type=int_arg(1, COMPARE_N_MAX), default=200, help="number of random torques"
    )
    c.add_argument("--seed", type=int_arg(0, 2**32 - 1), default=0)
    c.add_argument("--methods", default=None, help="comma-separated subset")
    c.add_argument("--spacecraft", default=None, help=SPACECRAFT_HELP)
    c.add_argument("--json", action="store_true")
    c.add_argument("--plot", type=plot_arg, default=None, metavar="FILE.png")
    c.set_defaults(func=command("allocation", "cmd_allocators_compare"))
    ls = alsub.add_parser("list", help="installed methods")
    ls.add_argument("--json", action="store_true")
    ls.set_defaults(func=command("allocation", "cmd_allocators_list"))


def _add_dynamics(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("simulate", help="open-loop run of a command schedule in a problem file")
    s.add_argument("file", help="problem TOML or shipped name, e.g. open_loop_step")
    s.add_argument(
        "--out", type=folder_arg, default=None, help="output folder (default results/<name>)"
    )
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=command("simulate", "cmd_simulate"))


def _add_ocp(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("solve", help="optimise a slew or spin-up, then re-simulate it")
    s.add_argument("file", help="problem TOML or shipped name, e.g. slew_90deg")
    s.add_argument(
        "--out", type=folder_arg, default=None, help="output folder (default results/<name>)"
    )
    s.add_argument(
        "--time-limit",
        type=float,
        default=None,
        metavar="S",
        help="IPOPT wall-clock limit, s (overrides [solver] max_wall_time_s)",
    )
    s.add_argument(
        "--progress",
        action="store_true",
        help="IPOPT progress (iteration, objective, infeasibility) on stderr even when it is "
        "not a terminal (on a terminal it shows anyway, except with --json)",
    )
    s.add_argument(
        "--uncompiled",
        action="store_true",
        help="CasADi's own NLP derivatives instead of the compiled structured ones (the "
        "reference route; same optimum, slower; [solver] compiled = false)",
    )
    s.add_argument(
        "--nlp",
        choices=("ipopt", "fatrop"),
        default=None,
        help="NLP solver (overrides [solver] nlp): ipopt, or fatrop on the same NLP ordered "
        "stage by stage",
    )
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=command("solve", "cmd_solve"))


def _add_run_options(p: argparse.ArgumentParser) -> None:
    """--duration and --estimator of the closed-loop commands."""
    p.add_argument("--duration", type=float, default=None, help="shorten the run, s")
    p.add_argument(
        "--estimator",
        choices=ESTIMATOR_TYPES,
        default=None,
        help="override [estimator] type: mekf (sensors + filters) or truth (oracle)",
    )


def _add_mpc(sub: argparse._SubParsersAction) -> None:
    m = sub.add_parser("mpc", help="fly a closed-loop scenario")
    m.add_argument("file", help="scenario TOML or shipped name, e.g. hold_srp")
    m.add_argument(
        "--controller",
        default="full",
        help="; ".join(f"{e.name}: {e.description}" for e in REGISTRY.values()),
    )
    _add_run_options(m)
    m.add_argument("--out", type=folder_arg, default=None)
    m.add_argument("--json", action="store_true")
    m.set_defaults(func=command("closed_loop", "cmd_mpc"))
    c = sub.add_parser("compare-controllers", help="the three controllers on one scenario")
    c.add_argument("file", help="scenario TOML or shipped name, e.g. hold_srp")
    _add_run_options(c)
    c.add_argument(
        "--out",
        type=folder_arg,
        default=None,
        help="folder for the overlay figure and each controller's outputs "
        "(default results/<name>_compare)",
    )
    c.add_argument(
        "--controllers",
        default=None,
        metavar="A,B",
        help="comma-separated subset of full, full-ipopt, torque, pd (default full,torque,pd)",
    )
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=command("closed_loop", "cmd_compare_controllers"))
    sm = sub.add_parser("summarize", help="headline summary of a closed-loop log.jsonl")
    sm.add_argument("log", help="log.jsonl of a run (also one cut short or damaged)")
    sm.add_argument("--json", action="store_true")
    sm.set_defaults(func=command("closed_loop", "cmd_summarize"))
    b = sub.add_parser("bench", help="benchmarks")
    bsub = b.add_subparsers(dest="bench_cmd", required=True)
    bm = bsub.add_parser("mpc", help="NMPC (RTI) vs IPOPT vs torque-level MPC step times")
    bm.add_argument("--file", default=None, help="scenario TOML or shipped name (hold_srp)")
    bm.add_argument("--steps", type=int_arg(2, BENCH_STEPS_MAX), default=40)
    bm.add_argument("--ipopt-steps", type=int_arg(2, BENCH_STEPS_MAX), default=15)
    bm.add_argument(
        "--horizons",
        default=None,
        help="horizon sweep of the dense and structured NMPC, e.g. 10,20,40,80 (default: none)",
    )
    bm.add_argument("--sweep-steps", type=int_arg(2, BENCH_STEPS_MAX), default=10)
    bm.add_argument(
        "--dense-max-horizon",
        type=int_arg(1, 10_000),
        default=40,
        help="skip the dense NMPC above this horizon (N = 80 needs ~10 GB; default 40)",
    )
    bm.add_argument("--peers", action="store_true", help="also run the peers (HPIPM route, ...)")
    bm.add_argument(
        "--busy",
        type=int_arg(0, 64),
        default=0,
        metavar="K",
        help="also time the full NMPC with K CPU-bound processes running (e.g. 2)",
    )
    bm.add_argument(
        "--loop-steps",
        type=int_arg(2, BENCH_STEPS_MAX),
        default=None,
        help="steps of the in-loop run (full_nmpc_in_loop_median_ms; default: the whole "
        "scenario, as `radopt mpc` flies it)",
    )
    bm.add_argument("--plot", default=None, help="PNG of step time against the horizon")
    bm.add_argument("--json", action="store_true")
    bm.set_defaults(func=command("closed_loop", "cmd_bench_mpc"))


def _add_problems(sub: argparse._SubParsersAction) -> None:
    pr = sub.add_parser("problems", help="the shipped spacecraft and problem files")
    psub = pr.add_subparsers(dest="problems_cmd", required=True)
    ls = psub.add_parser("list", help="name, kind and description of every shipped file")
    ls.add_argument("--json", action="store_true")
    ls.set_defaults(func=command("problems", "cmd_problems_list"))
    cp = psub.add_parser("copy", help="copy a shipped file and its spacecraft into DIR")
    cp.add_argument("name", help="shipped name, e.g. hold_srp (see `radopt problems list`)")
    cp.add_argument("dir", help="destination folder (created if missing)")
    cp.add_argument("--force", action="store_true", help="overwrite files that differ")
    cp.add_argument("--json", action="store_true")
    cp.set_defaults(func=command("problems", "cmd_problems_copy"))


def _add_design(sub: argparse._SubParsersAction) -> None:
    s = sub.add_parser("design", help="size the actuators: Pareto set against torque and power")
    s.add_argument("file", help="design problem TOML or shipped name, e.g. design_3u")
    s.add_argument(
        "--out", type=folder_arg, default=None, help="output folder (default results/<name>)"
    )
    s.add_argument("--json", action="store_true")
    s.set_defaults(func=command("design", "cmd_design"))


def _add_campaign(sub: argparse._SubParsersAction) -> None:
    c = sub.add_parser(
        "campaign",
        help="Monte Carlo campaign on Dask (radopt campaign FILE | campaign replay DIR RUN_ID)",
        description="radopt campaign FILE [options]: fly a dispersed campaign; "
        "radopt campaign replay DIR RUN_ID [--out D]: re-fly one run of it with full logs.",
    )
    c.add_argument("target", help="campaign file (path or shipped name), or 'replay'")
    c.add_argument("rest", nargs="*", help="after 'replay': DIR RUN_ID")
    c.add_argument("--runs", type=int_arg(1, 1_000_000), default=None, help="number of runs")
    c.add_argument(
        "--duration",
        type=float_arg(1e-3, 1e6, "s"),
        default=None,
        help="length of every run, s (at most the scenario's duration_s)",
    )
    c.add_argument(
        "--workers",
        type=int_arg(1, 512),
        default=None,
        help="local worker processes, one thread each (default: one per core)",
    )
    c.add_argument(
        "--scheduler",
        default=None,
        help="a Dask scheduler address (tcp://host:port) or scheduler file: run there",
    )
    c.add_argument(
        "--out",
        type=folder_arg,
        default=None,
        help="output folder (default results/campaign_<name>; replay: DIR/replay/run_N)",
    )
    c.add_argument("--resume", action="store_true", help="skip the runs already in the table")
    c.add_argument("--json", action="store_true")
    c.set_defaults(func=command("campaign", "cmd_campaign"))


def _add_budget(sub: argparse._SubParsersAction) -> None:
    b = sub.add_parser(
        "budget",
        help="pointing error budget of a scenario: each error source switched off in turn",
    )
    b.add_argument("file", help="closed-loop scenario (path or shipped name)")
    b.add_argument("--controller", default="full", choices=CONTROLLERS)
    b.add_argument("--seeds", default="1,2", help="comma-separated run seeds (default 1,2)")
    b.add_argument(
        "--duration",
        type=float_arg(1e-3, 1e6, "s"),
        default=None,
        help="length of every run, s (at most the scenario's duration_s)",
    )
    b.add_argument("--sources", default=None, help="comma-separated sources (default all)")
    b.add_argument("--out", type=folder_arg, default=None, help="output folder")
    b.add_argument("--json", action="store_true")
    b.set_defaults(func=command("campaign", "cmd_budget"))


_REGISTRARS: list[Callable[[argparse._SubParsersAction], None]] = [
    _add_paper,
    _add_allocation,
    _add_dynamics,
    _add_ocp,
    _add_mpc,
    _add_problems,
    _add_design,
    _add_campaign,
    _add_budget,
]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, no usage dump
        sys.stderr.write(f"radopt: error: {message}\n")
        raise SystemExit(2)


def build_parser() -> argparse.ArgumentParser:
    """The radopt argument parser with every sub-command registered."""
    parser = _Parser(prog="radopt", description=DESCRIPTION)
    parser.add_argument("--version", action="version", version=f"radopt {__version__}")
    sub = parser.add_subparsers(dest="cmd", required=True, parser_class=_Parser)
    for register in _REGISTRARS:
        register(sub)
    return parser
