"""Pointing error budget: what each error source adds to each index, one source off at a time.

The scenario is flown on the same seeds with everything on (the total), then once per source
with that source switched off (its sensor perfect, its disturbance gone, its mismatch zero).
With independent sources the squares of an index add, so a source's contribution is

    c_i = sqrt(max(I_all^2 - I_without_i^2, 0))

and the root-sum-square of the c_i beside I_all shows how far the sources are from
independent (and what is left: the interactions and the controller's own floor). An index
over several seeds is the root-mean-square of the per-seed values. The budget says what to
buy: the sensor whose contribution dominates.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from radopt.errors import InputError
from radopt.jsonio import write_json
from radopt.mpc.progress import progress_bar
from radopt.mpc.registry import CONTROLLERS
from radopt.mpc.runner import run_closed_loop
from radopt.mpc.scenario import load_scenario

SourceSwitch = Callable[[Any], dict[str, Any]]
"""A scenario -> the overrides that switch a source off (empty: the source is not present)."""


def _st(sc) -> dict:
    return {
        "sensors.star_tracker.sigma_cross_arcsec": 0.0,
        "sensors.star_tracker.sigma_roll_arcsec": 0.0,
    }


def _fgs(sc) -> dict:
    return {"sensors.fine_guidance.sigma_arcsec": 0.0} if sc.sensors.fine_guidance.enabled else {}


def _arw(sc) -> dict:
    return {"sensors.gyro.arw_rad_per_sqrt_s": 0.0}


def _rrw(sc) -> dict:
    return {"sensors.gyro.rrw_rad_per_s_sqrt_s": 0.0, "sensors.gyro.bias_initial_radps": [0.0] * 3}


def _thermistor_noise(sc) -> dict:
    return {"sensors.thermistors.sigma_K": 0.0}


def _thermistor_quant(sc) -> dict:
    q = sc.sensors.thermistors.quantisation_K
    return {"sensors.thermistors.quantisation_K": 0.0} if q > 0 else {}


def _dac(sc) -> dict:
    return {"actuator.dac_bits": 0} if sc.dac_bits > 0 else {}


def _mismatch(sc) -> dict:
    return {"mismatch": None}  # the table goes: the plant is the model


def _srp(sc) -> dict:
    return {"disturbances.srp": False} if sc.disturbances.srp else {}


def _latency(sc) -> dict:
    out = {}
    if sc.sensors.star_tracker.latency_s > 0:
        out["sensors.star_tracker.latency_s"] = 0.0
    if sc.sensors.fine_guidance.enabled and sc.sensors.fine_guidance.latency_s > 0:
        out["sensors.fine_guidance.latency_s"] = 0.0
    if sc.command_latency_s > 0:
        out["problem.command_latency_s"] = 0.0
    return out


def _initial(sc) -> dict:
    # the estimator starts on the truth (its guess is drawn from a 1 milliarcsec P0)
    return {
        "estimator.initial_attitude_sigma_arcsec": 1e-3,
        "estimator.initial_bias_sigma_radps": 1e-9,
    }


SOURCES: dict[str, tuple[SourceSwitch, str]] = {
    "star_tracker_noise": (_st, "star tracker noise (cross and roll) off"),
    "fine_guidance_noise": (_fgs, "fine guidance sensor noise off"),
    "gyro_arw": (_arw, "gyro angle random walk off"),
    "gyro_rrw": (_rrw, "gyro rate random walk and turn-on bias off"),
    "thermistor_noise": (_thermistor_noise, "thermistor noise off"),
    "thermistor_quantisation": (_thermistor_quant, "thermistor quantisation off"),
    "dac_quantisation": (_dac, "TED current DAC exact"),
    "model_mismatch": (_mismatch, "plant = model (no [mismatch])"),
    "srp": (_srp, "no solar radiation pressure"),
    "latency": (_latency, "no sensor or command latency"),
    "initial_errors": (_initial, "estimator started on the truth"),
}
"""Error source -> (switch, what switching it off means)."""

INDICES = (
    ("los", "rms_arcsec", None),
    ("los", "APE_arcsec", None),
    ("los", "RPE_arcsec", "10"),
    ("los", "knowledge_rms_arcsec", None),
    ("roll", "rms_arcsec", None),
    ("total", "rms_arcsec", None),
)
"""The indices budgeted: (axis, key of the pointing block, window)."""


def index_name(axis: str, key: str, window: str | None) -> str:
    """E.g. "los APE_arcsec" or "los RPE_arcsec(10)"."""
    return f"{axis} {key}" + ("" if window is None else f"({window})")


def _read(p: dict, axis: str, key: str, window: str | None) -> float | None:
    v = (p.get(axis) or {}).get(key)
    if window is not None:
        v = (v or {}).get(window)
    return None if v is None else float(v)


@dataclass(frozen=True)
class BudgetResult:
    """The budget: per index, the total, each source's contribution and their RSS."""

    scenario: str
    controller: str
    seeds: tuple[int, ...]
    duration_s: float
    level: float
    total: dict[str, float | None]
    without: dict[str, dict[str, float | None]]
    contributions: dict[str, dict[str, float | None]]
    rss: dict[str, float | None]
    skipped: dict[str, str] = field(default_factory=dict)
    figures: tuple[str, ...] = ()

    def ranking(self, index: str = "los APE_arcsec") -> list[tuple[str, float]]:
        """Sources by their contribution to `index`, largest first."""
        c = [(s, v.get(index)) for s, v in self.contributions.items()]
        return sorted(((s, v) for s, v in c if v is not None), key=lambda t: -t[1])

    def to_dict(self) -> dict:
        """The JSON interface (budget.json, --json)."""
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "seeds": list(self.seeds),
            "duration_s": self.duration_s,
            "level": self.level,
            "indices": [index_name(*i) for i in INDICES],
            "total": self.total,
            "without": self.without,
            "contributions": self.contributions,
            "rss": self.rss,
            "top_sources_los_APE": [s for s, _ in self.ranking()[:3]],
            "skipped": self.skipped,
            "figures": list(self.figures),
        }


