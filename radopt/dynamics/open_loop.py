"""Open-loop simulation of a command schedule given in a problem file (`radopt simulate`)."""

from __future__ import annotations

import csv
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import ClassVar

import numpy as np

from radopt.config import Key, TomlReader, table_keys
from radopt.dynamics.layout import pair_tag
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.dynamics.plant import Plant, Trajectory
from radopt.dynamics.quaternion import attitude_error_angle_rad
from radopt.errors import InputError, PlantError
from radopt.jsonio import write_json
from radopt.provenance import provenance
from radopt.scenario import (
    DURATION_KEY,
    STEPS_MAX,
    Disturbances,
    open_problem,
    read_disturbances,
    read_initial,
    read_mismatch,
    require_no_orbit,
    resolve_spacecraft,
)
from radopt.settings import Settings, setting
from radopt.signals import stopped_summary

TORQUE_MAX_NM = 1.0
"""Largest |command| of the ideal actuator (a body torque), N m: far beyond any radiometric
actuator (about 1e-5 N m), so a larger value is a units error."""


@dataclass(frozen=True)
class OpenLoopProblem(Settings):
    """A command schedule to fly open loop (dt_s checked as the file's [problem] dt_s)."""

    TABLE: ClassVar[str] = "problem"
    DISPERSIBLE: ClassVar[bool] = False

    name: str
    model: AttitudeModel
    plant_params: ModelParams
    disturbances: Disturbances
    commands: np.ndarray  # (k, nu)
    x0: np.ndarray
    dt_s: float = setting(1.0, "command and output interval", "s", lo=1e-3, hi=100.0)
    source: str = ""  # the problem file (provenance)


KEYS: dict[str, Key] = {
    "problem.name": Key("string", "name in outputs", doc_default="the file's stem"),
    "problem.actuator": Key(
        "choice",
        "vane thermal model, or an ideal body torque",
        default="thermal",
        options=("thermal", "ideal"),
    ),
    "problem.controls": Key(
        "choice",
        "one signed current per pair (I_a = +i, I_b = -i) or one per TED",
        default="pair",
        options=("pair", "ted"),
    ),
    "problem.dt_s": OpenLoopProblem.keys()["problem.dt_s"],
    "problem.duration_s": DURATION_KEY,
    "schedule_csv": Key(
        "string",
        "CSV next to the problem file: a header row, then t_s and one column per "
        "command (instead of [[schedule]])",
        doc_default="none",
    ),
    "schedule.t_s": Key(
        "number", "from this time on (a multiple of dt_s before duration_s)", "s", 0.0, 1e6
    ),
    "schedule.value": Key(
        "number",
        "command on `channels`, zero elsewhere: TED current (A, at most the TED's "
        f"current_max_A) or, for the ideal actuator, torque (N m, at most {TORQUE_MAX_NM:g})",
        "A or N m",
        None,
        None,
        "required unless values",
    ),
    "schedule.values": Key(
        "vector",
        "every command at once, one per channel (instead of value and channels), each "
        "within its channel's limit as for value",
        "A or N m",
        None,
        None,
        "none",
    ),
    "schedule.channels": Key(
        "string",
        "indices of the channels `value` goes to (integers, no repeats)",
        doc_default="all",
    ),
}
"""Every key of an open-loop file beyond radopt.scenario.KEYS (docs/keys.md)."""


def _command_limits(model: AttitudeModel) -> tuple[np.ndarray, str]:
    """(nu,) largest |command| of each channel and its unit: the TED ratings, A (or N m)."""
    if model.actuator == "ideal":
        return np.full(model.nu, TORQUE_MAX_NM), "N m"
    rating = np.array([p.ted.current_max_A for p in model.sc.pairs])
    return np.resize(rating, model.nu), "A"  # "ted" controls: I_a of every pair, then I_b


def _check_step(
    error: Callable[[str, str], InputError],
    where: str,
    t: float,
    vals: np.ndarray,
    dt: float,
    k: int,
    limits: np.ndarray,
    unit: str,
) -> int:
    """Index of the step a command starting at t applies from; error(key, msg) makes the
    InputError raised for a bad entry."""
    j = t / dt
    if abs(j - round(j)) > 1e-9 * max(1.0, j):
        raise error("t_s", f"{float(t)!r} s is not a multiple of dt_s = {dt:g} s")
    if round(j) >= k:
        raise error("t_s", f"{float(t)!r} s is at or after the end of the run ({k * dt:g} s)")
    if not np.all(np.isfinite(vals)):
        raise error(where, f"must be finite, got {vals.tolist()}")
    over = np.flatnonzero(np.abs(vals) > limits)
    if over.size:
        i = int(over[0])
        what = "the ideal actuator's ceiling" if unit == "N m" else "the TED's current_max_A"
        raise error(
            where, f"{float(vals[i])!r} {unit} on channel {i} exceeds {what} ({limits[i]:g} {unit})"
        )
    return int(round(j))


