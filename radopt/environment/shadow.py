"""The Earth's shadow: the share of the Sun's disc a spacecraft sees (1 lit, 0 in umbra).

Conical with penumbra after Montenbruck & Gill, *Satellite Orbits* (2000), section 3.4.2:
a = asin(R_sun / |s - r|) and b = asin(R_E / |r|) the apparent radii of the Sun and the Earth,
c = the angle between them; the Sun is whole for c >= a + b, hidden for c <= b - a, and in
between the lit share is 1 - A / (pi a^2) with A the overlap of two discs of radii a, b at
distance c. Cylindrical: in shadow where r . s_hat < 0 and the distance from the Sun line is
under R_E (no penumbra). The Earth is a sphere of its equatorial radius (oblateness and the
atmosphere's refraction are left out: docs/environment.md).
"""

from __future__ import annotations

import numpy as np

from radopt.environment.ephemeris import R_SUN_M
from radopt.environment.frames import WGS84_A_M

SHADOW_MODELS = ("conical", "cylindrical", "none")


def lit_fraction(r_m, sun_m, model: str = "conical", earth_radius_m: float = WGS84_A_M):
    """Share (0..1) of the Sun's disc seen from positions r_m (..., 3), the Sun at sun_m
    (..., 3), both geocentric ECI in m."""
    r = np.asarray(r_m, dtype=float)
    s = np.asarray(sun_m, dtype=float)
    if model == "none":
        return np.ones(r.shape[:-1])
    if model == "cylindrical":
        s_hat = s / np.linalg.norm(s, axis=-1, keepdims=True)
        along = np.sum(r * s_hat, axis=-1)
        perp = np.linalg.norm(r - along[..., None] * s_hat, axis=-1)
        return np.where((along < 0.0) & (perp < earth_radius_m), 0.0, 1.0)
    if model != "conical":
        raise ValueError(f"shadow model must be one of {SHADOW_MODELS}, got {model!r}")
    d = s - r
    rn = np.linalg.norm(r, axis=-1)
    dn = np.linalg.norm(d, axis=-1)
    a = np.arcsin(np.clip(R_SUN_M / dn, -1.0, 1.0))
    b = np.arcsin(np.clip(earth_radius_m / rn, -1.0, 1.0))
    c = np.arccos(np.clip(np.sum(-r * d, axis=-1) / (rn * dn), -1.0, 1.0))
    with np.errstate(invalid="ignore", divide="ignore"):
        x = (c**2 + a**2 - b**2) / (2.0 * c)
        y = np.sqrt(np.maximum(a**2 - x**2, 0.0))
        overlap = (
            a**2 * np.arccos(np.clip(x / a, -1.0, 1.0))
            + b**2 * np.arccos(np.clip((c - x) / b, -1.0, 1.0))
            - c * y
        )
        partial = 1.0 - overlap / (np.pi * a**2)
    return np.where(c >= a + b, 1.0, np.where(c <= b - a, 0.0, np.clip(partial, 0.0, 1.0)))


def eclipse_intervals(t_s, lit, threshold: float = 0.5) -> list[list[float]]:
    """[[entry, exit], ...] s: where lit falls below threshold and rises again (times
    interpolated linearly between samples; an eclipse open at either end of the run starts
    or ends there)."""
    t = np.asarray(t_s, dtype=float)
    f = np.asarray(lit, dtype=float) - threshold
    dark = f < 0
    out: list[list[float]] = []
    start = float(t[0]) if dark[0] else None
    for k in range(1, len(t)):
        if dark[k] != dark[k - 1]:
            tc = float(t[k - 1] + (t[k] - t[k - 1]) * f[k - 1] / (f[k - 1] - f[k]))
            if dark[k]:
                start = tc
            else:
                out.append([start, tc])
                start = None
    if start is not None:
        out.append([start, float(t[-1])])
    return out
