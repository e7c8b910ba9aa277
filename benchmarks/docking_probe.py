"""How the case fares on the way up: where it is lost, and how hard the robot docks.

Runs seeded missions (in-process, a pool of workers) and watches the world's truth from the
drone's verification to the end of the judge's hold: the robot's tilt and the wire tension in
the last 0.3 m of line (docking), and, when the case is lost, at what paid-out length. Prints a
table and writes JSON. A false claim is the drone claiming the case the truth says it lost.

    python benchmarks/docking_probe.py --scenarios flat grass --seeds 160000-160039 --out F.json
"""

from __future__ import annotations

import argparse
import json
import statistics
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

DOCKING_M = 0.3  # paid-out line below which the robot is "docking"


def _seed_range(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def probe_one(job: tuple[str, int]) -> dict:
    """One mission: its verdict and what the truth showed on the way up."""
    from spibot.experiments.mission.runner import run_mission

    scenario, seed = job
    rows: list[tuple[float, float, float, float, bool, float]] = []
    liftoff: list[float] = []  # robot's horizontal offset from the drone as the case leaves

    def note_liftoff(truth) -> None:
        if liftoff or not truth.target_touching_robot or truth.target_lift_m < 0.05:
            return
        drone = truth.drone_xyz
        liftoff.append(
            float(
                ((truth.robot_xy[0] - drone[0]) ** 2 + (truth.robot_xy[1] - drone[1]) ** 2) ** 0.5
            )
        )

    def on_step(world, _record) -> None:
        truth = world.truth()
        note_liftoff(truth)
        rows.append(
            (
                truth.t,
                truth.paid_out_m,
                truth.robot_tilt_rad,
                truth.tether_tension_n,
                truth.target_touching_robot,
                truth.target_lift_m,
            )
        )

    report = run_mission(scenario, seed, on_step=on_step).report
    held_high = [r for r in rows if r[4] and r[5] > 0.3]
    lost_at_paid = None
    if held_high and not report["success"] and report["claimed_success"]:
        lost_at_paid = round(held_high[-1][1], 3)
    docking = [r for r in rows if r[1] < DOCKING_M and r[5] > 0.3]
    return {
        "scenario": scenario,
        "seed": seed,
        "success": report["success"],
        "claimed_success": report["claimed_success"],
        "false_claim": bool(report["claimed_success"] and not report["success"]),
        "failure_reason": report["failure_reason"],
        "ground_time_s": report["ground_time_s"],
        "mission_time_s": report["mission_time_s"],
        "retry_reasons": report["drone"]["retry_reasons"],
        "lost_at_paid_m": lost_at_paid,
        "docking_max_tilt_deg": round(max((r[2] for r in docking), default=0.0) * 57.2958, 1),
        "docking_max_tension_n": round(max((r[3] for r in docking), default=0.0), 1),
        "docking_s": round(len(docking) * 0.02, 2),
        "liftoff_offset_m": round(liftoff[0], 3) if liftoff else None,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenarios", nargs="+", default=["flat", "grass", "coastal_mats"])
    parser.add_argument("--seeds", default="160000-160019", help="LO-HI, inclusive")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--out", type=Path, default=Path("runs/docking_probe.json"))
    args = parser.parse_args()
    jobs = [(s, n) for n in _seed_range(args.seeds) for s in args.scenarios]
    with ProcessPoolExecutor(args.workers) as pool:
        results = list(pool.map(probe_one, jobs))
    claimed = [r for r in results if r["claimed_success"]]
    summary = {
        "missions": len(results),
        "success": sum(r["success"] for r in results),
        "false_claims": sum(r["false_claim"] for r in results),
        "target_dropped_retries": sum(
            reason.startswith("target_dropped") for r in results for reason in r["retry_reasons"]
        ),
        "docking_tilt_deg_median": statistics.median(r["docking_max_tilt_deg"] for r in claimed)
        if claimed
        else None,
        "docking_tension_n_median": statistics.median(r["docking_max_tension_n"] for r in claimed)
        if claimed
        else None,
        "docking_s_median": statistics.median(r["docking_s"] for r in claimed) if claimed else None,
        "liftoff_offset_m_median": statistics.median(
            r["liftoff_offset_m"] for r in results if r["liftoff_offset_m"] is not None
        ),
    }
    for r in results:
        flag = "FALSE CLAIM" if r["false_claim"] else ("ok" if r["success"] else "failed")
        print(
            f"{r['scenario']:>13} {r['seed']:>7} {flag:>11} tilt {r['docking_max_tilt_deg']:5.1f}"
            f" deg  tension {r['docking_max_tension_n']:6.1f} N  lost at {r['lost_at_paid_m']}"
        )
    print(json.dumps(summary, indent=2))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps({"summary": summary, "missions": results}, indent=2))


if __name__ == "__main__":
    main()
