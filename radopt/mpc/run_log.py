"""The closed-loop log: one JSON line per step, streamed and flushed as the run goes.

A run cut short keeps every step it finished; `summarize_log` rebuilds the headline summary
from the file alone, and skips (and counts, "skipped_lines") a line cut mid-write, a damaged
line anywhere, a row that is not an object or lacks a key it needs.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np


class RunLog:
    """``log.jsonl`` writer: a header line, then ``write(row)`` per step. A context manager."""

    def __init__(self, path: str | Path, header: dict[str, Any]) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._fh = open(self.path, "w")  # noqa: SIM115 - streamed for the whole run
        self.write({"header": True, **header})

    def write(self, row: dict[str, Any]) -> None:
        """Append one row and flush it to disk."""
        self._fh.write(json.dumps(row) + "\n")
        self._fh.flush()

    def close(self) -> None:
        """Close the file (idempotent)."""
        if not self._fh.closed:
            self._fh.close()

    def __enter__(self) -> RunLog:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def time_stats(v: np.ndarray) -> dict:
    """Median, 95th percentile and maximum of the finite entries (None when there are none)."""
    v = np.asarray(v, dtype=float)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"median": None, "p95": None, "max": None}
    return {
        "median": float(np.median(v)),
        "p95": float(np.percentile(v, 95)),
        "max": float(v.max()),
    }


_ROW_NUMBERS = ("t_s", "pointing_arcsec", "power_W", "max_abs_dT_K")
"""Keys every step row must carry as numbers to count in the summary."""


def _usable_row(d: Any) -> bool:
    """True if d is a step row with every key the summary reads, of the right type."""
    if not isinstance(d, dict):
        return False
    for k in _ROW_NUMBERS:
        v = d.get(k)
        if isinstance(v, bool) or not isinstance(v, (int, float)):
            return False
    st = d.get("solve_time_ms", float("nan"))
    if st is not None and (isinstance(st, bool) or not isinstance(st, (int, float))):
        return False
    fb = d.get("fallback")
    return fb is None or isinstance(fb, str)


def summarize_log(path: str | Path) -> dict:
    """Rebuild the headline summary from log.jsonl alone (works on a log cut short).

    "status" and "error" come from the run's end record: completed, interrupted, plant_failed
    (then no pointing figures) or "incomplete" when the log stops before it. Damaged lines
    (cut mid-write, not JSON), rows that are not objects and rows without the keys the
    summary needs are skipped, counted in "skipped_lines", and reading goes on.
    """
    rows: list[dict] = []
    header: dict = {}
    last: dict = {}  # the end record
    fdir_events: list[dict] = []
    skipped = 0
    with open(path, errors="replace") as fh:
        for line in fh:
            line = line.strip()
            if not line:
                continue
            try:
                d = json.loads(line)
            except ValueError:  # a line cut mid-write, or garbage
                skipped += 1
                continue
            if isinstance(d, dict) and d.get("header"):
                header = d
            elif isinstance(d, dict) and d.get("end"):
                last = d
            elif isinstance(d, dict) and isinstance(d.get("fdir"), dict):
                fdir_events.append(d["fdir"])  # a fault monitor's decision (radopt.fdir)
            elif _usable_row(d):
                rows.append(d)
            else:
                skipped += 1
    t = np.array([float(r["t_s"]) for r in rows])
    p = np.array([float(r["pointing_arcsec"]) for r in rows])
    window = header.get("hold_window_s", [0.0, np.inf])
    try:
        lo, hi = (float(v) for v in window)
    except (TypeError, ValueError):
        lo, hi = 0.0, np.inf
    win = (t >= lo) & (t <= hi) & np.isfinite(p)
    # steady state: the last half of the hold window (radopt.mpc.run_metrics.steady_window_s)
    end = hi if np.isfinite(hi) else (float(t.max()) if t.size else lo)
    s_lo = lo + 0.5 * (end - lo)
    steady = win & (t >= s_lo)
    reasons: dict = {}
    for r in rows:
        if r.get("fallback"):
            reasons[r["fallback"]] = reasons.get(r["fallback"], 0) + 1
    times = np.array(
        [
            np.nan if r.get("solve_time_ms") is None else r.get("solve_time_ms", np.nan)
            for r in rows
        ],
        dtype=float,
    )
    # how the run ended, from its last record ("incomplete": the log stops before it, e.g. a
    # process killed); a run whose plant failed has no pointing figures (they would be wrong)
    status = last.get("status") if isinstance(last.get("status"), str) else "incomplete"
    if status == "plant_failed":
        win = steady = np.zeros_like(win)
    return {
        "scenario": header.get("scenario"),
        "controller": header.get("controller"),
        "status": status,
        "error": last.get("error"),
        "steps": len(rows),
        "skipped_lines": skipped,
        "pointing_rms_arcsec": float(np.sqrt(np.mean(p[win] ** 2))) if win.any() else None,
        "pointing_max_arcsec": float(np.max(p[win])) if win.any() else None,
        "steady_window_s": [s_lo, end],
        "steady_pointing_rms_arcsec": (
            float(np.sqrt(np.mean(p[steady] ** 2))) if steady.any() else None
        ),
        "steady_pointing_max_arcsec": float(np.max(p[steady])) if steady.any() else None,
        "fallbacks": int(sum(reasons.values())),
        "fallback_reasons": reasons,
        "solve_time_ms": time_stats(times),
        "peak_power_W": float(max(r["power_W"] for r in rows)) if rows else None,
        "max_abs_dT_K": float(max(r["max_abs_dT_K"] for r in rows)) if rows else None,
        "fdir_events": fdir_events,
    }
