"""ECSS-E-ST-60-10C pointing indices over a time series of error vectors, and their statistics.

For an error vector e(t) (LOS, roll or total, radians; see radopt.pointing.errors) sampled
over an observation window [t0, t1]:

    APE(t)        = e(t)                                  absolute performance error
    MPE_i         = mean of e over window i               mean performance error
    RPE(t)        = e(t) - MPE_i(t)                       relative performance error (stability)
    PDE_i         = MPE over [s_i + sep, s_i + sep + D) - MPE over [s_i, s_i + D)
                                                          performance drift error

The windows of length D are consecutive and do not overlap, [t0 + i D, t0 + (i + 1) D); only
complete windows count (samples after the last complete one have no RPE). The knowledge
indices (AKE, MKE, RKE) are the same formulas applied to the knowledge error (estimate
against truth). Each index is a set of magnitudes |.|; its value at a confidence level P is
their P-quantile (numpy's "linear" method: the (n - 1) P order statistic, interpolated).

Statistical interpretations over a campaign of runs (ECSS-E-HB-60-10A, sec. 4.2.3):
- temporal: each run's P-quantile over time, the worst run's value (P of the time in every
  run);
- ensemble: at each time (sample or window position) the P-quantile over the runs, the worst
  time's value (P of the runs at every time);
- mixed: the P-quantile of every run's samples pooled (P of time and runs together).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from radopt.pointing.errors import AxisErrors
from radopt.settings import Settings, read_3, setting, unit_vector
from radopt.units import ARCSEC_RAD

INTERPRETATIONS = ("temporal", "ensemble", "mixed")
"""The statistical interpretations of ECSS-E-HB-60-10A."""
INDICES = ("APE", "MPE", "RPE", "PDE")
"""The performance indices (AKE, MKE, RKE, KDE: the same on the knowledge error)."""
AXES = ("los", "roll", "total")


def _key(w: float) -> str:
    """A window length as the summary's key: seconds, shortest form ("10", "0.5")."""
    return f"{w:g}"


@dataclass(frozen=True)
class PointingSettings(Settings):
    """How pointing is scored (the scenario's [pointing] table), SI.

    boresight_B: the line-of-sight axis in body axes (None: the star tracker's boresight);
    level: confidence level P of every index (default 0.9973, the 3-sigma of a normal);
    windows_s: window lengths of the MPE, RPE, MKE and RKE (default 1, 10, 60 s);
    pde_window_s, pde_separation_s: the PDE's window length and the time between the starts
    of the two windows compared.
    """

    TABLE: ClassVar[str] = "pointing"
    DISPERSIBLE: ClassVar[bool] = False  # how runs are scored, not the world they fly in

    boresight_B: tuple[float, float, float] | None = setting(
        None,
        "line-of-sight axis, body frame: 3 numbers, a unit vector within 1e-3 (normalised)",
        "1",
        kind="custom",
        reader=read_3,
        optional=True,
        doc_default="the fine guidance sensor's boresight_B if enabled, else the star tracker's",
    )
    level: float = setting(
        0.9973, "confidence level of every index (0.9973: 3 sigma)", "1", lo=0.5, hi=0.999999
    )
    windows_s: tuple[float, ...] = setting(
        (1.0, 10.0, 60.0), "window lengths of MPE, RPE, MKE, RKE", "s", lo=1e-3, hi=1e5, n=0
    )
    pde_window_s: float = setting(10.0, "window length of the PDE", "s", lo=1e-3, hi=1e5)
    pde_separation_s: float = setting(
        60.0, "time between the starts of the PDE's two windows", "s", lo=1e-3, hi=1e6
    )

    def normalise(self) -> None:
        if isinstance(self.windows_s, list | np.ndarray):
            object.__setattr__(self, "windows_s", tuple(float(w) for w in self.windows_s))

    def check(self) -> None:
        unit_vector(self, "boresight_B")
        object.__setattr__(self, "windows_s", tuple(float(w) for w in self.windows_s))


def quantile(values, level: float) -> float | None:
    """The level-quantile of values ("linear"), None when there are none."""
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    return float(np.quantile(v, level)) if v.size else None


