"""Closed-loop runner: controller against the (mismatched) plant, with fallbacks and a log.

Every step: failures due at t are applied (plant currents forced to 0, controller told), the
controller sees the delayed, noisy measurement (radopt.mpc.sensing) and returns a command
through the fallbacks of radopt.mpc.supervisor (shifted plan, then the PD baseline; each
fallback counted and logged). One JSON line per step streams to log.jsonl (radopt.mpc.run_log),
so a run cut short keeps what it did, and `summarize_log` rebuilds the summary from the log.
The parts are public: docs/mpc.md writes the same loop by hand.
"""

from __future__ import annotations

import contextlib
import dataclasses
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from radopt.dynamics.plant import Plant
from radopt.dynamics.quaternion import attitude_error_small_rad
from radopt.errors import InputError, PlantError
from radopt.estimation.rotation import attitude_errors_rad
from radopt.fdir.faults import faults_of_failures
from radopt.fdir.injection import PlantFaults
from radopt.fdir.report import fdir_report
from radopt.jsonio import write_json
from radopt.mpc.base import Controller
from radopt.mpc.progress import progress_bar
from radopt.mpc.registry import REGISTRY
from radopt.mpc.run_log import RunLog, summarize_log
from radopt.mpc.run_metrics import (
    control_filter_report,
    limit_excess,
    pointing_error_arcsec,
    pointing_kind,
    pointing_summary,
    rate_error_radps,
    run_status,
    steady_window_s,
    summarize_run,
)
from radopt.mpc.scenario import MpcScenario
from radopt.mpc.sensing import make_sensing
from radopt.mpc.supervisor import Command, CommandSupervisor
from radopt.provenance import provenance
from radopt.signals import InterruptGuard, check_terminated, deferred_signals
from radopt.units import ARCSEC_RAD as ARCSEC

__all__ = [
    "FailureSchedule",
    "apply_command",
    "RunOutput",
    "finish_run",
    "log_row",
    "make_backup",
    "measurement_uncertainty",
    "quantise_command",
    "make_controller",
    "make_supervisor",
    "pointing_error_arcsec",
    "pointing_kind",
    "rate_error_radps",
    "run_closed_loop",
    "run_status",
    "summarize_log",
    "steady_window_s",
    "summarize_run",
]


def measurement_uncertainty(sc: MpcScenario) -> dict[str, float]:
    """How far the vane temperatures the controller sees may be from the truth, for the
    torque-level power guard: the estimator's dT knowledge (the loader's
    scenario.dT_knowledge_K, the same allowance the NMPC's dT bound makes), or the truth
    sensing's delay (exact, but delay_steps intervals old), and the command latency (the
    previous command still acts that long after the sample the new one is computed from)."""
    age = sc.delay_steps * sc.dt_s if sc.estimator.type == "truth" else 0.0
    age += sc.command_latency_s
    return {"dT_uncertainty_K": sc.nmpc.dT_uncertainty_K, "measurement_age_s": age}


def _torque_level_common(sc: MpcScenario) -> dict[str, Any]:
    """Keyword arguments every torque-level controller of a scenario takes."""
    return {
        "allocator": sc.allocator,
        "current_max_A": sc.nmpc.current_max_A,
        **measurement_uncertainty(sc),
    }


def make_controller(sc: MpcScenario, name: str) -> Controller:
    """The controller `name` of the registry (radopt.mpc.registry: full | full-dense |
    full-ipopt | torque | pd) built for the scenario."""
    entry = REGISTRY.get(name)
    if entry is None:
        raise InputError(f"unknown controller {name!r}; one of {', '.join(REGISTRY)}")
    return entry.build(sc, _torque_level_common(sc))


@dataclass
class RunOutput:
    """Summary plus the arrays behind the plots."""

    summary: dict
    t_s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    pointing_arcsec: np.ndarray
    solve_ms: np.ndarray
    power_W: np.ndarray
    dT_K: np.ndarray
    knudsen: np.ndarray
    fallback: list
    knowledge_arcsec: np.ndarray | None = None  # (k, 3) estimate vs truth at the samples
    filter_sigma_arcsec: np.ndarray | None = None  # (k, 3) the filter's own 1-sigma
    # (t_s, AxisErrors, knowledge t_s, knowledge AxisErrors | None), rad (radopt.pointing)
    pointing_errors: tuple | None = None


def make_backup(sc: MpcScenario) -> Controller:
    """The last-resort baseline of a scenario: the registry's PD (quaternion PD through the
    allocator), built anew."""
    return make_controller(sc, "pd")


