"""Benchmark of the mission video: what `spibot mission --video` costs in time, memory and disk.

Flies one seeded mission (default: pontoon seed 1, the demo, ~90 s of simulated time) with the
video wired as the mission command wires it (`MissionVideo` streaming to ffmpeg, a frame every
1/fps simulated seconds, captions from the robot's tick), and the same mission without video
for reference. Each run is its own process, so its peak RSS is its own. Reports per run:

- wall_s: wall-clock time of the whole run, from building the world to the closed mp4;
- cpu_s: CPU time of the Python process (ffmpeg's own in ffmpeg_cpu_s);
- peak_rss_mb: peak resident memory of the Python process (resource.getrusage, ru_maxrss),
  ffmpeg_rss_mb the encoder's (largest of the samples); rss_mb_by_quarter: resident memory at 25/50/75/100 % of
  the mission (flat when frames are streamed, growing when they are kept);
- frames, video_s (frames / fps), size_mb, render_s (time spent drawing and encoding frames);
- load_avg_1min at the start: the machine may be busy with other work; wall time depends on it.

    MUJOCO_GL=egl .venv/bin/python benchmarks/bench_video.py [--out runs/bench/video.json]
        [--scenario pontoon] [--seed 1] [--fps 15] [--size 640x360] [--view both] [--no-plain]
        [--sim-time S] [--keep FILE.mp4]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

PAGE_MB = os.sysconf("SC_PAGE_SIZE") / 2**20


def _rss_mb() -> float:
    """Resident memory of this process now."""
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * PAGE_MB


def _children_rss_mb() -> float:
    """Resident memory of this process's children now (the ffmpeg encoder)."""
    total = 0.0
    for task in Path("/proc/self/task").iterdir():
        for pid in (task / "children").read_text().split():
            try:
                status = Path(f"/proc/{pid}/status").read_text()
            except OSError:
                continue
            for line in status.splitlines():
                if line.startswith("VmRSS:"):
                    total += int(line.split()[1]) / 1024
    return total


def _fly(args: argparse.Namespace, video_path: Path | None) -> dict:
    """One mission in this process, with or without the video; its figures."""
    from spibot.experiments.mission import MissionConfig, run_mission
    from spibot.experiments.video import MissionVideo, VideoSettings, parse_video_size

    load = os.getloadavg()[0]
    wall0, cpu0 = time.perf_counter(), time.process_time()
    video = None
    if video_path is not None:
        width, height = parse_video_size(args.size)
        settings = VideoSettings(fps=args.fps, width=width, height=height, view=args.view)
        video = MissionVideo(video_path, settings)
    render = {"s": 0.0}
    rss_marks: list[float] = []
    ffmpeg_rss: list[float] = [0.0]
    config = (
        MissionConfig() if args.sim_time is None else MissionConfig(max_sim_time_s=args.sim_time)
    )
    horizon = config.max_sim_time_s

    def capture(world) -> None:
        t0 = time.perf_counter()
        video.capture(world)
        render["s"] += time.perf_counter() - t0

    def on_tick(t: float, label: str) -> None:
        if round(t * 50) % 500 == 0:  # every 10 s of simulated time
            rss_marks.append(round(_rss_mb(), 1))
            ffmpeg_rss.append(_children_rss_mb())

    result = run_mission(
        args.scenario,
        args.seed,
        config=config,
        on_tick=on_tick,
        frame_callback=capture if video else None,
        frame_period_s=video.frame_period_s if video else 0.1,
        on_step=video.note if video else None,
    )
    if video is not None:
        t0 = time.perf_counter()
        video.close()
        render["s"] += time.perf_counter() - t0
    wall = time.perf_counter() - wall0
    children = resource.getrusage(resource.RUSAGE_CHILDREN)  # CPU only: its ru_maxrss
    # counts the forked Python before ffmpeg's exec
    n = len(rss_marks)
    quarters = [rss_marks[min(n - 1, max(0, round(q * n) - 1))] for q in (0.25, 0.5, 0.75, 1.0)]
    figures = {
        "scenario": args.scenario,
        "seed": args.seed,
        "sim_time_s": result.report["sim_time_s"],
        "success": result.report["success"],
        "wall_s": round(wall, 1),
        "cpu_s": round(time.process_time() - cpu0, 1),
        "peak_rss_mb": round(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024, 1),
        "rss_mb_by_quarter": quarters if n else [],
        "load_avg_1min": round(load, 2),
        "horizon_s": horizon,
    }
    if video is not None:
        figures |= {
            "fps": args.fps,
            "size": args.size,
            "view": args.view,
            "frames": video.frames,
            "video_s": round(video.frames / args.fps, 2),
            "size_mb": round(video.path.stat().st_size / 1e6, 2),
            "render_s": round(render["s"], 1),
            "ffmpeg_rss_mb": round(max(ffmpeg_rss), 1),
            "ffmpeg_cpu_s": round(children.ru_utime + children.ru_stime, 1),
        }
    return figures


def _child(args: argparse.Namespace, kind: str, workdir: Path) -> dict:
    """Run one configuration in a fresh process; its JSON figures."""
    argv = [sys.executable, __file__, "--child", kind, "--workdir", str(workdir)]
    argv += ["--scenario", args.scenario, "--seed", str(args.seed), "--fps", str(args.fps)]
    argv += ["--size", args.size, "--view", args.view]
    if args.sim_time is not None:
        argv += ["--sim-time", str(args.sim_time)]
    done = subprocess.run(argv, check=True, capture_output=True, text=True)
    return json.loads(done.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=Path("runs/bench/video.json"))
    parser.add_argument("--scenario", default="pontoon")
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--fps", type=float, default=15.0)
    parser.add_argument("--size", default="640x360")
    parser.add_argument("--view", default="both")
    parser.add_argument("--sim-time", type=float, help="cap the mission (s; a quick check)")
    parser.add_argument("--no-plain", action="store_true", help="skip the run without video")
    parser.add_argument("--keep", type=Path, help="copy the mp4 here")
    parser.add_argument("--child", choices=("video", "plain"), help=argparse.SUPPRESS)
    parser.add_argument("--workdir", type=Path, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        path = args.workdir / "mission.mp4" if args.child == "video" else None
        print(json.dumps(_fly(args, path)))
        return
    with tempfile.TemporaryDirectory(prefix="bench-video-") as tmp:
        results = {"video": _child(args, "video", Path(tmp))}
        if args.keep:
            args.keep.parent.mkdir(parents=True, exist_ok=True)
            args.keep.write_bytes((Path(tmp) / "mission.mp4").read_bytes())
        if not args.no_plain:
            results["plain"] = _child(args, "plain", Path(tmp))
    for kind, figures in results.items():
        print(f"{kind:>6}: " + ", ".join(f"{k} {v}" for k, v in figures.items()))
    args.out.parent.mkdir(parents=True, exist_ok=True)
    args.out.write_text(json.dumps(results, indent=1) + "\n")
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
