"""`spibot bench`: how fast the full stack runs on this machine; writes bench.json.

Figures (all on the pontoon scenario with the affordance planner and default parameters):
- sim_rtf_per_core: simulated seconds / CPU seconds (time.process_time) of one whole mission
  run in this process (world, robot runtime, drone manager, link), median over >= 3 seeds;
- missions_per_minute {"1", "2"}: the same seeds run as a campaign with 1 worker (in-process)
  and then with 2 worker processes, side by side in one bench run;
- control_tick_us {p50, p99}: per 20 ms control tick, the time spent in RobotRuntime.tick +
  MissionManager.step + SikChannel.advance (everything the two computers and the radio do),
  excluding world.step() (physics). Measured by wrapping those three methods with
  perf_counter_ns for the length of one extra mission (not the RTF runs, so the RTF is not
  perturbed); sums per tick are closed by run_mission's on_tick callback, which runs once at the
  end of every tick;
- selection_us {p50, p99}: affordance decide() over random states, using
  benchmarks/bench_selection.py's random_states() and bench() (loaded from the source tree;
  absent in an installed package, then null).
"""

from __future__ import annotations

import contextlib
import importlib.util
import json
import os
import platform
import statistics
import time
from collections.abc import Callable, Iterator
from pathlib import Path

import numpy as np

BENCH_SCENARIO = "pontoon"
BENCH_PLANNER = "affordance"


def machine_info() -> dict:
    import mujoco
    import pydantic

    return {
        "platform": platform.platform(),
        "machine": platform.machine(),
        "processor": platform.processor(),
        "cpu_count": os.cpu_count(),
        "affinity_cpus": len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else None,
        "python": platform.python_version(),
        "mujoco": mujoco.__version__,
        "numpy": np.__version__,
        "pydantic": pydantic.VERSION,
    }


def measure_rtf(seeds: list[int]) -> dict:
    """Simulated / CPU seconds of whole missions run here, one per seed."""
    from spibot.experiments.mission import run_mission

    runs = []
    for seed in seeds:
        cpu0, wall0 = time.process_time(), time.perf_counter()
        report = run_mission(BENCH_SCENARIO, seed, BENCH_PLANNER).report
        cpu, wall = time.process_time() - cpu0, time.perf_counter() - wall0
        runs.append(
            {
                "seed": seed,
                "sim_s": report["sim_time_s"],
                "cpu_s": round(cpu, 3),
                "wall_s": round(wall, 3),
                "rtf": round(report["sim_time_s"] / cpu, 3),
                "success": report["success"],
            }
        )
    return {"median": statistics.median(r["rtf"] for r in runs), "runs": runs}


@contextlib.contextmanager
def _timed_methods(targets: list[tuple[type, str]], sink: list[int]) -> Iterator[None]:
    """Wrap methods so each call adds its perf_counter_ns duration to sink[0]."""
    originals = [(cls, name, getattr(cls, name)) for cls, name in targets]

    def wrap(fn: Callable) -> Callable:
        def timed(*args, **kwargs):
            t0 = time.perf_counter_ns()
            try:
                return fn(*args, **kwargs)
            finally:
                sink[0] += time.perf_counter_ns() - t0

        return timed

    try:
        for cls, name, fn in originals:
            setattr(cls, name, wrap(fn))
        yield
    finally:
        for cls, name, fn in originals:
            setattr(cls, name, fn)


def measure_control_tick(seed: int) -> dict:
    """Per-tick time of robot tick + drone step + link advance over one mission (no physics)."""
    from spibot.drone.mission_manager import MissionManager
    from spibot.experiments.mission import run_mission
    from spibot.link.sik_channel import SikChannel
    from spibot.robot.runtime import RobotRuntime

    acc = [0]
    per_tick: list[int] = []

    def on_tick(t: float, label: str) -> None:
        per_tick.append(acc[0])
        acc[0] = 0

    targets = [(RobotRuntime, "tick"), (MissionManager, "step"), (SikChannel, "advance")]
    with _timed_methods(targets, acc):
        run_mission(BENCH_SCENARIO, seed, BENCH_PLANNER, on_tick=on_tick)
    us = np.asarray(per_tick, dtype=float) / 1000.0
    return {
        "p50": float(np.percentile(us, 50)),
        "p99": float(np.percentile(us, 99)),
        "max": float(us.max()),
        "ticks": int(us.size),
        "budget_us": 20000.0,
        "measured": "RobotRuntime.tick + MissionManager.step + SikChannel.advance per tick",
    }