def make_supervisor(
    sc: MpcScenario, controller: str | Controller, backup: Controller | None = None
) -> CommandSupervisor:
    """The named (or given) controller with the scenario's fallbacks around it (backup: the
    last-resort controller, default make_backup(sc))."""
    ctrl = make_controller(sc, controller) if isinstance(controller, str) else controller
    return CommandSupervisor(
        ctrl,
        make_backup(sc) if backup is None else backup,
        sc.model.layout,
        dt_s=sc.dt_s,
        late_fraction=sc.late_fraction,
        max_error_rad=sc.max_error_rad,
        force_failure_steps=tuple(sc.force_failure_steps),
    )


class FailureSchedule:
    """Pair failures of a scenario, released as their times come."""

    def __init__(self, failures) -> None:
        self._queue = sorted(failures)
        self.failed: list[int] = []

    def due(self, t_s: float) -> bool:
        """Move the failures due by t_s into ``failed``; True if any did."""
        changed = False
        while self._queue and self._queue[0][0] <= t_s:
            self.failed.append(self._queue.pop(0)[1])
            changed = True
        return changed


def make_plant_faults(sc: MpcScenario) -> PlantFaults:
    """The plant's faults of a scenario: its [[faults]] and its failures (TEDs open)."""
    faults = tuple(sc.faults) + faults_of_failures(sc.failures)
    return PlantFaults(faults, sc.model.layout.n_pairs, seed=sc.seed)


def log_row(
    sc: MpcScenario, k: int, t_s: float, x: np.ndarray, cmd: Command, params, point: float
) -> dict:
    """One log.jsonl row for the true state x reached at t_s after the command of step k."""
    lay = sc.model.layout
    y = sc.model.evaluate_outputs(x, cmd.currents_A, params.to_vector())
    return {
        "step": k,
        "t_s": t_s,
        "pointing_arcsec": point,
        "w_radps": lay.rate_radps(x).tolist(),
        "max_abs_dT_K": float(np.abs(lay.dT_K(x)).max()),
        "power_W": float(y["power_W"][0]),
        "solve_time_ms": cmd.result.solve_time_ms,
        "status": cmd.result.status.value,
        "fallback": cmd.fallback,
        "kn_min": float(y["knudsen"].min()),
        "kn_max": float(y["knudsen"].max()),
        "max_abs_current_A": float(np.abs(cmd.currents_A).max()),
    }


