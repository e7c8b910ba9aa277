"""Per-decision latency of each planner (affordance, fsm, bt) over randomized states.

Median and p99 of time.perf_counter_ns around each decide() call, several repeats; prints a
table and writes JSON (--out, default runs/bench/selection.json).
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import time
from pathlib import Path

import numpy as np

from spibot.core.mission_state import MissionState
from spibot.core.planners import PLANNER_NAMES, make_planner


def random_states(n: int, seed: int) -> list[MissionState]:
    rng = np.random.default_rng(seed)
    return [
        MissionState(
            bool(rng.random() < 0.97),
            bool(rng.random() < 0.85),
            float(rng.uniform(-math.pi, math.pi)),
            float(rng.uniform(0.0, 2.0)),
            bool(rng.random() < 0.1),
            bool(rng.random() < 0.03),
        )
        for _ in range(n)
    ]


def bench(name: str, states: list[MissionState], repeats: int) -> dict:
    runs = []
    for _ in range(repeats):
        planner = make_planner(name)
        samples = np.empty(len(states), dtype=np.int64)
        clock = time.perf_counter_ns
        for i, state in enumerate(states):
            t0 = clock()
            planner.decide(state, i * 0.02)
            samples[i] = clock() - t0
        runs.append(samples)
    allv = np.concatenate(runs) / 1000.0
    return {
        "planner": name,
        "n_decisions": int(allv.size),
        "repeats": repeats,
        "median_us": float(np.median(allv)),
        "p99_us": float(np.percentile(allv, 99)),
        "mean_us": float(allv.mean()),
        "median_us_per_repeat": [float(np.median(r) / 1000.0) for r in runs],
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--out", type=Path, default=Path("runs/bench/selection.json"))
    ap.add_argument("--n", type=int, default=20000, help="decisions per repeat")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    states = random_states(args.n, args.seed)
    results = [bench(name, states, args.repeats) for name in PLANNER_NAMES]
    print(f"{'planner':<12}{'median us':>12}{'p99 us':>12}{'mean us':>12}")
    for r in results:
        print(f"{r['planner']:<12}{r['median_us']:>12.2f}{r['p99_us']:>12.2f}{r['mean_us']:>12.2f}")
    payload = {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "n": args.n,
        "repeats": args.repeats,
        "seed": args.seed,
        "results": results,
    }
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(payload, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
