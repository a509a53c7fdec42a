"""Sensor and estimator configuration: frozen dataclasses (SI inside) and their TOML reading.

Arcseconds appear only in the TOML keys (``sigma_cross_arcsec``, ...); the readers convert
them to radians at the edge, so every field of these dataclasses is SI (rad, rad/s, K, s, Hz).
Defaults and their sources: docs/estimation.md.

TOML tables read (all optional; a missing key takes its default, an unknown key is an error
that names the file and key)::

    [sensors.star_tracker]  rate_hz, sigma_cross_arcsec, sigma_roll_arcsec, boresight_B,
                            latency_s, outages_s
    [sensors.gyro]          rate_hz, arw_rad_per_sqrt_s, rrw_rad_per_s_sqrt_s,
                            bias_initial_radps, scale_factor_error, quantisation_radps
    [sensors.thermistors]   rate_hz, sigma_K, quantisation_K
    [estimator]             type, initial_attitude_sigma_arcsec, initial_bias_sigma_radps,
                            initial_temperature_sigma_K, thermal_process_noise_K_per_sqrt_s,
                            rate_process_noise_radps_per_sqrt_s
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass, field

import numpy as np

from radopt.config import TomlReader
from radopt.errors import InputError
from radopt.units import ARCSEC_RAD

RATE_MAX_HZ = 1000.0
"""Highest accepted sensor rate, Hz."""

LATENCY_MAX_S = 10.0
"""Longest accepted star-tracker latency, s."""

ESTIMATOR_TYPES = ("mekf", "truth")
"""``mekf``: the filters of this package; ``truth``: the controller sees the true state."""


def _check(cond: bool, what: str, value) -> None:
    if not cond:
        raise InputError(f"{what}, got {value!r}")


def _check_rate(name: str, rate_hz: float) -> None:
    _check(
        np.isfinite(rate_hz) and 0 < rate_hz <= RATE_MAX_HZ,
        f"{name} must be > 0 and <= {RATE_MAX_HZ:g} Hz",
        rate_hz,
    )


def _check_sigma(name: str, value: float) -> None:
    _check(np.isfinite(value) and value >= 0, f"{name} must be finite and >= 0", value)


def _unit_boresight(name: str, value) -> tuple[float, float, float]:
    """A unit 3-vector (norm within 1e-3), normalised; InputError naming `name` otherwise."""
    b = np.asarray(value, dtype=float)
    _check(
        b.shape == (3,) and bool(np.all(np.isfinite(b))) and abs(np.linalg.norm(b) - 1) < 1e-3,
        f"{name} must be a unit vector of 3 numbers",
        value,
    )
    x, y, z = (float(v) for v in b / np.linalg.norm(b))
    return (x, y, z)


def _check_latency(name: str, value: float) -> None:
    _check(
        np.isfinite(value) and 0 <= value <= LATENCY_MAX_S,
        f"{name} must be >= 0 and <= {LATENCY_MAX_S:g} s",
        value,
    )


def _check_outages(name: str, outages: tuple[tuple[float, float], ...]) -> None:
    prev_end = -np.inf
    for i, w in enumerate(outages):
        _check(len(w) == 2, f"{name}[{i}] must be [t_start, t_end]", w)
        t0, t1 = w
        _check(np.isfinite(t0) and np.isfinite(t1), f"{name}[{i}] must be finite", w)
        _check(t1 > t0, f"{name}[{i}] must have t_end > t_start", w)
        _check(t0 >= prev_end, f"{name}[{i}] must start after the previous window ends", w)
        prev_end = t1


@dataclass(frozen=True)
class StarTrackerConfig:
    """Star tracker: attitude quaternion with cross- and about-boresight noise, s/rad/Hz.

    The measured attitude is q_m = q(t_exp) (x) exp(n), n a body-frame small rotation with
    covariance R_B = sigma_cross^2 (I - b b') + sigma_roll^2 b b' (b = boresight_B). It is
    exposed at t_exp = t0 + k / rate_hz and arrives at t_exp + latency_s; none is exposed
    inside an outage window [t_start, t_end] (closed).
    """

    rate_hz: float = 5.0
    sigma_cross_rad: float = 6.0 * ARCSEC_RAD
    sigma_roll_rad: float = 40.0 * ARCSEC_RAD
    boresight_B: tuple[float, float, float] = (0.0, 0.0, 1.0)
    latency_s: float = 0.0
    outages_s: tuple[tuple[float, float], ...] = ()
    max_rate_cross_radps: float = 0.0  # 0: no limit
    max_rate_roll_radps: float = 0.0  # 0: no limit
    sun_exclusion_rad: float = 0.0  # 0: none

    def __post_init__(self) -> None:
        for name in ("max_rate_cross_radps", "max_rate_roll_radps", "sun_exclusion_rad"):
            _check_sigma(f"star_tracker.{name}", getattr(self, name))
        _check_rate("star_tracker.rate_hz", self.rate_hz)
        _check_sigma("star_tracker.sigma_cross_rad", self.sigma_cross_rad)
        _check_sigma("star_tracker.sigma_roll_rad", self.sigma_roll_rad)
        object.__setattr__(
            self, "boresight_B", _unit_boresight("star_tracker.boresight_B", self.boresight_B)
        )
        _check_latency("star_tracker.latency_s", self.latency_s)
        outages = tuple((float(a), float(b)) for a, b in self.outages_s)
        _check_outages("star_tracker.outages_s", outages)
        object.__setattr__(self, "outages_s", outages)

    @property
    def period_s(self) -> float:
        """Sample interval 1 / rate_hz, s."""
        return 1.0 / self.rate_hz

    @property
    def boresight(self) -> np.ndarray:
        """Boresight unit vector in body axes (copy)."""
        return np.array(self.boresight_B)

    def covariance_body_rad2(self, floor_rad: float = 0.0) -> np.ndarray:
        """R_B = s_c^2 (I - b b') + s_r^2 b b' (rad^2); each sigma at least floor_rad."""
        b = self.boresight
        bb = np.outer(b, b)
        sc = max(self.sigma_cross_rad, floor_rad)
        sr = max(self.sigma_roll_rad, floor_rad)
        return sc * sc * (np.eye(3) - bb) + sr * sr * bb

    def in_outage(self, t_s: float) -> bool:
        """True if an exposure at t_s falls inside an outage window (closed interval)."""
        return any(a <= t_s <= b for a, b in self.outages_s)

    def too_fast(self, w_radps: np.ndarray) -> bool:
        """True if the body rate is beyond what the tracker can solve at: the rate across
        the boresight above max_rate_cross or about it above max_rate_roll (0: no limit)."""
        w = np.asarray(w_radps, dtype=float)
        b = self.boresight
        roll = abs(float(w @ b))
        cross = float(np.linalg.norm(w - (w @ b) * b))
        return bool(
            (self.max_rate_cross_radps > 0 and cross > self.max_rate_cross_radps)
            or (self.max_rate_roll_radps > 0 and roll > self.max_rate_roll_radps)
        )


@dataclass(frozen=True)
class FineGuidanceConfig:
    """Fine guidance sensor: the payload's own two-axis line of sight, SI.

    Measures the attitude across its boresight b (body axes) with 1-sigma sigma_rad per axis,
    nothing about b; exposed at t0 + k / rate_hz, delivered latency_s later, only while the
    true boresight is within fov_half_angle_rad of the target (the commanded boresight
    direction). enabled False: no such sensor.
    """

    enabled: bool = False
    rate_hz: float = 20.0
    sigma_rad: float = 1.0 * ARCSEC_RAD
    boresight_B: tuple[float, float, float] = (0.0, 0.0, 1.0)
    latency_s: float = 0.05
    fov_half_angle_rad: float = math.radians(4.5)

    def __post_init__(self) -> None:
        _check_rate("fine_guidance.rate_hz", self.rate_hz)
        _check_sigma("fine_guidance.sigma_rad", self.sigma_rad)
        object.__setattr__(
            self, "boresight_B", _unit_boresight("fine_guidance.boresight_B", self.boresight_B)
        )
        _check_latency("fine_guidance.latency_s", self.latency_s)
        _check(
            np.isfinite(self.fov_half_angle_rad) and 0 < self.fov_half_angle_rad <= np.pi / 2,
            "fine_guidance.fov_half_angle must be in (0, 90] deg",
            self.fov_half_angle_rad,
        )

    @property
    def period_s(self) -> float:
        """Sample interval 1 / rate_hz, s."""
        return 1.0 / self.rate_hz

    @property
    def boresight(self) -> np.ndarray:
        """Boresight unit vector in body axes (copy)."""
        return np.array(self.boresight_B)

    def covariance_body_rad2(self, unobserved_rad: float = 1.0) -> np.ndarray:
        """R_B = s^2 (I - b b') + u^2 b b' (rad^2): u (1 rad) stands for "not measured" about
        the boresight, so the filter takes nothing from that axis (gain ~ P / u^2 ~ 1e-9)."""
        b = self.boresight
        bb = np.outer(b, b)
        s = max(self.sigma_rad, 1e-3 * ARCSEC_RAD)
        return s * s * (np.eye(3) - bb) + unobserved_rad**2 * bb


@dataclass(frozen=True)
class GyroConfig:
    """Rate gyro (Farrenkopf model): ARW sigma_v, bias random walk sigma_u, SI units.

    arw_rad_per_sqrt_s is sigma_v (rad/s^(1/2)), rrw_rad_per_s_sqrt_s is sigma_u
    (rad/s^(3/2)); scale_factor_error is a fraction per axis (1e-4 = 100 ppm), the measured
    rate being (1 + s) w; quantisation_radps rounds the output to that step (0 = off).
    """

    rate_hz: float = 10.0
    arw_rad_per_sqrt_s: float = 4.4e-5
    rrw_rad_per_s_sqrt_s: float = 1.0e-8
    bias_initial_radps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    scale_factor_error: tuple[float, float, float] = (0.0, 0.0, 0.0)
    quantisation_radps: float = 0.0

    def __post_init__(self) -> None:
        _check_rate("gyro.rate_hz", self.rate_hz)
        _check_sigma("gyro.arw_rad_per_sqrt_s", self.arw_rad_per_sqrt_s)
        _check_sigma("gyro.rrw_rad_per_s_sqrt_s", self.rrw_rad_per_s_sqrt_s)
        _check_sigma("gyro.quantisation_radps", self.quantisation_radps)
        for name in ("bias_initial_radps", "scale_factor_error"):
            raw = getattr(self, name)
            v = np.broadcast_to(np.asarray(raw, dtype=float), (3,))
            _check(np.all(np.isfinite(v)), f"gyro.{name} must be finite", raw)
            object.__setattr__(self, name, tuple(float(a) for a in v))

    @property
    def period_s(self) -> float:
        """Sample interval 1 / rate_hz, s."""
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class ThermistorConfig:
    """One thermistor on every vane: white noise sigma_K, optional quantisation step, K/Hz."""

    rate_hz: float = 1.0
    sigma_K: float = 0.005
    quantisation_K: float = 0.0

    def __post_init__(self) -> None:
        _check_rate("thermistors.rate_hz", self.rate_hz)
        _check_sigma("thermistors.sigma_K", self.sigma_K)
        _check_sigma("thermistors.quantisation_K", self.quantisation_K)

    @property
    def period_s(self) -> float:
        """Sample interval 1 / rate_hz, s."""
        return 1.0 / self.rate_hz

    @property
    def variance_K2(self) -> float:
        """Reading variance sigma_K^2 + quantisation_K^2 / 12 (uniform rounding error), K^2."""
        return self.sigma_K**2 + self.quantisation_K**2 / 12.0


@dataclass(frozen=True)
class SensorConfig:
    """The three sensor models together (plant side, and the filters' belief about them)."""

    star_tracker: StarTrackerConfig = field(default_factory=StarTrackerConfig)
    gyro: GyroConfig = field(default_factory=GyroConfig)
    thermistors: ThermistorConfig = field(default_factory=ThermistorConfig)
    fine_guidance: FineGuidanceConfig = field(default_factory=FineGuidanceConfig)


@dataclass(frozen=True)
class EstimatorConfig:
    """Estimator choice and filter tuning, SI.

    type: ``"mekf"`` (MEKF on star tracker + gyro, EKF on the vane temperatures) or
    ``"truth"`` (the controller sees the true state). Initial 1-sigma of the attitude error
    (rad, per axis), gyro bias (rad/s, per axis) and vane temperatures (K); the thermal
    filter's process noise is a random walk of spectral density q_T (K/s^(1/2)) per vane.
    """

    type: str = "mekf"
    initial_attitude_sigma_rad: float = 60.0 * ARCSEC_RAD
    initial_bias_sigma_radps: float = 1.0e-5
    initial_temperature_sigma_K: float = 0.05
    thermal_process_noise_K_per_sqrt_s: float = 1.0e-3
    # unmodelled torque / inertia driving the rate filter (radopt.estimation.rate_filter);
    # 0 passes the bias-corrected gyro rate through
    rate_process_noise_radps_per_sqrt_s: float = 1.0e-6

    def __post_init__(self) -> None:
        _check(
            self.type in ESTIMATOR_TYPES,
            f"estimator.type must be one of {ESTIMATOR_TYPES}",
            self.type,
        )
        for name in (
            "initial_attitude_sigma_rad",
            "initial_bias_sigma_radps",
            "initial_temperature_sigma_K",
        ):
            v = getattr(self, name)
            _check(np.isfinite(v) and v > 0, f"estimator.{name} must be > 0", v)
        _check_sigma(
            "estimator.thermal_process_noise_K_per_sqrt_s", self.thermal_process_noise_K_per_sqrt_s
        )
        _check_sigma(
            "estimator.rate_process_noise_radps_per_sqrt_s",
            self.rate_process_noise_radps_per_sqrt_s,
        )


# -- TOML ----------------------------------------------------------------------------------------
_ST_KEYS = {
    "rate_hz",
    "sigma_cross_arcsec",
    "sigma_roll_arcsec",
    "boresight_B",
    "latency_s",
    "outages_s",
    "max_rate_cross_dps",
    "max_rate_roll_dps",
    "sun_exclusion_deg",
}
_FGS_KEYS = {
    "enabled",
    "rate_hz",
    "sigma_arcsec",
    "boresight_B",
    "latency_s",
    "fov_half_angle_deg",
}
_GYRO_KEYS = {
    "rate_hz",
    "arw_rad_per_sqrt_s",
    "rrw_rad_per_s_sqrt_s",
    "bias_initial_radps",
    "scale_factor_error",
    "quantisation_radps",
}
_THERM_KEYS = {"rate_hz", "sigma_K", "quantisation_K"}
_EST_KEYS = {
    "type",
    "initial_attitude_sigma_arcsec",
    "initial_bias_sigma_radps",
    "initial_temperature_sigma_K",
    "thermal_process_noise_K_per_sqrt_s",
    "rate_process_noise_radps_per_sqrt_s",
}
SENSOR_SUBTABLES = ("star_tracker", "gyro", "thermistors", "fine_guidance")
"""Sub-tables of [sensors] read by read_sensor_config."""


def _outages(r: TomlReader, key: str) -> tuple[tuple[float, float], ...]:
    raw = r.data.get(key, [])
    if not isinstance(raw, list):
        raise r.fail(key, f"expected an array of [t_start, t_end] pairs, got {raw!r}")
    out = []
    prev_end = -np.inf
    for i, w in enumerate(raw):
        ok = (
            isinstance(w, list)
            and len(w) == 2
            and all(isinstance(v, int | float) and not isinstance(v, bool) for v in w)
        )
        if not ok or not all(np.isfinite(float(v)) for v in w):
            raise r.fail(
                f"{key}[{i}]", f"expected [t_start, t_end] (two finite numbers), got {w!r}"
            )
        t0, t1 = float(w[0]), float(w[1])
        if not t1 > t0:
            raise r.fail(f"{key}[{i}]", f"t_end must be > t_start, got {w!r}")
        if t0 < prev_end:
            raise r.fail(
                f"{key}[{i}]",
                f"windows must be ordered and not overlap, got {w!r} after end {prev_end:g}",
            )
        prev_end = t1
        out.append((t0, t1))
    return tuple(out)


def _vector_or_scalar(r: TomlReader, key: str, default: float, bound: float) -> tuple:
    if key in r.data and isinstance(r.data[key], int | float) and not isinstance(r.data[key], bool):
        v = np.full(3, r.number(key, lo=-bound, hi=bound))
    else:
        v = r.vector(key, 3, np.full(3, default))
    if np.any(np.abs(v) > bound):
        raise r.fail(key, f"each component must be within +-{bound:g}, got {v.tolist()}")
    return tuple(float(a) for a in v)


def _read_boresight(r: TomlReader, default) -> np.ndarray:
    """The table's boresight_B: 3 numbers of norm 1 within 1e-3 (error naming the key)."""
    b = r.vector("boresight_B", 3, default)
    if abs(np.linalg.norm(b) - 1.0) > 1e-3:
        raise r.fail(
            "boresight_B", f"must be a unit vector (|b| = 1 within 1e-3), got {b.tolist()}"
        )
    return b


def read_star_tracker_config(r: TomlReader) -> StarTrackerConfig:
    """StarTrackerConfig from a [sensors.star_tracker] table (arcsec keys -> rad)."""
    r.unknown_keys(_ST_KEYS)
    d = StarTrackerConfig()
    b = _read_boresight(r, d.boresight_B)
    return StarTrackerConfig(
        rate_hz=r.number("rate_hz", d.rate_hz, positive=True, hi=RATE_MAX_HZ),
        sigma_cross_rad=r.number("sigma_cross_arcsec", 6.0, lo=0.0, hi=36000.0) * ARCSEC_RAD,
        sigma_roll_rad=r.number("sigma_roll_arcsec", 40.0, lo=0.0, hi=36000.0) * ARCSEC_RAD,
        boresight_B=tuple(float(v) for v in b),
        latency_s=r.number("latency_s", d.latency_s, lo=0.0, hi=LATENCY_MAX_S),
        outages_s=_outages(r, "outages_s"),
        max_rate_cross_radps=math.radians(r.number("max_rate_cross_dps", 0.0, lo=0.0, hi=360.0)),
        max_rate_roll_radps=math.radians(r.number("max_rate_roll_dps", 0.0, lo=0.0, hi=360.0)),
        sun_exclusion_rad=math.radians(r.number("sun_exclusion_deg", 0.0, lo=0.0, hi=90.0)),
    )


def read_fine_guidance_config(r: TomlReader) -> FineGuidanceConfig:
    """FineGuidanceConfig from a [sensors.fine_guidance] table (arcsec, deg -> rad)."""
    r.unknown_keys(_FGS_KEYS)
    d = FineGuidanceConfig()
    b = _read_boresight(r, d.boresight_B)
    return FineGuidanceConfig(
        enabled=r.boolean("enabled", d.enabled),
        rate_hz=r.number("rate_hz", d.rate_hz, positive=True, hi=RATE_MAX_HZ),
        sigma_rad=r.number("sigma_arcsec", 1.0, lo=0.0, hi=3600.0) * ARCSEC_RAD,
        boresight_B=tuple(float(v) for v in b),
        latency_s=r.number("latency_s", d.latency_s, lo=0.0, hi=LATENCY_MAX_S),
        fov_half_angle_rad=np.radians(r.number("fov_half_angle_deg", 4.5, positive=True, hi=90.0)),
    )


def read_gyro_config(r: TomlReader) -> GyroConfig:
    """GyroConfig from a [sensors.gyro] table."""
    r.unknown_keys(_GYRO_KEYS)
    d = GyroConfig()
    bias = r.vector("bias_initial_radps", 3, d.bias_initial_radps)
    if np.any(np.abs(bias) > 0.1):
        raise r.fail(
            "bias_initial_radps", f"each component must be within +-0.1 rad/s, got {bias.tolist()}"
        )
    return GyroConfig(
        rate_hz=r.number("rate_hz", d.rate_hz, positive=True, hi=RATE_MAX_HZ),
        arw_rad_per_sqrt_s=r.number("arw_rad_per_sqrt_s", d.arw_rad_per_sqrt_s, lo=0.0, hi=1e-2),
        rrw_rad_per_s_sqrt_s=r.number(
            "rrw_rad_per_s_sqrt_s", d.rrw_rad_per_s_sqrt_s, lo=0.0, hi=1e-3
        ),
        bias_initial_radps=tuple(float(v) for v in bias),
        scale_factor_error=_vector_or_scalar(r, "scale_factor_error", 0.0, 0.1),
        quantisation_radps=r.number("quantisation_radps", d.quantisation_radps, lo=0.0, hi=1e-2),
    )


def read_thermistor_config(r: TomlReader) -> ThermistorConfig:
    """ThermistorConfig from a [sensors.thermistors] table."""
    r.unknown_keys(_THERM_KEYS)
    d = ThermistorConfig()
    return ThermistorConfig(
        rate_hz=r.number("rate_hz", d.rate_hz, positive=True, hi=RATE_MAX_HZ),
        sigma_K=r.number("sigma_K", d.sigma_K, lo=0.0, hi=10.0),
        quantisation_K=r.number("quantisation_K", d.quantisation_K, lo=0.0, hi=1.0),
    )


def read_sensor_config(root: TomlReader, allowed_extra_keys: Iterable[str] = ()) -> SensorConfig:
    """SensorConfig from the [sensors] table of `root` (defaults where a table or key is missing).

    [sensors] may hold only the sub-tables star_tracker, gyro, thermistors plus
    `allowed_extra_keys` (for keys another reader owns, e.g. the runner's legacy
    ``attitude_noise_arcsec``); anything else raises InputError naming file and key.
    """
    s = root.sub("sensors", required=False)
    s.unknown_keys(set(SENSOR_SUBTABLES) | set(allowed_extra_keys))
    return SensorConfig(
        star_tracker=read_star_tracker_config(s.sub("star_tracker", required=False)),
        gyro=read_gyro_config(s.sub("gyro", required=False)),
        thermistors=read_thermistor_config(s.sub("thermistors", required=False)),
        fine_guidance=read_fine_guidance_config(s.sub("fine_guidance", required=False)),
    )


def read_estimator_config(root: TomlReader) -> EstimatorConfig:
    """EstimatorConfig from the [estimator] table of `root` (defaults if it is missing)."""
    r = root.sub("estimator", required=False)
    r.unknown_keys(_EST_KEYS)
    d = EstimatorConfig()
    return EstimatorConfig(
        type=r.choice("type", ESTIMATOR_TYPES, d.type),
        initial_attitude_sigma_rad=r.number(
            "initial_attitude_sigma_arcsec", 60.0, positive=True, hi=648000.0
        )
        * ARCSEC_RAD,
        initial_bias_sigma_radps=r.number(
            "initial_bias_sigma_radps", d.initial_bias_sigma_radps, positive=True, hi=1.0
        ),
        initial_temperature_sigma_K=r.number(
            "initial_temperature_sigma_K", d.initial_temperature_sigma_K, positive=True, hi=100.0
        ),
        thermal_process_noise_K_per_sqrt_s=r.number(
            "thermal_process_noise_K_per_sqrt_s",
            d.thermal_process_noise_K_per_sqrt_s,
            lo=0.0,
            hi=1.0,
        ),
        rate_process_noise_radps_per_sqrt_s=r.number(
            "rate_process_noise_radps_per_sqrt_s",
            d.rate_process_noise_radps_per_sqrt_s,
            lo=0.0,
            hi=1.0,
        ),
    )
