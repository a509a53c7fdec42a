"""Per-run metrics of a campaign (one table column each) and their statistics.

Each metric is read from a closed-loop run's summary (radopt.mpc.runner.summarize_run and the
"estimation" report). Timing columns (TIMING) differ between identical runs; every other
column is bit-for-bit reproducible from the seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np


def _at(s: dict, path: tuple[str, ...]):
    """s[path[0]][path[1]]... or None where a level is missing or null."""
    v: Any = s
    for p in path:
        if not isinstance(v, dict) or v.get(p) is None:
            return None
        v = v[p]
    return v


def _get(*path: str) -> Callable[[dict], float | None]:
    def f(s: dict) -> float | None:
        v = _at(s, path)
        return None if v is None else float(v)

    return f


def _norm(*path: str) -> Callable[[dict], float | None]:
    def f(s: dict) -> float | None:
        v = _at(s, path)
        return None if v is None else float(np.linalg.norm(np.asarray(v, dtype=float)))

    return f


METRICS: dict[str, tuple[Callable[[dict], float | None], str]] = {
    "pointing_rms_arcsec": (_get("pointing_rms_arcsec"), "true pointing RMS over the hold window"),
    "pointing_max_arcsec": (
        _get("pointing_max_arcsec"),
        "largest true pointing error, hold window",
    ),
    "steady_pointing_rms_arcsec": (
        _get("steady_pointing_rms_arcsec"),
        "true pointing RMS after the transient (when the run summary reports it)",
    ),
    "knowledge_rms_arcsec": (
        _norm("estimation", "knowledge_rms_arcsec"),
        "estimate-vs-truth attitude RMS, all axes (sqrt of the sum of the per-axis squares)",
    ),
    "knowledge_max_arcsec": (_get("estimation", "knowledge_max_arcsec"), "largest knowledge error"),
    "nees_mean": (_get("estimation", "nees_mean"), "mean attitude NEES (3 when consistent)"),
    "bias_error_rms_radps": (
        _norm("estimation", "bias_error_rms_radps"),
        "gyro-bias estimate error RMS, all axes",
    ),
    "fallbacks": (_get("fallbacks"), "steps the supervisor replaced the controller's command"),
    "peak_power_W": (_get("peak_power_W"), "largest electrical power of the actuators"),
    "max_abs_dT_K": (_get("max_abs_dT_K"), "largest |dT| of any pair"),
    "final_rate_radps": (_norm("final_rate_radps"), "body-rate magnitude at the end"),
    "solve_time_median_ms": (_get("solve_time_ms", "median"), "median controller step (timing)"),
    "solve_time_max_ms": (_get("solve_time_ms", "max"), "slowest controller step (timing)"),
}
"""Metric name -> (reader of a run summary, meaning)."""

TIMING = ("solve_time_median_ms", "solve_time_max_ms", "wall_s", "setup_s", "worker")
"""Columns that measure time or placement: not reproducible, left out of equality checks."""

QUANTILES = {"p50": 0.50, "p95": 0.95, "p99": 0.99, "p997": 0.997}


def metrics_of(summary: dict) -> dict[str, float | None]:
    """Every metric of one run summary (None where the run does not report it)."""
    out = {}
    for name, (read, _) in METRICS.items():
        v = read(summary)
        out[name] = v if v is None or math.isfinite(v) else None
    return out


def statistics(values) -> dict[str, float | None]:
    """mean, std (sample, ddof 1), p50, p95, p99, p997, max of the finite values (None when
    there are none). Quantiles are linear interpolations between order statistics."""
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    keys = ["mean", "std", *QUANTILES, "max"]
    if v.size == 0:
        return dict.fromkeys(keys)
    out = {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if v.size > 1 else 0.0}
    for k, q in QUANTILES.items():
        out[k] = float(np.quantile(v, q))
    out["max"] = float(v.max())
    return out


def requirement_value(values, quantile: float) -> float | None:
    """The quantile of a metric over all runs, a run without the metric (failed) counting as
    +inf: the value a requirement "metric <= max in quantile of runs" is judged on. None when
    more than (1 - quantile) of the runs have no value."""
    v = np.asarray(
        [x if (x is not None and math.isfinite(x)) else np.inf for x in values], dtype=float
    )
    if v.size == 0:
        return None
    q = float(np.quantile(v, quantile, method="higher"))
    return q if math.isfinite(q) else None
