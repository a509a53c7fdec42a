"""Trajectory-optimisation problems (slews and spin-ups) read from TOML problem files."""

from __future__ import annotations

import contextlib
import io
import os
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from radopt.config import Key
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.dynamics.quaternion import check_unit_quaternion, quat_from_axis_angle, quat_multiply
from radopt.errors import InputError
from radopt.scenario import (
    LIMIT_KEYS,
    Disturbances,
    open_problem,
    read_disturbances,
    resolve_spacecraft,
)
from radopt.spacecraft.geometry import effectiveness_matrix_Nm_per_K, max_torque_along
from radopt.spacecraft.model import Spacecraft

OBJECTIVES = ("min_time", "min_energy", "min_peak_power")
MANEUVERS = ("slew", "spinup")
RPM = 2 * np.pi / 60

KEYS: dict[str, Key] = {
    # [problem]
    "problem.name": Key("string", "name in outputs", doc_default="the file's stem"),
    "problem.actuator": Key(
        "choice",
        "vane thermal model, or an ideal box-limited body torque",
        default="thermal",
        options=("thermal", "ideal"),
    ),
    "problem.objective": Key(
        "choice",
        "what is minimised (the last two need final_time_s)",
        default="min_time",
        options=OBJECTIVES,
    ),
    "problem.final_time_s": Key(
        "number",
        "fixed manoeuvre time (min_energy, min_peak_power)",
        "s",
        0.0,
        1e5,
        "none",
        lo_open=True,
    ),
    # a time too short for the actuators is answered by the feasibility pre-check (exit 1)
    "problem.max_time_s": Key(
        "number", "upper bound on the manoeuvre time", "s", 0.0, 1e5, 3600.0, lo_open=True
    ),
    "problem.eigenaxis": Key("boolean", "constrain a slew to its eigenaxis", default=False),
    "problem.compare_eigenaxis": Key(
        "boolean", "solve a slew free and on the eigenaxis, report both", default=False
    ),
    # [maneuver]
    "maneuver.type": Key(
        "choice", "rest-to-rest slew or spin-up", default="slew", options=MANEUVERS
    ),
    "maneuver.axis": Key(
        "vector",
        "slew or spin axis, body frame at q0 (normalised; not zero)",
        "1",
        -1e3,
        1e3,
        [0.0, 0.0, 1.0],
        n=3,
    ),
    "maneuver.angle_deg": Key(
        "number", "slew angle (when q_target is not given)", "deg", -360.0, 360.0, "required"
    ),
    "maneuver.rate_rpm": Key(
        "number", "spin-up target rate", "rpm", 0.0, 60.0, "required", lo_open=True
    ),
    "maneuver.q0": Key(
        "vector",
        "initial attitude quaternion, scalar first (unit)",
        "1",
        -1.0,
        1.0,
        [1, 0, 0, 0],
        n=4,
    ),
    "maneuver.w0_radps": Key(
        "vector", "initial body rate", "rad/s", -1.0, 1.0, [0.0, 0.0, 0.0], n=3
    ),
    "maneuver.q_target": Key(
        "vector",
        "target attitude quaternion (slews; instead of axis and angle_deg)",
        "1",
        -1.0,
        1.0,
        "axis and angle_deg",
        n=4,
    ),
    # [limits] (defaults: the spacecraft's)
    **LIMIT_KEYS,
    "limits.torque_max_Nm": Key(
        "vector",
        "ideal actuator's torque box",
        "N m",
        0.0,
        1.0,
        "the spacecraft's pure-axis authority at dT_max_K (radopt geometry)",
        n=3,
        lo_open=True,
    ),
    "limits.margin": Key("number", "share the NLP tightens every limit by", "1", 0.0, 0.2, 0.005),
    # [grid]
    "grid.intervals": Key("integer", "control intervals", "", 2, 1000, 40, ceiling=True),
    "grid.substeps": Key("integer", "RK4 steps per interval", "", 1, 20, 4, ceiling=True),
    "grid.method": Key(
        "choice",
        "transcription",
        default="multiple_shooting",
        options=("multiple_shooting", "collocation"),
    ),
    "grid.resim_substeps": Key(
        "integer",
        "plant output samples per interval in the re-simulation",
        "",
        1,
        1000,
        10,
        ceiling=True,
    ),
    "grid.threads": Key("integer", "threads (0: one per CPU)", "", 0, 256, 1, ceiling=True),
    "grid.thermal_lag_s": Key(
        "number", "thermal lag used by the time guess", "s", 0.0, 1e4, "from the spacecraft"
    ),
    # [solver]: IPOPT options, passed on; these are range-checked here
    "solver.max_iter": Key("integer", "IPOPT iterations", "", 0, 100_000, 1000, ceiling=True),
    "solver.print_level": Key(
        "integer",
        "IPOPT terminal output: must stay 0 (it would corrupt --json); the log file "
        "(<out>/ipopt.log) takes file_print_level",
        "",
        0,
        0,
        0,
    ),
    "solver.file_print_level": Key("integer", "detail of <out>/ipopt.log", "", 0, 12, 5),
    "solver.compiled": Key(
        "boolean",
        "radopt's own key: the NLP's Jacobian and Hessian by compiled, structure-exploiting "
        "functions (false: CasADi's own, the reference route; `radopt solve --uncompiled`)",
        default=True,
    ),
    "solver.max_wall_time_s": Key(
        "number",
        "wall-clock limit of each IPOPT solve (IPOPT max_wall_time; `radopt solve "
        "--time-limit` overrides): reached, the result is not_converged",
        "s",
        0.0,
        1e7,
        "none",
        lo_open=True,
    ),
}
"""Every key of an OCP file beyond radopt.scenario.KEYS (docs/keys.md)."""