def _channels(st: TomlReader, nu: int) -> list[int]:
    chans = st.data.get("channels", list(range(nu)))
    if (
        not isinstance(chans, list)
        or not chans
        or not all(isinstance(i, int) and not isinstance(i, bool) for i in chans)
    ):
        raise st.fail("channels", f"expected a non-empty list of channel indices, got {chans!r}")
    for i in chans:
        if not 0 <= i < nu:
            raise st.fail("channels", f"index {i} out of range 0..{nu - 1}")
    if len(set(chans)) != len(chans):
        raise st.fail("channels", f"an index is listed twice in {chans!r}")
    return chans


def _schedule(r: TomlReader, model: AttitudeModel, k: int, dt: float, base_dir: Path) -> np.ndarray:
    nu = model.nu
    limits, unit = _command_limits(model)
    U = np.zeros((k, nu))
    steps: list[tuple[int, np.ndarray]] = []
    if r.has("schedule_csv"):
        if r.has("schedule"):
            raise r.fail("schedule_csv", "give either schedule_csv or [[schedule]], not both")
        path = base_dir / r.string("schedule_csv")
        try:
            data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except OSError:
            raise r.fail("schedule_csv", f"cannot read {path}") from None
        except ValueError as exc:
            raise r.fail("schedule_csv", f"{path.name}: {exc}") from None
        if data.shape[1] != nu + 1:
            raise r.fail(
                "schedule_csv",
                f"{path.name} has {data.shape[1] - 1} command columns, the model takes {nu}",
            )
        for n, row in enumerate(data):

            def row_error(key: str, msg: str, n: int = n) -> InputError:
                return r.fail("schedule_csv", f"{path.name} row {n + 2} ({key}): {msg}")

            if not np.isfinite(row[0]) or row[0] < 0:
                raise row_error("t_s", f"must be finite and >= 0, got {float(row[0])!r}")
            steps.append(
                (_check_step(row_error, "commands", row[0], row[1:], dt, k, limits, unit), row[1:])
            )
    elif r.has("schedule"):
        for st in r.items("schedule"):
            st.unknown_keys({"t_s", "value", "values", "channels"})

            t = st.key(KEYS, "schedule.t_s", None)
            if st.has("values"):
                if st.has("value") or st.has("channels"):
                    raise st.fail("values", "give either values or value and channels, not both")
                vals = st.vector("values", nu)
                where = "values"
            else:
                c = st.number("value")
                vals = np.zeros(nu)
                vals[_channels(st, nu)] = c
                where = "value"
            steps.append((_check_step(st.fail, where, t, vals, dt, k, limits, unit), vals))
    # else: no schedule, zero commands throughout
    steps.sort(key=lambda s: s[0])
    for (j, _), (j2, _) in zip(steps, steps[1:], strict=False):
        if j == j2:
            raise r.fail("schedule", f"two entries start at the same time ({j * dt:g} s)")
    for j, vals in steps:
        U[j:] = vals
    return U


def load_open_loop(path: str | Path) -> OpenLoopProblem:
    """Read an open-loop problem file (see problems/open_loop_step.toml)."""
    root, path = open_problem(
        path,
        {
            "problem",
            "initial",
            "disturbances",
            "mismatch",
            "schedule",
            "schedule_csv",
        },  # the spacecraft is [problem] spacecraft; a top-level one would be ignored
    )
    pr = root.sub("problem")
    pr.unknown_keys(table_keys(KEYS, "problem") | {"spacecraft"})
    sc = resolve_spacecraft(pr, path.parent)
    actuator = pr.key(KEYS, "problem.actuator")
    controls = pr.key(KEYS, "problem.controls")
    dist = read_disturbances(root)
    require_no_orbit(root, dist)
    model = AttitudeModel(sc, actuator=actuator, controls=controls, srp=dist.srp)
    dt = pr.key(KEYS, "problem.dt_s")
    dur = pr.key(KEYS, "problem.duration_s")
    k = dur / dt
    if abs(k - round(k)) > 1e-9 * max(1.0, k):
        raise pr.fail("duration_s", f"must be a whole number of dt_s = {dt:g} s, got {dur!r}")
    k = int(round(k))
    if not 1 <= k <= STEPS_MAX:
        raise pr.fail(
            "duration_s",
            f"{dur:g} s is {k} steps of {dt:g} s; need 1 .. {STEPS_MAX} (resource ceiling)",
        )
    x0 = model.initial_state(*read_initial(root))
    plant_params = read_mismatch(root, model.nominal_params())
    U = _schedule(root, model, k, dt, path.parent)
    return OpenLoopProblem(
        name=pr.string("name", path.stem),
        model=model,
        plant_params=plant_params,
        disturbances=dist,
        commands=U,
        x0=x0,
        dt_s=dt,
        source=str(path),
    )


INTERRUPTED_KEYS = ("steps", "duration_s", "stopped_in")
"""Keys an interrupted simulation's summary.json always has (null where the stop came first);
stopped_in is "build" (the plant's CasADi functions), "simulate" or "writing"."""


