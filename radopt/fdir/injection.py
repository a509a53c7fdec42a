"""The plant's faults acting: TED currents, thermistor readings, star tracker, gyro.

``PlantFaults`` is the one holder of a run's fault list (radopt.fdir.faults). The runner asks it
for the currents the TEDs really carry; the sensor models (radopt.estimation.sensors) ask it
for what a faulty thermistor reads, whether the star tracker is out and the gyro's bias step.
Nothing of it reaches the flight software except through those sensors. A TED fault acts from
the first control step at or after its t_s (commands are held over a step); a sensor fault
from the first sample at or after it.
"""

from __future__ import annotations

import numpy as np

from radopt.fdir.faults import Fault

__all__ = ["PlantFaults"]


class PlantFaults:
    """A run's faults (tuple of Fault), acting on the plant and its sensors.

    n_pairs: the spacecraft's pairs; seed: the noise stream of thermistor_noise faults (its
    own, so that a fault leaves the sensors' streams as they were).
    """

    def __init__(self, faults: tuple[Fault, ...], n_pairs: int, seed=None) -> None:
        self.faults = tuple(sorted(faults, key=lambda f: f.t_s))
        self.n_pairs = int(n_pairs)
        self._rng = np.random.default_rng(np.random.SeedSequence(seed).spawn(1)[0])
        self._ted = [f for f in self.faults if f.is_ted]
        self._therm = [f for f in self.faults if f.is_thermistor]
        self._outages = [
            (f.t_s, f.t_s + float(f.value)) for f in self.faults if f.kind == "star_tracker_outage"
        ]
        self._gyro = [f for f in self.faults if f.kind == "gyro_bias_step"]

    def __bool__(self) -> bool:
        return bool(self.faults)

    def active(self, t_s: float) -> list[Fault]:
        """The faults started by t_s."""
        return [f for f in self.faults if f.t_s <= t_s]

    def ted_onsets(self) -> list[tuple[float, int]]:
        """(t_s, pair) of every TED fault: what a supervisor told the truth is told."""
        return [(f.t_s, f.pair) for f in self._ted]

    def currents_A(self, t_s: float, u_A) -> np.ndarray:
        """The currents the TEDs carry at t_s for the command u_A (A): open 0, stuck at the
        fault's value, gain times the command."""
        u = np.array(u_A, dtype=float)
        for f in self._ted:
            if f.t_s > t_s:
                break
            j = f.pair
            if f.kind == "ted_open":
                u[j] = 0.0
            elif f.kind == "ted_stuck":
                u[j] = f.value
            else:  # ted_gain
                u[j] *= f.value
        return u

    def thermistor_readings_K(self, t_s: float, T_K) -> np.ndarray:
        """What the thermistors read at t_s, given their healthy readings T_K (layout order)."""
        T = np.array(T_K, dtype=float)
        for f in self._therm:
            if f.t_s > t_s:
                break
            i = f.thermistor_index(self.n_pairs)
            if f.kind == "thermistor_stuck":
                T[i] = f.value
            elif f.kind == "thermistor_bias":
                T[i] += f.value
            else:  # thermistor_noise
                T[i] += f.value * self._rng.normal()
        return T

    def star_tracker_out(self, t_exp_s: float) -> bool:
        """True if an exposure at t_exp_s falls in an injected outage."""
        return any(a <= t_exp_s <= b for a, b in self._outages)

    def gyro_bias_step_radps(self, t_s: float) -> np.ndarray:
        """The gyro bias steps that have happened by t_s, summed, rad/s."""
        s = np.zeros(3)
        for f in self._gyro:
            if f.t_s <= t_s:
                s += np.asarray(f.value)
        return s