@dataclass(frozen=True)
class OcpLimits:
    """Path limits (SI). knudsen = (low, high) band on every pair's gas state."""

    dT_max_K: float
    power_max_W: float
    current_max_A: float
    knudsen: tuple[float, float]
    torque_max_Nm: np.ndarray  # ideal actuator only
    margin: float  # limits are tightened by this fraction in the NLP


@dataclass(frozen=True)
class OcpProblem:
    """One slew or spin-up to optimise."""

    name: str
    spacecraft: Spacecraft
    model: AttitudeModel
    params: ModelParams
    disturbances: Disturbances
    maneuver: str
    objective: str
    q0: np.ndarray
    w0_radps: np.ndarray
    q_target: np.ndarray
    w_target_radps: np.ndarray
    final_time_s: float | None  # fixed-time objectives
    max_time_s: float
    limits: OcpLimits
    intervals: int
    substeps: int
    method: str
    eigenaxis: bool
    compare_eigenaxis: bool
    solver_options: dict
    resim_substeps: int
    threads: int = 1  # threads the interval function is mapped over ([grid] threads)
    thermal_lag_s: float | None = None  # time-guess lag, s ([grid]); None: from the spacecraft
    time_limit_s: float | None = None  # IPOPT wall-clock limit ([solver] max_wall_time_s)
    compiled: bool = True  # compiled structured derivatives ([solver] compiled; solve_ocp)
    source: str = ""  # the problem file read (summary.json's limits and provenance)

    @property
    def rotation_angle_rad(self) -> float:
        """Rotation angle from q0 to the target attitude (shortest way), rad."""
        d = abs(float(np.dot(self.q0, self.q_target)))
        return 2.0 * np.arccos(min(1.0, d))

    @property
    def rotation_axis_body(self) -> np.ndarray:
        """Eigenaxis of the slew in body axes of q0 (unit; x for no rotation)."""
        qe = quat_multiply(self.q0 * np.array([1, -1, -1, -1]), self.q_target)
        if qe[0] < 0:
            qe = -qe
        v = qe[1:]
        n = np.linalg.norm(v)
        return v / n if n > 1e-15 else np.array([1.0, 0.0, 0.0])


def axis_authority_Nm(sc: Spacecraft, dT_max_K: float) -> np.ndarray:
    """Largest pure torque about each body axis with every pair within +-dT_max_K, N m (an
    LP over the effectiveness matrix: radopt.spacecraft.geometry.max_torque_along)."""

    B = effectiveness_matrix_Nm_per_K(sc)
    umax = np.full(B.shape[1], float(dT_max_K))
    return np.array([max_torque_along(B, umax, e) for e in np.eye(3)])