def run_closed_loop(
    sc: MpcScenario,
    controller: str | Controller = "full",
    out_dir: str | Path | None = None,
    progress: bool = True,
    backup: Controller | None = None,
    plant_faults: PlantFaults | None = None,
) -> RunOutput:
    """Fly the scenario with the named controller; stream log.jsonl to out_dir if given.

    backup: the supervisor's last-resort controller (default: a new make_backup(sc)).
    plant_faults: the plant's faults (default make_plant_faults(sc): the scenario's
    [[faults]] and failures). They act on the plant and its sensors only; with the estimator
    the flight software's FaultMonitor finds them from the readings (radopt.fdir).

    Built from parts a user can recombine (docs/mpc.md shows a loop written by hand):
    make_sensing (sensors + estimator, or the truth: what the controller sees),
    CommandSupervisor (controller with fallbacks), apply_command (the plant over one interval
    with the command latency), RunLog, and finish_run (outputs, summary, files).
    """
    k_steps = int(round(sc.duration_s / sc.dt_s))
    bar = None
    if progress:  # before the build (the full NMPC takes seconds): a "building" stage
        label = f"{sc.name}/{controller if isinstance(controller, str) else controller.name}"
        bar = progress_bar(k_steps, f"{label}: building controller")
    if plant_faults is None:  # the plant's truth: the one reader of the scenario's faults
        plant_faults = make_plant_faults(sc)
    events: list[dict] = []  # the fault monitor's decisions, also streamed to the log
    log = None

    def log_event(e: dict) -> None:
        events.append(e["fdir"])
        if log is not None:
            log.write(e)

    try:
        sup = make_supervisor(sc, controller, backup)
        sensing = make_sensing(sc, plant_faults, log=log_event)
        plant = Plant(sc.model, sc.plant_params, dt_s=sc.dt_s)
    except BaseException:
        if bar is not None:
            bar.close()
        raise
    if bar is not None:
        bar.set_description(f"{sc.name}/{sup.controller.name}")
    monitor = getattr(sensing, "monitor", None)
    # estimator truth: the controllers see the plant's true state, its TEDs included, so the
    # supervisor is told of a TED fault when it happens; with the estimator only the fault
    # monitor tells it ([fdir] monitor = false: nobody does)
    oracle = monitor is None  # the truth estimator, or [fdir] monitor = false
    failures = FailureSchedule(plant_faults.ted_onsets()) if oracle else None
    in_orbit, env_prev = sc.orbit is not None, None
    housing = make_housing(sc)  # the faces' housings (sinks) in orbit, if modelled
    lay = sc.model.layout
    nu = sc.model.nu
    x = sc.x0.copy()
    X = np.empty((k_steps + 1, x.size))
    X[0] = x
    U = np.zeros((k_steps, nu))
    u_sent = np.zeros(nu)  # the last command sent (in effect until the new one lands)
    point = np.zeros(k_steps + 1)
    solve_ms = np.full(k_steps, np.nan)
    fallbacks: list = []
    out = Path(out_dir) if out_dir is not None else None
    build = getattr(sup.controller, "build_info", None)  # e.g. whether the stage is compiled
    if out is not None:
        header = {
            "scenario": sc.name,
            "controller": sup.controller.name,
            "dt_s": sc.dt_s,
            "hold_window_s": list(sc.hold_window_s),
            "controller_build": build,
        }
        log = RunLog(out / "log.jsonl", header)
    los_B = sc.pointing.boresight_B or sc.sensors.star_tracker.boresight_B
    point[0] = pointing_error_arcsec(lay.quaternion(x), sc.reference_at(0.0), los_B)
    done, stop, interrupted = 0, None, None  # steps completed; why the run ended early
    finished = False  # the loop ran to its end (or to a plant failure it records)
    try:
        for k in range(k_steps):
            t = k * sc.dt_s
            if failures is not None and failures.due(t):  # the truth, TEDs included
                carried = plant_faults.currents_A(t, np.zeros(nu))
                sup.set_failed(failures.failed, {j: carried[j] for j in failures.failed})
            if in_orbit:  # the environment of this step, as the flight software knows it
                now = sc.model_params_at(t)
                if housing is not None:  # the sinks as the housings' thermistors read them
                    offsets = housing.measured_offsets_K(now.sink_temperature_K)
                    now = now.with_(face_sink_offset_K=offsets)
                if hasattr(sensing, "set_environment"):
                    # the estimator now predicts over the interval just flown: its environment
                    sensing.set_environment(now if env_prev is None else env_prev)
                sup.set_environment(now)
                env_prev = now
            with InterruptGuard():  # a signal inside the estimator's CasADi calls stops the run
                x_seen = sensing.observe(t, x, u_sent)
            if monitor is not None and monitor.changed:  # the flight software's own finding
                monitor.changed = False
                sup.set_failed(monitor.failed_pairs, monitor.known_currents_A)
            cmd = quantise_command(sup.step(x_seen, t, sc.reference_at(t), nu), sc.current_step_A)
            solve_ms[k] = cmd.result.solve_time_ms
            if cmd.fallback is not None:
                fallbacks.append({"step": k, "t_s": t, "reason": cmd.fallback, "used": cmd.used})
            U[k] = cmd.currents_A
            params = sc.plant_params_at(t)
            if housing is not None:
                offsets = housing.plant_offsets_K(params.sink_temperature_K)
                params = params.with_(face_sink_offset_K=offsets)
            # what the TEDs carry (the plant's faults act here, from this step on): the command
            # still in effect over the latency, then the new one
            i_held, i_new = u_sent, cmd.currents_A
            if plant_faults:
                i_held = plant_faults.currents_A(t, u_sent)
                i_new = plant_faults.currents_A(t, cmd.currents_A)
            try:
                x = apply_command(plant, x, i_held, i_new, sc.command_latency_s, params)
            except PlantError as exc:  # the run ends here, marked failed (never a score)
                stop = f"step {k} (t = {t:g} s): {exc}"
                break
            u_sent = cmd.currents_A
            if housing is not None:
                housing.step(lay.quaternion(X[k]), t, sc.dt_s)
            X[k + 1] = x
            ref_next = sc.reference_at(t + sc.dt_s)
            point[k + 1] = pointing_error_arcsec(lay.quaternion(x), ref_next, los_B)
            if log is not None:
                with InterruptGuard():  # CasADi output evaluation, as above
                    row = log_row(sc, k, t + sc.dt_s, x, cmd, params, float(point[k + 1]))
                row["failed"] = list(sup.failed)
                e = getattr(sensing, "last", None)
                if e is not None:
                    err = attitude_error_small_rad(lay.quaternion(e.x), lay.quaternion(X[k]))
                    row["knowledge_arcsec"] = float(err[0] / ARCSEC)
                    row["filter_sigma_arcsec"] = (e.sigma_attitude_rad / ARCSEC).tolist()
            with deferred_signals():  # the row and the step count together: log = summary
                if log is not None:
                    log.write(row)
                done = k + 1
            if bar is not None:
                bar.update(1)
            check_terminated()  # a SIGTERM whose exception C code swallowed still stops the run
        finished = True
    except KeyboardInterrupt as exc:  # SIGINT (or SIGTERM via the CLI): keep what was done
        interrupted = exc
    finally:
        if log is not None:
            # how the run ended, for a reader of the log alone (radopt summarize)
            why: str | None
            if stop:
                how, why = "plant_failed", stop
            elif interrupted:
                how, why = "interrupted", None
            elif finished:
                how, why = "completed", None
            else:  # an exception of the code itself ends the run: say so
                how, why = "error", "the run stopped on an error (see the command's message)"
            with contextlib.suppress(OSError, ValueError):
                log.write({"end": True, "status": how, "error": why, "steps": done})
            log.close()
        if bar is not None:
            bar.close()
    t_s = np.arange(done + 1) * sc.dt_s
    fallbacks = [f for f in fallbacks if f["step"] < done]
    run = finish_run(
        sc,
        sup.controller.name,
        plant,
        t_s,
        X[: done + 1],
        U[:done],
        point[: done + 1],
        solve_ms[:done],
        fallbacks,
        out,
        sensing,
        error=stop,
        interrupted=interrupted is not None,
        failed=list(sup.failed),
        controller_build=build,
        fdir=(plant_faults, events, monitor),
        housing_K=None if housing is None else np.asarray(housing.history_K[: done + 1]),
    )
    if interrupted is not None:
        raise interrupted
    return run


