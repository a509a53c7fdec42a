"""[fdir]: the fault monitor's false-alarm probability, windows and the fault filter's noise.

Defaults and where they come from: docs/fdir.md. The thresholds are not tuned on fault cases:
each follows from false_alarm_probability under the filter's own (checked) statistics.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from radopt.settings import Settings, setting

__all__ = ["FdirSettings"]


@dataclass(frozen=True)
class FdirSettings(Settings):
    """Fault monitor and fault filter settings (radopt.fdir)."""

    TABLE: ClassVar[str] = "fdir"

    monitor: bool = setting(
        False,
        "the flight software finds the faults from its readings (false, for now the default: "
        "the supervisor is told of a TED fault when it happens, as under the truth estimator; "
        "docs/fdir.md says why)",
    )
    false_alarm_probability: float = setting(
        1e-9,
        "probability that one test on one healthy sample crosses its threshold",
        lo=1e-15,
        hi=1e-2,
    )
    variance_window_samples: int = setting(
        30, "readings in a thermistor's variance tests (noisy, stuck)", lo=5, hi=1000
    )
    classify_after_s: float = setting(
        20.0,
        "time after a TED detection (the pair dropped) before its mode is decided",
        "s",
        lo=1.0,
        hi=600.0,
    )
    replay_before_s: float = setting(
        40.0,
        "how far before a TED detection the mode replay starts",
        "s",
        lo=1.0,
        hi=600.0,
    )
    thermistor_classify_samples: int = setting(
        10, "readings of an isolated thermistor that decide its mode", lo=3, hi=1000
    )
    star_tracker_patience_s: float = setting(
        10.0,
        "longest gap between star-tracker solutions that is not an outage",
        "s",
        lo=0.1,
        hi=1e5,
    )
    temperature_noise_K_per_sqrt_s: float = setting(
        2e-4, "fault filter: random walk of each vane temperature", "K/s^(1/2)", lo=0.0, hi=1.0
    )
    heat_bias_noise_K_per_s_sqrt_s: float = setting(
        2e-5,
        "fault filter: random walk of each pair's common-mode heat-rate bias",
        "K/s^(3/2)",
        lo=0.0,
        hi=1.0,
    )
    current_error_noise_A_per_sqrt_s: float = setting(
        2e-5, "fault filter: random walk of each TED's current error", "A/s^(1/2)", lo=0.0, hi=1.0
    )
    pair_gain_error_noise_per_sqrt_s: float = setting(
        1e-4, "fault filter: random walk of each TED's gain error", "1/s^(1/2)", lo=0.0, hi=1.0
    )
    initial_pair_gain_error_sigma: float = setting(
        0.05, "fault filter: initial 1-sigma of each TED's gain error", "", lo=1e-9, hi=10.0
    )
    gain_error_noise_per_sqrt_s: float = setting(
        1e-5,
        "fault filter: random walk of the TEDs' common gain error",
        "1/s^(1/2)",
        lo=0.0,
        hi=1.0,
    )
    initial_heat_bias_sigma_K_per_s: float = setting(
        0.02, "fault filter: initial 1-sigma of each heat-rate bias", "K/s", lo=1e-9, hi=10.0
    )
    initial_current_error_sigma_A: float = setting(
        1e-3, "fault filter: initial 1-sigma of each TED's current error", "A", lo=1e-9, hi=10.0
    )
    initial_gain_error_sigma: float = setting(
        0.2, "fault filter: initial 1-sigma of the common gain error", "", lo=1e-9, hi=10.0
    )
