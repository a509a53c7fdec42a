"""Trajectory-optimisation problems (slews and spin-ups) read from TOML problem files."""

from __future__ import annotations

import contextlib
import io
import os
import sys
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, ClassVar

import numpy as np

from radopt.config import Key, TomlReader, table_keys
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.dynamics.quaternion import check_unit_quaternion, quat_from_axis_angle, quat_multiply
from radopt.errors import InputError
from radopt.scenario import (
    AXIS_KEY,
    Disturbances,
    open_problem,
    read_disturbances,
    require_no_orbit,
    resolve_spacecraft,
)
from radopt.settings import (
    REQUIRED,
    Settings,
    built_in_file,
    optional_number,
    setting,
    setting_like,
)
from radopt.spacecraft.geometry import effectiveness_matrix_Nm_per_K, max_torque_along
from radopt.spacecraft.model import Limits, Spacecraft

OBJECTIVES = ("min_time", "min_energy", "min_peak_power")
MANEUVERS = ("slew", "spinup")
RPM = 2 * np.pi / 60

_SPACECRAFTS = "the spacecraft's"


@dataclass(frozen=True)
class OcpLimits(Settings):
    """Path limits of an OCP file's [limits] (SI). knudsen = (low, high) band on every pair's
    gas state; torque_max_Nm the ideal actuator's box; margin the share the NLP tightens every
    limit by. The first three are declared as the spacecraft's Limits are."""

    TABLE: ClassVar[str] = "limits"
    DISPERSIBLE: ClassVar[bool] = False

    dT_max_K: float = setting_like(Limits, "dT_max_K", default=REQUIRED, doc_default=_SPACECRAFTS)
    power_max_W: float = setting_like(
        Limits, "power_max_W", default=REQUIRED, doc_default=_SPACECRAFTS
    )
    current_max_A: float = setting_like(
        Limits, "current_max_A", default=REQUIRED, doc_default=_SPACECRAFTS, optional=False
    )
    torque_max_Nm: np.ndarray = setting(
        REQUIRED,
        "ideal actuator's torque box (> 0 about every axis for the ideal actuator; unused by "
        "the thermal one)",
        "N m",
        lo=0.0,
        hi=1.0,
        kind="vector",
        n=3,
        array=True,
        doc_default="the spacecraft's pure-axis authority at dT_max_K (radopt geometry)",
    )
    knudsen: tuple[float, float] = setting(
        (1e-3, 10.0),
        "band [low, high] on every pair's Knudsen number (low < high)",
        "1",
        lo=1e-6,
        hi=1e6,
    )
    margin: float = setting(0.005, "share the NLP tightens every limit by", "1", lo=0.0, hi=0.2)

    def check(self) -> None:
        lo, hi = self.knudsen
        if not 0 < lo < hi:
            raise InputError(f"limits.knudsen: need 0 < low < high, got {list(self.knudsen)}")


@dataclass(frozen=True)
class GridSettings(Settings):
    """The transcription of an OCP file's [grid]."""

    TABLE: ClassVar[str] = "grid"
    DISPERSIBLE: ClassVar[bool] = False

    intervals: int = setting(40, "control intervals", "", lo=2, hi=1000, ceiling=True)
    substeps: int = setting(4, "RK4 steps per interval", "", lo=1, hi=20, ceiling=True)
    method: str = setting(
        "multiple_shooting", "transcription", options=("multiple_shooting", "collocation")
    )
    resim_substeps: int = setting(
        10,
        "plant output samples per interval in the re-simulation",
        "",
        lo=1,
        hi=1000,
        ceiling=True,
    )
    threads: int = setting(1, "threads (0: one per CPU)", "", lo=0, hi=256, ceiling=True)
    thermal_lag_s: float | None = optional_number(
        "thermal lag used by the time guess",
        "s",
        lo=0.0,
        hi=1e4,
        doc_default="from the spacecraft",
    )

    @property
    def workers(self) -> int:
        """Threads the interval function is mapped over (threads, or one per CPU for 0)."""
        return self.threads or (os.cpu_count() or 1)