def _defined(t: np.ndarray, e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    e = np.asarray(e, dtype=float)
    if e.ndim == 1:
        e = e[:, None]
    ok = np.all(np.isfinite(e), axis=1)
    return np.asarray(t, dtype=float)[ok], e[ok]


def window_means(
    t, e, window_s: float, t0: float, t1: float
) -> list[tuple[np.ndarray, np.ndarray]]:
    """(mask of the samples, mean vector) of each complete window [t0 + i D, t0 + (i+1) D).

    A window counts when it ends by t1 (within 1e-9 D) and holds at least one sample.
    """
    t = np.asarray(t, dtype=float)
    if t.size == 0:
        return []
    e = np.asarray(e, dtype=float).reshape(len(t), -1)
    D = float(window_s)
    n = int(math.floor((t1 - t0) / D + 1e-9))
    out = []
    for i in range(n):
        a, b = t0 + i * D, t0 + (i + 1) * D
        m = (t >= a - 1e-9 * D) & (t < b - 1e-9 * D)
        if m.any():
            out.append((m, e[m].mean(axis=0)))
    return out


def _interval_mean(t, e, a: float, b: float) -> np.ndarray | None:
    D = b - a
    m = (t >= a - 1e-9 * D) & (t < b - 1e-9 * D)
    return e[m].mean(axis=0) if m.any() else None


def index_samples(
    index: str, t, e, *, window_s: float = 10.0, separation_s: float = 60.0, span=None
) -> np.ndarray:
    """The magnitudes (rad) whose quantile is the index, in time order (module docstring).

    index: APE | MPE | RPE | PDE (the knowledge ones take the same names here); t (k,) s;
    e (k, d) error vectors (rows with NaN are left out); span: [t0, t1] of the observation
    window (default the first and last sample). APE: |e(t)| per sample; MPE: |mean| per
    window; RPE: |e - window mean| per sample in a complete window; PDE: one per window start
    s_i = t0 + i D with s_i + separation + D <= t1.
    """
    t_all = np.asarray(t, dtype=float)
    t0, t1 = (float(t_all[0]), float(t_all[-1])) if span is None else map(float, span)
    t, e = _defined(t_all, e)
    if index == "APE":
        return np.linalg.norm(e, axis=1)
    if index == "MPE":
        return np.array([np.linalg.norm(mu) for _, mu in window_means(t, e, window_s, t0, t1)])
    if index == "RPE":
        parts = [
            np.linalg.norm(e[m] - mu, axis=1) for m, mu in window_means(t, e, window_s, t0, t1)
        ]
        return np.concatenate(parts) if parts else np.zeros(0)
    if index == "PDE":
        D, S = float(window_s), float(separation_s)
        out = []
        i = 0
        while t0 + i * D + S + D <= t1 + 1e-9 * D:
            s = t0 + i * D
            m1, m2 = _interval_mean(t, e, s, s + D), _interval_mean(t, e, s + S, s + S + D)
            if m1 is not None and m2 is not None:
                out.append(float(np.linalg.norm(m2 - m1)))
            i += 1
        return np.array(out)
    raise ValueError(f"index must be one of {INDICES}, got {index!r}")


def ensemble_index(
    samples: Sequence[np.ndarray], level: float, interpretation: str
) -> float | None:
    """An index over a campaign from each run's index_samples (same times in every run).

    temporal: max over runs of each run's quantile; ensemble: max over positions of the
    quantile across runs (positions every run has); mixed: quantile of all pooled.
    """
    runs = [np.asarray(s, dtype=float).ravel() for s in samples]
    runs = [r for r in runs if r.size]
    if not runs:
        return None
    if interpretation == "temporal":
        return max(float(np.quantile(r, level)) for r in runs)
    if interpretation == "mixed":
        return float(np.quantile(np.concatenate(runs), level))
    if interpretation == "ensemble":
        n = min(r.size for r in runs)
        stack = np.vstack([r[:n] for r in runs])
        return float(np.max(np.quantile(stack, level, axis=0)))
    raise ValueError(f"interpretation must be one of {INTERPRETATIONS}, got {interpretation!r}")


def _arcsec(v: float | None) -> float | None:
    return None if v is None else v / ARCSEC_RAD


def _rms(e: np.ndarray) -> float | None:
    e = e[np.all(np.isfinite(e), axis=1)] if e.size else e
    return float(np.sqrt(np.mean(np.sum(e**2, axis=1)))) / ARCSEC_RAD if len(e) else None


def _max(e: np.ndarray) -> float | None:
    e = e[np.all(np.isfinite(e), axis=1)] if e.size else e
    return float(np.max(np.linalg.norm(e, axis=1))) / ARCSEC_RAD if len(e) else None


def _axis_block(t, e, tk, ek, s: PointingSettings, span) -> dict:
    P = s.level

    def idx(name, tt, ee, w=10.0):
        if ee is None:
            return None
        if name == "RPE" and len(tt) > 1 and w < 2.0 * float(np.median(np.diff(tt))) - 1e-12:
            return None  # a window of one sample has no stability to score
        vals = index_samples(name, tt, ee, window_s=w, separation_s=s.pde_separation_s, span=span)
        return _arcsec(quantile(vals, P))

    e2 = np.asarray(e, dtype=float).reshape(len(t), -1) if len(t) else np.zeros((0, 1))
    block = {
        "rms_arcsec": _rms(e2),
        "max_arcsec": _max(e2),
        "APE_arcsec": idx("APE", t, e2),
        "MPE_arcsec": {_key(w): idx("MPE", t, e2, w) for w in s.windows_s},
        "RPE_arcsec": {_key(w): idx("RPE", t, e2, w) for w in s.windows_s},
        "PDE_arcsec": idx("PDE", t, e2, s.pde_window_s),
    }
    if ek is None:
        know = dict.fromkeys(("knowledge_rms_arcsec", "AKE_arcsec"))
        know["MKE_arcsec"] = dict.fromkeys(_key(w) for w in s.windows_s)
        know["RKE_arcsec"] = dict.fromkeys(_key(w) for w in s.windows_s)
    else:
        k2 = (
            np.asarray(ek, dtype=float).reshape(len(tk), -1)
            if len(tk)
            else np.zeros((0, np.shape(ek)[-1] if np.ndim(ek) > 1 else 1))
        )
        know = {
            "knowledge_rms_arcsec": _rms(k2),
            "AKE_arcsec": idx("APE", tk, k2),
            "MKE_arcsec": {_key(w): idx("MPE", tk, k2, w) for w in s.windows_s},
            "RKE_arcsec": {_key(w): idx("RPE", tk, k2, w) for w in s.windows_s},
        }
    return {**block, **know}


def pointing_block(
    t_s,
    errors: AxisErrors,
    settings: PointingSettings,
    span: tuple[float, float],
    *,
    knowledge_t_s=None,
    knowledge: AxisErrors | None = None,
    los_axis: str = "boresight",
) -> dict:
    """The summary's "pointing" block over the observation window span = [t0, t1] (s).

    errors: pointing errors (true against commanded) at t_s; knowledge: estimate against
    truth at knowledge_t_s (None: no estimator, knowledge values null). Only samples inside
    span count, and span ends at the last pointing sample (a run cut short has no windows
    past its data); "window_s" is the span scored. Keys: level, interpretation
    ("temporal": one run), window_s, windows_s, pde_window_s, pde_separation_s, los_axis,
    and per axis (los, roll, total): rms_arcsec,
    max_arcsec, APE_arcsec, MPE_arcsec / RPE_arcsec (window in s as a string -> value),
    PDE_arcsec, knowledge_rms_arcsec, AKE_arcsec, MKE_arcsec, RKE_arcsec (arcsec, null where
    there is nothing to score).
    """
    lo, hi = float(span[0]), float(span[1])
    t = np.asarray(t_s, dtype=float)
    if t.size:  # a run cut short is scored up to its last sample: no window past the data
        hi = max(lo, min(hi, float(t[-1])))
    win = (t >= lo - 1e-9) & (t <= hi + 1e-9)
    if knowledge is not None and knowledge_t_s is not None:
        tk = np.asarray(knowledge_t_s, dtype=float)
        kwin = (tk >= lo - 1e-9) & (tk <= hi + 1e-9)
    block: dict = {
        "level": settings.level,
        "interpretation": "temporal",
        "window_s": [lo, hi],
        "windows_s": list(settings.windows_s),
        "pde_window_s": settings.pde_window_s,
        "pde_separation_s": settings.pde_separation_s,
        "los_axis": los_axis,
    }
    for name in AXES:
        e = errors.axis(name)[win]
        if knowledge is not None and knowledge_t_s is not None:
            args = (tk[kwin], knowledge.axis(name)[kwin])
        else:
            args = (None, None)
        block[name] = _axis_block(t[win], e, *args, settings, (lo, hi))
    return block
