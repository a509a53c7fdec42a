"""The fault filter: a Kalman filter on the vane temperatures that also estimates each TED's
current error, the flight software's source of evidence for TED faults (radopt.fdir.monitor).

State z = [T (2n) K, b (n) K/s, delta (n) A, kappa (n), g (1)]:
- T the vane temperatures [T_a, T_b] in the layout's order;
- b a heat-rate bias per pair, added to both of its vanes (common mode: it absorbs what the
  model gets wrong in the sink temperature and the gap conductance, which warm or cool both
  vanes of a pair alike);
- delta the current each TED carries beyond its command, A, and kappa its gain error (a
  fault: open circuit, kappa = -1; stuck at c, delta = c with kappa = -1; gain k,
  kappa = k - 1). Both are needed: a hold's commands swing about zero, so a gain fault
  leaves the mean current error near zero and shows only through kappa, while a stuck
  current shows through delta;
- g one gain error common to every TED (the Seebeck coefficient and TED conductance scales,
  which the plant may have wrong for all of them alike).

The TEDs carry u_eff = (1 + g)(1 + kappa) u + delta. Prediction over dt with u held:
  T+ = RK4(T, u_eff, p, h) + h [b; b],  b+ = b,  delta+ = delta,  kappa+ = kappa,  g+ = g,
linearised with A = dT+/dT and B = dT+/du from CasADi on the one model
(radopt.estimation.thermal_filter.thermal_step_function), each state a random walk of the
stated intensity ([fdir], radopt.fdir.settings). Update with the thermistors in use (one the
monitor has isolated is dropped: that vane is then flown on the model), H = [I 0],
P+ = P - K S K'. The normalised innovations nu_i = z_i / sqrt(S_ii) and the normalised
current and gain errors delta_j / sigma_j, kappa_j / sigma_j are the monitor's test
statistics: residuals by parameter estimation in the sense of Isermann, Fault-Diagnosis
Systems (Springer 2006), ch. 9.
"""

from __future__ import annotations

import numpy as np

from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.params import ModelParams
from radopt.errors import InputError
from radopt.estimation.thermal_filter import SIGMA_FLOOR_K, thermal_step_function
from radopt.fdir.settings import FdirSettings

__all__ = ["FaultFilter"]


