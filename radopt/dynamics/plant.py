"""Plant simulator: integrates the model between control updates with zero-order-hold commands.

CVODES (through CasADi, with the model's exact Jacobian) integrates one control interval at a
time; the quaternion is renormalised after each interval. Long runs stream one CSV row per
interval to disk as they go, so an interrupted run keeps what it did.
"""

from __future__ import annotations

import csv
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.errors import InputError, PlantError
from radopt.signals import InterruptGuard

# Adams (non-stiff: thermal time constants 29-162 s against 1 s steps) beat BDF here by ~20 %
# at tighter tolerances; abstol suits rates of 1e-6 rad/s and reltol temperatures of 300 K.
DEFAULT_TOLERANCES = {"abstol": 1e-14, "reltol": 1e-12, "linear_multistep_method": "adams"}

QUIET_OPTIONS = {"disable_internal_warnings": True, "show_eval_warnings": False}
"""CVODES and CasADi warnings stay off stderr: a failed interval raises PlantError instead."""

_CVODES_FLAGS = {
    "CV_TOO_MUCH_WORK": "too many internal steps within the interval (the state changes too "
    "fast to follow: an absurd rate, torque or parameter)",
    "CV_FIRST_RHSFUNC_ERR": "the model's right-hand side is not finite at the start of the "
    "interval (an out-of-range state or parameter)",
    "CV_REPTD_RHSFUNC_ERR": "the model's right-hand side kept returning non-finite values",
    "CV_RHSFUNC_FAIL": "the model's right-hand side failed",
    "CV_UNREC_RHSFUNC_ERR": "the model's right-hand side failed",
    "CV_CONV_FAILURE": "the corrector did not converge at the smallest step",
    "CV_ERR_FAILURE": "the error test failed at the smallest step",
    "CV_TOO_MUCH_ACC": "the requested accuracy cannot be reached",
    "CV_ILL_INPUT": "an input to CVODES was illegal (non-finite state?)",
}


TINY_INTERVAL_S = 1e-9
"""Intervals shorter than this (a latency a rounding error short of the control interval) are
one explicit Euler step: CVODES stalls on them (t + h = t)."""


def _cvodes_reason(exc: Exception) -> str:
    """The CVODES return flag in a CasADi error, with what it means."""
    text = str(exc)
    for flag, why in _CVODES_FLAGS.items():
        if flag in text:
            return f"{why} (CVODES {flag})"
    last = text.strip().splitlines()[-1] if text.strip() else type(exc).__name__
    return f"CVODES failed: {last.strip()[:200]}"


