"""The fault monitor: tests on what the flight software measures, isolation, recovery decisions.

Fed every thermistor reading with the command held over it (``on_thermistors``) and every
star-tracker arrival (``on_star_tracker``), it runs the fault filter (radopt.fdir.fault_filter)
and, with h = the two-sided normal quantile of false_alarm_probability alpha
(h = Phi^-1(1 - alpha/2), 6.11 at 1e-9) and W = variance_window_samples:

- a reading's jump: |nu_i| > h on one vane while its pair partner stays below h/2: that
  thermistor (an instantaneous step of one reading cannot come from a TED, whose heat
  reaches both vanes, opposite in sign, through their thermal lag);
- both vanes of a pair past h with opposite signs, or the pair's current error
  |delta_j| / sigma_j > h: that pair's TED;
- a thermistor's variance: sum of its last W nu^2 above chi2_W's upper alpha quantile (noisy)
  or below its lower one (stuck: a reading that no longer carries its own noise).

Isolation, then recovery:
- a thermistor is dropped at once (its vane flown on the model by the filters) and its mode
  decided from its next readings (thermistor_classify_samples): spread below a quarter of the
  spec's sigma = stuck; residual spread beyond twice the spec = noise; otherwise bias;
- a TED's pair is dropped at once (the controllers stop commanding it) and its mode decided
  classify_after_s later by replaying the fault filter from replay_before_s before the
  detection under each hypothesis (open: no current; stuck: a constant current; gain: a
  constant factor on the command) and taking the largest likelihood of the pair's
  innovations, penalised by half log(N) per free parameter (BIC); the filters then carry the
  TED at the current it was found to carry.

Every decision is an event (dict: t_s, event, pair, vane, mode, statistic, threshold, value).
"""

from __future__ import annotations

from collections import deque

import numpy as np
from scipy import stats

from radopt.fdir.fault_filter import FaultFilter
from radopt.fdir.settings import FdirSettings
from radopt.threads import single_thread

__all__ = ["FaultMonitor", "thresholds"]

SNAPSHOT_S = 10.0
"""How often the monitor keeps a copy of the fault filter for its replays, s."""
ONSET_SIGMA = 1.0
"""A TED fault's onset, for the replays: the last sample before its detection at which the
pair's normalised current and gain errors were both below this."""
ONSET_SEARCH_S = 10.0
"""How far before that sample the onset may lie, s (searched in ONSET_CANDIDATES steps)."""
ONSET_CANDIDATES = 6
STUCK_PRIOR_A = 0.2
"""1-sigma of the stuck current the stuck hypothesis starts from, A (the spacecraft's
operating current limit)."""
GAIN_PRIOR = 1.0
"""1-sigma of the gain error the gain hypothesis starts from."""
OPEN_GAIN = 0.1
"""A TED found to carry less than this share of its command is open: below it the hold's
milliamp commands cannot tell the two apart within the replay (docs/fdir.md)."""


def thresholds(alpha: float, window: int) -> dict[str, float]:
    """The tests' thresholds for a false-alarm probability alpha per test and sample: the
    two-sided normal quantile for single-sample tests and chi2_W's lower and upper alpha
    quantiles for the windowed variance tests."""
    return {
        "normalised_innovation": float(stats.norm.isf(alpha / 2.0)),
        "variance_low": float(stats.chi2.ppf(alpha, window)),
        "variance_high": float(stats.chi2.isf(alpha, window)),
    }