def quantise_command(cmd: Command, step_A: float) -> Command:
    """The command as the DAC sends it: each current rounded to the step towards zero (0: as
    is), A. Towards zero, so the DAC never takes a current past the guards' caps (the dT and
    power limits hold for the current sent, not only for the one computed)."""
    if step_A <= 0:
        return cmd
    return dataclasses.replace(cmd, currents_A=step_A * np.trunc(cmd.currents_A / step_A))


def apply_command(plant: Plant, x, u_sent, u_new, latency_s: float, params) -> np.ndarray:
    """The plant over one control interval: u_sent for latency_s, then u_new, ZOH.

    latency_s (0 <= latency <= dt) is the time from the sample to the new command taking
    effect (computation and bus); with 0 the new command holds over the whole interval.
    """
    dt = plant.dt_s
    if latency_s <= 0:
        return plant.step(x, u_new, params=params)[0]
    if latency_s > dt:  # never step the plant past its interval (MpcScenario refuses it)
        raise ValueError(f"command latency {latency_s!r} s exceeds the control interval {dt!r} s")
    x_mid = plant.step(x, u_sent, dt_s=latency_s, params=params)[0]
    if latency_s == dt:
        return x_mid
    return plant.step(x_mid, u_new, dt_s=dt - latency_s, params=params)[0]


from radopt.mpc.run_environment import (  # noqa: E402
    environment_report,
    make_housing,
    plot_environment,
)