@dataclass
class Trajectory:
    """Sampled trajectory: times (k,), states (k, nx), commands (k-1, nu), outputs by name."""

    t_s: np.ndarray
    x: np.ndarray
    u: np.ndarray
    outputs: dict[str, np.ndarray] = field(default_factory=dict)
    energy_in_J: np.ndarray | None = None
    energy_to_sink_J: np.ndarray | None = None

    def save_npz(self, path: str | Path) -> Path:
        """Write all arrays to an .npz file a user can reopen with numpy.load."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        extra: dict[str, Any] = {f"y_{k}": v for k, v in self.outputs.items()}
        if self.energy_in_J is not None:
            extra["energy_in_J"] = self.energy_in_J
            extra["energy_to_sink_J"] = self.energy_to_sink_J
        np.savez(path, t_s=self.t_s, x=self.x, u=self.u, **extra)
        return path


class Plant:
    """Simulates an AttitudeModel with given (possibly mismatched) parameters."""

    def __init__(
        self,
        model: AttitudeModel,
        params: ModelParams | None = None,
        dt_s: float = 1.0,
        tolerances: dict | None = None,
        quadratures: bool = False,
    ) -> None:
        if not dt_s > 0:
            raise InputError(f"dt_s must be > 0, got {dt_s!r}")
        self.model = model
        self.params = params if params is not None else model.nominal_params()
        self.dt_s = float(dt_s)
        x, u, p = model._x, model._u, model._p
        dae = {"x": x, "p": ca.vertcat(u, p), "ode": model._xdot}
        self.quadratures = quadratures and model.actuator == "thermal"
        if self.quadratures:
            y = model.outputs(x, u, p)
            names = model.output_names
            power = y[names.index("power_W")]
            sink = y[names.index("heat_to_sink_W")]
            dae["quad"] = ca.vertcat(power, sink)
        opts: dict[str, Any] = dict(QUIET_OPTIONS)
        opts.update(DEFAULT_TOLERANCES if tolerances is None else tolerances)
        self._opts = opts
        self._dae = dae
        self._integrators: dict[float, ca.Function] = {}
        self.integrator(self.dt_s)

    def integrator(self, dt_s: float) -> ca.Function:
        """CVODES integrator over one interval of dt_s (built once per distinct dt)."""
        key = round(float(dt_s), 12)
        if key not in self._integrators:
            self._integrators[key] = ca.integrator(
                "plant", "cvodes", self._dae, 0.0, float(dt_s), self._opts
            )
        return self._integrators[key]

    def _check_u(self, u) -> np.ndarray:
        u = np.asarray(u, dtype=float).ravel()
        if u.size != self.model.nu:
            raise InputError(
                f"command has {u.size} channels, the model takes {self.model.nu} "
                f"({self.model.actuator}/{self.model.controls})"
            )
        if not np.all(np.isfinite(u)):
            raise InputError("command must be finite")
        return u

    def step(self, x, u, dt_s: float | None = None, params: ModelParams | None = None):
        """Advance one interval with u held; returns (x_next, quadratures or None).

        Raises PlantError (one line: what failed and why) when CVODES fails, stops short of
        the interval's end (step-size underflow, "t + h = t") or returns a non-finite state.
        """
        u = self._check_u(u)
        pv = (params or self.params).to_vector()
        h = self.dt_s if dt_s is None else float(dt_s)
        F = self.integrator(h)
        where = f"plant integration failed over an interval of {h:g} s"
        if not np.all(np.isfinite(np.asarray(x, dtype=float))):
            raise PlantError(f"{where}: the initial state is not finite")
        if h < TINY_INTERVAL_S:  # below CVODES's resolution (it stalls): one Euler step
            xd = np.asarray(self.model.f(x, u, pv).full()).ravel()
            xn = np.asarray(x, dtype=float).ravel() + h * xd
            if not np.all(np.isfinite(xn)):
                raise PlantError(f"{where}: the state became non-finite")
            xn[self.model.layout.q] /= np.linalg.norm(xn[self.model.layout.q])
            return xn, (np.zeros(2) if self.quadratures else None)
        failure = None
        guard = InterruptGuard()  # CasADi turns a Ctrl-C / SIGTERM into a CVODES failure
        with guard:
            try:
                res = F(x0=x, p=np.concatenate([u, pv]))
            except RuntimeError as exc:
                failure = exc
        guard.reraise()
        if failure is not None:
            raise PlantError(f"{where}: {_cvodes_reason(failure)}")
        t_reached = F.stats().get("tcur")
        if t_reached is not None and np.isfinite(t_reached) and t_reached < h * (1 - 1e-9):
            raise PlantError(
                f"{where}: CVODES stalled at t = {t_reached:g} s of the interval (step size "
                "underflow, t + h = t: the dynamics are out of range, e.g. an absurd torque)"
            )
        xn = np.asarray(res["xf"].full()).ravel()
        q = self.model.layout.q
        n = np.linalg.norm(xn[q])
        if not (np.all(np.isfinite(xn)) and n > 0):
            raise PlantError(f"{where}: the state became non-finite")
        xn[q] /= n
        qf = np.asarray(res["qf"].full()).ravel() if self.quadratures else None
        if qf is not None and not np.all(np.isfinite(qf)):
            raise PlantError(f"{where}: the energy quadratures became non-finite")
        return xn, qf

    def simulate(
        self, x0, commands: np.ndarray, *, params_at=None, log_path=None, progress: bool = False
    ) -> Trajectory:
        """Run len(commands) intervals of dt_s from x0; commands (k, nu) held over each.

        params_at(t) -> ModelParams may update slowly varying parameters (sun, nadir) per
        interval. With log_path, one CSV row per interval (t, x, u, power) streams to disk.
        A failed interval raises PlantError; its ``trajectory`` holds the intervals done.
        """
        U = np.atleast_2d(np.asarray(commands, dtype=float))
        if U.shape[1] != self.model.nu:
            raise InputError(
                f"schedule has {U.shape[1]} channels, the model takes "
                f"{self.model.nu} ({self.model.actuator}/{self.model.controls})"
            )
        x = np.asarray(x0, dtype=float).copy()
        if x.size != self.model.nx:
            raise InputError(f"x0 has {x.size} entries, the model has {self.model.nx} states")
        k = U.shape[0]
        X = np.empty((k + 1, x.size))
        X[0] = x
        E = np.zeros((k + 1, 2))
        writer = fh = None
        if log_path is not None:
            log_path = Path(log_path)
            log_path.parent.mkdir(parents=True, exist_ok=True)
            fh = open(log_path, "w", newline="")  # noqa: SIM115 - kept open for streaming
            writer = csv.writer(fh)
            writer.writerow(  # units in the names: t_s, q_w, w_x_radps, Ta_03_K, I_03_A, ...
                [
                    "t_s",
                    *self.model.layout.column_names(),
                    *self.model.control_layout.column_names(),
                ]
            )
        it = range(k)
        if progress:
            from tqdm import tqdm

            it = tqdm(it, desc="plant", leave=False)
        done = k
        j = 0
        try:
            for j in it:
                params = params_at(j * self.dt_s) if params_at is not None else None
                try:
                    x, qf = self.step(x, U[j], params=params)
                except PlantError as exc:  # keep the intervals done, say where it stopped
                    done = j
                    err = PlantError(f"interval {j} (t = {j * self.dt_s:g} s): {exc}")
                    break
                X[j + 1] = x
                if qf is not None:
                    E[j + 1] = E[j] + qf
                if writer is not None and fh is not None:
                    writer.writerow(
                        [f"{(j + 1) * self.dt_s:.6f}"]
                        + [f"{v:.12g}" for v in x]
                        + [f"{v:.9g}" for v in U[j]]
                    )
                    fh.flush()
        except KeyboardInterrupt as exc:  # the intervals before j are done (and logged)
            exc.radopt_partial = {"steps": j}  # type: ignore[attr-defined]
            raise
        finally:
            if fh is not None:
                fh.close()
        X, U, E = X[: done + 1], U[:done], E[: done + 1]
        t = np.arange(done + 1) * self.dt_s
        traj = Trajectory(t, X, U)
        if self.quadratures:
            traj.energy_in_J, traj.energy_to_sink_J = E[:, 0], E[:, 1]
        traj.outputs = self.sample_outputs(X, U, params_at=params_at)
        if done < k:
            err.trajectory = traj  # the intervals done
            raise err
        return traj

    def sample_outputs(
        self, X: np.ndarray, U: np.ndarray, *, params_at=None
    ) -> dict[str, np.ndarray]:
        """Model outputs at each sample (the command of the interval that starts there).

        Sample k is at t = k dt_s; params_at(t) -> ModelParams gives the parameters that acted
        there (disturbance state), as in simulate; without it the plant's own parameters.
        """
        m = self.model
        Uh = np.vstack([U, U[-1:]]) if len(U) else np.zeros((len(X), m.nu))
        fmap = m.outputs.map(len(X))
        if params_at is None:
            pv = np.tile(self.params.to_vector()[:, None], (1, len(X)))
        else:
            pv = np.column_stack([params_at(k * self.dt_s).to_vector() for k in range(len(X))])
        vals = fmap(X.T, Uh.T, pv)
        if not isinstance(vals, (list, tuple)):
            vals = [vals]
        return {name: np.asarray(v.full()).T for name, v in zip(m.output_names, vals, strict=True)}