class FaultMonitor:
    """The flight software's fault monitor (module docstring).

    model, params: the flight software's model and parameters; T0_K its initial vane
    temperatures; thermistors: the ThermistorConfig (the spec the tests assume);
    settings: FdirSettings; log: a callable taking each event (e.g. the run's log.jsonl).
    """

    def __init__(self, model, params, T0_K, thermistors, settings: FdirSettings, log=None):
        self.settings = s = settings
        self.n = model.layout.n_pairs
        self.sigma_spec_K = float(np.sqrt(thermistors.variance_K2))
        self.filter = FaultFilter(model, params, T0_K, thermistors.variance_K2, s)
        self.th = thresholds(s.false_alarm_probability, s.variance_window_samples)
        self.h = self.th["normalised_innovation"]
        self._nu2: deque[np.ndarray] = deque(maxlen=s.variance_window_samples)
        self._history: deque[tuple] = deque()  # (t, filter before the sample or None, u, y)
        self._t_snapshot = -np.inf
        reach_s = settings.replay_before_s + ONSET_SEARCH_S
        self._stats: deque[tuple] = deque(maxlen=int(np.ceil(reach_s / thermistors.period_s)) + 2)
        self._onset: dict[int, float] = {}  # pair -> estimated onset of its TED fault
        self.events: list[dict] = []
        self._log = log
        self.failed_pairs: list[int] = []  # TEDs dropped (the controllers' failed pairs)
        self.known_currents_A: dict[int, float] = {}  # isolated TEDs: what they carry
        self.dropped_thermistors: list[int] = []  # layout order
        self._pending_ted: dict[int, float] = {}  # pair -> detection time (mode undecided)
        self._pending_th: dict[int, list] = {}  # thermistor -> readings since its detection
        self.changed = False  # the failed pairs or the thermistors in use changed
        # the test statistics at every reading, for the figure (radopt.fdir.plots)
        self.trace_t_s: list[float] = []
        self.trace_ted: list[np.ndarray] = []  # per pair: max(|delta|/sigma, |kappa|/sigma)
        self.trace_nu: list[np.ndarray] = []  # per thermistor: |nu|
        self.trace_var: list[np.ndarray] = []  # per thermistor: sum of nu^2 over the window
        self._t_star: float | None = None  # last star-tracker arrival
        self.star_tracker_out = False

    # -- events --------------------------------------------------------------------------------
    def _event(self, **e) -> None:
        e = {k: (float(v) if isinstance(v, np.floating) else v) for k, v in e.items()}
        self.events.append(e)
        if self._log is not None:
            self._log({"fdir": e})

    @property
    def detections(self) -> list[dict]:
        """The isolation decisions: {t_s (of the detection), pair, vane, mode, value, ...}."""
        return [e for e in self.events if e["event"] == "isolated"]

    def set_environment(self, params) -> None:
        """This moment's model parameters (in orbit)."""
        self.filter.set_environment(params)

    # -- thermistors and TEDs ------------------------------------------------------------------
    def advance(self, t_s: float, u_A) -> None:
        """Carry the fault filter to t_s with the command u_A (A) held since its last time:
        at every control step, so that between readings each command acts for its own
        interval."""
        f = self.filter
        if t_s <= f.t_s + 1e-12:
            return
        u = np.asarray(u_A, dtype=float).ravel()
        with single_thread():
            f.predict(u, t_s - f.t_s)
        self._history.append((t_s, None, u.copy(), None))

    def on_thermistors(self, t_s: float, T_meas_K, u_A) -> None:
        """One set of thermistor readings at t_s, with the command u_A (A) held before it."""
        with single_thread():  # 100 x 100 products: a second BLAS thread costs more than it gives
            self._on_thermistors(t_s, T_meas_K, u_A)

    def _on_thermistors(self, t_s: float, T_meas_K, u_A) -> None:
        f = self.filter
        u = np.asarray(u_A, dtype=float).ravel()
        y = np.asarray(T_meas_K, dtype=float).ravel()
        keep = self.settings.replay_before_s + ONSET_SEARCH_S + self.settings.classify_after_s + 5.0
        # the inputs of every sample, the filter before it every SNAPSHOT_S (for the replays)
        snap = None
        if not self._history or t_s >= self._t_snapshot + SNAPSHOT_S - 1e-9:
            snap, self._t_snapshot = f.copy(), t_s
        self._history.append((t_s, snap, u.copy(), y.copy()))
        hist = self._history
        while True:  # forget up to the last snapshot from before the replays' reach
            k = next((k for k in range(1, len(hist)) if hist[k][1] is not None), None)
            if k is None or hist[k][0] > t_s - keep:
                break
            for _ in range(k):
                hist.popleft()
        self._before_last = f.copy() if snap is None else snap
        f.predict(u, t_s - f.t_s)
        nu = f.update(y)
        self._nu2.append(nu**2)
        self._new_drops: list[int] = []
        for i, readings in list(self._pending_th.items()):
            readings.append((y[i], f.T_K[i]))
            if len(readings) >= self.settings.thermistor_classify_samples:
                self._classify_thermistor(t_s, i, readings)
        self._test_thermistors(t_s, nu)
        if self._new_drops:  # this sample again without the thermistors just isolated
            f = self.filter = self._before_last.copy()
            for i in self.dropped_thermistors:
                f.drop_thermistor(i)
            for i in self._new_drops:  # one thermistor left: its heat bias carries the pair
                f.set_pair_mode(i % self.n, "nominal")
            f.predict(u, t_s - f.t_s)
            nu = f.update(y)
            self._nu2[-1] = nu**2
        self._test_teds(t_s, nu)
        self.trace_t_s.append(t_s)
        self.trace_ted.append(self._stats[-1][1].astype(np.float32))
        self.trace_nu.append(np.abs(nu).astype(np.float32))
        full = len(self._nu2) == self._nu2.maxlen
        var = np.sum(self._nu2, axis=0) if full else np.full(2 * self.n, np.nan)
        self.trace_var.append(var.astype(np.float32))
        for j, t_d in list(self._pending_ted.items()):
            if t_s >= t_d + self.settings.classify_after_s - 1e-9:
                self._classify_ted(t_s, j, t_d)

    def _suspect(self, j: int) -> bool:
        n = self.n
        return (
            j in self.failed_pairs
            or j in self._pending_ted
            or j in self._pending_th
            or (j + n) in self._pending_th
        )

    def _test_thermistors(self, t_s: float, nu: np.ndarray) -> None:
        n, h, f = self.n, self.h, self.filter
        full = len(self._nu2) == self._nu2.maxlen
        var = np.sum(self._nu2, axis=0) if full else None
        for i in range(2 * n):
            if not f.used[i]:
                continue
            j = i % n
            partner = i + n if i < n else i - n
            if j in self.failed_pairs or j in self._pending_ted:
                continue
            a, b = abs(nu[i]), abs(nu[partner]) if f.used[partner] else 0.0
            kind, stat, thr = None, None, None
            if a > h and b < h / 2:
                kind, stat, thr = "jump", a, h
            elif var is not None and var[i] > self.th["variance_high"]:
                if not f.used[partner] or var[partner] < self.th["variance_high"]:
                    kind, stat, thr = "variance_high", var[i], self.th["variance_high"]
            elif var is not None and var[i] < self.th["variance_low"]:
                kind, stat, thr = "variance_low", var[i], self.th["variance_low"]
            if kind is None:
                continue
            vane = "a" if i < n else "b"
            self._event(
                t_s=t_s,
                event="detected",
                pair=j,
                vane=vane,
                suspect="thermistor",
                test=kind,
                statistic=stat,
                threshold=thr,
            )
            self.dropped_thermistors.append(i)
            self._pending_th[i] = []
            self._new_drops.append(i)
            self.changed = True

    def _classify_thermistor(self, t_s: float, i: int, readings: list) -> None:
        del self._pending_th[i]
        y = np.array([r[0] for r in readings])
        model = np.array([r[1] for r in readings])
        spread = float(np.std(y, ddof=1))
        resid = y - model
        resid_spread = float(np.std(resid, ddof=1))
        sig = self.sigma_spec_K
        if spread < 0.25 * sig:
            mode, value = "thermistor_stuck", float(np.mean(y))
        elif resid_spread > 2.0 * sig:
            mode, value = "thermistor_noise", resid_spread
        else:
            mode, value = "thermistor_bias", float(np.mean(resid))
        n = self.n
        vane = "a" if i < n else "b"
        t_d = next(
            e["t_s"]
            for e in reversed(self.events)
            if e["event"] == "detected" and e.get("vane") == vane and e["pair"] == i % n
        )
        self._event(
            t_s=t_d,
            event="isolated",
            pair=i % n,
            vane="a" if i < n else "b",
            mode=mode,
            value=value,
            decided_t_s=t_s,
            statistic=spread,
            threshold=0.25 * sig,
        )

    def _test_teds(self, t_s: float, nu: np.ndarray) -> None:
        n, h, f = self.n, self.h, self.filter
        sd = np.abs(f.current_error_A) / f.current_error_sigma_A
        sk = np.abs(f.pair_gain_error) / f.pair_gain_error_sigma
        stat = np.maximum(sd, sk)
        self._stats.append((t_s, stat))
        for j in range(n):
            if self._suspect(j):
                continue
            a, b = nu[j], nu[j + n]
            both = f.used[j] and f.used[j + n] and abs(a) > h and abs(b) > h and a * b < 0
            if not (both or stat[j] > h):
                continue
            test = "opposite_jumps" if both else ("current_error" if sd[j] > h else "gain_error")
            self._event(
                t_s=t_s,
                event="detected",
                pair=j,
                suspect="ted",
                test=test,
                statistic=float(max(abs(a), abs(b)) if both else stat[j]),
                threshold=h,
            )
            # the onset, for the replays: the last sample at which the pair looked healthy
            onset = next(
                (tk for tk, sk_ in reversed(self._stats) if tk < t_s and sk_[j] < ONSET_SIGMA),
                t_s - self.settings.replay_before_s,
            )
            self._onset[j] = max(onset, t_s - self.settings.replay_before_s)
            self._pending_ted[j] = t_s
            self.failed_pairs = sorted({*self.failed_pairs, j})
            self.changed = True

    def _replay(
        self, j: int, t_from: float, mode: str, t_switch: float | None = None
    ) -> tuple[float, float, int]:
        """Log-likelihood of pair j's innovations after t_from with the fault mode in force
        after t_switch (default t_from), its parameter (stuck current A, gain) and the number
        of samples."""
        t_switch = t_from if t_switch is None else t_switch
        hist = list(self._history)
        start = max(
            (k for k, h in enumerate(hist) if h[1] is not None and h[0] <= t_from + 1e-9),
            default=0,
        )
        hist = hist[start:]
        f = hist[0][1].copy()
        now = self.filter  # what was decided since the snapshot holds over the whole window
        f.used = f.used & now.used
        for p, mode in now.pair_mode.items():
            if p != j and p not in f.pair_mode:
                f.pair_mode[p] = mode
                if mode == "known":
                    f.known_current_A[p] = now.known_current_A[p]
        n, ll = self.n, 0.0
        m = 0
        for t, _, u, y in hist:
            if y is None:  # a control step between readings: the command's own interval
                f.predict(u, t - f.t_s)
                continue
            if t > t_switch and j not in f.pair_mode:  # the fault begins: the hypothesis
                if mode == "ted_open":
                    f.set_pair_mode(j, "known", 0.0)
                elif mode == "ted_stuck":
                    f.set_pair_mode(j, "free", 0.0, STUCK_PRIOR_A)
                else:
                    f.set_pair_mode(j, "gain", 0.0, GAIN_PRIOR)
            f.predict(u, t - f.t_s)
            nu = f.update(y)
            if t <= t_from:  # before the onset: only brings the filter to it
                continue
            m += 1
            for i in (j, j + n):
                if f.used[i]:
                    ll += -0.5 * (nu[i] ** 2 + np.log(f.last_S_K2[i]))
        if mode == "ted_stuck":
            value = float(f.current_error_A[j])
        elif mode == "ted_gain":
            value = 1.0 + float(f.pair_gain_error[j])
        else:
            value = 0.0
        return ll, value, m

    def _classify_ted(self, t_s: float, j: int, t_d: float) -> None:
        del self._pending_ted[j]
        onset = self._onset.pop(j)
        # the onset is known to a few samples (the thermal lag): each hypothesis takes the
        # most likely of ONSET_CANDIDATES, scored over one window from the earliest
        t_from = max(onset - ONSET_SEARCH_S, self._history[0][0])
        cands = np.linspace(t_from, onset, ONSET_CANDIDATES)
        scores = {}
        for mode, k in (("ted_open", 0), ("ted_stuck", 1), ("ted_gain", 1)):
            best = max((self._replay(j, t_from, mode, float(c)) for c in cands), key=lambda r: r[0])
            ll, value, m = best
            scores[mode] = (ll - 0.5 * k * np.log(max(m, 1)), value)
        mode = max(scores, key=lambda k: scores[k][0])
        value = scores[mode][1]
        if mode == "ted_gain" and value < OPEN_GAIN:  # a gain this small is an open circuit
            mode, value = "ted_open", 0.0
        current = value if mode == "ted_stuck" else 0.0  # dropped: open and gain carry none
        self.known_currents_A[j] = current
        self.filter.set_pair_mode(j, "known", current, 1e-9)
        self.changed = True
        self._event(
            t_s=t_d,
            event="isolated",
            pair=j,
            mode=mode,
            value=None if mode == "ted_open" else value,
            decided_t_s=t_s,
            statistic=float(scores[mode][0]),
            scores={k: float(v[0]) for k, v in scores.items()},
        )

    # -- star tracker --------------------------------------------------------------------------
    def on_star_tracker(self, t_s: float, arrived: bool, explained: bool = False) -> None:
        """At each control step: whether a star-tracker solution arrived since the last, and
        whether the flight software expects none now (its outage schedule, the Sun in the
        exclusion cone of its estimated boresight, a rate past the tracking limit): such a
        gap is not a fault."""
        if arrived or (explained and not self.star_tracker_out):
            if self.star_tracker_out:
                self.star_tracker_out = False
                self._event(t_s=t_s, event="recovered", pair=None, mode="star_tracker_outage")
            self._t_star = t_s
            return
        if self._t_star is None:
            self._t_star = t_s
        gap = t_s - self._t_star
        if not self.star_tracker_out:
            if gap > self.settings.star_tracker_patience_s:
                self.star_tracker_out = True
                self._event(
                    t_s=t_s,
                    event="detected",
                    pair=None,
                    suspect="star_tracker",
                    test="gap",
                    statistic=gap,
                    threshold=self.settings.star_tracker_patience_s,
                )
                self._event(
                    t_s=t_s,
                    event="isolated",
                    pair=None,
                    mode="star_tracker_outage",
                    value=None,
                    decided_t_s=t_s,
                    statistic=gap,
                )