def finish_run(
    sc: MpcScenario,
    name: str,
    plant: Plant,
    t_s: np.ndarray,
    X: np.ndarray,
    U: np.ndarray,
    point: np.ndarray,
    solve_ms: np.ndarray,
    fallbacks: list,
    out: Path | None = None,
    sensing=None,
    *,
    error: str | None = None,
    interrupted: bool = False,
    failed: list[int] | None = None,
    controller_build: dict | None = None,
    housing_K: np.ndarray | None = None,
    fdir: tuple | None = None,
) -> RunOutput:
    """Outputs along the run, its summary and, with out, summary.json, run.npz and the plots.

    fdir: (PlantFaults, the monitor's events, the FaultMonitor or None) for the summary's
    "fdir" block (radopt.fdir.report).

    housing_K: the faces' housing temperatures (samples, 6) K in orbit with housing =
    "lumped": the plant's sinks at each sample.

    controller_build: how the controller was built (the full NMPC's "build_info": whether its
    stage function is compiled and, if not, why), the summary's "controller_build" (null for
    controllers without one).

    With a command latency the command in effect at sample k is the one sent at k - 1, and
    the sampled outputs (power, Kn) use it. sensing (with a recorder) adds the "estimation"
    report over the hold window. The summary's "status" is "ok", "degraded" (failed pairs
    left fewer than three controllable directions, see "failures"), "interrupted" or
    "plant_failed" (error: the plant's message; no pointing figures: they would be wrong) or
    "limits_violated" (the plant's true |dT|, power or current passed a hard limit:
    "limits_violated" names each, its worst value and when; the CLI exits 1).
    """
    U_eff = U
    if sc.command_latency_s > 0 and len(U):
        U_eff = np.vstack([np.zeros((1, U.shape[1])), U[:-1]])
    params_at = sc.plant_params_at
    if housing_K is not None:

        def params_at(t_s: float):
            p = sc.plant_params_at(t_s)
            k = min(int(round(t_s / sc.dt_s)), len(housing_K) - 1)
            return p.with_(face_sink_offset_K=housing_K[k] - p.sink_temperature_K)

    ys = plant.sample_outputs(
        X,
        U_eff,  # (0, nu) for a run with no step: zero commands at the one sample
        params_at=params_at,
    )
    summary = summarize_run(
        sc, name, t_s, point, solve_ms, ys["power_W"][:, 0], ys["dT_K"], fallbacks, X
    )
    knowledge = sigma = None
    rec = getattr(sensing, "recorder", None)
    summary["estimation"] = None
    if rec is not None and rec.t_s:
        knowledge = attitude_errors_rad(np.asarray(rec.q_est), np.asarray(rec.q_true)) / ARCSEC
        P = np.asarray(rec.P_att)
        sigma = np.sqrt(np.maximum(np.diagonal(P, axis1=1, axis2=2), 0.0)) / ARCSEC
        t_rec = np.asarray(rec.t_s)
        lo, hi = sc.hold_window_s
        window = (lo, hi) if np.any((t_rec >= lo) & (t_rec <= hi)) else None
        summary["estimation"] = rec.report(window)
    summary["pointing"], pointing_errors = pointing_summary(
        sc, t_s, X, rec, sensing, error is not None, series=True
    )
    if summary["estimation"] is not None and getattr(sensing, "control_history", None):
        cf = control_filter_report(sc, sensing, failed=error is not None)
        summary["estimation"]["control_filter"] = cf
    summary["command_latency_s"] = sc.command_latency_s
    summary["environment"] = environment_report(sc, t_s, ys, X, housing_K)
    summary["controller_build"] = controller_build
    if fdir is None:  # a loop written by hand: no faults it knows of
        fdir = (None, [], None)
    summary["fdir"] = fdir_report(sc, fdir[0], fdir[1], fdir[2], t_s, point)
    summary["limits"] = getattr(sc, "limits", None) or None  # in force, and where from
    summary["provenance"] = provenance(getattr(sc, "input_files", ()), sc.seed)
    broken = limit_excess(sc, ys["power_W"][:, 0], ys["dT_K"], U) if len(U) else None
    summary.update(run_status(sc, failed, error, interrupted, broken))
    if error is not None:  # no pointing figures: they would be wrong
        for k in (
            "pointing_rms_arcsec",
            "pointing_max_arcsec",
            "steady_pointing_rms_arcsec",
            "steady_pointing_max_arcsec",
            "rate_error_rms_radps",
            "rate_error_max_radps",
            "steady_rate_error_rms_radps",
        ):
            summary[k] = None
    run = RunOutput(
        summary,
        t_s,
        X,
        U,
        point,
        solve_ms,
        ys["power_W"][:, 0],
        ys["dT_K"],
        ys["knudsen"],
        fallbacks,
        knowledge,
        sigma,
        pointing_errors,
    )
    if out is not None:
        out = Path(out)
        out.mkdir(parents=True, exist_ok=True)
        write_json(out / "summary.json", summary)
        np.savez(
            out / "run.npz",
            t_s=t_s,
            x=X,
            u=U,
            pointing_arcsec=point,
            solve_ms=solve_ms,
            power_W=run.power_W,
            dT_K=run.dT_K,
            knudsen=run.knudsen,
        )
        from radopt.mpc.plots import plot_run

        figures = plot_run(run, sc, out)
        env_png = plot_environment(sc, t_s, ys, X, out, housing_K)
        from radopt.fdir.plots import plot_fdir

        fdir_png = plot_fdir(fdir[2], fdir[0].faults if fdir[0] else (), out)
        extra = [p for p in (env_png, fdir_png) if p is not None]
        summary["figures"] = [str(p) for p in figures + extra]
        write_json(out / "summary.json", summary)
    return run