@dataclass(frozen=True)
class SolverSettings(Settings):
    """An OCP file's [solver]: IPOPT options passed on (`ipopt`, each checked by IPOPT when
    read from a file), the ones declared here range-checked, and radopt's own keys."""

    TABLE: ClassVar[str] = "solver"
    DISPERSIBLE: ClassVar[bool] = False

    max_iter: int = setting(
        1000, "iterations of each solve (IPOPT or Fatrop)", "", lo=0, hi=100_000, ceiling=True
    )
    print_level: int = setting(
        0,
        "IPOPT terminal output: must stay 0 (it would corrupt --json); the log file "
        "(<out>/ipopt.log) takes file_print_level",
        "",
        lo=0,
        hi=0,
        hint=": IPOPT's terminal output would corrupt --json; set file_print_level (0..12) for "
        "the detail of <out>/ipopt.log",
    )
    file_print_level: int = setting(5, "detail of <out>/ipopt.log", "", lo=0, hi=12)
    nlp: str = setting(
        "ipopt",
        "NLP solver: ipopt, or fatrop (CasADi's structure-exploiting interior point, on the "
        "same NLP ordered stage by stage; `radopt solve --nlp`)",
        options=("ipopt", "fatrop"),
    )
    compiled: bool = setting(
        True,
        "radopt's own key: the NLP's Jacobian and Hessian by compiled, structure-exploiting "
        "functions (false: CasADi's own, the reference route; `radopt solve --uncompiled`)",
    )
    max_wall_time_s: float | None = optional_number(
        "wall-clock limit of each IPOPT solve (IPOPT max_wall_time; `radopt solve "
        "--time-limit` overrides): reached, the result is not_converged",
        "s",
        lo=0.0,
        hi=1e7,
        lo_open=True,
        doc_default="none",
    )
    ipopt: tuple[tuple[str, Any], ...] = ()  # the other IPOPT options, as (name, value)

    def normalise(self) -> None:
        if isinstance(self.ipopt, dict):
            object.__setattr__(self, "ipopt", tuple(self.ipopt.items()))

    def check(self) -> None:
        declared = self.key_names()
        for name, _ in self.ipopt:
            if name in declared:
                raise InputError(
                    f"solver.{name}: a declared [solver] key, give it as SolverSettings.{name}"
                )
        if self.nlp == "fatrop":  # IPOPT's own options would do nothing: say so
            if self.ipopt:
                raise InputError(
                    f"solver.{self.ipopt[0][0]}: an IPOPT option, but solver.nlp = 'fatrop' "
                    "(remove it, or set nlp = 'ipopt')"
                )
            if self.max_wall_time_s is not None:
                raise InputError(
                    "solver.max_wall_time_s: a wall-clock limit is IPOPT's (max_wall_time); "
                    "Fatrop has none (set nlp = 'ipopt', or cap its iterations: max_iter)"
                )
            if not self.compiled:
                raise InputError(
                    "solver.compiled: false selects IPOPT's reference derivatives; Fatrop "
                    "always runs on CasADi's expansion (remove it, or set nlp = 'ipopt')"
                )
            if self.file_print_level != type(self).file_print_level:  # not the default
                raise InputError(
                    f"solver.file_print_level: {self.file_print_level} sets ipopt.log's detail; "
                    "Fatrop writes no log (remove it, or set nlp = 'ipopt')"
                )

    @property
    def options(self) -> dict[str, Any]:
        """The IPOPT options to pass on: the declared ones, then the others by name."""
        out = {
            "max_iter": self.max_iter,
            "print_level": self.print_level,
            "file_print_level": self.file_print_level,
        }
        out.update(self.ipopt)
        return out


