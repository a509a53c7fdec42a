"""Closed-loop scenario files: reference phases, mismatch, noise, delay, failures, controllers."""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from pathlib import Path
from typing import ClassVar

import numpy as np

from radopt.config import Key, table_keys
from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.orbit_disturbances import OrbitDisturbances
from radopt.dynamics.params import ModelParams
from radopt.dynamics.quaternion import quat_from_axis_angle, quat_multiply
from radopt.environment.settings import EnvironmentSettings, OrbitSettings
from radopt.errors import InputError
from radopt.estimation.config import (
    ESTIMATOR_TYPES,
    SENSOR_TABLES,
    EstimatorConfig,
    SensorConfig,
    read_estimator_config,
    read_sensor_config,
)
from radopt.estimation.control_filter import ControlFilterConfig
from radopt.fdir.faults import FAULT_KEYS, Fault, read_fault
from radopt.fdir.settings import FdirSettings
from radopt.log import logger
from radopt.mpc.base import Reference
from radopt.mpc.guidance import DirectionGuidance, GroundTargetGuidance, NadirGuidance
from radopt.mpc.settings import (
    NmpcSettings,
    PdSettings,
    TorqueSettings,
    default_model_dt_s,
)
from radopt.pointing import PointingSettings
from radopt.problems import base_files
from radopt.scenario import (
    AXIS_KEY,
    DURATION_KEY,
    LIMIT_KEYS,
    STEPS_MAX,
    Disturbances,
    effective_limits,
    limits_report,
    open_problem,
    read_disturbances,
    read_initial,
    read_mismatch,
    read_orbit,
    resolve_spacecraft,
)
from radopt.settings import REQUIRED, Settings, built_in_file, setting, setting_of_key

RPM = 2 * np.pi / 60


def settings_tables() -> tuple[type[Settings], ...]:
    """The scenario's tables declared as `radopt.settings.Settings`: [sensors.*],
    [estimator], [nmpc], [pd], [torque], [control_filter], [pointing] (settings_of finds each in an
    MpcScenario by its TABLE name). Looked up when called, so a subclass put in their place
    is read, documented and dispersible alike."""
    return (
        *SENSOR_TABLES,
        EstimatorConfig,
        NmpcSettings,
        PdSettings,
        TorqueSettings,
        ControlFilterConfig,
        PointingSettings,
        FdirSettings,
    )


def settings_of(sc: MpcScenario, table: type[Settings]) -> Settings:
    """The scenario's settings object of a table: the MpcScenario attribute path of its TABLE
    ("sensors.gyro" -> sc.sensors.gyro)."""
    obj: object = sc
    for part in table.TABLE.split("."):
        obj = getattr(obj, part)
    if not isinstance(obj, table):
        raise TypeError(f"{table.TABLE}: the scenario holds a {type(obj).__name__}")
    return obj


def scenario_keys() -> dict[str, Key]:
    """Every key of a closed-loop scenario file read here (docs/keys.md): KEYS and the
    settings tables' declarations."""
    out = dict(KEYS)
    for table in settings_tables():
        out.update(table.keys())
    return out


def _whole_steps(what: str, duration: float, dt: float) -> int:
    """duration / dt as a whole number of steps, at most STEPS_MAX (InputError naming what)."""
    k = duration / dt
    if k < 1.0 - 1e-9:
        raise InputError(f"{what}: must be at least one dt_s = {dt:g} s, got {duration!r}")
    if abs(k - round(k)) > 1e-9 * max(1.0, k):
        raise InputError(f"{what}: must be a whole number of dt_s = {dt:g} s, got {duration!r}")
    if round(k) > STEPS_MAX:
        raise InputError(
            f"{what}: {duration:g} s is {round(k)} steps of {dt:g} s, above the ceiling of "
            f"{STEPS_MAX} steps"
        )
    return int(round(k))


PHASE_TYPES = ("hold", "slew", "spin", "nadir", "sun", "target", "ground_target")

