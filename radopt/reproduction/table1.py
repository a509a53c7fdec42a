"""Paper Table 1 side by side with what the force model gives.

Paper values (Table 1): He sigma 260 pm, 13.52 Pa, 389.1 nm, alpha 0.51, dT 0.024 K;
Ar 348 pm, 7.56 Pa, 217.2 nm, 0.83, 0.051 K; N2 364 pm, 6.87 Pa, 198.5 nm, 0.79, 0.055 K.
Design force (paper §5): 2.1e-8 N m over a 5 cm arm = 4.2e-7 N from one actuator of 4 pairs.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from radopt.physics import _backend as bk
from radopt.physics.constants import BOLTZMANN_J_PER_K
from radopt.physics.design import PairDesign
from radopt.physics.gas import GAS_NAMES, get_gas
from radopt.physics.mean_free_path import mean_free_path_m, pressure_for_mean_free_path_Pa

PAPER_LAMBDA_COLUMN_M = {"He": 389.1e-9, "Ar": 217.2e-9, "N2": 198.5e-9}
PAPER_DT_K = {"He": 0.024, "Ar": 0.051, "N2": 0.055}
DESIGN_TORQUE_NM = 2.1e-8
DESIGN_ARM_M = 0.05
PAIRS_PER_ACTUATOR = 4
STANDARD_T_K = 273.0
STANDARD_P_PA = 101_325.0
REPRODUCED_TOLERANCE = 0.01
"""A column is REPRODUCED when every gas is within this relative difference of the paper (1 %;
at the paper's 293.15 K the pressures are within 0.50 %, at 250 K they are 15.1 % off)."""


@dataclass(frozen=True)
class Table1Row:
    """One gas of Table 1: paper value beside reproduction (SI units)."""

    gas: str
    diameter_m: float
    alpha: float
    paper_pressure_Pa: float
    pressure_for_lambda_1mm_Pa: float
    pressure_rel_diff: float
    mean_free_path_at_paper_pressure_m: float
    paper_lambda_column_m: float
    lambda_column_reconstructed_m: float
    lambda_column_rel_diff: float
    knudsen_at_paper_pressure: float
    normal_force_per_K_per_pair_N: float
    shear_force_per_K_per_pair_N: float
    force_per_K_per_pair_N: float
    dT_for_design_force_K: float
    paper_dT_K: float
    paper_dT_implied_actuator_force_N: float


@dataclass(frozen=True)
class Table1Reproduction:
    """Table 1 reproduced at one gas temperature, with notes on what cannot be reproduced."""

    temperature_K: float
    design_force_N: float
    pairs_per_actuator: int
    rows: tuple[Table1Row, ...]
    notes: tuple[str, ...] = field(default_factory=tuple)

    @property
    def worst_pressure_rel_diff(self) -> float:
        """Largest |relative difference| of the pressure column from the paper's."""
        return max(abs(r.pressure_rel_diff) for r in self.rows)

    @property
    def pressure_reproduced(self) -> bool:
        """Pressure column within REPRODUCED_TOLERANCE of the paper for every gas."""
        return self.worst_pressure_rel_diff <= REPRODUCED_TOLERANCE

    def to_dict(self) -> dict:
        """JSON-ready dictionary (keys are a public interface)."""
        d = asdict(self)
        d["rows"] = [asdict(r) for r in self.rows]
        d["notes"] = list(self.notes)
        d["reproduced_tolerance"] = REPRODUCED_TOLERANCE
        d["pressure_column_reproduced"] = self.pressure_reproduced
        d["worst_pressure_rel_diff"] = self.worst_pressure_rel_diff
        return d


def _lambda_column_reconstruction_m(diameter_m: float) -> float:
    """kT/(sqrt(2) d^2 p) at 273 K and 1 atm: eq. (7) read with sigma = d^2, no pi."""
    return BOLTZMANN_J_PER_K * STANDARD_T_K / (2**0.5 * diameter_m**2 * STANDARD_P_PA)


def reproduce_table1(temperature_K: float = 293.15) -> Table1Reproduction:
    """Recompute Table 1 with the paper preset at gas temperature temperature_K (K)."""
    bk.require_positive("temperature_K", temperature_K)
    design_force = DESIGN_TORQUE_NM / DESIGN_ARM_M
    rows = []
    for name in GAS_NAMES:
        gas = get_gas(name, "paper")
        p_paper = float(gas.paper_pressure_Pa)
        p_1mm = pressure_for_mean_free_path_Pa(gas, temperature_K, 1e-3)
        pair = PairDesign(gas, p_paper, T_gas_K=temperature_K)
        f_per_K = pair.force_per_K_N
        lam_rec = _lambda_column_reconstruction_m(gas.diameter_ref_m)
        rows.append(
            Table1Row(
                gas=name,
                diameter_m=gas.diameter_ref_m,
                alpha=gas.alpha,
                paper_pressure_Pa=p_paper,
                pressure_for_lambda_1mm_Pa=p_1mm,
                pressure_rel_diff=(p_1mm - p_paper) / p_paper,
                mean_free_path_at_paper_pressure_m=mean_free_path_m(gas, temperature_K, p_paper),
                paper_lambda_column_m=PAPER_LAMBDA_COLUMN_M[name],
                lambda_column_reconstructed_m=lam_rec,
                lambda_column_rel_diff=(lam_rec - PAPER_LAMBDA_COLUMN_M[name])
                / PAPER_LAMBDA_COLUMN_M[name],
                knudsen_at_paper_pressure=pair.knudsen,
                normal_force_per_K_per_pair_N=pair.normal_force_N(1.0),
                shear_force_per_K_per_pair_N=pair.shear_force_N(1.0),
                force_per_K_per_pair_N=f_per_K,
                dT_for_design_force_K=design_force / (PAIRS_PER_ACTUATOR * f_per_K),
                paper_dT_K=PAPER_DT_K[name],
                paper_dT_implied_actuator_force_N=PAIRS_PER_ACTUATOR * f_per_K * PAPER_DT_K[name],
            )
        )
    rows_t = tuple(rows)
    return Table1Reproduction(
        temperature_K=float(temperature_K),
        design_force_N=design_force,
        pairs_per_actuator=PAIRS_PER_ACTUATOR,
        rows=rows_t,
        notes=tuple(_notes(rows_t, temperature_K, design_force)),
    )


def _notes(rows: tuple[Table1Row, ...], T: float, design_force: float) -> list[str]:
    worst_p = max(abs(r.pressure_rel_diff) for r in rows)
    worst_lam = max(abs(r.lambda_column_rel_diff) for r in rows)
    implied = [r.paper_dT_implied_actuator_force_N for r in rows]
    mean_implied = sum(implied) / len(implied)
    fmt = ", ".join
    return [
        "Mean free path uses the hard-sphere form k*T/(sqrt(2)*pi*d_m**2*p). The paper's "
        "eq. (7) prints k*T/(sqrt(2)*P_gas*sigma), correct only if sigma is the collision "
        "cross-section pi*d_m**2; Table 1 calls sigma a diameter, so the diameter form is used.",
        (
            "Pressure column REPRODUCED"
            if worst_p <= REPRODUCED_TOLERANCE
            else "Pressure column NOT REPRODUCED at this temperature"
        )
        + f": the pressures giving lambda = 1 mm at T = {T:g} K are "
        + fmt(f"{r.gas} {r.pressure_for_lambda_1mm_Pa:.3f} Pa" for r in rows)
        + f" against the paper's 13.52, 7.56, 6.87 Pa (worst {100 * worst_p:.2f} %, "
        + ("within" if worst_p <= REPRODUCED_TOLERANCE else "beyond")
        + f" the {100 * REPRODUCED_TOLERANCE:g} % threshold"
        + (
            ""
            if worst_p <= REPRODUCED_TOLERANCE
            else "; the paper's pressures are those of T = 293 K"
        )
        + ").",
        "Lambda column NOT REPRODUCED as a mean free path: at the listed pressures lambda is "
        + fmt(f"{r.gas} {1e3 * r.mean_free_path_at_paper_pressure_m:.4f} mm" for r in rows)
        + ", not hundreds of nanometres. Its ratios follow 1/d_m**2, and it matches "
        "k*T/(sqrt(2)*d_m**2*p) at T = 273 K, p = 101325 Pa (eq. 7 read with sigma = d_m**2, "
        "no pi, at standard conditions): "
        + fmt(f"{r.gas} {1e9 * r.lambda_column_reconstructed_m:.1f} nm" for r in rows)
        + f" (worst {100 * worst_lam:.2f} %). It is not used anywhere in the model.",
        f"Design force: 2.1e-8 N m over a 5 cm arm = {design_force:.3g} N from one actuator "
        f"of {PAIRS_PER_ACTUATOR} pairs (paper §5). With the paper's vane "
        "(l = 13 cm, w = 3 cm, d = 1 mm, x = beta = 0.5) at the paper's pressures this needs dT = "
        + fmt(f"{r.gas} {r.dT_for_design_force_K:.4f} K" for r in rows)
        + ".",
        "dT column NOT REPRODUCED from the stated force: the paper's dT (0.024, 0.051, 0.055 K) "
        f"times {PAIRS_PER_ACTUATOR} pairs times the force per kelvin gives "
        + fmt(f"{r.gas} {r.paper_dT_implied_actuator_force_N:.3g} N" for r in rows)
        + f", about {mean_implied:.2g} N ({mean_implied / design_force:.2f}x the "
        f"{design_force:.2g} N the text states). The paper's column corresponds to a force of "
        "about 1e-6 N, e.g. the 2.1e-8 N m torque over a ~2.1 cm arm, or to "
        f"{PAIRS_PER_ACTUATOR * design_force / mean_implied:.1f} pairs instead of "
        f"{PAIRS_PER_ACTUATOR}; the paper does not say which.",
        "Eq. (6) equals eqs. (1)+(2) only at Kn = 1: eqs. (1)+(2) give "
        "phi*dT*P*[(2-alpha)*Kn + alpha/(2*Kn)], eq. (6) prints phi*dT*P*[2 + alpha*(1/(2*Kn)-1)].",
    ]