@dataclass(frozen=True)
class OcpProblem(Settings):
    """One slew or spin-up to optimise: the spacecraft and model, the manoeuvre, the
    objective, and the file's [limits], [grid] and [solver] as checked settings."""

    TABLE: ClassVar[str] = "problem"
    DISPERSIBLE: ClassVar[bool] = False
    EXTRA_KEYS: ClassVar[dict[str, Key]] = {
        "name": Key("string", "name in outputs", doc_default="the file's stem"),
        "actuator": Key(
            "choice",
            "vane thermal model, or an ideal box-limited body torque",
            default="thermal",
            options=("thermal", "ideal"),
        ),
    }

    name: str
    spacecraft: Spacecraft
    model: AttitudeModel
    params: ModelParams
    disturbances: Disturbances
    q_target: np.ndarray  # target attitude quaternion (unit)
    w_target_radps: np.ndarray  # target body rate, rad/s
    limits: OcpLimits
    objective: str = setting(
        "min_time", "what is minimised (the last two need final_time_s)", options=OBJECTIVES
    )
    final_time_s: float | None = optional_number(
        "fixed manoeuvre time (min_energy, min_peak_power)",
        "s",
        lo=0.0,
        hi=1e5,
        lo_open=True,
        doc_default="none",
    )
    # a time too short for the actuators is answered by the feasibility pre-check (exit 1)
    max_time_s: float = setting(
        3600.0, "upper bound on the manoeuvre time", "s", lo=0.0, hi=1e5, lo_open=True
    )
    eigenaxis: bool = setting(False, "constrain a slew to its eigenaxis")
    compare_eigenaxis: bool = setting(False, "solve a slew free and on the eigenaxis, report both")
    maneuver: str = setting(
        "slew", "rest-to-rest slew or spin-up", options=MANEUVERS, toml="maneuver.type"
    )
    q0: np.ndarray = setting(
        (1.0, 0.0, 0.0, 0.0),
        "initial attitude quaternion, scalar first (unit)",
        "1",
        lo=-1.0,
        hi=1.0,
        array=True,
        toml="maneuver.q0",
    )
    w0_radps: np.ndarray = setting(
        (0.0, 0.0, 0.0),
        "initial body rate",
        "rad/s",
        lo=-1.0,
        hi=1.0,
        array=True,
        toml="maneuver.w0_radps",
    )
    grid: GridSettings = GridSettings()
    solver: SolverSettings = SolverSettings()
    source: str = ""  # the problem file read (summary.json's limits and provenance)

    def check(self) -> None:
        object.__setattr__(self, "q0", check_unit_quaternion("maneuver.q0", self.q0))
        if self.objective != "min_time" and self.final_time_s is None:
            raise InputError(
                f"problem.final_time_s: objective {self.objective!r} needs a fixed final_time_s"
            )
        if self.objective == "min_peak_power" and self.model.actuator == "ideal":
            # the ideal actuator draws no power: the peak-power objective is unbounded below
            raise InputError(
                "problem.objective: min_peak_power needs the thermal actuator (the ideal one "
                'draws no power); use min_time or min_energy with actuator = "ideal"'
            )
        box = np.asarray(self.limits.torque_max_Nm)
        if self.model.actuator == "ideal" and not np.all(box > 0):
            raise InputError(
                "limits.torque_max_Nm: the ideal actuator needs a torque > 0 about every axis, "
                f"got {box.tolist()}"
            )
        if self.maneuver == "spinup" and self.eigenaxis:
            raise InputError("problem.eigenaxis: applies to slews only")

    def with_(self, **changes: Any) -> OcpProblem:
        """A copy with fields changed; [grid] and [solver] fields by their own names
        (intervals=12, max_wall_time_s=60.0), each checked as the file's are."""
        grid = {k: changes.pop(k) for k in list(changes) if k in _GRID_FIELDS}
        solver = {k: changes.pop(k) for k in list(changes) if k in _SOLVER_FIELDS}
        if grid:
            changes["grid"] = replace(self.grid, **grid)
        if solver:
            changes["solver"] = replace(self.solver, **solver)
        return replace(self, **changes)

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


_GRID_FIELDS = {f.name for f in fields(GridSettings)}
_SOLVER_FIELDS = {f.name for f in fields(SolverSettings)}

