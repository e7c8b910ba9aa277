"""Fingerprints of seeded missions, to check that a change keeps the same seed -> same mission.

Runs a grid of (scenario, seed, planner) missions and writes, for each, a SHA-256 of the
report (wall time removed) and of the final MuJoCo state (qpos, qvel). Compare two runs with
`--compare OLD.json`: every mismatch is listed; exit 1 if any.

    python benchmarks/mission_fingerprints.py --out runs/fingerprints.json
    python benchmarks/mission_fingerprints.py --out new.json --compare runs/fingerprints.json
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from spibot.core.planners import PLANNER_NAMES

SCENARIOS = ("flat", "pontoon", "grass", "coastal_mats", "ship_deck", "uneven_landing")
SEEDS = (11, 27)


def _run(job: tuple[str, int, str]) -> tuple[str, dict]:
    from spibot.experiments.mission import run_mission

    scenario, seed, planner = job
    result = run_mission(scenario, seed, planner)
    report = dict(result.report)
    report.pop("wall_time_s", None)
    text = json.dumps(report, sort_keys=True, default=str)
    data = result.world.data
    state = data.qpos.tobytes() + data.qvel.tobytes()
    return f"{scenario}/{seed}/{planner}", {
        "report_sha256": hashlib.sha256(text.encode()).hexdigest(),
        "state_sha256": hashlib.sha256(state).hexdigest(),
        "success": report["success"],
        "sim_time_s": report["sim_time_s"],
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--compare", type=Path, default=None)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument(
        "--quick", action="store_true", help="6 missions (one per scenario), for a fast check."
    )
    args = parser.parse_args()
    jobs = [(s, seed, p) for s in SCENARIOS for seed in SEEDS for p in PLANNER_NAMES]
    if args.quick:
        jobs = [(s, SEEDS[0], PLANNER_NAMES[i % 3]) for i, s in enumerate(SCENARIOS)]
    with ProcessPoolExecutor(args.workers) as pool:
        prints = dict(pool.map(_run, jobs))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(prints, indent=1, sort_keys=True))
    print(f"{len(prints)} missions, {sum(v['success'] for v in prints.values())} successes")
    if args.compare is None:
        return 0
    old = json.loads(args.compare.read_text())
    keys = sorted(set(prints) if args.quick else set(old) | set(prints))
    bad = [k for k in keys if old.get(k) != prints.get(k)]
    for key in bad:
        print(f"DIFFERENT {key}: {old.get(key)} -> {prints.get(key)}")
    print(f"{len(prints) - len(bad)} of {len(prints)} identical")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
