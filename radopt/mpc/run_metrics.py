"""What a closed-loop run scores: the summary's figures from the run's arrays.

Pure functions of the scenario and the logged true state (and the estimator's record): the
pointing block (radopt.pointing), the rate error, the steady-state window, the status after
failures. The runner fills a summary with them, the plots read the same, and nothing here
writes files or draws.
"""

from __future__ import annotations

import numpy as np

from radopt.allocation import failure_report, problem_from_spacecraft
from radopt.dynamics.quaternion import attitude_error_small_rad, body_to_inertial
from radopt.mpc.run_log import time_stats
from radopt.mpc.scenario import MpcScenario
from radopt.pointing import los_roll_total, pointing_block
from radopt.units import ARCSEC_RAD as ARCSEC


def pointing_error_arcsec(q: np.ndarray, ref, boresight_B=(0.0, 0.0, 1.0)) -> float:
    """Attitude error (tracked attitude) or the direction error of the line of sight (a spin:
    its axis; a spin at 0 rpm: the boresight), arcsec."""
    if ref.track_attitude:
        return float(attitude_error_small_rad(q, ref.q)[0] / ARCSEC)
    axis_B = ref.line_of_sight_B(boresight_B)
    a_I = body_to_inertial(q, axis_B)
    t_I = body_to_inertial(ref.q, axis_B)
    c = float(np.clip(a_I @ t_I, -1, 1))
    return float(np.arccos(c) / ARCSEC)


def _axes_at(sc: MpcScenario, t_s) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """Reference attitudes, line-of-sight axes (body) and whether roll is commanded, per time.

    A tracked attitude scores the [pointing] boresight; a spin scores its spin axis (its
    phase about the axis is free: no roll or total there).
    """
    b = np.asarray(sc.pointing.boresight_B or sc.sensors.star_tracker.boresight_B, dtype=float)
    refs = [sc.reference_at(float(t)) for t in t_s]
    q_ref = np.array([r.q for r in refs]).reshape(-1, 4)
    track = np.array([r.track_attitude for r in refs], dtype=bool)

    axes = np.array([r.line_of_sight_B(b) for r in refs]).reshape(-1, 3)
    # the label says which axis was scored (a spin at 0 rpm scores the boresight)
    spin = [not r.track_attitude and np.linalg.norm(r.w_radps) >= 1e-12 for r in refs]
    kind = {False: "boresight", True: "spin axis"}
    los_axis = "/".join(kind[v] for v in sorted(set(spin))) or "boresight"
    return q_ref, axes, track, los_axis


def _null_leaves(d):
    if isinstance(d, dict):
        return {k: _null_leaves(v) for k, v in d.items()}
    return None


def pointing_summary(
    sc: MpcScenario, t_s, X, rec=None, sensing=None, failed=False, *, series=False
):
    """The summary's "pointing" block (radopt.pointing.pointing_block) over the hold window.

    Pointing: the true attitude against the reference at t_s; knowledge: the estimator's
    attitude against the truth at the recorder's samples (null without an estimator). A
    failed run keeps the keys with null values. series: also return the error series
    (t_s, AxisErrors, knowledge t_s, knowledge AxisErrors or None; rad) for figures and
    campaigns.
    """
    lay = sc.model.layout
    q_ref, axes, track, los_axis = _axes_at(sc, t_s)
    err = los_roll_total(lay.quaternion(np.asarray(X)), q_ref, axes, roll_defined=track)
    kt = know = None
    if rec is not None and rec.t_s:
        kt = np.asarray(rec.t_s)
        _, k_axes, k_track, _ = _axes_at(sc, kt)
        know = los_roll_total(
            np.asarray(rec.q_true), np.asarray(rec.q_est), k_axes, roll_defined=True
        )
    block = pointing_block(
        t_s, err, sc.pointing, sc.hold_window_s, knowledge_t_s=kt, knowledge=know, los_axis=los_axis
    )
    if failed:
        for name in ("los", "roll", "total"):
            block[name] = _null_leaves(block[name])
    if not series:
        return block
    return block, (np.asarray(t_s), err, kt, know)


def control_filter_report(sc: MpcScenario, sensing, failed: bool = False) -> dict:
    """The control filter's own error over the hold window: what the controllers acted on
    against the truth (LOS and total RMS, arcsec), beside the estimator's knowledge. A
    failed run keeps the keys with null values."""
    if failed:
        return {"enabled": True, "los_rms_arcsec": None, "total_rms_arcsec": None}
    t = np.asarray([h[0] for h in sensing.control_history])
    qc = np.asarray([h[1] for h in sensing.control_history])
    qt = np.asarray([h[2] for h in sensing.control_history])
    _, axes, _, _ = _axes_at(sc, t)
    e = los_roll_total(qt, qc, axes)
    lo, hi = sc.hold_window_s
    w = (t >= lo) & (t <= hi)
    rms = lambda v: float(np.sqrt(np.mean(np.sum(v[w] ** 2, axis=1)))) / ARCSEC if w.any() else None  # noqa: E731
    return {
        "enabled": True,
        "los_rms_arcsec": rms(e.los),
        "total_rms_arcsec": rms(e.total),
    }


LIMIT_TOLERANCE_REL = 1e-9
"""Share by which a logged true value may pass its hard limit before the run counts as having
broken it (float rounding only: the limits are hard)."""