_PHASE_KEYS: dict[str, Key] = {
    "phases.type": Key(
        "choice",
        "what is tracked (nadir, sun, ground_target: need an [orbit])",
        default="hold",
        options=PHASE_TYPES,
    ),
    "phases.axis": AXIS_KEY,
    "phases.angle_deg": Key("number", "slew angle (type slew)", "deg", -360.0, 360.0, "required"),
    "phases.rate_rpm": Key("number", "spin rate (type spin)", "rpm", -60.0, 60.0, "required"),
    "phases.label": Key("string", "label in outputs", doc_default="the type"),
    "phases.boresight_B": Key(
        "vector",
        "body axis pointed (nadir: at the Earth's centre; sun: at the Sun; target: at target_I)",
        "1",
        -1e3,
        1e3,
        doc_default="[pointing] boresight_B",
        n=3,
    ),
    "phases.second_axis_B": Key(
        "vector",
        "body axis kept nearest a second direction (nadir: the velocity; sun, target: the "
        "celestial north, ECI z)",
        "1",
        -1e3,
        1e3,
        [1.0, 0.0, 0.0],
        n=3,
    ),
    "phases.lat_deg": Key(
        "number", "geodetic latitude of the ground target", "deg", -90.0, 90.0, "required"
    ),
    "phases.lon_deg": Key(
        "number", "longitude of the ground target (east)", "deg", -360.0, 360.0, "required"
    ),
    "phases.height_m": Key(
        "number", "height of the ground target above the WGS 84 ellipsoid", "m", -500.0, 1e4, 0.0
    ),
    "phases.target_I": Key(
        "vector", "inertial direction pointed at (type target)", "1", -1e3, 1e3, "required", n=3
    ),
}

PHASE_TAKES = {
    "hold": (),
    "slew": ("angle_deg", "axis"),
    "spin": ("rate_rpm", "axis"),
    "nadir": ("boresight_B", "second_axis_B"),
    "sun": ("boresight_B", "second_axis_B"),
    "target": ("boresight_B", "second_axis_B", "target_I"),
    "ground_target": ("boresight_B", "second_axis_B", "lat_deg", "lon_deg", "height_m"),
}
"""The keys each phase type reads beyond t_s, type and label (others are errors)."""


@dataclass(frozen=True)
class Phase(Settings):
    """From t_start_s on, track this reference (a [[phases]] table)."""

    TABLE: ClassVar[str] = "phases"
    DISPERSIBLE: ClassVar[bool] = False
    EXTRA_KEYS: ClassVar[dict[str, Key]] = _PHASE_KEYS

    # a fixed Reference or a guidance (radopt.mpc.guidance: .at(t) -> Reference)
    reference: Reference | NadirGuidance | DirectionGuidance | GroundTargetGuidance
    label: str
    t_start_s: float = setting(
        0.0, "start of the phase (at most duration_s)", "s", lo=0.0, hi=1e6, toml="t_s"
    )


