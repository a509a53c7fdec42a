"""The random draws of a campaign: one seed tree, one stream per run and dispersion.

Run i of a campaign with root seed s draws dispersion j from
``SeedSequence(s, spawn_key=(i, 1, j))`` and its sensor-noise seed (the scenario's
``problem.seed``) from ``SeedSequence(s, spawn_key=(i, 0))``. A run's draws therefore depend
only on (s, i, j): not on the number of runs, the number of workers, the order runs finish in,
or dispersions added after j.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from radopt.campaign.keys import INITIAL_ERRORS, key_components
from radopt.campaign.spec import CampaignSpec, Dispersion, thaw


def run_seed(spec: CampaignSpec, run_id: int) -> int:
    """The scenario seed (sensor noise, estimator start) of run run_id: a uint32."""
    ss = np.random.SeedSequence(spec.seed, spawn_key=(int(run_id), 0))
    return int(ss.generate_state(1, np.uint32)[0])


def stream(spec: CampaignSpec, run_id: int, j: int) -> np.random.Generator:
    """The random stream of dispersion j in run run_id."""
    return np.random.default_rng(np.random.SeedSequence(spec.seed, spawn_key=(int(run_id), 1, j)))


def truncnormal_from_uniform(
    mean: float, sigma: float, low: float, high: float, u: np.ndarray
) -> np.ndarray:
    """N(mean, sigma) restricted to [low, high] at the uniforms u in [0, 1) (inverse CDF).

    Exact in either tail: the CDF is taken on the log scale (log_ndtr, inverted by
    ndtri_exp) on the side of the mean the bounds lie beyond, so a window 10 or 40 sigma out
    keeps its shape (the plain CDF rounds to 1 there and every draw fell on a bound).
    """
    from scipy.special import log_ndtr, ndtri_exp

    za, zb = (low - mean) / sigma, (high - mean) / sigma
    flip = za > 0  # both bounds above the mean: draw -z from the lower tail
    lo_z, hi_z = (-zb, -za) if flip else (za, zb)
    la, lb = log_ndtr(lo_z), log_ndtr(hi_z)
    with np.errstate(divide="ignore"):  # u = 0 at a bound whose CDF underflows: -inf
        log_p = lb + np.log(u + (1.0 - u) * np.exp(la - lb))
    z = ndtri_exp(log_p)
    x = mean + sigma * (-z if flip else z)
    return np.clip(x, low, high)  # clip: rounding at the bounds only


def sample(d: Dispersion, rng: np.random.Generator, size: int | None = None) -> Any:
    """Values of one dispersion's distribution (size None: one value).

    normal N(mean, sigma); uniform U[low, high); truncnormal: N(mean, sigma) restricted to
    [low, high] (inverse CDF); lognormal: exp(N(mu, s)) with mu, s set so that the value has
    the given mean and standard deviation (s^2 = ln(1 + sigma^2/mean^2),
    mu = ln(mean) - s^2/2); choice: one of values (weights relative).
    """
    n = 1 if size is None else size
    if d.dist == "normal":
        out = d.mean + d.sigma * rng.standard_normal(n)
    elif d.dist == "uniform":
        out = rng.uniform(d.low, d.high, n)
    elif d.dist == "truncnormal":
        out = truncnormal_from_uniform(d.mean, d.sigma, d.low, d.high, rng.uniform(size=n))
    elif d.dist == "lognormal":
        s2 = np.log1p((d.sigma / d.mean) ** 2)
        out = np.exp(np.log(d.mean) - s2 / 2 + np.sqrt(s2) * rng.standard_normal(n))
    else:
        p = None
        if d.weights is not None:
            w = np.asarray(d.weights, float)
            p = w / w.sum()
        idx = rng.choice(len(d.values), size=n, p=p)
        picks = [thaw(d.values[int(i)]) for i in idx]
        return picks[0] if size is None else picks
    return float(out[0]) if size is None else out


def random_axis(rng: np.random.Generator) -> np.ndarray:
    """A direction uniform on the unit sphere."""
    while True:
        v = rng.standard_normal(3)
        n = float(np.linalg.norm(v))
        if n > 1e-9:
            return v / n


def draw_value(d: Dispersion, rng: np.random.Generator, n_components: int | None) -> Any:
    """The value dispersion d sets in one run: a number, a list of n_components numbers
    (vector keys; one draw per component, or one for all), or a choice's value; for the
    initial-state errors, (magnitude, unit axis)."""
    if d.key in INITIAL_ERRORS:
        mag = sample(d, rng)
        return {"magnitude": float(mag), "axis": random_axis(rng).tolist()}
    if d.dist == "choice" or n_components is None:
        return sample(d, rng)
    if d.per_component:
        return [float(v) for v in sample(d, rng, n_components)]
    return [float(sample(d, rng))] * n_components


def draw_run(spec: CampaignSpec, run_id: int) -> dict[str, Any]:
    """Every dispersion's value in run run_id, by key."""
    return {
        d.key: draw_value(d, stream(spec, run_id, j), key_components(d.key))
        for j, d in enumerate(spec.dispersions)
    }
