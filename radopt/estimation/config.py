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
from typing import Any, ClassVar

import numpy as np

from radopt.config import TomlReader
from radopt.errors import InputError
from radopt.settings import Settings, is_number, read_3, setting, unit_vector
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


def _outage_windows(name: str, raw: Any) -> tuple[tuple[float, float], ...]:
    """Outage windows as ((t_start, t_end), ...) floats: each two finite numbers, t_end >
    t_start, ordered and not overlapping; InputError naming the key and window otherwise
    (the one check, for a file's value and a value built in code alike)."""
    _check(isinstance(raw, list | tuple), f"{name}: expected an array of [t_start, t_end]", raw)
    out, prev_end = [], -np.inf
    for i, w in enumerate(raw):
        shown = list(w) if isinstance(w, list | tuple) else w  # as a file writes it
        _check(
            isinstance(w, list | tuple)
            and len(w) == 2
            and all(is_number(v) and math.isfinite(v) for v in w),
            f"{name}[{i}]: expected [t_start, t_end] (two finite numbers)",
            shown,
        )
        t0, t1 = float(w[0]), float(w[1])
        _check(t1 > t0, f"{name}[{i}]: t_end must be > t_start", shown)
        _check(t0 >= prev_end, f"{name}[{i}]: windows must be ordered and not overlap", shown)
        out.append((t0, t1))
        prev_end = t1
    return tuple(out)


def _read_outages(r: TomlReader, key: str) -> Any:
    """The table's outage windows as written (StarTrackerConfig checks them)."""
    return r.data.get(key, [])


def _read_vector_or_scalar(r: TomlReader, key: str) -> Any:
    """A key of 3 numbers that also takes one number for all three (kept as given: the
    class broadcasts and range-checks it)."""
    v = r.data[key]
    if is_number(v):
        return r.number(key)
    return tuple(float(x) for x in r.vector(key, 3))


_RATE = {"lo": 0.0, "hi": RATE_MAX_HZ, "lo_open": True}
_LATENCY = {"lo": 0.0, "hi": LATENCY_MAX_S}
_DEG = math.pi / 180.0