@dataclass(frozen=True)
class MpcScenario(Settings):
    """Everything a closed-loop run needs.

    Its own [problem], [sensors] (truth sensing) and [actuator] keys are declared on their
    fields and checked on construction, from a file or from code alike.
    """

    TABLE: ClassVar[str] = "problem"
    DISPERSIBLE: ClassVar[bool] = False
    EXTRA_KEYS: ClassVar[dict[str, Key]] = {
        "name": Key("string", "name in outputs", doc_default="the file's stem"),
    }

    name: str
    model: AttitudeModel
    controller_params: ModelParams
    plant_params: ModelParams
    disturbances: Disturbances
    phases: tuple[Phase, ...]
    x0: np.ndarray
    nmpc: NmpcSettings
    pd: PdSettings
    torque: TorqueSettings
    duration_s: float = setting_of_key(DURATION_KEY, REQUIRED)
    hold_window_s: tuple[float, float] = setting(
        REQUIRED,
        "[start, end] where pointing is scored: 0 <= start < end <= duration_s",
        "s",
        lo=0.0,
        hi=1e6,
        kind="vector",
        n=2,
        doc_default="[0, duration_s]",
    )
    dt_s: float = setting(1.0, "control interval", "s", lo=1e-3, hi=100.0)
    failures: tuple[tuple[float, int], ...] = ()  # (time s, pair), sorted: TEDs open
    # [[faults]]: the plant's faults (plant truth: only radopt.fdir.PlantFaults reads them)
    faults: tuple[Fault, ...] = ()
    fdir: FdirSettings = field(default_factory=FdirSettings)
    noise_attitude_arcsec: float = setting(
        0.0,
        "white attitude noise (truth sensing)",
        "arcsec",
        lo=0.0,
        hi=3600.0,
        toml="sensors.attitude_noise_arcsec",
    )
    noise_rate_radps: float = setting(
        0.0,
        "white rate noise (truth sensing)",
        "rad/s",
        lo=0.0,
        hi=0.1,
        toml="sensors.rate_noise_radps",
    )
    delay_steps: int = setting(
        0,
        "measurement delay (truth sensing)",
        "steps",
        lo=0,
        hi=1000,
        ceiling=True,
        toml="sensors.delay_steps",
    )
    allocator: str = setting("active-set", "allocation method (radopt allocators list)")
    late_fraction: float = setting(
        1.0,
        "a step longer than this share of dt_s counts as late",
        "1",
        lo=0.0,
        hi=100.0,
        lo_open=True,
    )
    seed: int = setting(0, "random seed (noise, sensors)", "", lo=0, hi=2**32 - 1)
    sensors: SensorConfig = field(default_factory=SensorConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    command_latency_s: float = setting(
        0.0,
        "delay from a sample to its command taking effect (at most dt_s: within the interval "
        "the command is sent in)",
        "s",
        lo=0.0,
        hi=100.0,
    )
    max_error_rad: float = setting(
        np.radians(1.0),
        "attitude error beyond which the supervisor takes over",
        "deg",
        lo=0.0,
        hi=180.0,
        lo_open=True,
        toml="max_error_deg",
        to_si=np.pi / 180.0,
    )
    force_failure_steps: tuple[int, ...] = field(default_factory=tuple)
    limits: dict = field(default_factory=dict)  # the limits in force and their sources
    pointing: PointingSettings = field(default_factory=PointingSettings)
    dac_bits: int = setting(
        0,
        "resolution of the TED current command over +-current_max_A (0: exact)",
        "bits",
        lo=0,
        hi=24,
        toml="actuator.dac_bits",
    )
    control_filter: ControlFilterConfig = field(default_factory=ControlFilterConfig)
    input_files: tuple[Path, ...] = ()  # the scenario file and its spacecraft file
    orbit: OrbitDisturbances | None = None  # [orbit]: the environment along the run

    def plant_params_at(self, t_s: float) -> ModelParams:
        """The plant's parameters at t_s: its own, with the disturbances of that moment."""
        if self.orbit is not None:
            return self.orbit.params_at(self.plant_params, t_s)
        return self.disturbances.params_at(self.plant_params, t_s)

    def model_params_at(self, t_s: float) -> ModelParams:
        """The controllers' model parameters at t_s: theirs, with the environment as the
        flight software knows it (radopt.dynamics.orbit_disturbances)."""
        if self.orbit is not None:
            return self.orbit.known.params_at(self.controller_params, t_s)
        return self.controller_params

    def check(self) -> None:
        # the window may reach past a run shortened in code: scoring cuts it at the run's end
        a, b = self.hold_window_s
        if not 0.0 <= a < b:
            raise InputError(
                f"problem.hold_window_s: need 0 <= start < end, got {list(self.hold_window_s)}"
            )
        if self.command_latency_s > self.dt_s:
            # the plant holds the previous command for the latency, then the new one: a
            # latency past the interval would need commands queued over several samples
            raise InputError(
                f"problem.command_latency_s: must be <= dt_s = {self.dt_s:g} s (a command takes "
                f"effect within the control interval it is sent in), got "
                f"{self.command_latency_s!r}"
            )

    @property
    def current_step_A(self) -> float:
        """The TED current command's step, A: 2 current_max_A / 2^dac_bits (0: exact)."""
        i_max = self.nmpc.current_max_A
        if self.dac_bits <= 0 or i_max is None:
            return 0.0
        return 2.0 * float(i_max) / 2**self.dac_bits

    def reference_at(self, t_s: float) -> Reference:
        """The reference of the phase in force at t_s."""
        ref = self.phases[0].reference
        for ph in self.phases:
            if t_s >= ph.t_start_s:
                ref = ph.reference
        return ref if isinstance(ref, Reference) else ref.at(t_s)


def _scenario_keys() -> dict[str, Key]:
    own = MpcScenario.keys()
    problem = {k: v for k, v in own.items() if k.startswith("problem.")}
    return {
        **problem,
        **Phase.keys(),
        **{k: v for k, v in own.items() if k.startswith("sensors.")},
        "failures.t_s": Key(
            "number",
            "time the pair's TED goes open (a ted_open fault: with the estimator the flight "
            "software has to find it, docs/fdir.md; at most duration_s)",
            "s",
            0.0,
            1e6,
        ),
        "failures.pair": Key("integer", "index of the failed pair (0 .. pairs - 1)", "", 0, 10_000),
        **FAULT_KEYS,
        **LIMIT_KEYS,
        **{k: v for k, v in own.items() if k.startswith("actuator.")},
        **OrbitSettings.keys(),
        **EnvironmentSettings.keys(),
        "initial.on_reference": Key(
            "boolean",
            "start on the first phase's reference, attitude and rate (a nadir, sun, target or "
            "ground_target phase; q and w_radps are then not given)",
            default=False,
        ),
    }


KEYS: dict[str, Key] = _scenario_keys()


"""Keys of a closed-loop scenario file read here beyond radopt.scenario.KEYS, the [sensors.*] /
[estimator] tables of radopt.estimation.config and the settings tables (settings_tables):
those MpcScenario and Phase declare, and the [[failures]] and [limits] keys."""


def load_scenario(
    path: str | Path,
    *,
    duration_s: float | None = None,
    duration_name: str = "duration_s",
    estimator: str | None = None,
    overrides: dict | None = None,
) -> MpcScenario:
    """Read a closed-loop scenario (see problems/hold_srp.toml); duration_s shortens it.

    duration_s must be finite and at least one control interval; duration_name is how an
    error names it (the CLI passes "--duration"). estimator overrides [estimator] type
    ("mekf" or "truth"). overrides: dotted keys set before the file is read (see
    radopt.scenario.open_problem), checked like the file's own values.
    """
    root, path = open_problem(
        path,
        {
            "problem",
            "initial",
            "phases",
            "disturbances",
            "mismatch",
            "sensors",
            "estimator",
            "failures",
            "faults",
            "fdir",
            "nmpc",
            "pd",
            "torque",
            "limits",
            "pointing",
            "control_filter",
            "actuator",
            "orbit",
            "environment",
        },
        overrides,
    )
    pr = root.sub("problem")
    pr.unknown_keys(table_keys(KEYS, "problem") | {"spacecraft"})
    sc = resolve_spacecraft(pr, path.parent)
    # the limits in force: [limits] here over the spacecraft file's over the one default;
    # every controller, the allocator and the inner loop read them from the model's spacecraft
    lim = root.sub("limits", required=False)
    lim.unknown_keys(table_keys(KEYS, "limits"))
    sc = effective_limits(lim, KEYS, sc)
    dist = read_disturbances(root)
    model = AttitudeModel(
        sc,
        actuator="thermal",
        controls="pair",
        srp=dist.srp,
        aero=dist.aero,
        magnetic=dist.magnetic,
    )
    dt = pr.key(KEYS, "problem.dt_s")
    dur = pr.key(KEYS, "problem.duration_s")
    try:
        _whole_steps("duration_s", dur, dt)
    except InputError as exc:
        raise pr.fail("duration_s", str(exc).split(": ", 1)[1]) from None
    file_dur = dur
    if duration_s is not None:
        d = float(duration_s)
        if not (np.isfinite(d) and d >= dt):
            raise InputError(
                f"{duration_name}: must be finite and at least one control interval "
                f"({dt:g} s), got {duration_s!r}"
            )
        if d > dur:
            raise InputError(
                f"{duration_name}: {d:g} s is longer than the scenario's duration_s "
                f"({dur:g} s); it can only shorten the run"
            )
        _whole_steps(duration_name, d, dt)
        dur = d
    orbit = read_orbit(root, dist, sc, dur, dt)
    if orbit is not None:
        nominal = orbit.known.params_at(model.nominal_params(), 0.0)
    else:
        nominal = dist.params_at(model.nominal_params(), 0.0)
    plant = read_mismatch(root, nominal)
    hw = pr.key(KEYS, "problem.hold_window_s", [0.0, file_dur])
    if not 0.0 <= hw[0] < hw[1] <= file_dur:
        raise pr.fail(
            "hold_window_s",
            f"need 0 <= start < end <= duration_s = {file_dur:g} s, got {hw.tolist()}",
        )
    hold = (float(hw[0]), float(min(hw[1], dur)))
    if not hold[0] < hold[1]:  # a run shortened (duration_s) to end before the window starts
        logger.warning(
            "%s: the run shortened to %g s ends before hold_window_s %s starts; pointing is "
            "scored over the whole run",
            root.fname,
            dur,
            hw.tolist(),
        )
        hold = (0.0, dur)
    ini = root.sub("initial", required=False)
    on_ref = bool(ini.key(KEYS, "initial.on_reference"))
    if on_ref:
        for key in ("q", "w_radps"):
            if ini.has(key):
                raise ini.fail(key, "is not read with on_reference = true (the reference sets it)")
        root.data["initial"] = {k: v for k, v in ini.data.items() if k != "on_reference"}
    q0, w0 = read_initial(root)
    legacy = {"attitude_noise_arcsec", "rate_noise_radps", "delay_steps"}
    sensors = read_sensor_config(root, allowed_extra_keys=legacy)
    tables = []
    for ph in root.items("phases"):
        ph.unknown_keys(Phase.key_names())
        kind = ph.key(KEYS, "phases.type")
        takes = PHASE_TAKES[kind]
        for key in sorted({k for v in PHASE_TAKES.values() for k in v}):
            if ph.has(key) and key not in takes:  # never silently ignored
                what = f"reads {', '.join(takes)}" if takes else "holds the initial attitude"
                raise ph.fail(key, f"is not read by a {kind} phase (type = {kind!r} {what})")
        t_ph = ph.key(KEYS, "phases.t_s")
        if t_ph > file_dur:
            raise ph.fail("t_s", f"{t_ph!r} s is after the end of the run ({file_dur:g} s)")
        tables.append((t_ph, ph, kind))
    tables.sort(key=lambda e: e[0])
    if on_ref:  # the start is the first phase's reference: resolved before holds and slews
        t0_ph, ph0, kind0 = tables[0] if tables else (0.0, None, "hold")
        if t0_ph > 0 or kind0 in ("hold", "slew", "spin"):
            raise ini.fail(
                "on_reference",
                "needs a nadir, sun, target or ground_target phase at t_s = 0 to start on",
            )
        r0 = _phase_reference(root, ph0, kind0, q0, orbit, sensors).at(0.0)
        q0, w0 = r0.q, r0.w_radps
    phases = []
    for t_ph, ph, kind in tables:
        ref = _phase_reference(root, ph, kind, q0, orbit, sensors)
        phases.append(
            built_in_file(
                root.fname, Phase, t_start_s=t_ph, reference=ref, label=ph.string("label", kind)
            )
        )
    est_cfg = read_estimator_config(root)
    if estimator is not None:
        if estimator not in ESTIMATOR_TYPES:
            raise InputError(f"estimator must be one of {ESTIMATOR_TYPES}, got {estimator!r}")
        est_cfg = dataclasses.replace(est_cfg, type=estimator)
    sen = root.sub("sensors", required=False)
    for key in sorted(legacy & set(sen.data)):
        sen.key(KEYS, f"sensors.{key}")  # range first: a bad value is named as such
    if est_cfg.type != "truth":
        for key in sorted(legacy & set(sen.data)):
            if sen.data[key] != 0:
                raise sen.fail(
                    key,
                    f"is for the truth sensing only (estimator type = 'truth'); the "
                    f"'{est_cfg.type}' estimator takes [sensors.star_tracker] / "
                    f"[sensors.gyro] / [sensors.thermistors], got {sen.data[key]!r}",
                )
    fails = []
    for f in root.items("failures") if root.has("failures") else []:
        f.unknown_keys(table_keys(KEYS, "failures"))
        pair = f.key(KEYS, "failures.pair")
        if pair >= sc.n_pairs:
            raise f.fail(
                "pair", f"must be <= {sc.n_pairs - 1} (the spacecraft's last pair), got {pair}"
            )
        t_f = f.key(KEYS, "failures.t_s")
        if t_f > file_dur:
            raise f.fail("t_s", f"{t_f!r} s is after the end of the run ({file_dur:g} s)")
        fails.append((t_f, pair))
    faults = [
        read_fault(f, sc.n_pairs, file_dur)
        for f in (root.items("faults") if root.has("faults") else [])
    ]
    for i, fl in enumerate(faults):
        if est_cfg.type == "truth" and not fl.is_ted:
            raise InputError(
                f"{root.fname}: faults[{i}].kind: {fl.kind!r} acts on a sensor, which the "
                f"'truth' estimator does not read ([estimator] type = 'mekf' flies the sensors)"
            )
    kn = lim.key(KEYS, "limits.knudsen")
    if not kn[0] < kn[1]:
        raise lim.fail("knudsen", f"need low < high, got {kn.tolist()}")
    nm = root.sub("nmpc", required=False)
    nk = NmpcSettings.keys()
    nm.unknown_keys(NmpcSettings.key_names())
    # the NMPC's model interval: a whole number of control intervals (the plan shifts by one
    # model interval every that many control steps)
    dt_model = nm.key(nk, "nmpc.dt_s", default_model_dt_s(dt))
    ratio = dt_model / dt
    if ratio < 1 - 1e-9 or abs(ratio - round(ratio)) > 1e-9 * ratio:
        raise nm.fail(
            "dt_s",
            f"must be a whole multiple of the control interval problem.dt_s = {dt:g} s, "
            f"got {dt_model!r}",
        )
    if nm.has("horizon_s") and nm.has("horizon"):
        raise nm.fail("horizon_s", "give horizon (intervals) or horizon_s (seconds), not both")
    if nm.has("horizon"):
        horizon = nm.key(nk, "nmpc.horizon", 10)
    else:  # a time: 10 s unless set, whatever the control rate
        h_s = nm.key(nk, "nmpc.horizon_s")
        n_h = h_s / dt_model
        if not nm.has("horizon_s"):
            n_h = max(2.0, float(round(n_h)))
        if abs(n_h - round(n_h)) > 1e-9 * n_h or round(n_h) < 2:
            raise nm.fail(
                "horizon_s",
                f"must be a whole number (at least 2) of model intervals dt_s = {dt_model:g} s, "
                f"got {h_s!r}",
            )
        horizon = int(round(n_h))
        h_max = int(nk["nmpc.horizon"].hi or 0)
        if horizon > h_max:
            raise nm.fail(
                "horizon_s",
                f"{h_s:g} s is {horizon} intervals of {dt_model:g} s; at most {h_max}",
            )
    _warn_short_horizon(root.fname, nm, model, horizon * dt_model)
    nmpc = NmpcSettings.read(
        nm,
        horizon=horizon,
        dt_s=dt_model,
        dT_max_K=sc.limits.dT_max_K,
        dT_uncertainty_K=dT_knowledge_K(est_cfg.type, sensors),
        power_max_W=sc.limits.power_max_W,
        current_max_A=sc.current_max_A,
        knudsen=(float(kn[0]), float(kn[1])),
    )
    kn_src = (
        f"problem file {lim.fname}" if lim.has("knudsen") else "default (the transitional regime)"
    )
    tq = root.sub("torque", required=False)
    act = root.sub("actuator", required=False)
    act.unknown_keys(table_keys(KEYS, "actuator"))
    return built_in_file(
        root.fname,
        MpcScenario,
        dac_bits=act.key(KEYS, "actuator.dac_bits"),
        pointing=_pointing(root, sensors),
        control_filter=_control_filter(root, est_cfg.type),
        name=pr.string("name", path.stem),
        model=model,
        controller_params=nominal,
        plant_params=plant,
        disturbances=dist,
        orbit=orbit,
        dt_s=dt,
        duration_s=dur,
        hold_window_s=hold,
        phases=tuple(phases),
        x0=model.initial_state(q0, w0),
        noise_attitude_arcsec=sen.key(KEYS, "sensors.attitude_noise_arcsec"),
        noise_rate_radps=sen.key(KEYS, "sensors.rate_noise_radps"),
        delay_steps=sen.key(KEYS, "sensors.delay_steps"),
        failures=tuple(sorted(fails)),
        faults=tuple(sorted(faults, key=lambda f: f.t_s)),
        fdir=FdirSettings.read(root.sub("fdir", required=False)),
        nmpc=nmpc,
        pd=PdSettings.read(root.sub("pd", required=False)),
        torque=TorqueSettings.read(
            tq, model_dt_s=tq.key(TorqueSettings.keys(), "torque.dt_s", default_model_dt_s(dt))
        ),
        allocator=_allocator(pr),
        late_fraction=pr.key(KEYS, "problem.late_fraction"),
        seed=pr.key(KEYS, "problem.seed"),
        sensors=sensors,
        estimator=est_cfg,
        command_latency_s=pr.key(KEYS, "problem.command_latency_s"),
        max_error_rad=np.radians(pr.key(KEYS, "problem.max_error_deg")),
        limits=limits_report(sc, {"knudsen": (list(nmpc.knudsen), kn_src)}),
        input_files=tuple(p for p in (path, *base_files(path), Path(sc.source)) if str(p)),
    )


def _phase_reference(root, ph, kind: str, q0, orbit, sensors):
    """The Reference (or guidance giving one at each time) of a [[phases]] table."""
    if kind in ("slew", "spin"):
        axis = ph.key(KEYS, "phases.axis")
        if not np.linalg.norm(axis) >= 1e-9:
            raise ph.fail("axis", f"must be a non-zero vector, got {axis.tolist()}")
        axis = axis / np.linalg.norm(axis)
    if kind == "hold":
        return Reference(q0, np.zeros(3), True)
    if kind == "slew":
        ang = np.radians(ph.key(KEYS, "phases.angle_deg", None))
        return Reference(quat_multiply(q0, quat_from_axis_angle(axis, ang)), np.zeros(3), True)
    if kind == "spin":
        return Reference(q0, axis * ph.key(KEYS, "phases.rate_rpm", None) * RPM, False)
    b1 = _unit_key(ph, "boresight_B", _pointing(root, sensors).boresight_B)
    b2 = _unit_key(ph, "second_axis_B")
    if abs(float(b1 @ b2)) > 0.999:
        raise ph.fail("second_axis_B", f"must not be along boresight_B ({b1.tolist()})")
    timeline = None if orbit is None else orbit.timeline
    if kind == "nadir":
        if timeline is None or not timeline.earth:
            raise ph.fail("type", "a nadir phase needs an [orbit] about the Earth")
        return NadirGuidance(timeline, tuple(b1), tuple(b2))
    if kind == "ground_target":
        if timeline is None or not timeline.earth:
            raise ph.fail("type", "a ground_target phase needs an [orbit] about the Earth")
        return GroundTargetGuidance(
            timeline,
            np.radians(ph.key(KEYS, "phases.lat_deg", None)),
            np.radians(ph.key(KEYS, "phases.lon_deg", None)),
            ph.key(KEYS, "phases.height_m"),
            tuple(b1),
            tuple(b2),
        )
    if kind == "sun" and timeline is None:
        raise ph.fail("type", "a sun phase needs an [orbit] (the Sun's direction comes from it)")
    target = _unit_key(ph, "target_I", None) if kind == "target" else None  # required
    return DirectionGuidance(
        timeline, tuple(b1), tuple(b2), (0.0, 0.0, 1.0), None if target is None else tuple(target)
    )


def _unit_key(ph, key: str, *default) -> np.ndarray:
    """A phase's 3-vector key normalised (InputError naming it if it is zero); default: the
    value when it is absent (None: required; none given: the key's own default)."""
    v = np.asarray(ph.key(KEYS, f"phases.{key}", *default), float)
    if not np.linalg.norm(v) >= 1e-9:
        raise ph.fail(key, f"must be a non-zero vector, got {v.tolist()}")
    return v / np.linalg.norm(v)


def dT_knowledge_K(estimator_type: str, sensors: SensorConfig) -> float:
    """How far (K) the dT a controller sees may be from the truth: 4 sqrt(2) sigma of the
    thermistors on dT through the estimator, plus their quantisation step (measured worst
    0.017 K at sigma 0.005 K on slew_settle and spinup_hold); 0 for the truth sensing."""
    if estimator_type == "truth":
        return 0.0
    th = sensors.thermistors
    return float(4.0 * np.sqrt(2.0) * th.sigma_K + th.quantisation_K)


def _pointing(root, sensors: SensorConfig) -> PointingSettings:
    """[pointing]: how pointing is scored (boresight default: the fine guidance sensor's if
    there is one, else the star tracker's)."""
    t = root.sub("pointing", required=False)
    fgs = sensors.fine_guidance
    own = fgs.boresight_B if fgs.enabled else sensors.star_tracker.boresight_B
    return PointingSettings.read(t, **({} if t.has("boresight_B") else {"boresight_B": own}))


def _control_filter(root, estimator: str = "mekf") -> ControlFilterConfig:
    """[control_filter]: the model-based filter of what the controllers act on (it filters
    the estimator's output: with estimator "truth" there is none, and a table is warned of)."""
    t = root.sub("control_filter", required=False)
    if estimator == "truth" and t.data:
        logger.warning(
            "%s: control_filter: ignored with estimator type 'truth' (the controllers see the "
            "true state)",
            root.fname,
        )
    return ControlFilterConfig.read(t)


SHORT_HORIZON_FRACTION = 1.0 / 3.0
"""A full-NMPC horizon shorter than this share of the vanes' fastest thermal time constant is
warned about: it sees too little of the dT response to plan with (a 1 s horizon at 10 Hz made
hold_srp diverge)."""


def _warn_short_horizon(fname: str, nm, model: AttitudeModel, horizon_s: float) -> None:
    """Warn (naming the key) when the NMPC horizon is short against the thermal lag."""
    taus = model.thermal_time_constants_s()
    if not taus:
        return
    fast, slow = min(taus), max(taus)
    if horizon_s < SHORT_HORIZON_FRACTION * fast:
        key = "nmpc.horizon_s" if nm.has("horizon_s") else "nmpc.horizon"
        logger.warning(
            "%s: %s: the NMPC horizon is %g s, short against the vanes' thermal time constants "
            "(%.0f-%.0f s); the controller plans on too little of the dT response (set "
            "nmpc.horizon_s or nmpc.dt_s)",
            fname,
            key,
            horizon_s,
            fast,
            slow,
        )


def _allocator(pr) -> str:
    """[problem] allocator: an installed allocation method."""
    from radopt.allocation import available_methods

    name = pr.key(KEYS, "problem.allocator")
    names = available_methods()
    if name not in names:
        raise pr.fail("allocator", f"unknown method {name!r}; installed: {', '.join(names)}")
    return name
