"""Campaign files: which scenario, how many runs, what is dispersed, what is required.

A campaign flies one closed-loop scenario many times with its plant, environment, sensors,
initial state and failures dispersed (``[[dispersions]]``), and states requirements on the
runs' metrics as quantiles (``[[requirements]]``). See problems/campaign_hold.toml and
docs/montecarlo.md.
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any

from radopt.campaign.keys import check_dispersions
from radopt.campaign.metrics import DEFAULT_SAMPLES, METRICS, sample_column
from radopt.config import Key, TomlReader, read_toml
from radopt.errors import InputError
from radopt.mpc.registry import CONTROLLERS
from radopt.problems import resolve_problem

DISTRIBUTIONS = ("normal", "uniform", "truncnormal", "lognormal", "choice")
RUNS_MAX = 1_000_000

KEYS: dict[str, Key] = {
    "campaign.scenario": Key(
        "string", "closed-loop scenario: a path (relative to the campaign file) or a shipped name"
    ),
    "campaign.controller": Key(
        "choice", "controller flown in every run", default="full", options=CONTROLLERS
    ),
    "campaign.runs": Key("integer", "number of runs", "", 1, RUNS_MAX, 100, ceiling=True),
    "campaign.seed": Key(
        "integer",
        "root of the random streams: run i draws from SeedSequence(seed, spawn_key=(i, ...))",
        "",
        0,
        2**63 - 1,
        0,
    ),
    "campaign.duration_s": Key(
        "number",
        "length of every run (at most the scenario's duration_s)",
        "s",
        0.0,
        1e6,
        doc_default="the scenario's",
        lo_open=True,
    ),
    "campaign.keep_worst": Key(
        "integer",
        "runs re-flown with full logs and plots at the end, worst first by the first "
        "requirement's metric",
        "",
        0,
        100,
        3,
    ),
    "campaign.estimator": Key(
        "choice",
        "override of the scenario's [estimator] type",
        doc_default="the scenario's",
        options=("mekf", "truth"),
    ),
    "dispersions.key": Key("string", "dotted scenario key (docs/montecarlo.md lists them)"),
    "dispersions.dist": Key("choice", "distribution", default="normal", options=DISTRIBUTIONS),
    "dispersions.mean": Key(
        "number",
        "normal, lognormal: mean of the value; truncnormal: mean of the parent normal",
        "key's",
        -1e12,
        1e12,
    ),
    "dispersions.sigma": Key(
        "number",
        "normal, lognormal: standard deviation of the value; truncnormal: of the parent normal",
        "key's",
        0.0,
        1e12,
    ),
    "dispersions.low": Key("number", "uniform, truncnormal: lower bound", "key's", -1e12, 1e12),
    "dispersions.high": Key("number", "uniform, truncnormal: upper bound", "key's", -1e12, 1e12),
    "dispersions.values": Key("table", "choice: the values to pick from (any TOML values)"),
    "dispersions.weights": Key(
        "table", "choice: relative weights of the values (>= 0, not all 0)", doc_default="equal"
    ),
    "dispersions.per_component": Key(
        "boolean",
        "vector keys: one draw per component (true) or one draw for all components",
        default=True,
    ),
    "requirements.metric": Key(
        "string", "run metric (docs/montecarlo.md lists them); or give index", doc_default="-"
    ),
    "requirements.index": Key(
        "choice",
        "pointing index (radopt.pointing) instead of a metric",
        default="APE",
        doc_default="-",
        options=("APE", "MPE", "RPE", "PDE", "AKE", "MKE", "RKE", "KDE"),
    ),
    "requirements.axis": Key(
        "choice", "index: the axis scored", default="los", options=("los", "roll", "total")
    ),
    "requirements.window_s": Key(
        "number",
        "index: window of MPE, RPE, PDE (and MKE, RKE, KDE)",
        "s",
        0.0,
        1e5,
        10.0,
        lo_open=True,
    ),
    "requirements.max_arcsec": Key(
        "number", "index: largest acceptable value", "arcsec", 0.0, 1e9, lo_open=False
    ),
    "requirements.level": Key("number", "index: confidence level", "1", 0.5, 0.999999, 0.9973),
    "requirements.interpretation": Key(
        "choice",
        "index: statistical interpretation over the runs (ECSS-E-HB-60-10A)",
        default="mixed",
        options=("temporal", "ensemble", "mixed"),
    ),
    "requirements.max": Key("number", "largest acceptable value", "metric's", -1e300, 1e300),
    "requirements.quantile": Key(
        "number",
        "share of runs that must meet it (0.997: 3 sigma)",
        "1",
        0.0,
        1.0,
        0.997,
        lo_open=True,
    ),
}
"""Every key of a campaign file (docs/keys.md)."""


@dataclass(frozen=True)
class Dispersion:
    """One dispersed key: its distribution and parameters (SI, in the key's own unit)."""

    key: str
    dist: str
    mean: float | None = None
    sigma: float | None = None
    low: float | None = None
    high: float | None = None
    values: tuple = ()
    weights: tuple[float, ...] | None = None
    per_component: bool = True


@dataclass(frozen=True)
class Requirement:
    """A run metric: quantile of the runs must have metric <= max. Or a pointing index
    (index set, radopt.pointing): the index of `axis` (over window_s for MPE/RPE/PDE and
    their knowledge forms) at confidence `level` under `interpretation` (temporal, ensemble
    or mixed, ECSS-E-HB-60-10A) must be <= max_arcsec."""

    metric: str | None = None
    max: float | None = None
    quantile: float = 0.997
    index: str | None = None
    axis: str = "los"
    window_s: float | None = None
    max_arcsec: float | None = None
    level: float = 0.9973
    interpretation: str = "mixed"

    @property
    def series(self) -> tuple[str, str, float | None]:
        """(axis, index, window) of a pointing requirement's samples."""
        w = self.window_s
        if self.index in ("MPE", "RPE", "PDE", "MKE", "RKE", "KDE") and w is None:
            w = 10.0
        return (self.axis, str(self.index), None if self.index in ("APE", "AKE") else w)

    @property
    def name(self) -> str:
        """How the report names it: the metric, or e.g. "los APE" / "los RPE(10 s)"."""
        if self.index is None:
            return str(self.metric)
        axis, idx, w = self.series
        return f"{axis} {idx}" + ("" if w is None else f"({w:g} s)")


@dataclass(frozen=True)
class CampaignSpec:
    """A campaign: scenario file, controller, runs, root seed, dispersions, requirements."""

    scenario: str  # resolved path of the scenario file
    controller: str = "full"
    runs: int = 100
    seed: int = 0
    duration_s: float | None = None
    dispersions: tuple[Dispersion, ...] = ()
    requirements: tuple[Requirement, ...] = ()
    keep_worst: int = 3
    estimator: str | None = None
    name: str = "campaign"
    source: str = ""  # the campaign file, for messages
    input_files: tuple[str, ...] = field(default_factory=tuple)

    def with_runs(self, runs: int) -> CampaignSpec:
        """The same campaign with another number of runs (the draws of run i do not change)."""
        if isinstance(runs, bool) or not isinstance(runs, int) or not 1 <= runs <= RUNS_MAX:
            raise InputError(f"--runs: must be a whole number in 1 .. {RUNS_MAX}, got {runs!r}")
        return replace(self, runs=runs)

    def sample_series(self) -> tuple[tuple[str, str, float | None], ...]:
        """The index-sample series a run keeps: LOS APE and RPE(10 s), and each pointing
        requirement's (radopt.campaign.metrics.sample_column)."""

        out = list(DEFAULT_SAMPLES)
        for r in self.requirements:
            if r.index is not None and r.series not in out:
                out.append(r.series)
        return tuple(out)

    def sample_columns(self) -> list[str]:
        """The table columns of sample_series."""

        return [sample_column(*s) for s in self.sample_series()]

    def fingerprint(self) -> str:
        """Hash of everything that decides a run's draws and result (not the number of runs),
        so a campaign can be resumed or extended only with the same definition."""
        d = asdict(self)
        for k in ("runs", "keep_worst", "source", "name", "input_files"):
            d.pop(k)
        # a requirement's fields at their defaults are left out: a campaign written before
        # the pointing-index fields existed keeps its fingerprint (and can be resumed)
        dflt = asdict(Requirement())
        d["requirements"] = [
            {k: v for k, v in r.items() if k in ("metric", "max", "quantile") or v != dflt[k]}
            for r in d["requirements"]
        ]
        d["scenario_sha256"] = _sha256(Path(self.scenario))
        text = json.dumps(d, sort_keys=True, default=repr)
        return hashlib.sha256(text.encode()).hexdigest()

    def to_json(self) -> dict:
        """Plain-data form (campaign.json)."""
        return asdict(self)

    @staticmethod
    def from_json(d: dict) -> CampaignSpec:
        """Inverse of to_json."""
        disp = tuple(
            Dispersion(
                **{
                    **x,
                    "values": _freeze(x.get("values", ())),
                    "weights": None if x.get("weights") is None else tuple(x["weights"]),
                }
            )
            for x in d.get("dispersions", ())
        )
        req = tuple(Requirement(**x) for x in d.get("requirements", ()))
        rest = {k: v for k, v in d.items() if k not in ("dispersions", "requirements")}
        rest["input_files"] = tuple(rest.get("input_files", ()))
        return CampaignSpec(**rest, dispersions=disp, requirements=req)


def _sha256(path: Path) -> str:
    try:
        return hashlib.sha256(path.read_bytes()).hexdigest()
    except OSError:
        return ""


def _freeze(v: Any) -> Any:
    """Lists (TOML arrays) to tuples, tables to sorted item tuples: hashable, comparable."""
    if isinstance(v, list | tuple):
        return tuple(_freeze(x) for x in v)
    if isinstance(v, dict):
        return tuple(sorted((k, _freeze(x)) for k, x in v.items()))
    return v


def thaw(v: Any) -> Any:
    """Inverse of _freeze for values set into a scenario: tuples of pairs back to tables."""
    if isinstance(v, tuple):
        if v and all(isinstance(x, tuple) and len(x) == 2 and isinstance(x[0], str) for x in v):
            return {k: thaw(x) for k, x in v}
        return [thaw(x) for x in v]
    if isinstance(v, list):
        return [thaw(x) for x in v]
    return v


_PARAMS = {
    "normal": ("mean", "sigma"),
    "lognormal": ("mean", "sigma"),
    "uniform": ("low", "high"),
    "truncnormal": ("mean", "sigma", "low", "high"),
    "choice": ("values",),
}


def _dispersion(d: TomlReader) -> Dispersion:
    d.unknown_keys(set(k.split(".", 1)[1] for k in KEYS if k.startswith("dispersions.")))
    key = d.key(KEYS, "dispersions.key")
    dist = d.key(KEYS, "dispersions.dist")
    need = _PARAMS[dist]
    allowed = (
        set(need) | {"key", "dist", "per_component"} | ({"weights"} if dist == "choice" else set())
    )
    for k in sorted(set(d.data) - allowed):
        raise d.fail(k, f"is not a parameter of dist = {dist!r} (it takes {', '.join(need)})")
    for k in need:
        if k not in d.data:
            raise d.fail(k, f"missing: dist = {dist!r} needs {', '.join(need)}")
    num = {k: d.key(KEYS, f"dispersions.{k}") for k in need if k != "values"}
    if dist == "uniform" and not num["low"] < num["high"]:
        raise d.fail("high", f"must be > low = {num['low']!r}, got {num['high']!r}")
    if dist == "truncnormal":
        if not num["low"] < num["high"]:
            raise d.fail("high", f"must be > low = {num['low']!r}, got {num['high']!r}")
        if not num["sigma"] > 0:
            raise d.fail("sigma", f"must be > 0 for truncnormal, got {num['sigma']!r}")
    if dist == "lognormal" and not num["mean"] > 0:
        raise d.fail(
            "mean", f"must be > 0 for lognormal (a positive quantity), got {num['mean']!r}"
        )
    values, weights = (), None
    if dist == "choice":
        raw = d.data["values"]
        if not isinstance(raw, list) or not raw:
            raise d.fail("values", f"expected a non-empty array, got {raw!r}")
        values = _freeze(raw)
        if "weights" in d.data:
            w = d.vector("weights", len(raw))
            if (w < 0).any() or not w.sum() > 0:
                raise d.fail("weights", f"must be >= 0 and not all 0, got {w.tolist()}")
            weights = tuple(float(x) for x in w)
    per = d.key(KEYS, "dispersions.per_component")
    if dist == "choice" and "per_component" in d.data:
        raise d.fail("per_component", "does not apply to dist = 'choice' (a value is drawn whole)")
    return Dispersion(key=key, dist=dist, values=values, weights=weights, per_component=per, **num)


def load_campaign(
    path: str | Path, *, runs: int | None = None, duration_s: float | None = None
) -> CampaignSpec:
    """Read a campaign file (see problems/campaign_hold.toml); runs and duration_s override
    [campaign] runs and duration_s (the CLI's --runs, --duration).

    Checks every dispersion's key against the scenario it disperses (radopt.campaign.draws)
    and every requirement's metric; a bad key, value or metric is an InputError naming the
    file and key.
    """

    path = resolve_problem(path, kind="campaign")
    data, fname = read_toml(path, "campaign file")
    root = TomlReader(fname, data)
    root.unknown_keys({"campaign", "dispersions", "requirements"})
    c = root.sub("campaign")
    c.unknown_keys(set(k.split(".", 1)[1] for k in KEYS if k.startswith("campaign.")))
    ref = c.key(KEYS, "campaign.scenario")
    scen = None
    for cand in (path.parent / ref,):
        if ref.strip() and cand.is_file():
            scen = cand.resolve()
    if scen is None:
        try:
            scen = resolve_problem(ref, kind="scenario").resolve()
        except InputError:
            raise c.fail(
                "scenario", f"file {ref!r} not found next to the campaign or shipped"
            ) from None
    dur = c.key(KEYS, "campaign.duration_s", None) if c.has("duration_s") else None
    if duration_s is not None:
        if isinstance(duration_s, bool) or not (
            isinstance(duration_s, int | float) and math.isfinite(duration_s) and duration_s > 0
        ):
            raise InputError(f"--duration: must be a finite number > 0 s, got {duration_s!r}")
        dur = float(duration_s)
    est = c.key(KEYS, "campaign.estimator", None) if c.has("estimator") else None
    disp = (
        tuple(_dispersion(d) for d in root.items("dispersions")) if root.has("dispersions") else ()
    )
    seen: dict[str, int] = {}
    for i, dsp in enumerate(disp):
        if dsp.key in seen:
            raise InputError(
                f"{fname}: dispersions[{i}].key: {dsp.key!r} is already dispersed by "
                f"dispersions[{seen[dsp.key]}]"
            )
        seen[dsp.key] = i
    reqs = []
    for r in root.items("requirements") if root.has("requirements") else []:
        r.unknown_keys(
            {
                "metric",
                "max",
                "quantile",
                "index",
                "axis",
                "window_s",
                "max_arcsec",
                "level",
                "interpretation",
            }
        )
        if r.has("index"):
            for k in ("metric", "max", "quantile"):
                if r.has(k):
                    raise r.fail(k, "is for a metric requirement; an index takes max_arcsec")
            idx = r.key(KEYS, "requirements.index")
            if idx in ("APE", "AKE") and r.has("window_s"):
                raise r.fail("window_s", f"{idx} has no window (it is instantaneous)")
            reqs.append(
                Requirement(
                    index=idx,
                    axis=r.key(KEYS, "requirements.axis"),
                    window_s=r.key(KEYS, "requirements.window_s")
                    if idx not in ("APE", "AKE")
                    else None,
                    max_arcsec=r.key(KEYS, "requirements.max_arcsec"),
                    level=r.key(KEYS, "requirements.level"),
                    interpretation=r.key(KEYS, "requirements.interpretation"),
                )
            )
            continue
        for k in ("axis", "window_s", "max_arcsec", "level", "interpretation"):
            if r.has(k):
                raise r.fail(k, "is for an index requirement (give index = ...)")
        m = r.key(KEYS, "requirements.metric")
        if m not in METRICS:
            raise r.fail("metric", f"unknown metric {m!r}; one of {', '.join(METRICS)}")
        reqs.append(
            Requirement(m, r.key(KEYS, "requirements.max"), r.key(KEYS, "requirements.quantile"))
        )
    spec = CampaignSpec(
        scenario=str(scen),
        controller=c.key(KEYS, "campaign.controller"),
        runs=c.key(KEYS, "campaign.runs"),
        seed=c.key(KEYS, "campaign.seed"),
        duration_s=dur,
        dispersions=disp,
        requirements=tuple(reqs),
        keep_worst=c.key(KEYS, "campaign.keep_worst"),
        estimator=est,
        name=path.stem,
        source=fname,
        input_files=(str(path.resolve()), str(scen)),
    )
    if runs is not None:
        spec = spec.with_runs(runs)
    try:
        check_dispersions(spec)  # loads the scenario: also checks duration_s against it
    except InputError as exc:
        if duration_s is not None and "duration" in str(exc):
            raise InputError(f"--duration: {exc}") from None
        raise
    return spec