def _rms(vals: list[float | None]) -> float | None:
    v = [x for x in vals if x is not None]
    if len(v) < len(vals) or not v:
        return None
    return math.sqrt(sum(x * x for x in v) / len(v))


def error_budget(
    scenario: str | Path,
    *,
    controller: str = "full",
    seeds: tuple[int, ...] = (1, 2),
    duration_s: float | None = None,
    sources: tuple[str, ...] | None = None,
    out_dir: str | Path | None = None,
    progress: bool = True,
) -> BudgetResult:
    """Fly the budget (module docstring); with out_dir write budget.jsonl (one line per run,
    as it goes), budget.json and budget.png.

    seeds: the runs' [problem] seed values (the same for every configuration); sources: the
    names of SOURCES to switch (default all; those absent from the scenario are skipped).
    """

    if controller not in CONTROLLERS:
        raise InputError(
            f"--controller must be one of {', '.join(CONTROLLERS)}, got {controller!r}"
        )
    names = tuple(SOURCES) if sources is None else tuple(sources)
    bad = [s for s in names if s not in SOURCES]
    if bad:
        raise InputError(f"--sources: unknown {bad[0]!r}; one of {', '.join(SOURCES)}")
    if not seeds or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in seeds):
        raise InputError(f"--seeds: need one or more whole numbers >= 0, got {seeds!r}")

    def load(over: dict) -> Any:
        return load_scenario(scenario, duration_s=duration_s, overrides=over or None)

    base = load({})
    configs: dict[str, dict] = {"all": {}}
    skipped: dict[str, str] = {}
    for s in names:
        over = SOURCES[s][0](base)
        if over:
            configs[s] = over
        else:
            skipped[s] = "not present in this scenario"
    out = Path(out_dir) if out_dir is not None else None
    logf = None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        logf = (out / "budget.jsonl").open("w", buffering=1)
    bar = None
    if progress:
        bar = progress_bar(len(configs) * len(seeds), f"budget {base.name}")
    values: dict[str, dict[str, list[float | None]]] = {}
    try:
        for cfg, over in configs.items():
            values[cfg] = {index_name(*i): [] for i in INDICES}
            for seed in seeds:
                sc = load({**over, "problem.seed": seed})
                s = run_closed_loop(sc, controller, progress=False).summary
                row = {"config": cfg, "seed": seed, "status": s["status"]}
                for i in INDICES:
                    v = _read(s["pointing"], *i) if s["status"] != "plant_failed" else None
                    values[cfg][index_name(*i)].append(v)
                    row[index_name(*i)] = v
                if logf is not None:
                    import json

                    logf.write(json.dumps(row) + "\n")
                if bar is not None:
                    bar.update(1)
    finally:
        if bar is not None:
            bar.close()
        if logf is not None:
            logf.close()
    total = {k: _rms(v) for k, v in values["all"].items()}
    without = {c: {k: _rms(v) for k, v in values[c].items()} for c in configs if c != "all"}
    contrib: dict[str, dict[str, float | None]] = {}
    for c, w in without.items():
        contrib[c] = {}
        for k, tot in total.items():
            wk = w.get(k)
            contrib[c][k] = (
                None if tot is None or wk is None else math.sqrt(max(tot * tot - wk * wk, 0.0))
            )
    rss = {}
    for k in total:
        cs = [contrib[c][k] for c in contrib]
        rss[k] = None if any(v is None for v in cs) else math.sqrt(sum(v * v for v in cs))
    res = BudgetResult(
        scenario=base.name,
        controller=controller,
        seeds=tuple(seeds),
        duration_s=base.duration_s,
        level=base.pointing.level,
        total=total,
        without=without,
        contributions=contrib,
        rss=rss,
        skipped=skipped,
    )
    if out is not None:
        from radopt.campaign.plots import plot_budget

        figs = tuple(str(p) for p in plot_budget(res, out / "budget.png"))
        res = BudgetResult(**{**res.__dict__, "figures": figs})
        write_json(out / "budget.json", res.to_dict())
    return res
