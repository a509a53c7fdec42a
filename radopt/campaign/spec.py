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
from dataclasses import asdict, dataclass, field, fields, replace
from pathlib import Path
from typing import Any, ClassVar

from radopt.campaign.keys import check_dispersions
from radopt.campaign.metrics import DEFAULT_SAMPLES, METRICS, sample_column
from radopt.config import Key, TomlReader, read_toml
from radopt.errors import InputError
from radopt.mpc.registry import CONTROLLERS
from radopt.problems import resolve_problem
from radopt.provenance import file_sha256
from radopt.settings import REQUIRED, Settings, optional_number, setting

DISTRIBUTIONS = ("normal", "uniform", "truncnormal", "lognormal", "choice")
RUNS_MAX = 1_000_000

_INDICES = ("APE", "MPE", "RPE", "PDE", "AKE", "MKE", "RKE", "KDE")
_WINDOWED = ("MPE", "RPE", "PDE", "MKE", "RKE", "KDE")

_PARAMS = {
    "normal": ("mean", "sigma"),
    "lognormal": ("mean", "sigma"),
    "uniform": ("low", "high"),
    "truncnormal": ("mean", "sigma", "low", "high"),
    "choice": ("values",),
}
"""The parameters each distribution takes."""


def _key_value(meaning: str, lo: float = -1e12, **kw: Any) -> Any:
    """An optional number of a dispersion, in the dispersed key's unit."""
    return optional_number(meaning, "key's", lo=lo, hi=1e12, **kw)


@dataclass(frozen=True)
class Dispersion(Settings):
    """One dispersed key: its distribution and parameters (SI, in the key's own unit).

    A [[dispersions]] table; the parameters are those its dist takes (_PARAMS), checked on
    construction from a file or from code alike.
    """

    TABLE: ClassVar[str] = "dispersions"
    DISPERSIBLE: ClassVar[bool] = False
    EXTRA_KEYS: ClassVar[dict[str, Key]] = {
        "values": Key("table", "choice: the values to pick from (any TOML values)"),
        "weights": Key(
            "table", "choice: relative weights of the values (>= 0, not all 0)", doc_default="equal"
        ),
    }

    key: str = setting(
        REQUIRED, "dotted scenario key (docs/montecarlo.md lists them)", kind="string"
    )
    dist: str = setting("normal", "distribution", options=DISTRIBUTIONS)
    mean: float | None = _key_value(
        "normal, lognormal: mean of the value; truncnormal: mean of the parent normal",
        doc_default="required",
    )
    sigma: float | None = _key_value(
        "normal, lognormal: standard deviation of the value; truncnormal: of the parent normal",
        lo=0.0,
        doc_default="required",
    )
    low: float | None = _key_value("uniform, truncnormal: lower bound", doc_default="required")
    high: float | None = _key_value("uniform, truncnormal: upper bound", doc_default="required")
    values: tuple = ()
    weights: tuple[float, ...] | None = None
    per_component: bool = setting(
        True, "vector keys: one draw per component (true) or one draw for all components"
    )

    def check(self) -> None:
        need = _PARAMS[self.dist]
        for name in ("mean", "sigma", "low", "high"):
            given = getattr(self, name) is not None
            if given and name not in need:
                raise InputError(
                    f"dispersions.{name}: is not a parameter of dist = {self.dist!r} (it takes "
                    f"{', '.join(need)})"
                )
            if not given and name in need:
                raise InputError(
                    f"dispersions.{name}: missing: dist = {self.dist!r} needs {', '.join(need)}"
                )
        # every parameter the dist needs is given (above): NaN stands for the others here
        low, high, sigma, mean = (
            math.nan if v is None else v for v in (self.low, self.high, self.sigma, self.mean)
        )
        if self.dist in ("uniform", "truncnormal") and not low < high:
            raise InputError(f"dispersions.high: must be > low = {self.low!r}, got {self.high!r}")
        if self.dist == "truncnormal" and not sigma > 0:
            raise InputError(f"dispersions.sigma: must be > 0 for truncnormal, got {self.sigma!r}")
        if self.dist == "lognormal" and not mean > 0:
            raise InputError(
                f"dispersions.mean: must be > 0 for lognormal (a positive quantity), got "
                f"{self.mean!r}"
            )
        if self.dist == "choice":
            if not self.values:
                raise InputError("dispersions.values: missing: dist = 'choice' needs values")
            if self.weights is not None:
                w = list(self.weights)
                if len(w) != len(self.values):
                    raise InputError(f"dispersions.weights: expected {len(self.values)} numbers")
                if any(x < 0 for x in w) or not sum(w) > 0:
                    raise InputError(f"dispersions.weights: must be >= 0 and not all 0, got {w}")
        elif self.values or self.weights is not None:
            raise InputError(
                f"dispersions.values: is not a parameter of dist = {self.dist!r} (it takes "
                f"{', '.join(need)})"
            )


