"""The controllers' settings: [nmpc], [pd] and [torque] of a scenario file, declared once.

Each field is a `radopt.settings.setting`: its default, TOML key, range, unit and meaning in
one place; the loader (radopt.mpc.scenario), docs/keys.md, the campaign's dispersible keys
and the checks of a settings object built in code all come from it.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Any, ClassVar

from radopt.config import Key
from radopt.errors import InputError
from radopt.settings import Settings, is_number, optional_number, setting
from radopt.units import ARCSEC_RAD

DEFAULT_MODEL_DT_S = 1.0
"""The MPCs' model interval unless set: 1 s (as a whole multiple of the control interval), so
a faster control rate keeps the same horizon in seconds."""
DEFAULT_HORIZON_S = 10.0
"""The NMPC's horizon unless set: 10 s."""
_MODEL_DT_DOC = "1 s, as the nearest whole multiple of problem.dt_s"


def default_model_dt_s(dt_s: float) -> float:
    """DEFAULT_MODEL_DT_S as the nearest whole multiple (at least one) of dt_s, s."""
    return max(1, round(DEFAULT_MODEL_DT_S / dt_s)) * dt_s


def _spacecraft_limit(meaning: str, unit: str, hi: float) -> Any:
    """A limit the NMPC takes from [limits] (None: the spacecraft's), set by code only."""
    return optional_number(
        f"{meaning} (None: the spacecraft's)",
        unit,
        lo=0.0,
        hi=hi,
        lo_open=True,
        toml=None,
    )


