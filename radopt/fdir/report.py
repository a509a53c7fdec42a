"""The run's ``fdir`` summary block: what the monitor decided, scored against the plant's faults.

Scoring is the only place the flight software's decisions meet the plant's truth (as the
knowledge error meets the true attitude): it runs after the loop.

- ``detections``: the monitor's isolation decisions {t_s (of the detection), pair, vane,
  mode, value, decided_t_s, statistic}.
- ``faults``: each injected fault (its file keys) with ``detected_t_s``, ``detection_delay_s``,
  ``isolated_as`` and ``isolated_correctly`` (mode, pair and vane all right).
- ``detection_delay_s`` / ``isolated_correctly``: those two per injected fault, in order
  (None: not detected).
- ``false_alarms``: decisions that match no injected fault (a pair or a sensor that had none,
  or a decision before its fault began).
- ``pointing``: per injected fault, the pointing error RMS (arcsec) before it (up to
  POINTING_BEFORE_S), from its onset to RECOVERY_S after its detection (where the pair or
  thermistor is dropped), and after that;
  ``recovered`` says whether after <= RECOVERED_RATIO x before.
"""

from __future__ import annotations

import numpy as np

from radopt.fdir.monitor import thresholds

__all__ = ["POINTING_BEFORE_S", "RECOVERED_RATIO", "RECOVERY_S", "fdir_report"]

POINTING_BEFORE_S = 300.0
"""Longest stretch before a fault over which its "before" pointing RMS is taken, s."""
RECOVERY_S = 120.0
"""Time after an isolation by which the pointing is to be back (issue 21), s."""
RECOVERED_RATIO = 1.5
"""After / before pointing RMS ratio that counts as recovered (issue 21)."""


def _rms(x: np.ndarray) -> float | None:
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x**2))) if x.size else None


def _matches(fault, d: dict) -> bool:
    if d["t_s"] < fault.t_s - 1e-9:
        return False
    if fault.is_ted or fault.is_thermistor:
        return d.get("pair") == fault.pair
    return d.get("pair") is None and d.get("mode") == fault.kind


def _correct(fault, d: dict) -> bool:
    if d.get("mode") != fault.kind:
        return False
    return not fault.is_thermistor or d.get("vane") == fault.vane


def fdir_report(sc, plant_faults, events: list[dict], monitor, t_s, point_arcsec) -> dict:
    """The ``fdir`` block (module docstring) of a run: sc the scenario (its [fdir] settings),
    plant_faults its PlantFaults, events the monitor's events, monitor the FaultMonitor
    (None: none flew: the truth estimator's oracle, or [fdir] monitor = false), t_s and
    point_arcsec the samples and pointing error of the run."""
    t = np.asarray(t_s, dtype=float)
    p = np.asarray(point_arcsec, dtype=float)
    # without a monitor (the truth estimator, or [fdir] monitor = false) the supervisor is
    # told of a TED fault at its onset
    kind = "monitor" if monitor is not None else "oracle"
    decisions = [
        {k: v for k, v in e.items() if k != "event"} for e in events if e["event"] == "isolated"
    ]
    used: set[int] = set()
    rows, delays, correct, pointing = [], [], [], []
    end = float(t[-1]) if t.size else 0.0
    for f in plant_faults.faults if plant_faults else ():
        k = next((k for k, d in enumerate(decisions) if k not in used and _matches(f, d)), None)
        d = None if k is None else decisions[k]
        if k is not None:
            used.add(k)
        delay = None if d is None else float(d["t_s"] - f.t_s)
        ok = d is not None and _correct(f, d)
        rows.append(
            {
                **f.to_dict(),
                "detected_t_s": None if d is None else d["t_s"],
                "detection_delay_s": delay,
                "isolated_as": None if d is None else d.get("mode"),
                "isolated_correctly": ok,
            }
        )
        delays.append(delay)
        correct.append(ok)
        # recovery starts at the detection (the pair or thermistor is dropped there)
        t_back = (f.t_s if d is None else float(d["t_s"])) + RECOVERY_S
        before = _rms(p[(t >= max(f.t_s - POINTING_BEFORE_S, 0.0)) & (t < f.t_s)])
        during = _rms(p[(t >= f.t_s) & (t < t_back)])
        after = _rms(p[t >= t_back]) if t_back < end else None
        pointing.append(
            {
                "t_s": f.t_s,
                "kind": f.kind,
                "before_rms_arcsec": before,
                "during_rms_arcsec": during,
                "after_rms_arcsec": after,
                "after_from_s": t_back,
                "recovered": (
                    None
                    if before is None or after is None
                    else bool(after <= RECOVERED_RATIO * before)
                ),
            }
        )
    false_alarms = [d for k, d in enumerate(decisions) if k not in used]
    out = {
        "monitor": kind,
        "false_alarm_probability": sc.fdir.false_alarm_probability,
        # the thresholds the settings give, whether or not a monitor flew
        "thresholds": thresholds(sc.fdir.false_alarm_probability, sc.fdir.variance_window_samples),
        "detections": decisions,
        "faults": rows,
        "detection_delay_s": delays,
        "isolated_correctly": correct,
        "false_alarms": len(false_alarms),
        "false_alarm_decisions": false_alarms,
        "pointing": pointing,
    }
    return out
