"""Plant speed: 20 min of the full 48-vane thermal plant at 1 s control updates.

Runs the thermal plant and, side by side, the idealised (attitude-only) plant on the same
horizon, and reports wall time and the ratio of simulated to wall time (target >= 500x for the
thermal plant). Writes results/bench_plant.json.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from radopt.dynamics.model import AttitudeModel
from radopt.dynamics.plant import Plant
from radopt.spacecraft.loader import load_spacecraft


def run(actuator: str, seconds: int, repeats: int) -> dict:
    sc = load_spacecraft()
    model = AttitudeModel(sc, actuator=actuator)
    plant = Plant(model, dt_s=1.0)
    rng = np.random.default_rng(0)
    nu = model.nu
    amp = 0.02 if actuator == "thermal" else 1e-7
    # a command that changes every 10 s, like a slow controller
    U = np.repeat(rng.uniform(-amp, amp, size=(seconds // 10 + 1, nu)), 10, axis=0)[:seconds]
    walls = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        plant.simulate(model.initial_state(w_radps=(1e-4, -2e-4, 5e-4)), U)
        walls.append(time.perf_counter() - t0)
    wall = min(walls)
    return {
        "actuator": actuator,
        "states": model.nx,
        "simulated_s": seconds,
        "wall_s": wall,
        "realtime_factor": seconds / wall,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=int, default=1200)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--out", default="results/bench_plant.json")
    args = ap.parse_args()
    rows = [run("thermal", args.seconds, args.repeats), run("ideal", args.seconds, args.repeats)]
    print(f"{'plant':<10}{'states':>7}{'simulated s':>13}{'wall s':>9}{'x real time':>13}")
    for r in rows:
        print(
            f"{r['actuator']:<10}{r['states']:>7}{r['simulated_s']:>13}{r['wall_s']:>9.3f}"
            f"{r['realtime_factor']:>13.0f}"
        )
    print(
        f"thermal / ideal wall-time ratio: {rows[0]['wall_s'] / rows[1]['wall_s']:.2f}; "
        "target: thermal >= 500x real time"
    )
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"runs": rows}, indent=2))
    print(f"written {out}")


if __name__ == "__main__":
    main()
