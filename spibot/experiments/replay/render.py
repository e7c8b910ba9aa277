"""Re-render a logged mission to an mp4: the world rebuilt from its scenario and seed, posed
at every frame from `/sim/state`, drawn from the chosen view and captioned from the log.

Frame k shows the last logged state at or before t_from + k / fps (the log holds ~30 states a
second; a higher frame rate repeats states, a lower one skips them).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from spibot.experiments.replay.logged import LoggedMission, ReplayError
from spibot.experiments.replay.scene import ReplayScene
from spibot.experiments.replay.views import SceneRenderer
from spibot.experiments.video import VideoEncoder, VideoSettings, draw_caption


@dataclass(frozen=True)
class ReplayVideo:
    """What `replay_video` wrote."""

    path: Path
    frames: int
    t_from: float
    t_to: float


def replay_window(
    mission: LoggedMission, t_from: float | None, t_to: float | None
) -> tuple[float, float]:
    """[t_from, t_to] clipped to the logged states; ReplayError for an empty window."""
    start = mission.t_first if t_from is None else max(t_from, mission.t_first)
    end = mission.t_last if t_to is None else min(t_to, mission.t_last)
    if end <= start:
        raise ReplayError(
            f"nothing to replay between --from {t_from} and --to {t_to}: the log's states "
            f"cover {mission.t_first:.2f} s to {mission.t_last:.2f} s"
        )
    return start, end


def frame_times(t_from: float, t_to: float, fps: float) -> np.ndarray:
    """t_from, t_from + 1/fps, ... up to t_to (included when it falls on a frame)."""
    count = int(np.floor((t_to - t_from) * fps + 1e-9)) + 1
    return t_from + np.arange(count) / fps


def replay_video(
    mission: LoggedMission,
    out: Path,
    settings: VideoSettings,
    t_from: float | None = None,
    t_to: float | None = None,
    on_frame: Callable[[int, int], None] | None = None,
) -> ReplayVideo:
    """Write the mission between t_from and t_to (default: all of it) to `out`.

    `on_frame(done, total)` is called after each frame (progress bars).
    """
    start, end = replay_window(mission, t_from, t_to)
    scene = ReplayScene.for_mission(mission.scenario, mission.seed)
    if not mission.states[0].fits(scene.model):
        raise ReplayError(
            f"{mission.path}: its /sim/state does not fit the world rebuilt from "
            f"{mission.scenario} seed {mission.seed} (another version of spibot wrote it?)"
        )
    renderer = SceneRenderer(scene.model, settings.width, settings.height, settings.view)
    encoder = VideoEncoder(Path(out), settings)
    times = frame_times(start, end, settings.fps)
    try:
        for k, t in enumerate(times):
            scene.show(mission.state_at(float(t)))
            frame = renderer.render(scene.data)
            encoder.write(draw_caption(frame, mission.caption(float(t))))
            if on_frame is not None:
                on_frame(k + 1, len(times))
    finally:
        renderer.close()
        encoder.close()
    return ReplayVideo(Path(out), encoder.frames, start, end)
