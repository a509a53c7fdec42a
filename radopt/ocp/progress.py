"""IPOPT progress while an OCP solves: one report per iteration, and a one-line printer.

`attach_progress` hooks a callback on the CasADi Opti that, at every IPOPT iteration, reads
the iterate (objective, largest constraint violation, final time) and hands a `SolveProgress`
to the caller. `ProgressLine` prints them on a stream (the CLI: stderr), rewriting one line in
place on a terminal and writing at most one line a second elsewhere.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TextIO

import numpy as np


@dataclass(frozen=True)
class SolveProgress:
    """One IPOPT iteration as radopt sees it.

    stage names the solve ("solve, start 1", "eigenaxis", ...); objective is the NLP's (scaled,
    1 = the time guess for minimum time); infeasibility the largest constraint violation of the
    scaled NLP (its constraints are O(1)); final_time_s the iterate's manoeuvre time, s;
    elapsed_s the wall time since this solve started, s.
    """

    stage: str
    iteration: int
    objective: float
    infeasibility: float
    final_time_s: float
    elapsed_s: float

    def line(self) -> str:
        """The progress line: ``<stage>: iter 12  objective 0.8123  infeasibility 3.1e-04 ...``."""
        return (
            f"{self.stage}: iter {self.iteration}  objective {self.objective:.6g}  "
            f"infeasibility {self.infeasibility:.2e}  T {self.final_time_s:.5g} s  "
            f"{self.elapsed_s:.1f} s"
        )


def constraint_violation(opti, bounds: dict | None = None) -> float:
    """Largest constraint violation of the Opti's current iterate (opti.debug), in the scaled
    NLP's units (its rows are O(1)); bounds caches lbg/ubg between calls."""
    dbg = opti.debug
    bounds = {} if bounds is None else bounds
    if not bounds:
        bounds["lb"] = np.asarray(dbg.value(opti.lbg), dtype=float).ravel()
        bounds["ub"] = np.asarray(dbg.value(opti.ubg), dtype=float).ravel()
    g = np.asarray(dbg.value(opti.g), dtype=float).ravel()
    with np.errstate(invalid="ignore"):
        below = np.where(np.isfinite(bounds["lb"]), bounds["lb"] - g, 0.0)
        above = np.where(np.isfinite(bounds["ub"]), g - bounds["ub"], 0.0)
    return float(max(0.0, np.max(below, initial=0.0), np.max(above, initial=0.0)))


def attach_progress(
    tr, stage: str, report: Callable[[SolveProgress], None]
) -> Callable[[int], None]:
    """Call report(SolveProgress) at every IPOPT iteration of tr.opti (a Transcription).

    An exception from report other than an interruption is swallowed (a closed stream must not
    fail the solve); KeyboardInterrupt stops IPOPT, which the solve's InterruptGuard delivers.
    Returns the callback (iteration number -> None): a solver that calls no iteration callback
    (Fatrop) reports its last point through it once the solve returns.
    """
    opti = tr.opti
    t0 = time.perf_counter()
    bounds: dict[str, np.ndarray] = {}

    def callback(i: int) -> None:
        dbg = opti.debug
        try:
            viol = constraint_violation(opti, bounds)
            info = SolveProgress(
                stage,
                int(i),
                float(dbg.value(opti.f)),
                viol,
                float(dbg.value(tr.T)),
                time.perf_counter() - t0,
            )
            report(info)
        except Exception:  # noqa: BLE001 - progress is advisory; never fail the solve for it
            return

    opti.callback(callback)
    return callback


class ProgressLine:
    """Print SolveProgress reports on a stream: in place on a terminal, else a line per second.

    tty defaults to stream.isatty(). Call close() when the solve ends (ends the line).
    """

    def __init__(
        self, stream: TextIO | None = None, tty: bool | None = None, min_interval_s: float = 1.0
    ) -> None:
        self.stream = sys.stderr if stream is None else stream
        self.tty = bool(self.stream.isatty()) if tty is None else tty
        self.min_interval_s = float(min_interval_s)
        self._last = -np.inf
        self._open = False
        self._stage: str | None = None

    def __call__(self, info: SolveProgress) -> None:
        """Show one report (a new stage always shows)."""
        now = time.perf_counter()
        if self.tty:
            if self._stage is not None and info.stage != self._stage:
                self.close()
            self.stream.write("\r" + info.line() + "\x1b[K")
            self._open = True
        else:
            if info.stage == self._stage and now - self._last < self.min_interval_s:
                return
            self.stream.write(info.line() + "\n")
        self._stage, self._last = info.stage, now
        self.stream.flush()

    def close(self) -> None:
        """End the line in place (terminal) so that what follows starts on a fresh line."""
        if self._open:
            self.stream.write("\n")
            self.stream.flush()
            self._open = False


__all__ = ["ProgressLine", "SolveProgress", "attach_progress"]