KEYS: dict[str, Key] = {
    **{k: v for k, v in OcpProblem.keys().items() if k.startswith("problem.")},
    **{k: v for k, v in OcpProblem.keys().items() if k.startswith("maneuver.")},
    "maneuver.axis": AXIS_KEY,
    "maneuver.angle_deg": Key(
        "number", "slew angle (when q_target is not given)", "deg", -360.0, 360.0, "required"
    ),
    "maneuver.rate_rpm": Key(
        "number", "spin-up target rate", "rpm", 0.0, 60.0, "required", lo_open=True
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
    **OcpLimits.keys(),
    **GridSettings.keys(),
    **SolverSettings.keys(),
}
"""Every key of an OCP file beyond radopt.scenario.KEYS (docs/keys.md): those the problem's
settings declare (OcpProblem, OcpLimits, GridSettings, SolverSettings) and the ones the loader
reads to derive the target."""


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
    pr.unknown_keys(table_keys(KEYS, "problem") | {"spacecraft"})
    sc = resolve_spacecraft(pr, path.parent)
    actuator = pr.key(KEYS, "problem.actuator")
    dist = read_disturbances(root)
    require_no_orbit(root, dist)
    model = AttitudeModel(sc, actuator=actuator, controls="pair", srp=dist.srp)
    params = dist.params_at(model.nominal_params(), 0.0)
    mv = root.sub("maneuver")
    mv.unknown_keys(table_keys(KEYS, "maneuver"))
    kind = mv.key(KEYS, "maneuver.type")
    # a key the manoeuvre does not read is an error, never silently ignored
    foreign = {"slew": ("rate_rpm",), "spinup": ("angle_deg", "q_target")}[kind]
    for key in foreign:
        if mv.has(key):
            takes = "rate_rpm" if kind == "spinup" else "angle_deg or q_target"
            raise mv.fail(key, f"is not read by a {kind} (type = {kind!r} takes {takes})")
    if kind == "slew" and mv.has("q_target") and mv.has("angle_deg"):
        raise mv.fail("angle_deg", "give angle_deg (about axis) or q_target, not both")
    q0 = check_unit_quaternion(f"{fname}: maneuver.q0", mv.key(KEYS, "maneuver.q0"))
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
    lim.unknown_keys(table_keys(KEYS, "limits"))
    dT_max = lim.key(KEYS, "limits.dT_max_K", sc.limits.dT_max_K)
    if lim.has("torque_max_Nm"):
        tau_box = lim.key(KEYS, "limits.torque_max_Nm", None)
    else:  # the ideal actuator as strong as this spacecraft's vanes
        tau_box = axis_authority_Nm(sc, dT_max)
    limit_values = {
        "dT_max_K": dT_max,
        "power_max_W": lim.key(KEYS, "limits.power_max_W", sc.limits.power_max_W),
        "current_max_A": lim.key(KEYS, "limits.current_max_A", sc.current_max_A),
        "knudsen": lim.key(KEYS, "limits.knudsen"),
        "torque_max_Nm": tau_box,
        "margin": lim.key(KEYS, "limits.margin"),
    }
    limits = built_in_file(fname, OcpLimits, **limit_values)
    check_current_limit(lim, sc, limits.current_max_A)
    grid = GridSettings.read(root.sub("grid", required=False))
    sol = root.sub("solver", required=False)
    declared = SolverSettings.key_names()
    own = TomlReader(fname, {k: v for k, v in sol.data.items() if k in declared}, sol.path)
    extra = {k: v for k, v in sol.data.items() if k not in declared}
    solver = SolverSettings.read(own, ipopt=extra)
    check_ipopt_options(sol, {k: v for k, v in sol.data.items() if k not in _RADOPT_SOLVER_KEYS})
    values = {
        "name": pr.string("name", path.stem),
        "source": str(path),
        "spacecraft": sc,
        "model": model,
        "params": params,
        "disturbances": dist,
        "maneuver": kind,
        "objective": pr.key(KEYS, "problem.objective"),
        "q0": q0,
        "w0_radps": mv.key(KEYS, "maneuver.w0_radps"),
        "q_target": qt,
        "w_target_radps": wt,
        "final_time_s": (
            pr.key(KEYS, "problem.final_time_s", None) if pr.has("final_time_s") else None
        ),
        "max_time_s": pr.key(KEYS, "problem.max_time_s"),
        "limits": limits,
        "eigenaxis": pr.key(KEYS, "problem.eigenaxis"),
        "compare_eigenaxis": pr.key(KEYS, "problem.compare_eigenaxis"),
        "grid": grid,
        "solver": solver,
    }
    return built_in_file(fname, OcpProblem, **values)


_RADOPT_SOLVER_KEYS = ("max_wall_time_s", "compiled", "nlp")
"""[solver] keys that are radopt's own, not IPOPT options."""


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
                    f"not an IPOPT option{hint} (radopt's own keys: "
                    f"{', '.join(_RADOPT_SOLVER_KEYS)})",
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
