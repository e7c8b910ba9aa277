"""Benchmark of the simulated robot: commanded vs achieved walking speeds, and the simulation
speed (real-time factor per core) of the robot alone with the gait running at 50 Hz.

    .venv/bin/python benchmarks/bench_robot.py [--out runs/bench/robot.json] [--runs 5]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time
from pathlib import Path

import mujoco

from spibot.commands.walk import run_walk
from spibot.core.gait import GaitParams, TripodGait, max_forward_speed_mps, max_yaw_rate_radps
from spibot.sim import scene
from spibot.sim.servo_bus import SimServoBus

SPEEDS = [(0.05, 0.0), (0.10, 0.0), (0.15, 0.0), (0.21, 0.0), (0.30, 0.0), (-0.10, 0.0)]
TURNS = [(0.0, 0.3), (0.0, 0.6), (0.0, 1.0), (0.0, -0.6), (0.10, 0.3)]


def realtime_factor(seconds: float = 10.0, substeps: int = 2) -> dict:
    """Sim seconds per CPU second (and per wall second): physics + gait + servo bus, flat."""
    model = scene.load_model("flat", options={"with_target": False, "tether_length_m": 100.0})
    data = mujoco.MjData(model)
    scene.place_robot(model, data)
    bus, gait = SimServoBus(model, data), TripodGait()
    chunk = 10 // substeps
    cpu0, wall0 = time.process_time(), time.perf_counter()
    for _ in range(round(seconds / 0.02)):
        bus.move(gait.step(0.15, 0.0), 0.02)
        for _ in range(substeps):
            bus.apply(data.time + chunk * model.opt.timestep / 2)
            mujoco.mj_step(model, data, nstep=chunk)
    cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
    return {"rtf_cpu": seconds / cpu, "rtf_wall": seconds / wall}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/bench/robot.json"))
    parser.add_argument("--runs", type=int, default=5, help="RTF repetitions (median)")
    parser.add_argument("--seconds", type=float, default=8.0, help="walk duration per row")
    args = parser.parse_args()

    params = GaitParams()
    rows = []
    print(
        f"gait: period {params.period_s} s, coxa half-swing "
        f"{params.coxa_amplitude_rad:.3f} rad; kinematic max "
        f"{max_forward_speed_mps(params):.3f} m/s, {max_yaw_rate_radps(params):.3f} rad/s"
    )
    print(
        f"{'v cmd':>7} {'w cmd':>7} {'v clip':>7} {'w clip':>7} | {'v got':>7} {'w got':>7} "
        f"{'drift m':>8} {'fell':>5}"
    )
    for v, w in SPEEDS + TURNS:
        r = run_walk("flat", v=v, omega=w, seconds=args.seconds, seed=0)
        rows.append(r)
        print(
            f"{v:7.3f} {w:7.3f} {r['clipped_v_mps']:7.3f} {r['clipped_omega_radps']:7.3f} | "
            f"{r['forward_speed_mps']:7.3f} {r['yaw_rate_radps']:7.3f} "
            f"{r['lateral_drift_m']:8.4f} {r['fell']!s:>5}"
        )

    rtf = {}
    for substeps in (1, 2, 10):
        runs = [realtime_factor(substeps=substeps) for _ in range(args.runs)]
        rtf[f"servo_writes_per_tick_{substeps}"] = {
            "rtf_cpu_median": statistics.median(r["rtf_cpu"] for r in runs),
            "rtf_wall_median": statistics.median(r["rtf_wall"] for r in runs),
            "runs": runs,
        }
        print(
            f"RTF (robot alone, flat, gait 50 Hz, {substeps} servo writes/tick): "
            f"{rtf[f'servo_writes_per_tick_{substeps}']['rtf_cpu_median']:.0f}x per core "
            f"(wall {rtf[f'servo_writes_per_tick_{substeps}']['rtf_wall_median']:.0f}x), "
            f"median of {args.runs}"
        )
    args.out.parent.mkdir(parents=True, exist_ok=True)
    result = {
        "gait": params.model_dump(),
        "max_forward_speed_mps": max_forward_speed_mps(params),
        "max_yaw_rate_radps": max_yaw_rate_radps(params),
        "walks": rows,
        "realtime_factor": rtf,
        "mujoco": mujoco.__version__,
    }
    args.out.write_text(json.dumps(result, indent=2))
    print(args.out)


if __name__ == "__main__":
    main()