def limit_excess(
    sc: MpcScenario, power_W: np.ndarray, dT_K: np.ndarray, U_A: np.ndarray
) -> dict | None:
    """The hard limits the plant's true state broke during the run (None: every one held).

    Per limit broken, {"worst", "limit", "excess_rel", "t_s"}: the worst logged value, the
    limit in force, worst / limit - 1 and when it came; "dT_K" is the largest pair |dT|,
    "power_W" the total TED power, "current_A" the largest |TED current| commanded (what the
    TEDs carry). A value over its limit by more than LIMIT_TOLERANCE_REL counts.
    """
    sc_model = sc.model.sc
    series = {
        "dT_K": (
            np.max(np.abs(dT_K), axis=1) if dT_K.size else np.zeros(0),
            sc_model.limits.dT_max_K,
        ),
        "power_W": (np.ravel(power_W), sc_model.limits.power_max_W),
        "current_A": (
            np.max(np.abs(U_A), axis=1) if U_A.size else np.zeros(0),
            sc_model.current_max_A,
        ),
    }
    out = {}
    for key, (values, limit) in series.items():
        if not values.size:
            continue
        k = int(np.argmax(values))
        worst = float(values[k])
        if worst > limit * (1.0 + LIMIT_TOLERANCE_REL):
            out[key] = {
                "worst": worst,
                "limit": float(limit),
                "excess_rel": worst / float(limit) - 1.0,
                "t_s": float(k * sc.dt_s),
            }
    return out or None


def run_status(
    sc: MpcScenario,
    failed: list[int] | None,
    error: str | None = None,
    interrupted=False,
    limits_violated: dict | None = None,
) -> dict:
    """The summary's "status", "error", "failures" (pairs failed by the end of the run) and
    "limits_violated" (the hard limits the true state broke, `limit_excess`; such a run is
    never "ok")."""
    if failed is None:  # the failures of the schedule that were due within the run
        failed = [i for t, i in sc.failures if t < sc.duration_s]
    rep = failure_report(problem_from_spacecraft(sc.model.sc), failed)
    status = "degraded" if rep["rank"] < 3 else "ok"
    if limits_violated:
        status = "limits_violated"
    if interrupted:
        status = "interrupted"
    if error is not None:
        status = "plant_failed"
    return {
        "status": status,
        "error": error,
        "failures": rep,
        "limits_violated": limits_violated or None,
    }


STEADY_FRACTION = 0.5
"""The steady-state figures are taken over the last STEADY_FRACTION of the hold window (after
the transient at its start: the initial error, a slew's or spin-up's settling)."""


def steady_window_s(sc: MpcScenario) -> tuple[float, float]:
    """The steady-state window: the last half of the hold window, s."""
    lo, hi = sc.hold_window_s
    return (float(lo + (1.0 - STEADY_FRACTION) * (hi - lo)), float(hi))


def pointing_kind(sc: MpcScenario) -> str:
    """What the pointing figure measures: "attitude" (tracked attitude error), "spin-axis"
    (direction error of the spin axis: every phase is a spin) or "attitude/spin-axis"."""
    track = {ph.reference.track_attitude for ph in sc.phases}
    if track == {True}:
        return "attitude"
    return "spin-axis" if track == {False} else "attitude/spin-axis"


def rate_error_radps(sc: MpcScenario, t_s: np.ndarray, X: np.ndarray) -> np.ndarray:
    """|w - w_ref(t)| at every sample, rad/s (w_ref is 0 for a tracked attitude)."""
    w = sc.model.layout.rate_radps(np.asarray(X))
    ref = np.array([sc.reference_at(float(t)).w_radps for t in t_s]).reshape(-1, 3)
    return np.linalg.norm(w - ref, axis=1)


def _rms(v: np.ndarray) -> float | None:
    return float(np.sqrt(np.mean(v**2))) if v.size else None


def _max(v: np.ndarray) -> float | None:
    return float(np.max(v)) if v.size else None


def summarize_run(sc, name, t_s, point, solve_ms, power, dT, fallbacks, X) -> dict:
    """Headline figures of a run: pointing over the hold window, fallbacks, times, limits.

    Beside the whole-window figures, "steady_*" over the steady-state window (the last half
    of the hold window, "steady_window_s"), and the rate error |w - w_ref| (the figure that
    matters in a spin, where "pointing" is the spin axis's direction error).
    """
    lo, hi = sc.hold_window_s
    win = (t_s >= lo) & (t_s <= hi)
    pw = point[win]
    s_lo, s_hi = steady_window_s(sc)
    steady = (t_s >= s_lo) & (t_s <= s_hi)
    ps = point[steady]
    rate_err = rate_error_radps(sc, t_s, X)
    reasons: dict = {}
    for f in fallbacks:
        reasons[f["reason"]] = reasons.get(f["reason"], 0) + 1
    return {
        "scenario": sc.name,
        "controller": name,
        "steps": int(len(t_s) - 1),
        "dt_s": sc.dt_s,
        "hold_window_s": [lo, hi],
        "pointing_rms_arcsec": _rms(pw),
        "pointing_max_arcsec": _max(pw),
        "fallbacks": len(fallbacks),
        "fallback_reasons": reasons,
        "solve_time_ms": time_stats(solve_ms),
        "peak_power_W": float(np.max(power)),
        "max_abs_dT_K": float(np.max(np.abs(dT))),
        "final_rate_radps": sc.model.layout.rate_radps(X[-1]).tolist(),
        "pointing_kind": pointing_kind(sc),
        "steady_window_s": [s_lo, s_hi],
        "steady_pointing_rms_arcsec": _rms(ps),
        "steady_pointing_max_arcsec": _max(ps),
        "rate_error_rms_radps": _rms(rate_err[win]),
        "rate_error_max_radps": _max(rate_err[win]),
        "steady_rate_error_rms_radps": _rms(rate_err[steady]),
        "final_rate_error_radps": float(rate_err[-1]),
    }
