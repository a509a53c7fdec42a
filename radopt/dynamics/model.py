"""One CasADi model of attitude + vane/TED thermal dynamics + disturbances: f(x, u, p).

State x and controls u: see radopt.dynamics.layout (``model.layout``, ``model.control_layout``)
— quaternion, body rate (rad/s), vane temperatures T_a, T_b (K) of every pair; signed TED
currents (A), one per pair (I_a = +i, I_b = -i) or one per TED.
Parameters p: radopt.dynamics.params.ModelParams as a vector.

Each vane (heat capacity C) obeys radopt.physics.vane_thermal (the one thermal/power model):
  C dT_v/dt = S I T_v + R I^2/2 - K (T_v - T_s)              (TED)
              - G_gas (T_v - T_partner)                        (rarefied gas, Sherman)
              - eps_gap sigma A (T_v^4 - T_partner^4)          (radiation across the gap)
              - eps sigma A (T_v^4 - T_s^4)                    (radiation to the chamber wall)
The chamber is sealed: its number density is fixed by the fill pressure at the nominal sink
temperature, so the gas pressure follows the gas temperature (T_a + T_b)/2, which sets the
mean free path, the Knudsen number and the force (radopt.physics.forces).

The idealised actuator ("ideal") has x = [q, w] and u = body torque (N m), no thermal states.
"""

from __future__ import annotations

import casadi as ca
import numpy as np

from radopt.dynamics.disturbances import (
    aero_force_torque_body,
    gravity_gradient_torque_body,
    magnetic_torque_body,
    srp_force_torque_body,
)
from radopt.dynamics.layout import ControlLayout, StateLayout
from radopt.dynamics.params import FACES, ModelParams, unpack
from radopt.dynamics.quaternion import quat_derivative, rotation_matrix_body_to_inertial
from radopt.errors import InputError
from radopt.physics.forces import pair_force_N
from radopt.physics.gas_conduction import gap_conductance_W_per_K
from radopt.physics.mean_free_path import mean_free_path_hard_sphere_m, mean_free_path_vhs_m
from radopt.physics.vane_thermal import pair_heat_flows
from radopt.spacecraft.geometry import torque_arms
from radopt.spacecraft.model import Spacecraft

ACTUATORS = ("thermal", "ideal")
CONTROLS = ("pair", "ted")