def load_ocp(path: str | Path) -> OcpProblem:
    """Read and validate an OCP problem file (see problems/slew_90deg.toml)."""
    root, path = open_problem(
        path, {"problem", "maneuver", "limits", "grid", "solver", "disturbances"}
    )
    fname = root.fname
    pr = root.sub("problem")
    pr.unknown_keys(
        {
            "name",
            "spacecraft",
            "actuator",
            "objective",
            "final_time_s",
            "max_time_s",
            "compare_eigenaxis",
            "eigenaxis",
        }
    )
    sc = resolve_spacecraft(pr, path.parent)
    actuator = pr.key(KEYS, "problem.actuator")
    objective = pr.key(KEYS, "problem.objective")
    if objective == "min_peak_power" and actuator == "ideal":
        # the ideal actuator draws no power: the peak-power objective is unbounded below
        raise pr.fail(
            "objective",
            "min_peak_power needs the thermal actuator (the ideal one draws no power); "
            'use min_time or min_energy with actuator = "ideal"',
        )
    dist = read_disturbances(root)
    model = AttitudeModel(sc, actuator=actuator, controls="pair", srp=dist.srp)
    params = dist.params_at(model.nominal_params(), 0.0)
    mv = root.sub("maneuver")
    mv.unknown_keys({"type", "axis", "angle_deg", "rate_rpm", "q0", "w0_radps", "q_target"})
    kind = mv.key(KEYS, "maneuver.type")
    q0 = check_unit_quaternion(f"{fname}: maneuver.q0", mv.key(KEYS, "maneuver.q0"))
    w0 = mv.key(KEYS, "maneuver.w0_radps")
    axis = mv.key(KEYS, "maneuver.axis")
    if not np.linalg.norm(axis) >= 1e-9:
        raise mv.fail("axis", f"must be a non-zero vector, got {axis.tolist()}")
    axis = axis / np.linalg.norm(axis)
    if kind == "slew":
        if mv.has("q_target"):
            qt = check_unit_quaternion(
                f"{fname}: maneuver.q_target", mv.key(KEYS, "maneuver.q_target", None)
            )
        else:
            ang = np.radians(mv.key(KEYS, "maneuver.angle_deg", None))
            qt = quat_multiply(q0, quat_from_axis_angle(axis, ang))
        wt = np.zeros(3)
    else:
        rate = mv.key(KEYS, "maneuver.rate_rpm", None) * RPM
        qt = q0.copy()  # attitude free for spin-ups
        wt = rate * axis
    if np.dot(qt, q0) < 0:
        qt = -qt  # the short way round
    lim = root.sub("limits", required=False)
    lim.unknown_keys(
        {"dT_max_K", "power_max_W", "current_max_A", "knudsen", "torque_max_Nm", "margin"}
    )
    kn = lim.key(KEYS, "limits.knudsen")
    if not 0 < kn[0] < kn[1]:
        raise lim.fail("knudsen", f"need 0 < low < high, got {kn.tolist()}")
    dT_max = lim.key(KEYS, "limits.dT_max_K", sc.limits.dT_max_K)
    if lim.has("torque_max_Nm"):
        tau_box = lim.key(KEYS, "limits.torque_max_Nm", None)
    else:  # the ideal actuator as strong as this spacecraft's vanes
        tau_box = axis_authority_Nm(sc, dT_max)
    limits = OcpLimits(
        dT_max_K=dT_max,
        power_max_W=lim.key(KEYS, "limits.power_max_W", sc.limits.power_max_W),
        current_max_A=lim.key(KEYS, "limits.current_max_A", sc.current_max_A),
        knudsen=(float(kn[0]), float(kn[1])),
        torque_max_Nm=tau_box,
        margin=lim.key(KEYS, "limits.margin"),
    )
    check_current_limit(lim, sc, limits.current_max_A)
    grid = root.sub("grid", required=False)
    grid.unknown_keys(
        {"intervals", "substeps", "method", "resim_substeps", "threads", "thermal_lag_s"}
    )
    N = grid.key(KEYS, "grid.intervals")
    M = grid.key(KEYS, "grid.substeps")
    threads = grid.key(KEYS, "grid.threads") or (os.cpu_count() or 1)
    method = grid.key(KEYS, "grid.method")
    sol = root.sub("solver", required=False)
    opts = {k: v for k, v in sol.data.items() if k not in ("max_wall_time_s", "compiled")}
    compiled = sol.key(KEYS, "solver.compiled")
    time_limit = (
        sol.key(KEYS, "solver.max_wall_time_s", None) if sol.has("max_wall_time_s") else None
    )
    if sol.has("print_level") and sol.data["print_level"] != 0:
        raise sol.fail(
            "print_level",
            f"must be 0, got {sol.data['print_level']!r}: IPOPT's terminal output would corrupt "
            "--json; set file_print_level (0..12) for the detail of <out>/ipopt.log",
        )
    for key in ("max_iter", "print_level", "file_print_level"):
        if sol.has(key):
            sol.key(KEYS, f"solver.{key}")
    check_ipopt_options(sol, opts)
    final_time = pr.key(KEYS, "problem.final_time_s", None) if pr.has("final_time_s") else None
    if objective != "min_time" and final_time is None:
        raise pr.fail("final_time_s", f"objective {objective!r} needs a fixed final_time_s")
    return OcpProblem(
        name=pr.string("name", path.stem),
        source=str(path),
        spacecraft=sc,
        model=model,
        params=params,
        disturbances=dist,
        maneuver=kind,
        objective=objective,
        q0=q0,
        w0_radps=w0,
        q_target=qt,
        w_target_radps=wt,
        final_time_s=final_time,
        max_time_s=pr.key(KEYS, "problem.max_time_s"),
        limits=limits,
        intervals=N,
        substeps=M,
        method=method,
        eigenaxis=pr.key(KEYS, "problem.eigenaxis"),
        compare_eigenaxis=pr.key(KEYS, "problem.compare_eigenaxis"),
        solver_options=opts,
        resim_substeps=grid.key(KEYS, "grid.resim_substeps"),
        threads=threads,
        thermal_lag_s=(
            grid.key(KEYS, "grid.thermal_lag_s", None) if grid.has("thermal_lag_s") else None
        ),
        time_limit_s=time_limit,
        compiled=compiled,
    )


