"""`radopt design`: the actuators sized, a Pareto set against torque and power."""

from __future__ import annotations

import argparse
from pathlib import Path

from radopt.cli.output import emit_json, fmt, interrupted
from radopt.design import load_design, search, write_outputs
from radopt.design.solve import INTERRUPTED_KEYS
from radopt.jsonio import write_json
from radopt.outdir import locked_out_dir
from radopt.problems import resolve_problem
from radopt.signals import stopped_summary


def _stopped(exc: KeyboardInterrupt, name: str, out: Path, partial: dict | None) -> None:
    """design.json of a search stopped by a signal: INTERRUPTED_KEYS whatever the stage."""
    partial = dict(partial or {})
    stage = partial.pop("stopped_in", None) or "build"
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "design.json", stopped_summary(name, INTERRUPTED_KEYS, stage, partial))
    interrupted(exc, f"what was done in {out / 'design.json'}")


def cmd_design(args: argparse.Namespace) -> int:

    prob = load_design(resolve_problem(args.file, kind="design"))
    out = Path(args.out or f"results/{prob.name}")
    with locked_out_dir(out):
        if not args.json:
            print(f"designing {prob.name}: {', '.join(prob.objectives)}; outputs in {out}/")
        try:
            result = search(prob, progress=not args.json)
        except KeyboardInterrupt as exc:
            _stopped(exc, prob.name, out, getattr(exc, "radopt_partial", None))
            raise
        try:
            d = write_outputs(result, out)
        except KeyboardInterrupt as exc:
            n = result.n_candidates
            done = dict(candidates=n, candidates_done=n, n_solves=result.n_solves)
            done.update(points_found=len(result.all_points), stopped_in="writing")
            _stopped(exc, prob.name, out, done)
            raise
    if args.json:
        emit_json(d)
        return 0
    for i, x in enumerate(d["designs"]):
        print(
            f"{'*' if i == d['chosen'] else ' '}{i:2d} {x['gas']:9s} {x['ted']:14s} "
            f"{x['pairs_per_face']}/face, {x['pressure_Pa']:.3g} Pa, gap "
            f"{1e3 * x['gap_m']:.3g} mm, {100 * x['vane_length_m']:.3g} x "
            f"{100 * x['vane_width_m']:.3g} cm: {x['power_W']:.3g} W, "
            f"{1e3 * x['actuator_mass_kg']:.3g} g, margin {x['torque_margin']:.3g}, "
            f"Kn {x['kn_range'][0]:.3g}-{x['kn_range'][1]:.3g}"
        )
    fc = d.get("flown_check", {})
    print(
        f"chosen: design {d['chosen']} ({d['designs'][d['chosen']]['spacecraft_file']}); "
        f"flown (paper) model torque margin {fmt(fc.get('torque_margin'), '.3g')}; "
        f"{len(d['designs'])} designs in {d['solve_time_s']:.1f} s"
    )
    print(f"fly it: radopt mpc {d['scenario_file']} --controller pd --duration 20")
    return 0
