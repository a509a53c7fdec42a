"""Faults a plant can have: a scenario's ``[[faults]]`` (plant truth, read by the plant side only).

Each fault starts at t_s and lasts to the end of the run (a star-tracker outage lasts
``value`` seconds). Kinds and what ``value`` means:

- ``ted_open``: the TED of ``pair`` carries no current (value unused);
- ``ted_stuck``: it carries ``value`` A whatever is commanded;
- ``ted_gain``: it carries ``value`` times the commanded current (0 < value);
- ``thermistor_stuck`` / ``thermistor_bias`` / ``thermistor_noise``: the thermistor on
  ``vane`` ("a" or "b") of ``pair`` reads ``value`` K / the temperature plus ``value`` K / the
  temperature plus white noise of 1-sigma ``value`` K on top of its own;
- ``star_tracker_outage``: no star-tracker solution for ``value`` s;
- ``gyro_bias_step``: the gyro's bias steps by ``value`` (3 numbers, rad/s, body axes).

``leak`` (a chamber's pressure decaying) is named by the issue but its plant model is not
written yet: a file asking for it gets an error saying so, not a fault that does nothing.
The scenario key ``failures`` (t_s, pair) is the ``ted_open`` case.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from radopt.config import Key
from radopt.errors import InputError

__all__ = ["FAULT_KINDS", "FAULT_KEYS", "Fault", "faults_of_failures", "read_fault"]

TED_KINDS = ("ted_open", "ted_stuck", "ted_gain")
THERMISTOR_KINDS = ("thermistor_stuck", "thermistor_bias", "thermistor_noise")
SENSOR_KINDS = ("star_tracker_outage", "gyro_bias_step")
FAULT_KINDS = TED_KINDS + THERMISTOR_KINDS + ("leak",) + SENSOR_KINDS
_NOT_MODELLED = ("leak",)

FAULT_KEYS: dict[str, Key] = {
    "faults.t_s": Key("number", "time the fault starts (at most duration_s)", "s", 0.0, 1e6),
    "faults.kind": Key("choice", "what fails (radopt.fdir.faults)", options=FAULT_KINDS),
    "faults.pair": Key(
        "integer",
        "the pair of a TED or thermistor fault (0 .. pairs - 1)",
        "",
        0,
        10_000,
        doc_default="the kinds that take it",
    ),
    "faults.vane": Key(
        "choice",
        "the vane of a thermistor fault",
        options=("a", "b"),
        doc_default="the kinds that take it",
    ),
    "faults.value": Key(
        "number",
        "stuck current A | gain factor | stuck K | bias K | noise sigma K | outage s | "
        "gyro bias step rad/s (3 numbers)",
        doc_default="the kinds that take it",
    ),
    "faults.face": Key(
        "choice",
        "the actuator face of a leak",
        options=("+x", "-x", "+y", "-y", "+z", "-z"),
        doc_default="the kinds that take it",
    ),
}
"""Keys of one [[faults]] entry (docs/keys.md)."""

# which keys each kind takes (besides t_s and kind), and value's range
_NEEDS = {
    "ted_open": ("pair",),
    "ted_stuck": ("pair", "value"),
    "ted_gain": ("pair", "value"),
    "thermistor_stuck": ("pair", "vane", "value"),
    "thermistor_bias": ("pair", "vane", "value"),
    "thermistor_noise": ("pair", "vane", "value"),
    "leak": ("face", "value"),
    "star_tracker_outage": ("value",),
    "gyro_bias_step": ("value",),
}
_VALUE_RANGE = {  # (lo, hi, unit); lo excluded
    "ted_stuck": (-10.0, 10.0, "A"),
    "ted_gain": (0.0, 10.0, ""),
    "thermistor_stuck": (0.0, 2000.0, "K"),
    "thermistor_bias": (-100.0, 100.0, "K"),
    "thermistor_noise": (0.0, 100.0, "K"),
    "leak": (0.0, 1e9, "s"),
    "star_tracker_outage": (0.0, 1e6, "s"),
    "gyro_bias_step": (-1.0, 1.0, "rad/s"),
}


@dataclass(frozen=True)
class Fault:
    """One fault of the plant (module docstring); t_s in s, pair 0-based, value in the kind's
    unit (a 3-tuple for gyro_bias_step)."""

    t_s: float
    kind: str
    pair: int | None = None
    vane: str | None = None
    value: float | tuple[float, float, float] | None = None
    face: str | None = None

    def __post_init__(self) -> None:
        if self.kind not in FAULT_KINDS:
            raise InputError(
                f"fault kind must be one of {', '.join(FAULT_KINDS)}, got {self.kind!r}"
            )
        if not (np.isfinite(self.t_s) and self.t_s >= 0):
            raise InputError(f"fault t_s must be a time >= 0 s, got {self.t_s!r}")

    @property
    def is_ted(self) -> bool:
        """A fault of a TED (the pair's current)."""
        return self.kind in TED_KINDS

    @property
    def is_thermistor(self) -> bool:
        """A fault of one vane's thermistor."""
        return self.kind in THERMISTOR_KINDS

    def thermistor_index(self, n_pairs: int) -> int:
        """The thermistor's index in the layout order [T_a (n), T_b (n)]."""
        return int(self.pair) + (n_pairs if self.vane == "b" else 0)

    def to_dict(self) -> dict:
        """JSON form (keys as in the file)."""
        d: dict = {"t_s": self.t_s, "kind": self.kind}
        for k in ("pair", "vane", "value", "face"):
            v = getattr(self, k)
            if v is not None:
                d[k] = list(v) if isinstance(v, tuple) else v
        return d


def faults_of_failures(failures) -> tuple[Fault, ...]:
    """The scenario's ``failures`` (t_s, pair) as ted_open faults."""
    return tuple(Fault(float(t), "ted_open", pair=int(p)) for t, p in failures)


def read_fault(f, n_pairs: int, duration_s: float) -> Fault:
    """One [[faults]] entry (a radopt.config.TomlReader) checked: keys the kind takes and no
    other, ranges, the pair on the spacecraft, the time inside the run."""
    allowed = {"t_s", "kind", "pair", "vane", "value", "face"}
    f.unknown_keys(allowed)
    kind = f.key(FAULT_KEYS, "faults.kind", None)
    if kind in _NOT_MODELLED:
        raise f.fail(
            "kind",
            f"{kind!r} is not modelled yet (the chamber pressure is not a plant parameter "
            f"per face); one of {', '.join(k for k in FAULT_KINDS if k not in _NOT_MODELLED)}",
        )
    need = _NEEDS[kind]
    for k in sorted(allowed - {"t_s", "kind"}):
        if k in need and k not in f.data:
            raise f.fail(k, f"missing (a {kind} fault needs {', '.join(need)})")
        if k not in need and k in f.data:
            raise f.fail(k, f"does nothing for a {kind} fault (it takes {', '.join(need)})")
    t_s = f.key(FAULT_KEYS, "faults.t_s", None)
    if t_s > duration_s:
        raise f.fail("t_s", f"{t_s!r} s is after the end of the run ({duration_s:g} s)")
    pair = vane = value = face = None
    if "pair" in need:
        pair = f.key(FAULT_KEYS, "faults.pair", None)
        if pair >= n_pairs:
            raise f.fail(
                "pair", f"must be <= {n_pairs - 1} (the spacecraft's last pair), got {pair}"
            )
    if "vane" in need:
        vane = f.key(FAULT_KEYS, "faults.vane", None)
    if "face" in need:
        face = f.key(FAULT_KEYS, "faults.face", None)
    if "value" in need:
        lo, hi, unit = _VALUE_RANGE[kind]
        raw = f.data["value"]
        if kind == "gyro_bias_step":
            arr = f.vector("value", 3)
            if not np.all((arr > lo) & (arr < hi)) or not np.any(arr != 0):
                raise f.fail(
                    "value", f"need 3 rates in ({lo:g}, {hi:g}) {unit}, not all 0, got {raw!r}"
                )
            value = tuple(float(v) for v in arr)
        else:
            v = f.number("value", None)
            if not lo < v <= hi:
                raise f.fail("value", f"must be in ({lo:g}, {hi:g}] {unit} for {kind}, got {raw!r}")
            value = float(v)
    return Fault(float(t_s), kind, pair, vane, value, face)