COMMON_IPOPT_OPTIONS = (
    "tol",
    "acceptable_tol",
    "acceptable_iter",
    "constr_viol_tol",
    "dual_inf_tol",
    "compl_inf_tol",
    "max_iter",
    "max_wall_time",
    "max_cpu_time",
    "print_level",
    "file_print_level",
    "output_file",
    "print_frequency_iter",
    "mu_strategy",
    "mu_init",
    "mu_oracle",
    "linear_solver",
    "hessian_approximation",
    "limited_memory_max_history",
    "nlp_scaling_method",
    "bound_relax_factor",
    "bound_push",
    "bound_frac",
    "warm_start_init_point",
    "derivative_test",
    "expect_infeasible_problem",
    "max_soc",
    "sb",
)
"""IPOPT options offered as "did you mean" for a misspelt [solver] key."""


@contextlib.contextmanager
def _stdout_silenced():
    """Standard output (sys.stdout and file descriptor 1) silenced for the block.

    IPOPT prints its documentation of a rejected option there, which would corrupt --json.
    """
    import ctypes

    try:
        libc_fflush = ctypes.CDLL(None).fflush
    except (OSError, AttributeError):  # no C library to flush: still redirect
        libc_fflush = None
    sys.stdout.flush()
    saved = os.dup(1)
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        with contextlib.redirect_stdout(io.StringIO()):  # CasADi prints through sys.stdout
            yield
    finally:
        if libc_fflush is not None:
            libc_fflush(None)  # what IPOPT buffered goes to /dev/null, not to the real stdout
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)


def check_ipopt_options(r, opts: dict) -> None:
    """Each [solver] option must be an IPOPT option with a valid value (InputError naming it).

    IPOPT itself is asked, one option at a time, on a one-variable problem (a few ms each);
    options naming files are only checked to be strings (the check would create the file).
    """
    import difflib

    import casadi as ca

    x = ca.MX.sym("x")
    for key, val in opts.items():
        if key.endswith("_file") or key.endswith("file_name"):
            if not isinstance(val, str):
                raise r.fail(key, f"expected a file name (string), got {val!r}")
            continue
        try:
            with _stdout_silenced():
                ca.nlpsol(
                    "ipopt_option_check",
                    "ipopt",
                    {"x": x, "f": x**2},
                    {"ipopt": {"sb": "yes", "print_level": 0, key: val}, "print_time": False},
                )
        except RuntimeError as exc:
            text = str(exc)
            if "No such IPOPT option" in text:
                near = difflib.get_close_matches(key, COMMON_IPOPT_OPTIONS, n=1)
                hint = f"; did you mean {near[0]!r}?" if near else ""
                raise r.fail(
                    key,
                    f"not an IPOPT option{hint} (radopt's own keys: max_wall_time_s, compiled)",
                ) from None
            if "type mismatch" in text:
                raise r.fail(key, f"wrong type for this IPOPT option: {val!r}") from None
            raise r.fail(key, f"{val!r} is not a valid setting of this IPOPT option") from None


def check_current_limit(lim, sc: Spacecraft, current_max_A: float) -> None:
    """Raise (naming [limits] current_max_A) if the limit exceeds the weakest TED's rating."""
    rating = min(p.ted.current_max_A for p in sc.pairs)
    if current_max_A > rating:
        raise lim.fail(
            "current_max_A", f"{current_max_A!r} A exceeds the weakest TED's rating {rating:g} A"
        )


def check_problem(p: OcpProblem) -> None:
    """Raise InputError on combinations that cannot be solved as stated."""
    if p.maneuver == "spinup" and p.eigenaxis:
        raise InputError(f"{p.name}: eigenaxis applies to slews only")
    if p.objective == "min_peak_power" and p.model.actuator == "ideal":
        raise InputError(f"{p.name}: objective min_peak_power needs the thermal actuator")
    if p.threads < 1:
        raise InputError(f"{p.name}: threads must be >= 1, got {p.threads!r}")
