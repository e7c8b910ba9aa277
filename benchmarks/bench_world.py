"""Benchmark of the full simulated mission: real-time factor per core, per scenario.

Runs the whole world (MuJoCo physics, sensors, winch, drone, camera model) with the robot
runtime, the drone mission manager and the radio link, i.e. `run_mission`, capped at
`--sim-time` simulated seconds (descent, landing, walking, grasp and lift all fall inside the
default 60 s). Reports, per scenario, the median over `--runs` identical seeded runs of:

- rtf_cpu: simulated seconds per process CPU second (time.process_time), the figure of merit;
- the share of (wall) time spent in mj_step, in the rest of SimWorld.step (sensors, winch,
  drone, deck, camera model) and outside it (robot runtime, drone manager, link, report);
- mj_step cost per physics step (whole run, and while the robot is on the ground) and the rtf
  it alone would allow;
- MuJoCo contact counts (data.ncon; all, and those with the terrain geom) while the robot is
  on the ground (runtime mode GROUND), sampled every 5th tick.

    .venv/bin/python benchmarks/bench_world.py [--out runs/bench/world.json] [--runs 3]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from contextlib import contextmanager
from pathlib import Path

import mujoco
import numpy as np

from spibot.experiments.mission import MissionConfig, run_mission
from spibot.robot.runtime import Mode
from spibot.sim.world import SimWorld

SCENARIOS = ("flat", "pontoon", "grass", "coastal_mats", "ship_deck")


class _Timers:
    """Wall time inside mj_step and SimWorld.step (perf_counter: ~50 ns per reading)."""

    def __init__(self) -> None:
        self.mj_s = 0.0
        self.mj_calls = 0
        self.world_s = 0.0


@contextmanager
def _instrumented(timers: _Timers):
    """Wrap mujoco.mj_step and SimWorld.step with timers for the duration of one run."""
    raw_step, raw_world_step = mujoco.mj_step, SimWorld.step

    def mj_step(m, d, *args, **kwargs):
        t0 = time.perf_counter()
        raw_step(m, d, *args, **kwargs)
        timers.mj_s += time.perf_counter() - t0
        timers.mj_calls += 1

    def world_step(self):
        t0 = time.perf_counter()
        out = raw_world_step(self)
        timers.world_s += time.perf_counter() - t0
        return out

    mujoco.mj_step, SimWorld.step = mj_step, world_step
    try:
        yield
    finally:
        mujoco.mj_step, SimWorld.step = raw_step, raw_world_step


def run_once(scenario: str, seed: int, sim_time_s: float) -> dict:
    timers = _Timers()
    ncon: list[int] = []
    ncon_terrain: list[int] = []
    ticks = [0]
    ground = {"mj_s": 0.0, "steps": 0, "last_mj_s": 0.0}

    def sample_contacts(world: SimWorld, rec) -> None:
        ticks[0] += 1
        mj_tick = timers.mj_s - ground["last_mj_s"]  # mj_step time of the tick just run
        ground["last_mj_s"] = timers.mj_s
        if rec.mode != Mode.GROUND:
            return
        ground["mj_s"] += mj_tick
        ground["steps"] += world.n_substeps
        if ticks[0] % 5:
            return
        d = world.data
        ncon.append(int(d.ncon))
        terrain = world.model.geom("terrain").id if _has_geom(world, "terrain") else -1
        ncon_terrain.append(int(np.count_nonzero(d.contact.geom[: d.ncon] == terrain)))

    config = MissionConfig(max_sim_time_s=sim_time_s)
    with _instrumented(timers):
        cpu0, wall0 = time.process_time(), time.perf_counter()
        report = run_mission(scenario, seed, config=config, on_step=sample_contacts).report
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    sim = float(report["sim_time_s"])
    mj_us = 1e6 * timers.mj_s / max(timers.mj_calls, 1)
    return {
        "sim_s": sim,
        "cpu_s": cpu,
        "wall_s": wall,
        "rtf_cpu": sim / cpu,
        "rtf_wall": sim / wall,
        "mj_step_share": timers.mj_s / wall,
        "world_python_share": (timers.world_s - timers.mj_s) / wall,
        "outside_world_share": (wall - timers.world_s) / wall,
        "mj_step_us": mj_us,
        "mj_step_us_on_ground": 1e6 * ground["mj_s"] / max(ground["steps"], 1),
        "rtf_mj_step_only": 1e6 * (sim / max(timers.mj_calls, 1)) / mj_us,
        "python_us_per_tick": 1e6 * (wall - timers.mj_s) / (sim / 0.02),
        "ncon_ground_mean": float(np.mean(ncon)) if ncon else 0.0,
        "ncon_ground_max": max(ncon, default=0),
        "ncon_terrain_ground_mean": float(np.mean(ncon_terrain)) if ncon_terrain else 0.0,
        "success": report["success"],
        "ground_phase_s": report["ground_phase_s"],
    }


def _has_geom(world: SimWorld, name: str) -> bool:
    return mujoco.mj_name2id(world.model, mujoco.mjtObj.mjOBJ_GEOM, name) >= 0


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/bench/world.json"))
    parser.add_argument("--runs", type=int, default=3, help="repetitions per scenario (median)")
    parser.add_argument("--sim-time", type=float, default=60.0, help="simulated s per run")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scenarios", nargs="+", default=list(SCENARIOS))
    args = parser.parse_args()

    results = {}
    print(
        f"{'scenario':>13} {'rtf/core':>8} {'mj_step':>8} {'world py':>8} {'outside':>8} "
        f"{'mj us':>6} {'ground':>6} {'mj-only':>7} {'py us/tick':>10} {'ncon':>5} {'max':>4} {'terr':>5}"
    )
    for scenario in args.scenarios:
        runs = [run_once(scenario, args.seed, args.sim_time) for _ in range(args.runs)]
        med = {
            k: statistics.median(r[k] for r in runs)
            for k in runs[0]
            if isinstance(runs[0][k], float) and k not in ("sim_s",)
        }
        results[scenario] = {"median": med, "runs": runs}
        print(
            f"{scenario:>13} {med['rtf_cpu']:7.1f}x {med['mj_step_share']:8.0%} "
            f"{med['world_python_share']:8.0%} {med['outside_world_share']:8.0%} "
            f"{med['mj_step_us']:6.1f} {med['mj_step_us_on_ground']:6.1f} "
            f"{med['rtf_mj_step_only']:6.1f}x "
            f"{med['python_us_per_tick']:10.0f} {med['ncon_ground_mean']:5.1f} "
            f"{runs[0]['ncon_ground_max']:4d} {med['ncon_terrain_ground_mean']:5.1f}"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    payload = {
        "sim_time_s": args.sim_time,
        "seed": args.seed,
        "runs": args.runs,
        "note": "rtf_cpu = simulated s / process CPU s; shares are of wall time",
        "scenarios": results,
    }
    args.out.write_text(json.dumps(payload, indent=2))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