@dataclass(frozen=True)
class NmpcSettings(Settings):
    """Horizon, weights and limits of the full NMPC ([nmpc]; SI).

    The limits (dT_max_K, power_max_W, current_max_A; None: the spacecraft's, see
    for_spacecraft) and the Knudsen band come from [limits]; dT_uncertainty_K from the
    sensing (radopt.mpc.scenario.dT_knowledge_K).
    """

    TABLE: ClassVar[str] = "nmpc"
    EXTRA_KEYS: ClassVar[dict[str, Key]] = {
        "horizon_s": Key(
            "number",
            "prediction horizon as a time: a whole number of dt_s (instead of horizon)",
            "s",
            0.0,
            1e5,
            DEFAULT_HORIZON_S,
            lo_open=True,
        ),
    }

    horizon: int = setting(
        10,
        "prediction horizon in model intervals (instead of horizon_s)",
        "intervals",
        lo=2,
        hi=200,
        doc_default="horizon_s / dt_s",
        ceiling=True,
    )
    codegen: bool = setting(
        True,
        "compile the full NMPC's stage function to C (cached on disk; the CasADi virtual "
        "machine if false or if no C compiler is found)",
    )
    dt_s: float = setting(
        DEFAULT_MODEL_DT_S,
        "model interval: a whole multiple of problem.dt_s",
        "s",
        lo=1e-3,
        hi=100.0,
        doc_default=_MODEL_DT_DOC,
        dispersible=False,  # a whole multiple of problem.dt_s: not a continuous draw
    )
    substeps: int = setting(1, "RK4 steps per model interval", "", lo=1, hi=20, ceiling=True)
    # the attitude and rate errors that cost one unit: match them to what the sensing
    # resolves (1 arcsec and 2e-7 rad/s suit the truth; a star tracker wants ~10x more)
    theta_scale_rad: float = setting(
        ARCSEC_RAD,
        "attitude error that costs one unit",
        "arcsec",
        lo=0.0,
        hi=3600.0,
        lo_open=True,
        toml="theta_scale_arcsec",
        to_si=ARCSEC_RAD,
    )
    rate_scale_radps: float = setting(
        2e-7, "rate error that costs one unit", "rad/s", lo=0.0, hi=1.0, lo_open=True
    )
    w_attitude: float = setting(1.0, "attitude weight", "1", lo=0.0, hi=1e9)
    w_rate: float = setting(0.01, "rate weight", "1", lo=0.0, hi=1e9)
    w_current: float = setting(1e-3, "current weight", "1", lo=0.0, hi=1e9)
    w_current_rate: float = setting(1e-2, "current-rate weight", "1", lo=0.0, hi=1e9)
    w_transverse: float = setting(
        30.0,
        "in a spin, the weight of the rate error across the spin axis over the one along it "
        "(its integral is the spin axis's wander)",
        "1",
        lo=1.0,
        hi=1e6,
    )
    rate_cap_radps: float = setting(
        1.5e-3,
        "rate error beyond which a hold or slew pays w_rate_cap (a short horizon never "
        "outruns the thermal lag)",
        "rad/s",
        lo=0.0,
        hi=1.0,
        lo_open=True,
    )
    w_rate_cap: float = setting(1e3, "weight of the rate beyond rate_cap_radps", "1", lo=0, hi=1e9)
    margin: float = setting(
        0.005, "share of each limit kept in reserve (dT, power, Knudsen band)", "1", lo=0, hi=0.2
    )
    observer_beta: float = setting(
        0.05,
        "gain of the residual-torque observer, a fraction per second (1 - (1 - beta)^dt "
        "per sample)",
        "1",
        lo=0.0,
        hi=1.0,
        lo_open=True,
    )
    current_scale_A: float = setting(
        0.01, "current that costs one unit", "A", lo=0.0, hi=100.0, lo_open=True, toml=None
    )
    dT_max_K: float | None = _spacecraft_limit("dT limit", "K", 1e3)
    power_max_W: float | None = _spacecraft_limit("total TED power limit", "W", 1e6)
    current_max_A: float | None = _spacecraft_limit("TED current limit", "A", 1e3)
    knudsen: tuple[float, float] = setting(
        (1e-3, 10.0), "Knudsen band (low, high)", "1", lo=0.0, hi=1e6, lo_open=True, toml=None
    )
    dT_uncertainty_K: float = setting(
        0.0,
        "how far the dT the NMPC sees may be from the truth (its dT bound is tightened by it)",
        "K",
        lo=0.0,
        hi=1e3,
        toml=None,
    )

    def check(self) -> None:
        lo, hi = self.knudsen
        if is_number(lo) and is_number(hi) and not lo < hi:
            raise InputError(f"NmpcSettings.knudsen: need low < high, got {[lo, hi]}")

    def check_dT_allowance(self) -> None:
        """The dT bound tightened by what the thermistors miss must leave room to act: an
        InputError naming the keys that set it, for the controllers that use it (a loaded
        scenario flies the torque-level controllers whatever its thermistors)."""
        dT, unc = self.dT_max_K, self.dT_uncertainty_K
        if is_number(dT) and is_number(unc) and not unc < 0.5 * dT:
            raise InputError(
                f"the NMPC's dT bound, limits.dT_max_K = {dT:g} K less the thermistors' "
                f"allowance 4 sqrt(2) sensors.thermistors.sigma_K + quantisation_K = "
                f"{unc:.4g} K, leaves under half the limit: use better thermistors or a "
                "torque-level controller"
            )

    def for_spacecraft(self, sc: Any) -> NmpcSettings:
        """Copy with the limits left None taken from the spacecraft ([limits], TED rating)."""
        return replace(
            self,
            dT_max_K=sc.limits.dT_max_K if self.dT_max_K is None else self.dT_max_K,
            power_max_W=sc.limits.power_max_W if self.power_max_W is None else self.power_max_W,
            current_max_A=sc.current_max_A if self.current_max_A is None else self.current_max_A,
        )


@dataclass(frozen=True)
class PdSettings(Settings):
    """Gains of the PD controller ([pd])."""

    TABLE: ClassVar[str] = "pd"

    wn_radps: float = setting(0.15, "PD natural frequency", "rad/s", lo=0.0, hi=10.0, lo_open=True)
    zeta: float = setting(0.9, "PD damping ratio", "1", lo=0.0, hi=10.0, lo_open=True)


@dataclass(frozen=True)
class TorqueSettings(Settings):
    """Horizon and weights of the torque-level MPC ([torque])."""

    TABLE: ClassVar[str] = "torque"

    horizon: int = setting(20, "torque-MPC horizon", "steps", lo=2, hi=1000, ceiling=True)
    model_dt_s: float = setting(
        DEFAULT_MODEL_DT_S,
        "prediction interval of the torque MPC (its horizon is horizon x dt_s)",
        "s",
        lo=1e-3,
        hi=100.0,
        doc_default=_MODEL_DT_DOC,
        toml="dt_s",
        dispersible=False,  # a whole multiple of problem.dt_s: not a continuous draw
    )
    lag_s: float = setting(1.5, "modelled response of the inner dT loop", "s", lo=1e-3, hi=1000.0)
    w_tau: float = setting(1e3, "torque-rate weight", "1", lo=0.0, hi=1e12)
