"""`radopt solve`: a slew or spin-up optimised, then re-simulated."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import radopt.ocp as ocp
from radopt.cli.output import add_to_summary, emit_json, interrupted
from radopt.cli.tables import print_limits
from radopt.errors import InputError
from radopt.jsonio import write_json
from radopt.ocp.feasibility import time_budget_note, time_lower_bound
from radopt.ocp.progress import ProgressLine
from radopt.ocp.solve import compare_eigenaxis, summary_extras
from radopt.outdir import locked_out_dir
from radopt.problems import resolve_problem


def _solve_precheck_note(prob):
    """The pre-check's tight-time-budget note for an OCP (None when the budget is roomy)."""

    return time_budget_note(prob, time_lower_bound(prob))


def _solve_progress_line(args: argparse.Namespace):
    """IPOPT progress on stderr: on a terminal (not with --json), or asked for (--progress)."""

    if args.progress or (not args.json and sys.stderr.isatty()):
        return ProgressLine(sys.stderr)
    return None


INTERRUPTED_KEYS = ("iterations", "solve_time_s", "diagnosis", "stopped_in")
"""Keys an interrupted solve's summary.json always has (null where the stop came first)."""


def interrupted_summary(name: str, partial: dict | None, extras: dict) -> dict:
    """summary.json of a solve stopped by a signal: the same keys whatever it was doing (the
    build, an IPOPT solve, the diagnosis), null for what did not exist yet. stopped_in says
    where: "ipopt" (a solve, with its iterations so far), "diagnosis" (the elastic solve that
    names binding limits) or "outside_ipopt" (building the NLP or its compiled derivatives,
    re-simulating the plan)."""
    partial = dict(partial or {})
    if "iterations" in partial:
        where = "ipopt"
    elif "diagnosis" in partial:
        where = "diagnosis"
    else:
        where = "outside_ipopt"
    out = {"name": name, "status": "interrupted", **dict.fromkeys(INTERRUPTED_KEYS)}
    out.update(partial)
    out["stopped_in"] = where
    out.update(extras)
    return out


def cmd_solve(args: argparse.Namespace) -> int:
    limit = args.time_limit
    if limit is not None and not (math.isfinite(limit) and limit > 0):
        raise InputError(f"--time-limit must be a finite number of seconds > 0, got {limit!r}")
    src = resolve_problem(args.file, kind="ocp")
    prob = ocp.load_ocp(src)
    if (args.nlp or prob.solver.nlp) == "fatrop":  # name the flag the user gave, not a key
        for flag, given in (("--time-limit", limit is not None), ("--uncompiled", args.uncompiled)):
            if given:
                raise InputError(
                    f"{flag}: IPOPT's (a wall-clock limit / its reference derivatives), and the "
                    "NLP solver is Fatrop (--nlp or [solver] nlp); cap Fatrop with [solver] "
                    "max_iter, or use --nlp ipopt"
                )
    extras = summary_extras(prob)  # summary.json "limits" and "provenance"
    if limit is not None:
        try:
            prob = prob.with_(max_wall_time_s=float(limit))
        except InputError as exc:  # past solver.max_wall_time_s's range: name the flag
            raise InputError(f"--time-limit: {str(exc).split(': ', 1)[1]}") from None
    if args.uncompiled:  # CasADi's own derivatives: the reference route ([solver] compiled)
        prob = prob.with_(compiled=False)
    if args.nlp is not None:
        try:
            prob = prob.with_(nlp=args.nlp)
        except InputError as exc:  # e.g. an IPOPT-only [solver] key in the file
            raise InputError(f"--nlp {args.nlp}: {exc}") from None
    out = Path(args.out or f"results/{prob.name}")
    with locked_out_dir(out):
        if not args.json:
            print(
                f"solving {prob.name} ({prob.objective}, {prob.grid.intervals} intervals, "
                f"{prob.model.actuator} actuator); "
                + (
                    "Fatrop (no log file)"
                    if prob.solver.nlp == "fatrop"
                    else f"IPOPT log: {out / 'ipopt.log'}"
                ),
                flush=True,
            )
            note = _solve_precheck_note(prob)
            if note is not None:
                print(f"  pre-check: {note}", flush=True)
        bar = _solve_progress_line(args)  # IPOPT's iterations on stderr (None: quiet)
        try:
            res = ocp.solve_ocp(prob, log_file=out / "ipopt.log", progress=bar)
            if res.status.usable and prob.compare_eigenaxis and prob.maneuver == "slew":
                res = compare_eigenaxis(
                    prob, res, log_file=out / "ipopt_eigenaxis.log", progress=bar
                )
        except KeyboardInterrupt as exc:  # SIGINT or SIGTERM: say what was done, then stop
            if bar is not None:
                bar.close()
            summary = interrupted_summary(prob.name, getattr(exc, "radopt_partial", None), extras)
            write_json(out / "summary.json", summary)
            who = "Fatrop" if prob.solver.nlp == "fatrop" else "IPOPT"
            interrupted(exc, f"{who} stopped; summary in {out / 'summary.json'}")
            raise
        if bar is not None:
            bar.close()
        ocp.write_outputs(prob, res, out)
        add_to_summary(out / "summary.json", extras)
    d = res.to_dict()
    d.update(extras)
    d["out_dir"] = str(out)
    if args.json:
        emit_json(d)
    else:
        print(
            f"status {res.outcome} ({res.solver_status}) after {res.iterations} iterations, "
            f"{res.solve_time_s:.1f} s"
        )
        if res.status.usable:
            r = d["resim"]
            att = r["final_attitude_error_arcsec"]
            print(
                f"final time {res.final_time_s:.2f} s; re-simulated: attitude error "
                f"{'n/a' if att is None else f'{att:.3g} arcsec'}, rate error "
                f"{r['final_rate_error_radps']:.3g} rad/s, worst limit excess "
                f"{100 * r['max_violation_rel']:.3g} %"
            )
            if r.get("post_coast_s"):
                print(
                    f"after {r['post_coast_s']:g} s of coast (currents off): drift "
                    f"{r['post_coast_drift_arcsec']:.3g} arcsec, rate error "
                    f"{r['post_coast_rate_radps']:.3g} rad/s"
                )
            if res.eigenaxis:
                print(
                    f"eigenaxis manoeuvre: {res.eigenaxis.final_time_s:.2f} s "
                    f"({res.eigenaxis.time_ratio_eigenaxis_over_free:.3f}x the free "
                    "minimum time)"
                )
        for msg in res.diagnosis:
            print(f"  {msg}")
        print_limits(extras["limits"])
        print(f"outputs in {out}/")
    return 0 if res.status.usable else 1
