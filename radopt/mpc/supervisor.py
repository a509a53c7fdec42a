"""Command with fallbacks: the controller's step, guarded, with the shifted plan and a baseline.

A step that raises, does not converge or is late (solve time beyond ``late_fraction`` of the
control interval) is replaced by the previous step's plan shifted by the steps since, and
without one by the baseline controller's command (a PD through the allocator, stepped every
interval so its observer and integrators stay warm). Each fallback is an event: returned,
counted by the runner and logged on the ``radopt`` logger.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radopt.dynamics.layout import StateLayout
from radopt.log import logger
from radopt.mpc.base import Controller, Reference, StepResult, StepStatus, governed_reference
from radopt.signals import InterruptGuard


@dataclass(frozen=True)
class Command:
    """What goes to the plant for one interval, and how it was obtained."""

    currents_A: np.ndarray
    result: StepResult  # the primary controller's step (status, time, info)
    fallback: str | None  # None, or the reason: "exception", "failed", "not_converged", "late"
    used: str  # "controller", "shifted_plan" or "baseline"


class CommandSupervisor:
    """Primary controller + fallbacks; failed pairs are forced to zero current."""

    def __init__(
        self,
        controller: Controller,
        backup: Controller | None,
        layout: StateLayout,
        *,
        dt_s: float,
        late_fraction: float = 1.0,
        max_error_rad: float = float("inf"),
        force_failure_steps: tuple[int, ...] = (),
    ) -> None:
        self.controller, self.backup, self.layout = controller, backup, layout
        self.dt_s, self.late_fraction = dt_s, late_fraction
        self.max_error_rad = max_error_rad
        self.force_failure_steps = set(force_failure_steps)
        self.failed: list[int] = []
        self._plan: np.ndarray | None = None
        self._plan_age = 0
        self._k = 0

    def set_failed(self, failed: list[int], currents_A: dict[int, float] | None = None) -> None:
        """Tell both controllers which pairs no longer respond, and (currents_A) what the
        failed ones carry whatever is commanded (a stuck TED's current), A."""
        self.failed = sorted(set(failed))
        for c in (self.controller, self.backup):
            if c is None:
                continue
            c.set_failed(self.failed)
            if currents_A is not None:
                c.set_failed_currents(currents_A)

    def set_environment(self, params) -> None:
        """Give both controllers the model parameters of this moment of the orbit."""
        self.controller.set_environment(params)
        if self.backup is not None:
            self.backup.set_environment(params)

    def step(self, meas: np.ndarray, t_s: float, ref: Reference, n_u: int) -> Command:
        """Command for the next interval from the measurement at t_s."""
        k, self._k = self._k, self._k + 1
        ref_c = governed_reference(self.layout.quaternion(meas), ref, self.max_error_rad)
        kind = None
        guard = InterruptGuard()  # a Ctrl-C / SIGTERM inside CasADi stops the run, not the step
        with guard:
            try:
                if k in self.force_failure_steps:
                    raise RuntimeError("forced solver failure (test hook)")
                res = self.controller.step(meas, t_s, ref_c)
                if not res.status.usable:
                    kind = res.status.value
                elif res.solve_time_ms > self.late_fraction * self.dt_s * 1e3:
                    kind = "late"
            except Exception as exc:  # noqa: BLE001 - a solver failure is an event, not a crash
                res = StepResult(
                    np.zeros(n_u), StepStatus.FAILED, float("nan"), info={"error": str(exc)}
                )
                kind = "exception"
        guard.reraise()
        backup_cmd = None
        if self.backup is not None:
            backup_cmd = self.backup.step(meas, t_s, ref_c).command
        if kind is None:
            cmd, used = res.command, "controller"
            self._plan, self._plan_age = res.plan, 0
        else:
            self._plan_age += 1
            if self._plan is not None and self._plan_age < len(self._plan):
                cmd, used = self._plan[self._plan_age], "shifted_plan"
            elif backup_cmd is not None:
                cmd, used = backup_cmd, "baseline"
            else:
                cmd, used = np.zeros(n_u), "zero"
            logger.warning(
                "step %d (t = %.3f s): %s %s; used %s",
                k,
                t_s,
                self.controller.name,
                kind if kind != "exception" else f"raised: {res.info.get('error')}",
                used,
            )
        cmd = np.array(cmd, dtype=float)
        if self.failed:
            cmd[self.failed] = 0.0
        return Command(cmd, res, kind, used)
