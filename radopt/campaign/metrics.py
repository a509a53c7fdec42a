"""Per-run metrics of a campaign (one table column each) and their statistics.

Each metric is read from a closed-loop run's summary (radopt.mpc.run_metrics.summarize_run and the
"estimation" report). Timing columns (TIMING) differ between identical runs; every other
column is bit-for-bit reproducible from the seed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from radopt.pointing import ensemble_index, index_samples
from radopt.units import ARCSEC_RAD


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


def _fdir(what: str) -> Callable[[dict], float | None]:
    """A number from the run's fault-monitor block (radopt.fdir.report)."""

    def f(s: dict) -> float | None:
        b = s.get("fdir") or {}
        if what == "decisions":
            return float(len(b.get("detections") or []))
        if what == "false_alarms":
            v = b.get("false_alarms")
            return None if v is None else float(v)
        delays = b.get("detection_delay_s") or []
        if what == "missed":
            return float(sum(d is None for d in delays))
        if what == "detection_delay_max_s":
            found = [d for d in delays if d is not None]
            return max(found) if found else None
        ok = b.get("isolated_correctly") or []
        return float(np.mean(ok)) if ok else None  # isolated_share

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
    "fdir.false_alarms": (
        _fdir("false_alarms"),
        "fault-monitor decisions no injected fault explains",
    ),
    "fdir.decisions": (_fdir("decisions"), "fault-monitor isolation decisions"),
    "fdir.missed": (_fdir("missed"), "injected faults the monitor did not find"),
    "fdir.detection_delay_max_s": (
        _fdir("detection_delay_max_s"),
        "longest detection delay of the run's injected faults, s",
    ),
    "fdir.isolated_share": (
        _fdir("isolated_share"),
        "share of the run's injected faults isolated to the right pair, vane and mode",
    ),
}
"""Metric name -> (reader of a run summary, meaning)."""

for _axis in ("los", "roll", "total"):
    for _k, _what in (
        ("rms_arcsec", "pointing RMS"),
        ("APE_arcsec", "APE at the level (temporal, this run)"),
        ("PDE_arcsec", "PDE at the level"),
        ("knowledge_rms_arcsec", "knowledge RMS"),
        ("AKE_arcsec", "AKE at the level"),
    ):
        METRICS[f"pointing.{_axis}.{_k}"] = (_get("pointing", _axis, _k), f"{_axis}: {_what}")
    for _k, _what in (("RPE_arcsec", "RPE"), ("RKE_arcsec", "RKE")):
        for _w in ("10", "60"):
            METRICS[f"pointing.{_axis}.{_k}.{_w}"] = (
                _get("pointing", _axis, _k, _w),
                f"{_axis}: {_what} over {_w} s windows at the level",
            )

SAMPLE_PREFIX = "samples."
"""Table columns holding a run's index samples (arcsec, radopt.pointing.index_samples) for the
campaign's ensemble and mixed statistics: samples.<axis>.<index>[.<window s>]."""
DEFAULT_SAMPLES = (("los", "APE", None), ("los", "RPE", 10.0))
"""The series every campaign keeps: LOS APE and RPE over 10 s."""
KNOWLEDGE_INDEX = {"AKE": "APE", "MKE": "MPE", "RKE": "RPE", "KDE": "PDE"}
"""Knowledge indices: the performance index applied to the knowledge error."""


def sample_column(axis: str, index: str, window_s: float | None) -> str:
    """The table column of a series of index samples."""
    base = f"{SAMPLE_PREFIX}{axis}.{index}"
    return base if window_s is None or index in ("APE", "AKE") else f"{base}.{window_s:g}"


def index_series(run, axis: str, index: str, window_s: float | None, span, pde_sep_s: float):
    """A run's index samples (arcsec) over span from its RunOutput.pointing_errors."""

    t, err, tk, know = run.pointing_errors
    base = KNOWLEDGE_INDEX.get(index)
    if base is not None:
        if know is None:
            return []
        t, e, index = tk, know.axis(axis), base
    else:
        e = err.axis(axis)
    t = np.asarray(t, dtype=float)
    m = (t >= span[0] - 1e-9) & (t <= span[1] + 1e-9)
    v = index_samples(
        index, t[m], e[m], window_s=window_s or 10.0, separation_s=pde_sep_s, span=span
    )
    return (v / ARCSEC_RAD).astype(float).tolist()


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


FAILED = ("error", "plant_failed", "interrupted")
"""Run statuses that count as failures (no metric values)."""


def _run_samples(runs: list[dict], col: str) -> list[np.ndarray]:
    """Each run's samples of a series; a failed run counts as +inf samples (as many as the
    longest run has), so failures can only make an index worse."""
    have = [np.asarray(r.get(col) or [], dtype=float) for r in runs]
    n = max((len(v) for v in have), default=0)
    return [
        np.full(n, np.inf) if r.get("status") in FAILED else v
        for r, v in zip(runs, have, strict=True)
    ]


def index_value(runs: list[dict], col: str, level: float, interpretation: str) -> float | None:
    """A pointing index over runs' sample columns (arcsec; None if nothing to score, a
    failed run counting as +inf samples)."""
    v = ensemble_index(_run_samples(runs, col), level, interpretation)
    return v if v is None or math.isfinite(v) else None