_INDEX_ONLY = {
    "axis": "los",
    "window_s": None,
    "max_arcsec": None,
    "level": 0.9973,
    "interpretation": "mixed",
}
"""The fields of an index requirement at their defaults (a metric requirement leaves them)."""


@dataclass(frozen=True)
class Requirement(Settings):
    """A run metric: quantile of the runs must have metric <= max. Or a pointing index
    (index set, radopt.pointing): the index of `axis` (over window_s for MPE/RPE/PDE and
    their knowledge forms) at confidence `level` under `interpretation` (temporal, ensemble
    or mixed, ECSS-E-HB-60-10A) must be <= max_arcsec."""

    TABLE: ClassVar[str] = "requirements"
    DISPERSIBLE: ClassVar[bool] = False

    metric: str | None = setting(
        None,
        "run metric (docs/montecarlo.md lists them); or give index",
        kind="string",
        optional=True,
        doc_default="-",
    )
    max: float | None = optional_number(
        "largest acceptable value",
        "metric's",
        lo=-1e300,
        hi=1e300,
        doc_default="required",
    )
    quantile: float = setting(
        0.997, "share of runs that must meet it (0.997: 3 sigma)", "1", lo=0.0, hi=1.0, lo_open=True
    )
    index: str | None = setting(
        None,
        "pointing index (radopt.pointing) instead of a metric",
        kind="choice",
        options=_INDICES,
        optional=True,
        doc_default="-",
    )
    axis: str = setting("los", "index: the axis scored", options=("los", "roll", "total"))
    window_s: float | None = optional_number(
        "index: window of MPE, RPE, PDE (and MKE, RKE, KDE)",
        "s",
        lo=0.0,
        hi=1e5,
        lo_open=True,
        doc_default="10",
    )
    max_arcsec: float | None = optional_number(
        "index: largest acceptable value",
        "arcsec",
        lo=0.0,
        hi=1e9,
        doc_default="required",
    )
    level: float = setting(0.9973, "index: confidence level", "1", lo=0.5, hi=0.999999)
    interpretation: str = setting(
        "mixed",
        "index: statistical interpretation over the runs (ECSS-E-HB-60-10A)",
        options=("temporal", "ensemble", "mixed"),
    )

    def check(self) -> None:
        if self.index is not None:
            for k in ("metric", "max"):
                if getattr(self, k) is not None:
                    raise InputError(
                        f"requirements.{k}: is for a metric requirement; an index takes max_arcsec"
                    )
            if self.max_arcsec is None:
                raise InputError("requirements.max_arcsec: missing")
        else:
            for k, v in _INDEX_ONLY.items():
                if getattr(self, k) != v:
                    raise InputError(
                        f"requirements.{k}: is for an index requirement (give index = ...)"
                    )
            for k in ("metric", "max"):
                if getattr(self, k) is None:
                    raise InputError(f"requirements.{k}: missing")
        if self.metric is not None and self.metric not in METRICS:
            raise InputError(
                f"requirements.metric: unknown metric {self.metric!r}; one of {', '.join(METRICS)}"
            )
        if self.index in ("APE", "AKE") and self.window_s is not None:
            raise InputError(
                f"requirements.window_s: {self.index} has no window (it is instantaneous)"
            )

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
class CampaignSpec(Settings):
    """A campaign: scenario file, controller, runs, root seed, dispersions, requirements.

    The [campaign] keys are declared on their fields (checked from a file or from code)."""

    TABLE: ClassVar[str] = "campaign"
    DISPERSIBLE: ClassVar[bool] = False

    scenario: str = setting(  # resolved path of the scenario file
        REQUIRED,
        "closed-loop scenario: a path (relative to the campaign file) or a shipped name",
        kind="string",
    )
    controller: str = setting("full", "controller flown in every run", options=CONTROLLERS)
    runs: int = setting(100, "number of runs", "", lo=1, hi=RUNS_MAX, ceiling=True)
    seed: int = setting(
        0,
        "root of the random streams: run i draws from SeedSequence(seed, spawn_key=(i, ...))",
        "",
        lo=0,
        hi=2**63 - 1,
    )
    duration_s: float | None = optional_number(
        "length of every run (at most the scenario's duration_s)",
        "s",
        lo=0.0,
        hi=1e6,
        lo_open=True,
        doc_default="the scenario's",
    )
    dispersions: tuple[Dispersion, ...] = ()
    requirements: tuple[Requirement, ...] = ()
    keep_worst: int = setting(
        3,
        "runs re-flown with full logs and plots at the end, worst first by the first "
        "requirement's metric",
        "",
        lo=0,
        hi=100,
    )
    estimator: str | None = setting(
        None,
        "override of the scenario's [estimator] type",
        kind="choice",
        options=("mekf", "truth"),
        optional=True,
        doc_default="the scenario's",
    )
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
        dflt = {f.name: f.default for f in fields(Requirement)}
        d["requirements"] = [
            {k: v for k, v in r.items() if k in ("metric", "max", "quantile") or v != dflt[k]}
            for r in d["requirements"]
        ]
        d["scenario_sha256"] = file_sha256(self.scenario) or ""  # "": unreadable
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