@dataclass(frozen=True)
class StarTrackerConfig(Settings):
    """Star tracker: attitude quaternion with cross- and about-boresight noise, s/rad/Hz.

    The measured attitude is q_m = q(t_exp) (x) exp(n), n a body-frame small rotation with
    covariance R_B = sigma_cross^2 (I - b b') + sigma_roll^2 b b' (b = boresight_B). It is
    exposed at t_exp = t0 + k / rate_hz and arrives at t_exp + latency_s; none is exposed
    inside an outage window [t_start, t_end] (closed).
    """

    TABLE: ClassVar[str] = "sensors.star_tracker"

    rate_hz: float = setting(5.0, "attitude solutions per second", "Hz", **_RATE)
    sigma_cross_rad: float = setting(
        6.0 * ARCSEC_RAD,
        "1-sigma noise across the boresight, per axis",
        "arcsec",
        lo=0.0,
        hi=36000.0,
        toml="sigma_cross_arcsec",
        to_si=ARCSEC_RAD,
    )
    sigma_roll_rad: float = setting(
        40.0 * ARCSEC_RAD,
        "1-sigma noise about the boresight",
        "arcsec",
        lo=0.0,
        hi=36000.0,
        toml="sigma_roll_arcsec",
        to_si=ARCSEC_RAD,
    )
    boresight_B: tuple[float, float, float] = setting(
        (0.0, 0.0, 1.0),
        "boresight, body frame: 3 numbers, a unit vector within 1e-3 (normalised)",
        "1",
        kind="custom",
        reader=read_3,
        doc_default="[0, 0, 1]",
    )
    latency_s: float = setting(0.0, "time from exposure to the solution's arrival", "s", **_LATENCY)
    outages_s: tuple[tuple[float, float], ...] = setting(
        (),
        "windows [t_start, t_end] without solutions (ordered, not overlapping)",
        "s",
        kind="custom",
        reader=_read_outages,
        doc_default="none",
    )
    max_rate_cross_radps: float = setting(
        0.0,
        "no solution when the rate across the boresight is above this (0: no limit)",
        "deg/s",
        lo=0.0,
        hi=360.0,
        toml="max_rate_cross_dps",
        to_si=_DEG,
    )
    max_rate_roll_radps: float = setting(
        0.0,
        "no solution when the rate about the boresight is above this (0: no limit)",
        "deg/s",
        lo=0.0,
        hi=360.0,
        toml="max_rate_roll_dps",
        to_si=_DEG,
    )
    sun_exclusion_rad: float = setting(
        0.0,
        "no solution when the Sun is within this angle of the boresight (0: none)",
        "deg",
        lo=0.0,
        hi=90.0,
        toml="sun_exclusion_deg",
        to_si=_DEG,
    )

    def normalise(self) -> None:
        outages = _outage_windows(self.name_of("outages_s"), self.outages_s)
        object.__setattr__(self, "outages_s", outages)

    def check(self) -> None:
        unit_vector(self, "boresight_B")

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
class FineGuidanceConfig(Settings):
    """Fine guidance sensor: the payload's own two-axis line of sight, SI.

    Measures the attitude across its boresight b (body axes) with 1-sigma sigma_rad per axis,
    nothing about b; exposed at t0 + k / rate_hz, delivered latency_s later, only while the
    true boresight is within fov_half_angle_rad of the target (the commanded boresight
    direction). enabled False: no such sensor.
    """

    TABLE: ClassVar[str] = "sensors.fine_guidance"

    enabled: bool = setting(False, "fly the payload's fine guidance sensor")
    rate_hz: float = setting(20.0, "line-of-sight measurements per second", "Hz", **_RATE)
    sigma_rad: float = setting(
        1.0 * ARCSEC_RAD,
        "1-sigma noise per axis across its boresight",
        "arcsec",
        lo=0.0,
        hi=3600.0,
        toml="sigma_arcsec",
        to_si=ARCSEC_RAD,
    )
    boresight_B: tuple[float, float, float] = setting(
        (0.0, 0.0, 1.0),
        "its boresight, body frame: 3 numbers, a unit vector within 1e-3 (normalised)",
        "1",
        kind="custom",
        reader=read_3,
        doc_default="[0, 0, 1]",
    )
    latency_s: float = setting(
        0.05, "time from exposure to the measurement's arrival", "s", **_LATENCY
    )
    fov_half_angle_rad: float = setting(
        math.radians(4.5),
        "half-angle of its field of view (lost when the target leaves it)",
        "deg",
        lo=0.0,
        hi=90.0,
        lo_open=True,
        toml="fov_half_angle_deg",
        to_si=_DEG,
    )

    def check(self) -> None:
        unit_vector(self, "boresight_B")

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
class GyroConfig(Settings):
    """Rate gyro (Farrenkopf model): ARW sigma_v, bias random walk sigma_u, SI units.

    arw_rad_per_sqrt_s is sigma_v (rad/s^(1/2)), rrw_rad_per_s_sqrt_s is sigma_u
    (rad/s^(3/2)); scale_factor_error is a fraction per axis (1e-4 = 100 ppm), the measured
    rate being (1 + s) w; quantisation_radps rounds the output to that step (0 = off).
    """

    TABLE: ClassVar[str] = "sensors.gyro"

    rate_hz: float = setting(10.0, "rate samples per second", "Hz", **_RATE)
    arw_rad_per_sqrt_s: float = setting(
        4.4e-5, "angle random walk sigma_v", "rad/s^0.5", lo=0.0, hi=1e-2
    )
    rrw_rad_per_s_sqrt_s: float = setting(
        1.0e-8, "rate random walk (bias instability) sigma_u", "rad/s^1.5", lo=0.0, hi=1e-3
    )
    bias_initial_radps: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0), "bias at turn-on, per axis", "rad/s", lo=-0.1, hi=0.1
    )
    scale_factor_error: tuple[float, float, float] = setting(
        (0.0, 0.0, 0.0),
        "scale-factor error per axis, a fraction (one number: all three)",
        "1",
        lo=-0.1,
        hi=0.1,
        reader=_read_vector_or_scalar,
    )
    quantisation_radps: float = setting(0.0, "output step (0: off)", "rad/s", lo=0.0, hi=1e-2)

    def normalise(self) -> None:
        for name in ("bias_initial_radps", "scale_factor_error"):
            raw = getattr(self, name)
            if is_number(raw):
                object.__setattr__(self, name, (float(raw),) * 3)

    @property
    def period_s(self) -> float:
        """Sample interval 1 / rate_hz, s."""
        return 1.0 / self.rate_hz


