"""Campaign figures: each metric's distribution with its requirement, what drives it.

- ``cdf_<metric>.png``: histogram and empirical CDF, the requirement's max and quantile;
- ``scatter_<metric>.png``: the metric against every dispersed value;
- ``sensitivity.png``: Spearman rank correlation of every metric with every dispersed value
  (|rho| large: the dispersion drives the metric; rank-based, so monotone effects of any
  shape count), the same numbers in ``sensitivity.json``.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from radopt.campaign.apply import dispersion_columns
from radopt.campaign.metrics import index_value, sample_column
from radopt.campaign.spec import CampaignSpec
from radopt.jsonio import write_json
from radopt.plotting.style import new_figure, save_figure

PLOTTED = (
    "pointing_rms_arcsec",
    "pointing_max_arcsec",
    "knowledge_rms_arcsec",
    "peak_power_W",
    "max_abs_dT_K",
)
"""Metrics drawn as distributions and scatters (plus every requirement's metric)."""


def _column(rows: dict, name: str) -> np.ndarray:
    v = [rows[i].get(name) for i in sorted(rows)]
    return np.array([np.nan if x is None else float(x) for x in v], dtype=float)


def _numeric_dispersions(spec: CampaignSpec, rows: dict) -> list[str]:
    out = []
    for c in dispersion_columns(spec):
        if c == "failures":
            continue
        a = _column(rows, c)
        if np.isfinite(a).sum() >= 3 and np.nanstd(a) > 0:
            out.append(c)
    return out


def spearman(x: np.ndarray, y: np.ndarray) -> float | None:
    """Spearman's rank correlation of the pairs where both are finite (None if < 3 or
    constant). Ties take their mean rank."""
    from scipy.stats import rankdata

    ok = np.isfinite(x) & np.isfinite(y)
    if ok.sum() < 3:
        return None
    rx, ry = rankdata(x[ok]), rankdata(y[ok])
    if rx.std() == 0 or ry.std() == 0:
        return None
    return float(np.corrcoef(rx, ry)[0, 1])


def sensitivity(spec: CampaignSpec, rows: dict, metrics) -> dict[str, dict[str, float | None]]:
    """metric -> dispersed column -> Spearman rho."""
    cols = _numeric_dispersions(spec, rows)
    return {m: {c: spearman(_column(rows, c), _column(rows, m)) for c in cols} for m in metrics}


def plot_campaign(spec: CampaignSpec, rows: dict, out_dir: str | Path) -> list[Path]:
    """Write the campaign figures into out_dir; their paths."""

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths: list[Path] = []
    req = {r.metric: r for r in spec.requirements if r.metric is not None}
    metrics = list(dict.fromkeys([*req, *PLOTTED]))
    metrics = [m for m in metrics if np.isfinite(_column(rows, m)).any()]
    disp = _numeric_dispersions(spec, rows)
    for m in metrics:
        v = _column(rows, m)
        v = v[np.isfinite(v)]
        fig, axes = new_figure(1, 2, size=(10.0, 4.0))
        a1, a2 = axes[0]
        a1.hist(v, bins=max(5, min(40, int(math.sqrt(v.size)) + 1)), color="C0", alpha=0.8)
        a1.set_xlabel(m)
        a1.set_ylabel("runs")
        xs = np.sort(v)
        a2.step(xs, np.arange(1, xs.size + 1) / xs.size, where="post", color="C0")
        a2.set_xlabel(m)
        a2.set_ylabel("share of runs <= value")
        a2.set_ylim(0, 1.02)
        if m in req:
            r = req[m]
            for ax in (a1, a2):
                ax.axvline(r.max, color="C3", ls="--", label=f"requirement: <= {r.max:g}")
            a2.axhline(r.quantile, color="C3", ls=":", label=f"in {100 * r.quantile:g} % of runs")
            a2.legend(loc="lower right", fontsize=8)
        fig.suptitle(f"{spec.name}: {m} over {v.size} runs ({spec.controller})")
        paths.append(save_figure(fig, out / f"cdf_{m}.png"))
        if disp:
            n = len(disp)
            ncol = min(4, n)
            nrow = math.ceil(n / ncol)
            fig, axes = new_figure(nrow, ncol, size=(3.2 * ncol, 2.8 * nrow))
            axes = np.atleast_2d(axes)
            y = _column(rows, m)
            for k, c in enumerate(disp):
                ax = axes[k // ncol][k % ncol]
                ax.scatter(_column(rows, c), y, s=8, alpha=0.7)
                ax.set_xlabel(c, fontsize=8)
                ax.set_ylabel(m, fontsize=8)
                if m in req:
                    ax.axhline(req[m].max, color="C3", ls="--", lw=0.8)
            for k in range(n, nrow * ncol):
                axes[k // ncol][k % ncol].set_visible(False)
            fig.suptitle(f"{spec.name}: {m} against each dispersed value")
            paths.append(save_figure(fig, out / f"scatter_{m}.png"))
    if disp and metrics:
        sens = sensitivity(spec, rows, metrics)
        write_json(out / "sensitivity.json", sens)
        paths.append(out / "sensitivity.json")
        R = np.array(
            [[np.nan if sens[m][c] is None else sens[m][c] for c in disp] for m in metrics]
        )
        fig, ax = new_figure(size=(1.2 + 0.9 * len(disp), 1.5 + 0.5 * len(metrics)))
        im = ax.imshow(R, cmap="RdBu_r", vmin=-1, vmax=1, aspect="auto")
        ax.set_xticks(range(len(disp)), disp, rotation=45, ha="right", fontsize=8)
        ax.set_yticks(range(len(metrics)), metrics, fontsize=8)
        for (i, j), r in np.ndenumerate(R):
            if np.isfinite(r):
                ax.text(j, i, f"{r:+.2f}", ha="center", va="center", fontsize=7)
        fig.colorbar(im, ax=ax, label="Spearman rank correlation")
        ax.set_title(f"{spec.name}: which dispersions drive which metric")
        paths.append(save_figure(fig, out / "sensitivity.png"))
    paths += plot_index_requirements(spec, rows, out)
    return paths


def plot_index_requirements(spec: CampaignSpec, rows: dict, out: Path) -> list[Path]:
    """One figure per pointing-index requirement (index_<axis>_<index>[_<D>].png): the CDF of
    every run's samples pooled (the mixed interpretation) beside each run's own quantile
    (temporal), the value under each interpretation at the level, and the bound."""

    runs = [rows[i] for i in sorted(rows)]
    paths: list[Path] = []
    for q in spec.requirements:
        if q.index is None:
            continue
        axis, index, w = q.series
        col = sample_column(axis, index, w)
        per_run = [np.asarray(r.get(col) or [], dtype=float) for r in runs]
        pooled = np.sort(np.concatenate([v for v in per_run if v.size] or [np.zeros(0)]))
        if not pooled.size:
            continue
        name = f"{axis} {index}" + ("" if w is None else f"({w:g} s)")
        fig, axes = new_figure(1, 2, size=(11.0, 4.2))
        a1, a2 = list(np.ravel(axes))
        a1.step(pooled, np.arange(1, pooled.size + 1) / pooled.size, where="post",
                label=f"all samples pooled ({len(per_run)} runs)")  # fmt: skip
        own = np.sort([np.quantile(v, q.level) for v in per_run if v.size])
        a1.step(own, np.arange(1, own.size + 1) / own.size, where="post",
                label=f"each run's {100 * q.level:.4g} % quantile")  # fmt: skip
        a1.axhline(q.level, color="k", ls=":", lw=0.8)
        for interp, ls in (("mixed", "--"), ("ensemble", "-."), ("temporal", ":")):
            v = index_value(runs, col, q.level, interp)
            if v is not None:
                a1.axvline(v, color="C3", ls=ls, label=f"{interp}: {v:.3g} arcsec")
        a1.axvline(q.max_arcsec, color="k", lw=1.5, label=f"requirement {q.max_arcsec:g} arcsec")
        a1.set_xlabel(f"{name} [arcsec]")
        a1.set_ylabel("share <= value")
        a1.legend(fontsize=7, loc="lower right")
        a2.hist(pooled, bins=60, color="C0", alpha=0.8)
        a2.axvline(q.max_arcsec, color="k", lw=1.5)
        a2.set_xlabel(f"{name} samples [arcsec]")
        a2.set_ylabel("samples")
        fig.suptitle(f"{spec.name}: {name} at {100 * q.level:.4g} % ({q.interpretation})")
        stem = f"index_{axis}_{index}" + ("" if w is None else f"_{w:g}")
        paths.append(save_figure(fig, out / f"{stem}.png"))
    return paths


def plot_budget(res, path: str | Path) -> list[Path]:
    """budget.png: each source's contribution to the LOS APE, RPE(10 s) and knowledge RMS
    (bars, arcsec), the total and the root-sum-square of the contributions (lines)."""

    keys = ["los APE_arcsec", "los RPE_arcsec(10)", "los knowledge_rms_arcsec", "roll rms_arcsec"]
    fig, axes = new_figure(1, len(keys), size=(4.2 * len(keys), 4.6))
    axes = list(np.ravel(axes))
    order = [s for s, _ in res.ranking(keys[0])] or list(res.contributions)
    order += [s for s in res.contributions if s not in order]
    y = np.arange(len(order))
    for ax, k in zip(axes, keys, strict=True):
        v = [res.contributions[s].get(k) or 0.0 for s in order]
        ax.barh(y, v, color="C0")
        ax.set_yticks(y)
        ax.set_yticklabels(order if ax is axes[0] else [""] * len(order), fontsize=8)
        ax.invert_yaxis()
        if res.total.get(k) is not None:
            ax.axvline(res.total[k], color="C3", ls="--", label=f"total {res.total[k]:.3g}")
        if res.rss.get(k) is not None:
            ax.axvline(res.rss[k], color="k", ls=":", label=f"RSS {res.rss[k]:.3g}")
        ax.set_xlabel(f"{k} contribution [arcsec]", fontsize=9)
        ax.legend(fontsize=8, loc="lower right")
    fig.suptitle(
        f"error budget: {res.scenario} / {res.controller}, {len(res.seeds)} seed(s), "
        f"{res.duration_s:g} s, indices at {100 * res.level:.4g} %"
    )
    return [save_figure(fig, Path(path))]
