"""Argument types and parsers of the CLI: a bad value is a one-line error naming the
option (exit 2)."""

from __future__ import annotations

import argparse
from collections.abc import Callable
from typing import Any

from radopt.errors import InputError
from radopt.problems import resolve_problem

BENCH_STEPS_MAX = 10_000
"""Most closed-loop steps `bench mpc` flies per controller (--steps, --ipopt-steps)."""

COMPARE_N_MAX = 100_000
"""Most random torques `allocators compare --n` takes."""

PLOT_SUFFIXES = (".png", ".pdf", ".svg", ".jpg", ".jpeg")


def int_arg(lo: int, hi: int) -> Callable[[str], int]:
    """argparse type: an integer in [lo, hi] (no floats, no rounding)."""

    def parse(text: str) -> int:
        try:
            val = int(text, 10)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected an integer, got {text!r}") from None
        if not lo <= val <= hi:
            raise argparse.ArgumentTypeError(f"must be in {lo}..{hi}, got {val}")
        return val

    return parse


def float_arg(lo: float, hi: float, unit: str) -> Callable[[str], float]:
    """argparse type: a finite number in [lo, hi]."""

    def parse(text: str) -> float:
        try:
            val = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not (lo <= val <= hi):
            raise argparse.ArgumentTypeError(f"must be in [{lo:g}, {hi:g}] {unit}, got {text}")
        return val

    return parse


TEMPERATURE = float_arg(1.0, 5000.0, "K")
"""Gas temperature of `paper table1 / figures --temperature`, K."""


def folder_arg(text: str) -> str:
    """argparse type: a non-empty folder path (an empty --out is an error, not the default)."""
    if not text.strip() or "\0" in text:
        raise argparse.ArgumentTypeError(f"expected a folder path, got {text!r}")
    return text


def plot_arg(text: str) -> str:
    """argparse type: an image path with a suffix matplotlib writes."""
    if not text.strip() or not text.lower().endswith(PLOT_SUFFIXES):
        raise argparse.ArgumentTypeError(
            f"expected an image file ending in {', '.join(PLOT_SUFFIXES)}, got {text!r}"
        )
    return text


def parse_floats(text: str, name: str, n: int | None = None) -> list[float]:
    try:
        vals = [float(t) for t in text.split(",") if t.strip() != ""]
    except ValueError:
        raise InputError(f"{name}: expected comma-separated numbers, got {text!r}") from None
    if n is not None and len(vals) != n:
        raise InputError(f"{name}: expected {n} comma-separated numbers, got {text!r}")
    return vals


def parse_failed(text: str | None) -> list[int]:
    if not text:
        return []
    try:
        return [int(t) for t in text.split(",") if t.strip() != ""]
    except ValueError:
        raise InputError(f"--failed: expected comma-separated pair indices, got {text!r}") from None


def int_list(text: str, name: str, lo: int, hi: int) -> list[int]:
    """Comma-separated whole numbers in [lo, hi] (InputError naming the option)."""
    out = []
    for part in str(text).split(","):
        try:
            v = int(part.strip())
        except ValueError:
            raise InputError(
                f"{name}: expected whole numbers separated by commas, got {text!r}"
            ) from None
        if not lo <= v <= hi:
            raise InputError(f"{name}: each must be in {lo} .. {hi}, got {v}")
        out.append(v)
    if not out:
        raise InputError(f"{name}: give at least one, got {text!r}")
    return out


def spacecraft_file(arg: str | None) -> Any:
    """--spacecraft as a path or a shipped spacecraft's name (None: the default spacecraft)."""
    return None if arg is None else resolve_problem(arg, kind="spacecraft")


SPACECRAFT_HELP = "spacecraft TOML or shipped name (default cubesat_3u)"