class AttitudeModel:
    """The CasADi model. Build once; f, outputs and their Jacobians are CasADi Functions."""

    def __init__(
        self,
        sc: Spacecraft,
        actuator: str = "thermal",
        controls: str = "pair",
        srp: bool = True,
        aero: bool = False,
        magnetic: bool = False,
    ) -> None:
        """srp, aero, magnetic: whether those torques are in the model at all (their
        parameters then scale them; a term left out keeps the expression graph small)."""
        if actuator not in ACTUATORS:
            raise InputError(f"actuator must be one of {ACTUATORS}, got {actuator!r}")
        if controls not in CONTROLS:
            raise InputError(f"controls must be one of {CONTROLS}, got {controls!r}")
        self.sc, self.actuator, self.controls, self.srp = sc, actuator, controls, srp
        self.aero, self.magnetic = aero, magnetic
        n = sc.n_pairs
        self.n_pairs = n
        self.layout = StateLayout(n, thermal=actuator == "thermal")
        self.control_layout = ControlLayout(n, "torque" if actuator == "ideal" else controls)
        self.nx = self.layout.nx
        self.nu = self.control_layout.nu
        self.np = ModelParams.size()
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        p = ca.SX.sym("p", self.np)
        P = unpack(p)
        q, w = self.layout.quaternion(x), self.layout.rate_radps(x)
        J = ca.reshape(P["inertia_kgm2"], 3, 3).T  # row-major in the vector
        R = rotation_matrix_body_to_inertial(q)
        tau_dist = P["torque_const_Nm"]
        if srp:
            sun_B = ca.mtimes(R.T, P["sun_I"])
            _, tau_srp = srp_force_torque_body(
                sun_B,
                sc.dimensions_m,
                sc.surface.specular,
                sc.surface.diffuse,
                sc.surface.cp_offset_m - sc.com_offset_m,
                P["srp_pressure_N_per_m2"],
            )
        else:
            tau_srp = ca.SX.zeros(3)
        nadir_B = ca.mtimes(R.T, P["nadir_I"])
        tau_gg = gravity_gradient_torque_body(J, nadir_B, P["gravity_gradient_gain_per_s2"])
        y_env: dict[str, ca.SX] = {"gravity_gradient_torque_Nm": tau_gg}
        tau_dist = tau_dist + tau_srp + tau_gg
        if aero:
            _, tau_aero = aero_force_torque_body(
                ca.mtimes(R.T, P["wind_I"]),
                sc.dimensions_m,
                sc.surface.cp_offset_m - sc.com_offset_m,
                P["aero_pressure_N_per_m2"],
            )
            tau_dist = tau_dist + tau_aero
            y_env["aero_torque_Nm"] = tau_aero
        if magnetic:
            tau_mag = magnetic_torque_body(
                P["residual_dipole_Am2"], ca.mtimes(R.T, P["magnetic_field_I_T"])
            )
            tau_dist = tau_dist + tau_mag
            y_env["magnetic_torque_Nm"] = tau_mag
        outs: dict[str, ca.SX] = {}
        if actuator == "ideal":
            tau_act = u
            xdot_th = []
        else:
            tau_act, xdot_th, outs = self._thermal(x, u, P)
        tau = tau_act + tau_dist
        wdot = ca.solve(J, tau - ca.cross(w, ca.mtimes(J, w)))
        xdot = ca.vertcat(quat_derivative(q, w), wdot, *xdot_th)
        self.f = ca.Function("f", [x, u, p], [xdot], ["x", "u", "p"], ["xdot"])
        y = {"torque_Nm": tau_act, "disturbance_torque_Nm": tau_dist, "srp_torque_Nm": tau_srp}
        y.update(y_env)
        y.update(outs)
        self.output_names = tuple(y)
        self.output_sizes = tuple(int(v.numel()) for v in y.values())
        self.outputs = ca.Function(
            "y", [x, u, p], list(y.values()), ["x", "u", "p"], list(y.keys())
        )
        self._x, self._u, self._p, self._xdot = x, u, p, xdot

    # -- thermal actuator -------------------------------------------------------------------
    def _thermal(self, x, u, P):
        sc, lay = self.sc, self.layout
        Ta, Tb = lay.T_a_K(x), lay.T_b_K(x)
        Ia, Ib = self.control_layout.ted_currents_A(u)
        Ts = P["sink_temperature_K"]
        T_fill = sc.sink_temperature_K
        arms = torque_arms(sc)  # (3, n)
        F, Kn, dTa, dTb = [], [], [], []
        Pa, Pb, Qsink = [], [], []
        for i, pair in enumerate(sc.pairs):
            g, v = pair.gas, pair.vane
            ta, tb = Ta[i], Tb[i]
            T_gas = 0.5 * (ta + tb)
            p_gas = pair.pressure_Pa * T_gas / T_fill  # sealed chamber: fixed number density
            if g.is_hard_sphere:
                # fixed number density and diameter: lambda does not depend on T (keeps the
                # expression graph, and the optimiser's derivatives, small)
                d_m = g.diameter_ref_m
                lam = mean_free_path_hard_sphere_m(T_fill, pair.pressure_Pa, d_m)
            else:
                lam = mean_free_path_vhs_m(T_gas, p_gas, g.diameter_ref_m, g.omega, g.T_ref_K)
                d_m = g.diameter_m(T_gas)
            alpha = ca.fmin(g.alpha * P["alpha_scale"], 1.0)
            f_i = P["force_gain"] * pair_force_N(
                ta - tb,
                length_m=v.length_m,
                width_m=v.width_m,
                gap_m=v.gap_m,
                mean_free_path_m=lam,
                alpha=alpha,
                diameter_m=d_m,
                x=pair.x,
                beta=pair.beta,
            )
            F.append(f_i)
            Kn.append(lam / v.gap_m)
            G = P["gap_conductance_scale"] * gap_conductance_W_per_K(
                g, p_gas, T_gas, v.gap_m, v.area_m2, alpha
            )
            h = pair_heat_flows(
                pair.ted,
                T_a_K=ta,
                T_b_K=tb,
                I_a_A=Ia[i],
                I_b_A=Ib[i],
                T_sink_K=Ts + P["face_sink_offset_K"][FACES.index(pair.face)],
                gas_conductance_W_per_K=G,
                area_m2=v.area_m2,
                emissivity=v.emissivity,
                ted_conductance_scale=P["ted_conductance_scale"],
            )
            C = v.heat_capacity_J_per_K
            dTa.append(h.net_a_W / C)
            dTb.append(h.net_b_W / C)
            Pa.append(h.power_a_W)
            Pb.append(h.power_b_W)
            Qsink.append(h.to_sink_W)
        F = ca.vertcat(*F)
        tau = ca.mtimes(ca.DM(arms), F)
        power = ca.vertcat(*Pa, *Pb)
        outs = {
            "force_N": F,
            "knudsen": ca.vertcat(*Kn),
            "dT_K": Ta - Tb,
            "ted_power_W": power,
            "power_W": ca.sum1(power),
            "heat_to_sink_W": ca.sum1(ca.vertcat(*Qsink)),
            "currents_A": ca.vertcat(Ia, Ib),
        }
        return tau, dTa + dTb, outs

    # -- helpers ------------------------------------------------------------------------------
    def nominal_params(self, **overrides) -> ModelParams:
        """ModelParams with this spacecraft's inertia and sink temperature."""
        base = ModelParams(
            inertia_kgm2=self.sc.inertia_kgm2, sink_temperature_K=self.sc.sink_temperature_K
        )
        return base.with_(**overrides) if overrides else base

    def thermal_time_constants_s(self, params: ModelParams | None = None) -> list[float]:
        """Time constants (s) of the vane temperatures' linearised response at rest, at the
        sink temperature and zero current: -1/Re(eig) of the thermal rows of df/dx, each
        distinct value once (empty without a thermal state)."""
        lay = self.layout
        if not lay.thermal:
            return []
        x = ca.SX.sym("x", self.nx)
        u = ca.SX.sym("u", self.nu)
        p = ca.SX.sym("p", self.np)
        A = ca.Function("A", [x, u, p], [ca.jacobian(self.f(x, u, p), x)])
        pv = (params or self.nominal_params()).to_vector()
        M = np.asarray(A(self.initial_state(), np.zeros(self.nu), pv))
        i = np.r_[np.arange(self.nx)[lay.T_a], np.arange(self.nx)[lay.T_b]]
        ev = np.linalg.eigvals(M[np.ix_(i, i)]).real
        return sorted({round(float(-1.0 / v), 3) for v in ev if v < 0})

    def initial_state(
        self, q=(1.0, 0.0, 0.0, 0.0), w_radps=(0.0, 0.0, 0.0), T_K: float | None = None
    ) -> np.ndarray:
        """State vector with all vanes at T_K (default: the sink temperature)."""
        T = self.sc.sink_temperature_K if T_K is None else T_K
        return self.layout.pack(q, w_radps, T, T)

    def evaluate_outputs(self, x, u, p) -> dict[str, np.ndarray]:
        """Outputs at one point as NumPy arrays."""
        vals = self.outputs(x, u, p)
        if not isinstance(vals, (list, tuple)):
            vals = [vals]
        return {
            k: np.asarray(v.full()).ravel() for k, v in zip(self.output_names, vals, strict=True)
        }
