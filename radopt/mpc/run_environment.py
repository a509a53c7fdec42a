"""The environment a closed-loop run flew through: summary.json's "environment" block and
environment.png (orbit geometry, each disturbance torque, sink temperature and Knudsen)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from radopt.dynamics.disturbances import box_facets
from radopt.dynamics.orbit_disturbances import TORQUE_SOURCES
from radopt.dynamics.params import FACES
from radopt.dynamics.quaternion import rotation_matrix_body_to_inertial
from radopt.environment.housing import HousingModel
from radopt.environment.shadow import eclipse_intervals
from radopt.physics.constants import SOLAR_FLUX_1AU_W_PER_M2


class HousingRun:
    """The faces' housings along a closed loop: the plant's truth, stepped with the true
    attitude, and their thermistors as the flight software reads them (noise of
    [sensors.thermistors] sigma_K; exact on the truth sensing)."""

    def __init__(self, sc, seed_sequence) -> None:
        env = sc.orbit.environment_settings
        normals, _, areas = box_facets(sc.model.sc.dimensions_m)
        self.structure_K = float(sc.plant_params.sink_temperature_K)
        self.model = HousingModel(
            normals,
            areas,
            self.structure_K,
            heat_capacity_J_per_K=env.housing_heat_capacity_J_per_K,
            absorptivity=env.housing_absorptivity,
            emissivity=env.housing_emissivity,
            conductance_W_per_K=env.housing_conductance_W_per_K,
            solar_W_per_m2=SOLAR_FLUX_1AU_W_PER_M2,
            earth_ir_W_per_m2=env.earth_ir_W_per_m2,
            albedo=env.albedo,
        )
        self.tl = sc.orbit.timeline
        self.sigma_K = 0.0 if sc.estimator.type == "truth" else sc.sensors.thermistors.sigma_K
        self.rng = np.random.default_rng(seed_sequence)
        q0 = sc.model.layout.quaternion(sc.x0)
        self.T_K = self.model.equilibrium_K(self._absorbed(q0, 0.0))  # settled at the start
        self.history_K = [self.T_K.copy()]

    def _absorbed(self, q, t_s: float) -> np.ndarray:
        tl, k = self.tl, self.tl.index(t_s)
        R = np.asarray(rotation_matrix_body_to_inertial(q), float)
        return self.model.absorbed_W(
            R, tl.sun_I[k], float(tl.lit[k]), float(tl.sun_distance_au[k]), tl.r_m[k]
        )

    def plant_offsets_K(self, sink_K: float) -> np.ndarray:
        """The faces' housings above the plant's sink temperature, K."""
        return self.T_K - sink_K

    def measured_offsets_K(self, sink_K: float) -> np.ndarray:
        """The housings' thermistors above the model's sink temperature, K."""
        return self.T_K + self.sigma_K * self.rng.normal(size=self.T_K.size) - sink_K

    def step(self, q, t_s: float, dt_s: float) -> None:
        """Over [t_s, t_s + dt_s] with the attitude at t_s."""
        self.T_K = self.model.step(self.T_K, self._absorbed(q, t_s), dt_s)
        self.history_K.append(self.T_K.copy())


def make_housing(sc) -> HousingRun | None:
    """The housings of an orbit scenario with [environment] housing = "lumped" (else None)."""
    orbit = getattr(sc, "orbit", None)
    if orbit is None or orbit.environment_settings is None:
        return None
    if orbit.environment_settings.housing != "lumped":
        return None
    return HousingRun(sc, np.random.SeedSequence([sc.seed, 22]))


LIT_TOL = 1e-9
"""A sample sees the whole Sun above 1 - LIT_TOL and none of it below LIT_TOL."""


def _output(ys: dict, source: str, n: int) -> np.ndarray:
    key = f"{source}_torque_Nm"
    return np.asarray(ys[key], float) if key in ys else np.zeros((n, 3))


def environment_report(
    sc, t_s: np.ndarray, ys: dict, X: np.ndarray, housing_K: np.ndarray | None = None
) -> dict | None:
    """The "environment" block (None without an [orbit]): eclipse_fraction (the umbra's share
    of the run's samples), penumbra_fraction, eclipses_s ([[entry, exit], ...] s, the Sun
    partly or wholly hidden), torque_rms_Nm and torque_max_Nm per source (|tau|), the sink
    temperature [min, max] K (every face's housing with housing = "lumped", housing_K (n, 6))
    and the pairs' Knudsen number [min, max] along the run."""
    orbit = getattr(sc, "orbit", None)
    if orbit is None or len(t_s) == 0:
        return None
    tl = orbit.timeline
    k = np.array([tl.index(t) for t in t_s])
    lit = tl.lit[k]
    n = len(t_s)
    rms, peak = {}, {}
    on = {s: bool(getattr(orbit, s)) for s in TORQUE_SOURCES}
    for s in TORQUE_SOURCES:
        mag = np.linalg.norm(_output(ys, s, n), axis=1) if on[s] else np.zeros(n)
        rms[s] = float(np.sqrt(np.mean(mag**2)))
        peak[s] = float(mag.max())
    if housing_K is not None:
        sink = np.asarray(housing_K, float)
    else:
        sink = np.array(
            [sc.plant_params_at(t).sink_temperature_K for t in t_s[:: max(1, n // 200)]]
        )
    kn = np.asarray(ys["knudsen"], float)
    r = np.linalg.norm(tl.r_m[k], axis=1)
    return {
        "orbit": tl.settings.get("orbit"),
        "models": {key: tl.settings.get(key) for key in ("shadow", "atmosphere", "magnetic")},
        "start_utc": tl.start_utc.isoformat().replace("+00:00", "Z"),
        "torques_on": on,
        "eclipse_fraction": float(np.mean(lit < LIT_TOL)),
        "penumbra_fraction": float(np.mean((lit >= LIT_TOL) & (lit <= 1 - LIT_TOL))),
        "eclipses_s": eclipse_intervals(t_s, lit, 1.0 - LIT_TOL),
        "torque_rms_Nm": rms,
        "torque_max_Nm": peak,
        "sink_temperature_K": [float(sink.min()), float(sink.max())],
        "knudsen": [float(kn.min()), float(kn.max())],
        "radius_km": [float(r.min()) / 1e3, float(r.max()) / 1e3] if tl.earth else None,
        "density_kg_per_m3": [
            float(tl.density_kg_per_m3[k].min()),
            float(tl.density_kg_per_m3[k].max()),
        ],
    }


def environment_figure(sc, t_s, ys, X, housing_K=None):
    """Lit share of the Sun and the Sun's angle from the line of sight; each disturbance
    torque; sink temperature and the pairs' Knudsen range, against time (environment.png)."""
    from radopt.plotting.style import new_figure

    orbit = sc.orbit
    tl = orbit.timeline
    k = np.array([tl.index(t) for t in t_s])
    n = len(t_s)
    lay = sc.model.layout
    los_B = np.asarray(sc.pointing.boresight_B or sc.sensors.star_tracker.boresight_B, float)
    ang = np.empty(n)
    for j in range(n):
        R = np.asarray(rotation_matrix_body_to_inertial(lay.quaternion(X[j])), float)
        ang[j] = np.degrees(np.arccos(np.clip(tl.sun_I[k[j]] @ (R @ los_B), -1.0, 1.0)))
    fig, axes = new_figure(3, 1, size=(10, 9))
    axes = list(np.ravel(axes))
    ax = axes[0]
    ax.plot(t_s, tl.lit[k], "k", lw=1.0, label="Sun's disc seen (1 lit, 0 umbra)")
    ax.set_ylabel("lit share")
    ax.set_ylim(-0.05, 1.05)
    ax2 = ax.twinx()
    ax2.plot(t_s, ang, color="tab:orange", lw=0.8)
    ax2.set_ylabel("Sun from line of sight [deg]", color="tab:orange")
    ax.legend(fontsize=8, loc="lower left")
    ax = axes[1]
    for s in TORQUE_SOURCES:
        if getattr(orbit, s):
            mag = np.linalg.norm(_output(ys, s, n), axis=1)
            ax.semilogy(t_s, np.maximum(mag, 1e-16), lw=0.8, label=s.replace("_", " "))
    ax.set_ylabel("|disturbance torque| [N m]")
    ax.legend(fontsize=8)
    ax = axes[2]
    kn = np.asarray(ys["knudsen"], float)
    ax.fill_between(t_s, kn.min(axis=1), kn.max(axis=1), color="tab:blue", alpha=0.3)
    ax.set_ylabel("Knudsen number (all pairs)", color="tab:blue")
    ax.set_xlabel("time [s]")
    ax3 = ax.twinx()
    if housing_K is not None:
        H = np.asarray(housing_K, float)
        for i, face in enumerate(FACES):
            ax3.plot(t_s, H[:, i], lw=0.9, label=f"housing {face}")
        ax3.legend(fontsize=7, ncol=3, loc="upper right")
    else:
        ax3.plot(t_s, [sc.plant_params_at(t).sink_temperature_K for t in t_s], color="tab:red")
    ax3.set_ylabel("sink (housing) temperature [K]", color="tab:red")
    fig.suptitle(f"{sc.name}: environment along the run")
    return fig


def plot_environment(sc, t_s, ys, X, out_dir: str | Path, housing_K=None) -> Path | None:
    """environment.png in out_dir (None without an [orbit])."""
    if getattr(sc, "orbit", None) is None or len(t_s) == 0:
        return None
    from radopt.plotting.style import save_figure

    fig = environment_figure(sc, t_s, ys, X, housing_K)
    return save_figure(fig, Path(out_dir) / "environment.png")
