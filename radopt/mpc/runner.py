"""Closed-loop runner: controller against the (mismatched) plant, with fallbacks and a log.

Every step: failures due at t are applied (plant currents forced to 0, controller told), the
controller sees the delayed, noisy measurement and returns a command. A step that raises, does
not converge or is late (solve time beyond late_fraction of the interval) is replaced by the
shifted previous plan, and without one by the PD baseline; each fallback is counted and logged.
One JSON line per step streams to log.jsonl, so a run cut short keeps what it did, and
`summarize_log` rebuilds the summary from the log alone.
"""

from __future__ import annotations

import json
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radopt.dynamics.plant import Plant
from radopt.dynamics.quaternion import (
    attitude_error_small_rad,
    body_to_inertial,
    quat_from_axis_angle,
    quat_multiply,
)
from radopt.mpc.base import Controller, StepResult, StepStatus, governed_reference
from radopt.mpc.nmpc import FullNMPC
from radopt.mpc.scenario import MpcScenario
from radopt.mpc.torque_level import PDController, TorqueMPC

ARCSEC = np.pi / 180 / 3600


def make_controller(sc: MpcScenario, name: str) -> Controller:
    """Controller by name: full | full-ipopt | torque | pd."""
    m, p, dt = sc.model, sc.controller_params, sc.dt_s
    common = {"allocator": sc.allocator, "current_max_A": sc.nmpc.current_max_A}
    if name in ("full", "full-ipopt"):
        mode = "rti" if name == "full" else "ipopt"
        return FullNMPC(m, p, sc.nmpc, mode=mode, control_dt_s=dt)
    if name == "torque":
        return TorqueMPC(m, p, dt, **sc.torque, **common)
    if name == "pd":
        return PDController(m, p, dt, **sc.pd, **common)
    from radopt.errors import InputError

    raise InputError(f"unknown controller {name!r}; one of full, torque, pd")


def pointing_error_arcsec(q: np.ndarray, ref) -> float:
    """Attitude error (tracked attitude) or spin-axis direction error (spin), arcsec."""
    if ref.track_attitude:
        return float(attitude_error_small_rad(q, ref.q)[0] / ARCSEC)
    axis_B = ref.w_radps / max(np.linalg.norm(ref.w_radps), 1e-30)
    a_I = body_to_inertial(q, axis_B)
    t_I = body_to_inertial(ref.q, axis_B)
    c = float(np.clip(a_I @ t_I, -1, 1))
    return float(np.arccos(c) / ARCSEC)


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


def run_closed_loop(
    sc: MpcScenario,
    controller: str = "full",
    out_dir: str | Path | None = None,
    progress: bool = True,
) -> RunOutput:
    """Fly the scenario with the named controller; stream log.jsonl to out_dir if given."""
    ctrl = make_controller(sc, controller)
    backup = PDController(
        sc.model,
        sc.controller_params,
        sc.dt_s,
        **sc.pd,
        allocator=sc.allocator,
        current_max_A=sc.nmpc.current_max_A,
    )
    plant = Plant(sc.model, sc.plant_params, dt_s=sc.dt_s)
    rng = np.random.default_rng(sc.seed)
    k_steps = int(round(sc.duration_s / sc.dt_s))
    n = sc.model.n_pairs
    x = sc.x0.copy()
    history = [x.copy()]
    X = np.empty((k_steps + 1, x.size))
    X[0] = x
    U = np.zeros((k_steps, n))
    point = np.zeros(k_steps + 1)
    solve_ms = np.full(k_steps, np.nan)
    fallbacks: list = []
    failed: list[int] = []
    plan, plan_age = None, 0
    out = Path(out_dir) if out_dir is not None else None
    log = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        log = open(out / "log.jsonl", "w")  # noqa: SIM115 - streamed for the whole run
        log.write(
            json.dumps(
                {
                    "header": True,
                    "scenario": sc.name,
                    "controller": ctrl.name,
                    "dt_s": sc.dt_s,
                    "hold_window_s": list(sc.hold_window_s),
                }
            )
            + "\n"
        )
    bar = None
    if progress:
        from tqdm import tqdm

        # disable=None: no bar when stderr is not a terminal (CI logs stay readable)
        bar = tqdm(
            total=k_steps, desc=f"{sc.name}/{ctrl.name}", leave=False, file=sys.stderr, disable=None
        )
    point[0] = pointing_error_arcsec(x[:4], sc.reference_at(0.0))
    fail_queue = list(sc.failures)
    try:
        for k in range(k_steps):
            t = k * sc.dt_s
            while fail_queue and fail_queue[0][0] <= t:
                failed.append(fail_queue.pop(0)[1])
                ctrl.set_failed(failed)
                backup.set_failed(failed)
            ref = sc.reference_at(t)
            meas = history[max(0, len(history) - 1 - sc.delay_steps)].copy()
            if sc.noise_attitude_arcsec > 0:
                dq = quat_from_axis_angle(
                    rng.normal(size=3), rng.normal() * sc.noise_attitude_arcsec * ARCSEC
                )
                meas[:4] = quat_multiply(meas[:4], dq)
            if sc.noise_rate_radps > 0:
                meas[4:7] += rng.normal(size=3) * sc.noise_rate_radps
            kind = None
            try:
                if k in sc.force_failure_steps:
                    raise RuntimeError("forced solver failure (test hook)")
                ref_c = governed_reference(meas[:4], ref, sc.max_error_rad)
                res: StepResult = ctrl.step(meas, t, ref_c)
                if res.status is not StepStatus.OK:
                    kind = res.status.value
                elif res.solve_time_ms > sc.late_fraction * sc.dt_s * 1e3:
                    kind = "late"
            except Exception as exc:  # noqa: BLE001 - a solver failure is an event, not a crash
                res = StepResult(
                    np.zeros(n), StepStatus.FAILED, float("nan"), info={"error": str(exc)}
                )
                kind = "exception"
            solve_ms[k] = res.solve_time_ms
            # the baseline runs every step so its observer and integrators stay warm
            backup_cmd = backup.step(
                meas, t, governed_reference(meas[:4], ref, sc.max_error_rad)
            ).command
            if kind is None:
                cmd = res.command
                plan, plan_age = res.plan, 0
            else:
                plan_age += 1
                if plan is not None and plan_age < len(plan):
                    cmd = plan[plan_age]
                    used = "shifted_plan"
                else:
                    cmd = backup_cmd
                    used = "baseline"
                fallbacks.append({"step": k, "t_s": t, "reason": kind, "used": used})
            cmd = np.array(cmd, dtype=float)
            if failed:
                cmd[failed] = 0.0
            U[k] = cmd
            params = sc.disturbances.params_at(sc.plant_params, t)
            x, _ = plant.step(x, cmd, params=params)
            history.append(x.copy())
            X[k + 1] = x
            point[k + 1] = pointing_error_arcsec(x[:4], sc.reference_at(t + sc.dt_s))
            if log is not None:
                dT = x[7 : 7 + n] - x[7 + n : 7 + 2 * n]
                y = sc.model.evaluate_outputs(x, cmd, params.to_vector())
                log.write(
                    json.dumps(
                        {
                            "step": k,
                            "t_s": t + sc.dt_s,
                            "pointing_arcsec": point[k + 1],
                            "w_radps": x[4:7].tolist(),
                            "max_abs_dT_K": float(np.abs(dT).max()),
                            "power_W": float(y["power_W"][0]),
                            "solve_time_ms": res.solve_time_ms,
                            "status": res.status.value,
                            "fallback": kind,
                            "failed": failed,
                            "kn_min": float(y["knudsen"].min()),
                            "kn_max": float(y["knudsen"].max()),
                            "max_abs_current_A": float(np.abs(cmd).max()),
                        }
                    )
                    + "\n"
                )
                log.flush()
            if bar is not None:
                bar.update(1)
    finally:
        if log is not None:
            log.close()
        if bar is not None:
            bar.close()
    t_s = np.arange(k_steps + 1) * sc.dt_s
    ys = plant.sample_outputs(X, U if len(U) else np.zeros((1, n)))
    summary = _summary(
        sc, ctrl.name, t_s, point, solve_ms, ys["power_W"][:, 0], ys["dT_K"], fallbacks, X
    )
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
    )
    if out is not None:
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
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

        summary["figures"] = [str(p) for p in plot_run(run, sc, out)]
        (out / "summary.json").write_text(json.dumps(summary, indent=2))
    return run


