"""`spibot replay`: re-render a logged mission to an mp4, or show it in MuJoCo's viewer."""

from __future__ import annotations

from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

from spibot.config import ConfigError
from spibot.experiments.replay.logged import LoggedMission, read_logged_mission
from spibot.experiments.video import VideoSettings


def run_replay_command(
    log: Path,
    video: Path | None,
    settings: VideoSettings,
    t_from: float | None = None,
    t_to: float | None = None,
    viewer: bool = False,
    console: Console | None = None,
) -> dict:
    """Replay `log` into `video` and/or the viewer; returns what was done (for --json, tests).

    Raises ConfigError (ReplayError) for a log that cannot be replayed or no display.
    """
    console = console or Console(stderr=True)
    if video is None and not viewer:
        raise ConfigError("give --video FILE.mp4 or --viewer (or both)")
    if t_from is not None and t_to is not None and t_to <= t_from:
        raise ConfigError(f"--to ({t_to}) must be after --from ({t_from})")
    if viewer:
        from spibot.experiments.replay.viewer import require_display

        require_display()  # before reading or rendering anything
    mission = read_logged_mission(log)
    done: dict = {
        "scenario": mission.scenario,
        "seed": mission.seed,
        "states": len(mission.states),
        "log_span_s": [mission.t_first, mission.t_last],
    }
    if video is not None:
        done["video"] = _render(mission, video, settings, t_from, t_to, console)
    if viewer:
        from spibot.experiments.replay.viewer import play_in_viewer

        done["viewer_last_t"] = play_in_viewer(mission, t_from, t_to)
    return done


def _render(
    mission: LoggedMission,
    video: Path,
    settings: VideoSettings,
    t_from: float | None,
    t_to: float | None,
    console: Console,
) -> dict:
    """The video, with a progress bar; what was written."""
    from spibot.experiments.replay.render import replay_video

    with Progress(
        TextColumn("[bold]replay"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
    ) as progress:
        task = progress.add_task("frames", total=None)

        def on_frame(done: int, total: int) -> None:
            if done % 15 == 0 or done == total:
                progress.update(task, completed=done, total=total)

        result = replay_video(mission, video, settings, t_from, t_to, on_frame=on_frame)
    console.print(
        f"wrote {result.path}: {result.frames} frames, {result.t_from:.2f}-{result.t_to:.2f} s "
        f"of {mission.scenario} seed {mission.seed}, view {settings.view}"
    )
    return {
        "path": str(result.path),
        "frames": result.frames,
        "t_from": result.t_from,
        "t_to": result.t_to,
    }