@dataclass(frozen=True)
class ThermistorConfig(Settings):
    """One thermistor on every vane: white noise sigma_K, optional quantisation step, K/Hz."""

    TABLE: ClassVar[str] = "sensors.thermistors"

    rate_hz: float = setting(1.0, "readings per second", "Hz", **_RATE)
    sigma_K: float = setting(0.005, "1-sigma white noise of a reading", "K", lo=0.0, hi=10.0)
    quantisation_K: float = setting(0.0, "reading step (0: off)", "K", lo=0.0, hi=1.0)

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
class EstimatorConfig(Settings):
    """Estimator choice and filter tuning, SI ([estimator]; the design, not dispersible).

    type: ``"mekf"`` (MEKF on star tracker + gyro, EKF on the vane temperatures) or
    ``"truth"`` (the controller sees the true state). Initial 1-sigma of the attitude error
    (rad, per axis), gyro bias (rad/s, per axis) and vane temperatures (K); the thermal
    filter's process noise is a random walk of spectral density q_T (K/s^(1/2)) per vane.
    """

    TABLE: ClassVar[str] = "estimator"
    DISPERSIBLE: ClassVar[bool] = False

    type: str = setting(
        "mekf",
        "mekf: the filters on the sensors; truth: the controller sees the true state",
        options=ESTIMATOR_TYPES,
    )
    initial_attitude_sigma_rad: float = setting(
        60.0 * ARCSEC_RAD,
        "initial 1-sigma attitude error, per axis",
        "arcsec",
        lo=0.0,
        hi=648000.0,
        lo_open=True,
        toml="initial_attitude_sigma_arcsec",
        to_si=ARCSEC_RAD,
    )
    initial_bias_sigma_radps: float = setting(
        1.0e-5, "initial 1-sigma gyro bias, per axis", "rad/s", lo=0.0, hi=1.0, lo_open=True
    )
    initial_temperature_sigma_K: float = setting(
        0.05, "initial 1-sigma vane temperature", "K", lo=0.0, hi=100.0, lo_open=True
    )
    thermal_process_noise_K_per_sqrt_s: float = setting(
        1.0e-3, "thermal filter's random walk q_T per vane", "K/s^0.5", lo=0.0, hi=1.0
    )
    # unmodelled torque / inertia driving the rate filter (radopt.estimation.rate_filter);
    # 0 passes the bias-corrected gyro rate through
    rate_process_noise_radps_per_sqrt_s: float = setting(
        1.0e-6, "rate filter's unmodelled acceleration", "rad/s^1.5", lo=0.0, hi=1.0
    )


# -- TOML ----------------------------------------------------------------------------------------
SENSOR_TABLES = (StarTrackerConfig, GyroConfig, ThermistorConfig, FineGuidanceConfig)
"""The [sensors.*] sub-tables, each declared as a Settings class (TABLE "sensors.<name>")."""
SENSOR_SUBTABLES = tuple(t.TABLE.split(".", 1)[1] for t in SENSOR_TABLES)
"""Sub-tables of [sensors] read by read_sensor_config."""


def read_sensor_config(root: TomlReader, allowed_extra_keys: Iterable[str] = ()) -> SensorConfig:
    """SensorConfig from the [sensors] table of `root` (defaults where a table or key is missing).

    [sensors] may hold only the sub-tables star_tracker, gyro, thermistors, fine_guidance plus
    `allowed_extra_keys` (for keys another reader owns, e.g. the runner's legacy
    ``attitude_noise_arcsec``); anything else raises InputError naming file and key.
    """
    s = root.sub("sensors", required=False)
    s.unknown_keys(set(SENSOR_SUBTABLES) | set(allowed_extra_keys))
    return SensorConfig(
        **{
            name: table.read(s.sub(name, required=False))
            for name, table in zip(SENSOR_SUBTABLES, SENSOR_TABLES, strict=True)
        }
    )


def read_estimator_config(root: TomlReader) -> EstimatorConfig:
    """EstimatorConfig from the [estimator] table of `root` (defaults if it is missing)."""
    return EstimatorConfig.read(root.sub("estimator", required=False))
