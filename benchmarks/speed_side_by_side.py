"""Simulation speed of two source trees, side by side in one run (issue 16's before/after).

Each measurement is one whole seeded mission (`run_mission`: physics, sensors, robot runtime,
drone manager, link) in a fresh subprocess with one tree first on PYTHONPATH; the child times
the mission alone (CPU seconds, time.process_time, imports and compile excluded) and prints
its sim time. The trees alternate mission by mission (before, after, before, ...), so machine
load hits both alike; medians per scenario and the after/before ratio are reported.

    git worktree add /tmp/before <commit>
    .venv/bin/python benchmarks/speed_side_by_side.py --before /tmp/before --after . \\
        --scenarios grass pontoon --seeds 1 2 --rounds 3 --out runs/bench/side_by_side.json
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
from pathlib import Path

CHILD = """
import json, sys, time
from spibot.experiments.mission import MissionConfig, run_mission
scenario, seed, cap = sys.argv[1], int(sys.argv[2]), float(sys.argv[3])
run_mission(scenario, 1000 + seed, config=MissionConfig(max_sim_time_s=2.0))  # warm caches
t0 = time.process_time()
report = run_mission(scenario, seed, config=MissionConfig(max_sim_time_s=cap)).report
cpu = time.process_time() - t0
print(json.dumps({"cpu_s": cpu, "sim_s": report["sim_time_s"], "success": report["success"]}))
"""


def run_one(tree: Path, scenario: str, seed: int, cap_s: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(tree.resolve()), MUJOCO_GL="egl")
    out = subprocess.run(
        [sys.executable, "-c", CHILD, scenario, str(seed), str(cap_s)],
        env=env,
        capture_output=True,
        text=True,
        check=True,
        cwd=tree,
    )
    row = json.loads(out.stdout.strip().splitlines()[-1])
    row["rtf"] = row["sim_s"] / row["cpu_s"]
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--before", type=Path, required=True, help="Source tree (before).")
    parser.add_argument("--after", type=Path, required=True, help="Source tree (after).")
    parser.add_argument(
        "--scenarios", nargs="+", default=["flat", "pontoon", "grass", "coastal_mats", "ship_deck"]
    )
    parser.add_argument("--seeds", nargs="+", type=int, default=[1, 2])
    parser.add_argument("--rounds", type=int, default=3, help="Repeats of every mission.")
    parser.add_argument("--cap-s", type=float, default=60.0, help="Sim seconds per mission.")
    parser.add_argument("--out", type=Path, default=Path("runs/bench/side_by_side.json"))
    args = parser.parse_args()
    trees = {"before": args.before, "after": args.after}
    rows: list[dict] = []
    total = len(args.scenarios) * len(args.seeds) * args.rounds * 2
    for scenario in args.scenarios:
        for seed in args.seeds:
            for r in range(args.rounds):
                for name, tree in trees.items():
                    row = run_one(tree, scenario, seed, args.cap_s)
                    rows.append(
                        {"tree": name, "scenario": scenario, "seed": seed, "round": r, **row}
                    )
                    print(
                        f"[{len(rows)}/{total}] {name:6s} {scenario:12s} seed {seed}: "
                        f"{row['rtf']:5.1f}x ({row['sim_s']:.1f} s sim)",
                        flush=True,
                    )
    summary = {}
    print(f"\n{'scenario':>12s} {'before':>8s} {'after':>8s} {'ratio':>6s}")
    for scenario in [*args.scenarios, "all"]:
        sel = [r for r in rows if scenario in ("all", r["scenario"])]
        med = {n: statistics.median(r["rtf"] for r in sel if r["tree"] == n) for n in trees}
        ratio = med["after"] / med["before"]
        summary[scenario] = {"before_rtf": med["before"], "after_rtf": med["after"], "ratio": ratio}
        print(f"{scenario:>12s} {med['before']:7.1f}x {med['after']:7.1f}x {ratio:5.2f}")
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(
        json.dumps(
            {"summary": summary, "runs": rows, "trees": {k: str(v) for k, v in trees.items()}},
            indent=1,
        )
    )
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