KEYS: dict[str, Key] = {**CampaignSpec.keys(), **Dispersion.keys(), **Requirement.keys()}
"""Every key of a campaign file (docs/keys.md): those CampaignSpec, Dispersion and
Requirement declare."""


def _at(r: TomlReader, exc: InputError) -> InputError:
    """A settings object's error ("dispersions.high: ...") at the table it was read from
    ("c.toml: dispersions[2].high: ...")."""
    msg, table = str(exc), r.path.split("[")[0] + "."
    if msg.startswith(table):
        msg = f"{r.path}.{msg[len(table) :]}"
    return InputError(f"{r.fname}: {msg}")


def _dispersion(d: TomlReader) -> Dispersion:
    d.unknown_keys(Dispersion.key_names())
    values, weights = (), None
    if d.has("values"):
        raw = d.data["values"]
        if not isinstance(raw, list) or not raw:
            raise d.fail("values", f"expected a non-empty array, got {raw!r}")
        values = _freeze(raw)
        if d.has("weights"):
            weights = tuple(float(x) for x in d.vector("weights", len(raw)))
    elif d.has("weights"):
        dist = d.data.get("dist", "normal")
        need = ", ".join(_PARAMS.get(dist, ()))
        raise d.fail("weights", f"is not a parameter of dist = {dist!r} (it takes {need})")
    if d.has("per_component") and d.data.get("dist") == "choice":
        raise d.fail("per_component", "does not apply to dist = 'choice' (a value is drawn whole)")
    only = TomlReader(
        d.fname, {k: v for k, v in d.data.items() if k not in ("values", "weights")}, d.path
    )
    try:
        return Dispersion.read(only, values=values, weights=weights)
    except InputError as exc:
        raise _at(d, InputError(str(exc).split(": ", 1)[1])) from None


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
    c.unknown_keys(CampaignSpec.key_names())
    ref = c.key(KEYS, "campaign.scenario")
    scen = None
    for cand in (path.parent / ref,):
        if ref.strip() and cand.is_file():
            scen = cand.resolve()
    if scen is None:
        try:
            scen = resolve_problem(ref, kind="scenario").resolve()
        except InputError as exc:  # the shipped catalogue says why (another kind, a typo)
            raise c.fail("scenario", f"not next to the campaign file: {exc}") from None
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
        if r.has("index"):
            for k in ("metric", "max", "quantile"):
                if r.has(k):
                    raise r.fail(k, "is for a metric requirement; an index takes max_arcsec")
            if not r.has("max_arcsec"):
                raise r.fail("max_arcsec", "missing")
            windowed = r.data["index"] in _WINDOWED
            given = {} if (r.has("window_s") or not windowed) else {"window_s": 10.0}
        else:
            for k in ("axis", "window_s", "max_arcsec", "level", "interpretation"):
                if r.has(k):
                    raise r.fail(k, "is for an index requirement (give index = ...)")
            for k in ("metric", "max"):
                if not r.has(k):
                    raise r.fail(k, "missing")
            given = {}
        try:
            reqs.append(Requirement.read(r, **given))
        except InputError as exc:
            raise _at(r, InputError(str(exc).split(": ", 1)[1])) from None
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
        text = str(exc)
        if text.startswith("duration_s: "):  # the scenario's check of the run length
            where = "--duration" if duration_s is not None else f"{fname}: campaign.duration_s"
            raise InputError(f"{where}: {text.split(': ', 1)[1]}") from None
        raise
    return spec