def _stats(v: np.ndarray) -> dict:
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {
        "median": float(np.median(v)),
        "p95": float(np.percentile(v, 95)),
        "max": float(v.max()),
    }


def _summary(sc, name, t_s, point, solve_ms, power, dT, fallbacks, X) -> dict:
    lo, hi = sc.hold_window_s
    win = (t_s >= lo) & (t_s <= hi)
    pw = point[win]
    reasons: dict = {}
    for f in fallbacks:
        reasons[f["reason"]] = reasons.get(f["reason"], 0) + 1
    return {
        "scenario": sc.name,
        "controller": name,
        "steps": int(len(t_s) - 1),
        "dt_s": sc.dt_s,
        "hold_window_s": [lo, hi],
        "pointing_rms_arcsec": float(np.sqrt(np.mean(pw**2))) if pw.size else None,
        "pointing_max_arcsec": float(np.max(pw)) if pw.size else None,
        "fallbacks": len(fallbacks),
        "fallback_reasons": reasons,
        "solve_time_ms": _stats(solve_ms),
        "peak_power_W": float(np.max(power)),
        "max_abs_dT_K": float(np.max(np.abs(dT))),
        "final_rate_radps": X[-1, 4:7].tolist(),
    }


def summarize_log(path: str | Path) -> dict:
    """Rebuild the headline summary from log.jsonl alone (works on a log cut short)."""
    rows, header = [], {}
    with open(path) as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                d = json.loads(line)
            except json.JSONDecodeError:
                break  # a line cut mid-write: keep what came before
            if d.get("header"):
                header = d
            else:
                rows.append(d)
    t = np.array([r["t_s"] for r in rows])
    p = np.array([r["pointing_arcsec"] for r in rows])
    lo, hi = header.get("hold_window_s", [0.0, np.inf])
    win = (t >= lo) & (t <= hi)
    reasons: dict = {}
    for r in rows:
        if r["fallback"]:
            reasons[r["fallback"]] = reasons.get(r["fallback"], 0) + 1
    return {
        "scenario": header.get("scenario"),
        "controller": header.get("controller"),
        "steps": len(rows),
        "pointing_rms_arcsec": float(np.sqrt(np.mean(p[win] ** 2))) if win.any() else None,
        "pointing_max_arcsec": float(np.max(p[win])) if win.any() else None,
        "fallbacks": int(sum(reasons.values())),
        "fallback_reasons": reasons,
        "solve_time_ms": _stats(np.array([r["solve_time_ms"] for r in rows], dtype=float)),
        "peak_power_W": float(max(r["power_W"] for r in rows)) if rows else None,
        "max_abs_dT_K": float(max(r["max_abs_dT_K"] for r in rows)) if rows else None,
    }