class FaultFilter:
    """Kalman filter on [T, b, delta, g] (module docstring).

    model: the AttitudeModel (thermal actuator); params: the flight software's ModelParams;
    T0_K (2n) initial temperatures, sigma0_K their 1-sigma; variance_K2 a reading's variance.

    Each pair's current is read in one of four ways (``pair_mode``): "offset" (the default,
    u_eff = (1 + g)(1 + kappa) u + delta), "known" (u_eff = the known current: an isolated
    TED), and, for the monitor's replays of a detected fault, "free" (u_eff = delta
    whatever is commanded: stuck, delta constant) and "gain" (u_eff = (1 + g)(1 + kappa) u,
    kappa constant). "nominal" (u_eff = (1 + g) u) is a pair left with one thermistor: its
    current and gain errors are no longer told apart from its heat bias, so they are held.
    """

    def __init__(
        self,
        model: AttitudeModel,
        params: ModelParams,
        T0_K,
        variance_K2: float,
        config: FdirSettings | None = None,
        *,
        sigma0_K: float = 0.05,
        max_substep_s: float = 1.0,
        t0_s: float = 0.0,
    ) -> None:
        lay = model.layout
        if not lay.thermal:
            raise InputError("the fault filter needs the thermal actuator (vane temperatures)")
        self.config = c = config or FdirSettings()
        self.n = n = lay.n_pairs
        if model.nu != n:
            raise InputError(f"the fault filter expects one current per pair, got nu = {model.nu}")
        T0 = np.asarray(T0_K, dtype=float).ravel()
        if T0.shape != (2 * n,) or not np.all(np.isfinite(T0)):
            raise InputError(f"FaultFilter T0_K must be {2 * n} finite temperatures")
        self._F = thermal_step_function(model, with_inputs=True)
        self._p = params.to_vector()
        self.nz = 5 * n + 1
        self._z = np.concatenate([T0, np.zeros(3 * n + 1)])
        sig0 = np.concatenate(
            [
                np.full(2 * n, sigma0_K),
                np.full(n, c.initial_heat_bias_sigma_K_per_s),
                np.full(n, c.initial_current_error_sigma_A),
                np.full(n, c.initial_pair_gain_error_sigma),
                [c.initial_gain_error_sigma],
            ]
        )
        self._P = np.diag(sig0**2)
        self._q2 = np.concatenate(
            [
                np.full(2 * n, c.temperature_noise_K_per_sqrt_s**2),
                np.full(n, c.heat_bias_noise_K_per_s_sqrt_s**2),
                np.full(n, c.current_error_noise_A_per_sqrt_s**2),
                np.full(n, c.pair_gain_error_noise_per_sqrt_s**2),
                [c.gain_error_noise_per_sqrt_s**2],
            ]
        )
        self.r = max(float(variance_K2), SIGMA_FLOOR_K**2)
        self.max_substep_s = float(max_substep_s)
        self.t_s = float(t0_s)
        self.used = np.ones(2 * n, dtype=bool)  # thermistors in use
        self.pair_mode: dict[int, str] = {}  # pairs not in "offset" mode
        self.known_current_A: dict[int, float] = {}  # "known" pairs: the current they carry
        self.last_nu = np.zeros(2 * n)  # normalised innovations of the last update
        self.last_S_K2 = np.ones(2 * n)  # their variances, K^2

    def copy(self) -> FaultFilter:
        """An independent copy (the monitor replays hypotheses from one)."""
        new = object.__new__(FaultFilter)
        new.__dict__.update(self.__dict__)
        for k in ("_z", "_P", "used", "last_nu", "last_S_K2", "_p"):
            setattr(new, k, getattr(self, k).copy())
        new.pair_mode = dict(self.pair_mode)
        new.known_current_A = dict(self.known_current_A)
        return new

    # -- views ---------------------------------------------------------------------------------
    @property
    def T_K(self) -> np.ndarray:
        """Estimated vane temperatures [T_a, T_b], K."""
        return self._z[: 2 * self.n].copy()

    @property
    def current_error_A(self) -> np.ndarray:
        """Estimated current beyond the command for every TED (delta), A (in "free" mode the
        current itself, in "gain" mode the gain)."""
        n = self.n
        return self._z[3 * n : 4 * n].copy()

    @property
    def current_error_sigma_A(self) -> np.ndarray:
        """1-sigma of delta, A."""
        n = self.n
        return np.sqrt(np.diag(self._P)[3 * n : 4 * n])

    @property
    def pair_gain_error(self) -> np.ndarray:
        """Estimated gain error kappa of every TED (in "gain" mode the gain less 1)."""
        n = self.n
        return self._z[4 * n : 5 * n].copy()

    @property
    def pair_gain_error_sigma(self) -> np.ndarray:
        """1-sigma of kappa."""
        n = self.n
        return np.sqrt(np.diag(self._P)[4 * n : 5 * n])

    @property
    def gain_error(self) -> float:
        """Estimated common gain error g (u_eff = (1 + g) u + delta)."""
        return float(self._z[-1])

    def set_environment(self, params: ModelParams) -> None:
        """This moment's model parameters (in orbit)."""
        self._p = params.to_vector()

    def _inputs(self, u: np.ndarray):
        """u_eff and its derivatives with respect to delta, kappa (per pair) and g."""
        n = self.n
        g = self._z[-1]
        d = self._z[3 * n : 4 * n]
        kap = self._z[4 * n : 5 * n]
        u_eff = (1.0 + g) * (1.0 + kap) * u + d
        dd = np.ones(n)
        dk = (1.0 + g) * u
        dg = (1.0 + kap) * u
        for j, mode in self.pair_mode.items():
            if mode == "known":
                u_eff[j], dd[j], dk[j], dg[j] = self.known_current_A[j], 0.0, 0.0, 0.0
            elif mode == "free":
                u_eff[j], dk[j], dg[j] = d[j], 0.0, 0.0
            elif mode == "gain":
                dd[j] = 0.0
            elif mode == "nominal":
                u_eff[j], dd[j], dk[j], dg[j] = (1.0 + g) * u[j], 0.0, 0.0, u[j]
        return u_eff, dd, dk, dg

    def effective_currents_A(self, u) -> np.ndarray:
        """The currents the TEDs carry by the filter's belief for the command u, A."""
        return self._inputs(np.asarray(u, dtype=float).ravel())[0]

    # -- filter --------------------------------------------------------------------------------
    def predict(self, u, dt_s: float) -> None:
        """Advance by dt_s with the command u (A, as sent) held."""
        dt = float(dt_s)
        if dt < 0 or not np.isfinite(dt):
            raise InputError(f"FaultFilter.predict: dt_s must be >= 0, got {dt_s!r}")
        if dt == 0:
            return
        n, nz = self.n, self.nz
        u = np.asarray(u, dtype=float).ravel()
        k = max(1, int(np.ceil(dt / self.max_substep_s - 1e-9)))
        h = dt / k
        iT, ib = slice(0, 2 * n), slice(2 * n, 3 * n)
        q2 = self._q2.copy()
        for j in self.pair_mode:  # a replay's constants (free, gain) or unused slots (known)
            q2[3 * n + j] = q2[4 * n + j] = 0.0
        n2 = 2 * n
        E = np.vstack([np.eye(n), np.eye(n)])
        for _ in range(k):
            z = self._z
            u_eff, dd, dk, dg = self._inputs(u)
            Tn, A, B = self._F(z[iT], u_eff, self._p, h)
            A, B = np.asarray(A), np.asarray(B)
            # Phi = [[A, G], [0, I]]: the parameters (b, delta, kappa, g) do not move
            G = np.hstack([h * E, B * dd, B * dk, (B @ dg)[:, None]])
            z = z.copy()
            z[iT] = np.asarray(Tn).ravel() + h * np.concatenate([z[ib], z[ib]])
            self._z = z
            P = self._P
            Ptt, Ptp, Ppp = P[:n2, :n2], P[:n2, n2:], P[n2:, n2:]
            APtp = A @ Ptp
            GPpp = G @ Ppp
            new_tp = APtp + GPpp
            new_tt = A @ Ptt @ A.T + APtp @ G.T + (APtp @ G.T).T + GPpp @ G.T
            P = P.copy()
            P[:n2, :n2] = 0.5 * (new_tt + new_tt.T)
            P[:n2, n2:] = new_tp
            P[n2:, :n2] = new_tp.T
            P[np.diag_indices(nz)] += q2 * h
            self._P = P
        self.t_s += dt

    def update(self, T_meas_K) -> np.ndarray:
        """Thermistor update with the readings in use; returns the normalised innovations
        (0 for a dropped thermistor)."""
        n2 = 2 * self.n
        y = np.asarray(T_meas_K, dtype=float).ravel()
        if y.shape != (n2,):
            raise InputError(f"FaultFilter.update: need {n2} readings, got {y.size}")
        use = np.flatnonzero(self.used)
        z = y[use] - self._z[use]
        P = self._P
        PHt = P[:, use]
        S = PHt[use, :] + self.r * np.eye(use.size)
        K = np.linalg.solve(S, PHt.T).T
        self._z = self._z + K @ z
        # P - K S K' (K is the optimal gain; symmetrised): a quarter of the Joseph form's work
        P = P - K @ PHt.T
        self._P = 0.5 * (P + P.T)
        s_diag = np.diag(S)
        nu, sk = np.zeros(n2), np.ones(n2)
        nu[use], sk[use] = z / np.sqrt(s_diag), s_diag
        self.last_nu, self.last_S_K2 = nu, sk
        return nu

    def drop_thermistor(self, i: int) -> None:
        """Stop using thermistor i (layout order): its vane is flown on the model."""
        self.used[i] = False

    def _restart(self, j: int, value: float, sigma: float) -> None:
        self._z[j] = value
        self._P[j, :] = 0.0
        self._P[:, j] = 0.0
        self._P[j, j] = sigma**2

    def set_pair_mode(self, pair: int, mode: str, value: float = 0.0, sigma: float = 0.0) -> None:
        """Read pair's current as mode and restart its delta and kappa:
        "offset": both at 0 with their initial 1-sigmas; "known": the TED carries value A;
        "nominal": both held at 0;
        "free": delta at value A with 1-sigma sigma A (kappa unused); "gain": kappa at value
        with 1-sigma sigma (delta held at 0)."""
        c, n = self.config, self.n
        if mode not in ("offset", "free", "gain", "known", "nominal"):
            raise InputError(f"FaultFilter: unknown pair mode {mode!r}")
        if mode == "offset":
            self.pair_mode.pop(pair, None)
        else:
            self.pair_mode[pair] = mode
        if mode == "known":
            self.known_current_A[pair] = float(value)
        tiny = 1e-12  # a held slot: no variance (its column of Phi is zero)
        d_sig = {"offset": c.initial_current_error_sigma_A, "free": sigma}.get(mode, tiny)
        k_sig = {"offset": c.initial_pair_gain_error_sigma, "gain": sigma}.get(mode, tiny)
        self._restart(3 * n + pair, value if mode == "free" else 0.0, d_sig)
        self._restart(4 * n + pair, value if mode == "gain" else 0.0, k_sig)