def run_open_loop(
    prob: OpenLoopProblem, out_dir: str | Path | None = None, progress: bool = False
) -> tuple[dict, Trajectory]:
    """Simulate; write trajectories (npz, CSV), plots and summary.json to out_dir if given.

    Stopped by a signal (KeyboardInterrupt, or Terminated from the CLI), summary.json says
    where (INTERRUPTED_KEYS) and the interruption goes on; log.csv keeps the intervals done.
    """
    stage = {"stopped_in": "build"}
    try:
        return _run_open_loop(prob, out_dir, progress, stage)
    except KeyboardInterrupt as exc:
        if out_dir is not None:
            partial = dict(getattr(exc, "radopt_partial", None) or {})
            if partial.get("steps") is not None:
                partial["duration_s"] = partial["steps"] * prob.dt_s
            summary = stopped_summary(prob.name, INTERRUPTED_KEYS, stage["stopped_in"], partial)
            Path(out_dir).mkdir(parents=True, exist_ok=True)
            write_json(Path(out_dir) / "summary.json", summary)
        raise


def _run_open_loop(
    prob: OpenLoopProblem, out_dir: str | Path | None, progress: bool, stage: dict
) -> tuple[dict, Trajectory]:
    out = Path(out_dir) if out_dir is not None else None
    plant = Plant(prob.model, prob.plant_params, dt_s=prob.dt_s, quadratures=True)
    stage["stopped_in"] = "simulate"
    t0 = time.perf_counter()
    error = None
    try:
        traj = plant.simulate(
            prob.x0,
            prob.commands,
            params_at=lambda t: prob.disturbances.params_at(prob.plant_params, t),
            log_path=(out / "log.csv") if out else None,
            progress=progress,
        )
    except PlantError as exc:  # the intervals done are kept; the summary says it failed
        traj, error = exc.trajectory, str(exc)
    wall = time.perf_counter() - t0
    lay = prob.model.layout
    ang = attitude_error_angle_rad(lay.quaternion(traj.x), lay.quaternion(traj.x[0]))
    y = traj.outputs
    summary = {
        "name": prob.name,
        "status": "ok" if error is None else "plant_failed",
        "error": error,
        "actuator": prob.model.actuator,
        "duration_s": float(traj.t_s[-1]),
        "steps": int(len(traj.u)),
        "wall_time_s": wall,
        "realtime_factor": float(traj.t_s[-1] / wall) if wall > 0 else None,
        "final_rotation_deg": float(np.degrees(ang[-1])),
        "final_rate_radps": lay.rate_radps(traj.x[-1]).tolist(),
        "max_abs_torque_Nm": float(np.abs(y["torque_Nm"]).max()),
    }
    E_in, E_sink = traj.energy_in_J, traj.energy_to_sink_J  # set: the plant has quadratures
    if prob.model.actuator == "thermal" and E_in is not None and E_sink is not None:
        summary.update(
            {
                "max_abs_dT_K": float(np.abs(y["dT_K"]).max()),
                "peak_power_W": float(y["power_W"].max()),
                "energy_in_J": float(E_in[-1]),
                "energy_to_sink_J": float(E_sink[-1]),
                "knudsen_range": [float(y["knudsen"].min()), float(y["knudsen"].max())],
            }
        )
    stage["stopped_in"] = "writing"
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        traj.save_npz(out / "trajectory.npz")
        write_trajectory_csv(traj, prob.model, out / "trajectory.csv")
        from radopt.dynamics.plots import plot_trajectory

        summary["figures"] = [str(p) for p in plot_trajectory(traj, prob.model, out)]
        summary["provenance"] = provenance([prob.source, prob.model.sc.source], None)
        write_json(out / "summary.json", summary)
    return summary, traj


def write_trajectory_csv(traj: Trajectory, model: AttitudeModel, path: Path) -> Path:
    """CSV with t, q, w, actuator torque and (thermal) dT per pair and total power, one row per
    sample. Units in the column names (t_s, q_w (dimensionless), w_x_radps, tau_x_Nm,
    dT_03_K, power_W); the quaternion with 12 significant digits (1e-12 is 2e-7 arcsec), the
    rest with 9."""

    y = traj.outputs
    attitude = [c for c in model.layout.column_names() if c.startswith(("q_", "w_"))]
    cols = ["t_s", *attitude, "tau_x_Nm", "tau_y_Nm", "tau_z_Nm"]
    thermal = model.actuator == "thermal"
    if thermal:
        n = model.n_pairs
        cols += [f"dT_{pair_tag(i, n)}_K" for i in range(n)] + ["power_W"]
    with open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(cols)
        for k in range(len(traj.t_s)):
            row = [f"{traj.t_s[k]:.9g}"]
            row += [f"{v:.12g}" for v in traj.x[k, model.layout.q]]
            vals = [*traj.x[k, model.layout.w], *y["torque_Nm"][k]]
            if thermal:
                vals += [*y["dT_K"][k], y["power_W"][k, 0]]
            w.writerow(row + [f"{v:.9g}" for v in vals])
    return path
