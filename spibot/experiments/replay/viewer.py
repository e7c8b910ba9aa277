"""Replay a logged mission in MuJoCo's passive viewer, at real speed (or `speed` times it).

The viewer needs a display (X11 or Wayland; macOS always has one); without one
`play_in_viewer` raises ReplayError before building anything. The scene is the mission's own,
terrain at full resolution (a viewer window runs on a real GPU), with the caption (time,
drone phase, robot mode and action) in the top-left corner. The playback holds on the last
state until the window is closed; the viewer's camera controls stay available.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from typing import Any

from spibot.experiments.replay.logged import LoggedMission, ReplayError
from spibot.experiments.replay.render import replay_window
from spibot.experiments.replay.scene import ReplayScene

VIEWER_RATE_HZ = 60.0


def has_display() -> bool:
    """Whether a window can be opened here (X11 or Wayland display, or macOS)."""
    if sys.platform == "darwin":
        return True
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def require_display() -> None:
    """ReplayError (one line) unless a viewer window can be opened here."""
    if not has_display():
        raise ReplayError(
            "--viewer needs a display (DISPLAY or WAYLAND_DISPLAY is not set); "
            "use --video FILE.mp4 instead"
        )


def _launcher() -> Callable[..., Any]:
    try:
        import mujoco.viewer
    except ImportError as error:  # GLFW missing
        raise ReplayError(f"cannot open MuJoCo's viewer: {error}") from error
    return mujoco.viewer.launch_passive


def play_in_viewer(
    mission: LoggedMission,
    t_from: float | None = None,
    t_to: float | None = None,
    speed: float = 1.0,
    launch_passive: Callable[..., Any] | None = None,
) -> float:
    """Show the mission in a viewer window until it is closed; returns the last time shown.

    `launch_passive`: mujoco.viewer.launch_passive (default) or a stand-in for tests.
    """
    if launch_passive is None:
        require_display()
        launch_passive = _launcher()
    start, end = replay_window(mission, t_from, t_to)
    scene = ReplayScene.for_mission(mission.scenario, mission.seed, terrain_samples=None)
    try:
        handle = launch_passive(scene.model, scene.data)
    except Exception as error:  # GLFW could not open a window: say so in one line
        raise ReplayError(f"cannot open MuJoCo's viewer: {error}") from error
    shown = start
    with handle as viewer:
        wall0 = time.monotonic()
        while viewer.is_running():
            shown = min(end, start + (time.monotonic() - wall0) * speed)
            with viewer.lock():
                scene.show(mission.state_at(shown))
            if hasattr(viewer, "set_texts"):
                viewer.set_texts((None, None, "\n".join(mission.caption(shown)), ""))
            viewer.sync()
            time.sleep(1.0 / VIEWER_RATE_HZ)
    return shown