def measure_throughput(n_missions: int, seed_base: int = 1000) -> dict:
    """Missions per minute with 1 and 2 workers on the same seeds (paper suite)."""
    from spibot.experiments.campaign import load_suite, make_jobs, run_jobs

    suite = load_suite("paper")
    jobs = make_jobs(suite, [BENCH_PLANNER], n_missions, seed_base)
    out: dict[str, float] = {}
    detail: dict[str, dict] = {}
    for workers in (1, 2):
        wall0 = time.perf_counter()
        rows = run_jobs(jobs, "local", workers)
        wall = time.perf_counter() - wall0
        out[str(workers)] = round(60.0 * len(rows) / wall, 3)
        detail[str(workers)] = {
            "wall_s": round(wall, 3),
            "sim_s": round(sum(r["sim_time_s"] or 0 for r in rows), 3),
            "successes": sum(r["success"] for r in rows),
            "errors": [r["error"] for r in rows if r["error"]],
        }
        if detail[str(workers)]["errors"]:
            raise RuntimeError(f"bench missions failed: {detail[str(workers)]['errors']}")
    return {
        "missions_per_minute": out,
        "detail": detail,
        "seeds": [seed_base, seed_base + n_missions - 1],
    }


def _selection_module():
    path = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_selection.py"
    if not path.exists():
        return None
    spec = importlib.util.spec_from_file_location("spibot_bench_selection", path)
    module = importlib.util.module_from_spec(spec)
    assert spec.loader is not None
    spec.loader.exec_module(module)
    return module


def measure_selection(n: int = 20000, repeats: int = 3, seed: int = 0) -> dict | None:
    module = _selection_module()
    if module is None:
        return None
    result = module.bench(BENCH_PLANNER, module.random_states(n, seed), repeats)
    return {
        "p50": result["median_us"],
        "p99": result["p99_us"],
        "n_decisions": result["n_decisions"],
    }


def run_bench(
    out: Path,
    rtf_runs: int = 3,
    throughput_missions: int = 6,
    log: Callable[[str], None] = print,
) -> dict:
    """All figures; writes out/bench.json and logs a line per figure."""
    if rtf_runs < 3:
        raise ValueError("rtf_runs must be >= 3 (the RTF is a median of >= 3 runs)")
    t_start = time.perf_counter()
    result: dict = {"machine": machine_info(), "scenario": BENCH_SCENARIO, "planner": BENCH_PLANNER}
    log(f"machine: {result['machine']['platform']}, {result['machine']['cpu_count']} CPUs")

    rtf = measure_rtf(list(range(rtf_runs)))
    result["sim_rtf_per_core"] = rtf["median"]
    result["sim_rtf_runs"] = rtf["runs"]
    log(f"sim real-time factor per core (median of {rtf_runs}): {rtf['median']:.1f}x")

    tick = measure_control_tick(seed=rtf_runs)
    result["control_tick_us"] = tick
    log(f"control tick excl. physics: p50 {tick['p50']:.0f} us, p99 {tick['p99']:.0f} us")

    sel = measure_selection()
    result["selection_us"] = sel
    if sel is None:
        log("selection latency: benchmarks/bench_selection.py not found (installed package)")
    else:
        log(f"selection (affordance): p50 {sel['p50']:.1f} us, p99 {sel['p99']:.1f} us")

    thr = measure_throughput(throughput_missions)
    result["missions_per_minute"] = thr["missions_per_minute"]
    result["throughput"] = thr
    mpm = thr["missions_per_minute"]
    log(f"missions per minute: 1 worker {mpm['1']:.2f}, 2 workers {mpm['2']:.2f}")

    result["bench_wall_s"] = round(time.perf_counter() - t_start, 1)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "bench.json").write_text(json.dumps(result, indent=1, allow_nan=False))  # strict JSON
    log(f"wrote {out / 'bench.json'} ({result['bench_wall_s']} s)")
    return result
