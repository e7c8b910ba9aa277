"""Watching a mission while it runs: a Foxglove WebSocket, MuJoCo's viewer, real-time pacing.

`LiveOptions` says what to open (`spibot mission --live [--live-port N] [--speed X]
[--viewer]`); `LiveView.open` starts it and `after_tick(t)` paces the loop to `speed`
simulated seconds per wall second and refreshes the viewer. Pacing only sleeps: the
simulation, its random draws and the report are the same as without it. The viewer shows
the world's own MjData (no copy); it changes nothing unless someone drags a body with the
mouse (MuJoCo's perturbation), which a scripted run never does.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

from spibot.logs.live_server import DEFAULT_HOST, DEFAULT_PORT, LiveServer, LiveServerError

if TYPE_CHECKING:
    from spibot.sim.world import SimWorld


class LiveViewError(RuntimeError):
    """The live view cannot open (no display for the viewer, port in use)."""


@dataclass(frozen=True)
class LiveOptions:
    """What to show while the mission runs; nothing by default."""

    serve: bool = False  # a Foxglove WebSocket server on host:port
    host: str = DEFAULT_HOST
    port: int = DEFAULT_PORT
    speed: float = 1.0  # simulated seconds per wall second
    viewer: bool = False  # MuJoCo's passive viewer
    announce: Callable[[str], None] | None = None  # told the server's URL once it serves

    @property
    def active(self) -> bool:
        return self.serve or self.viewer


def check_display() -> None:
    """Raise LiveViewError unless a window can open here (the viewer needs one)."""
    if sys.platform.startswith("linux") and not (
        os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")
    ):
        raise LiveViewError(
            "--viewer needs a display (DISPLAY / WAYLAND_DISPLAY is not set); "
            "use --live and Foxglove instead, or run it on a desktop session"
        )


class RealTimePacer:
    """Sleeps so that simulated time t is reached no earlier than t / speed wall seconds."""

    def __init__(self, speed: float) -> None:
        if not speed > 0:
            raise ValueError(f"speed must be > 0, got {speed!r}")
        self.speed = speed
        self._wall0: float | None = None

    def wait(self, t: float) -> None:
        now = time.monotonic()
        if self._wall0 is None:
            self._wall0 = now - t / self.speed
        delay = self._wall0 + t / self.speed - now
        if delay > 0:
            time.sleep(delay)


def _open_viewer(world: SimWorld) -> Any:
    check_display()
    try:
        import mujoco.viewer

        return mujoco.viewer.launch_passive(world.model, world.data)
    except Exception as error:  # GLFW / OpenGL failures come in many types
        raise LiveViewError(f"--viewer could not open MuJoCo's viewer: {error}") from error


class LiveView:
    """The open live view of one mission: server (or None), viewer (or None), pacer."""

    def __init__(
        self,
        server: LiveServer | None,
        viewer: Any,
        pacer: RealTimePacer,
        announce: Callable[[str], None] | None = None,
    ) -> None:
        self.server = server
        self._viewer = viewer
        self._pacer = pacer
        self._announce = announce

    @classmethod
    def open(cls, options: LiveOptions, world: SimWorld) -> LiveView:
        """Open the viewer and make the server `options` ask for (LiveViewError if the viewer
        cannot open); `start()` then serves."""
        viewer = _open_viewer(world) if options.viewer else None
        server = LiveServer(options.host, options.port) if options.serve else None
        return cls(server, viewer, RealTimePacer(options.speed), options.announce)

    def start(self) -> None:
        """Start serving (once the log declared its topics); LiveViewError if it cannot."""
        if self.server is not None:
            try:
                self.server.start()
            except LiveServerError as error:
                raise LiveViewError(str(error)) from error
            if self._announce is not None:
                self._announce(self.server.url)

    def after_tick(self, t: float) -> None:
        """Refresh the viewer, then wait for the wall clock to catch up with t."""
        if self._viewer is not None and self._viewer.is_running():
            self._viewer.sync()
        self._pacer.wait(t)

    def close(self) -> None:
        if self._viewer is not None:
            self._viewer.close()
        if self.server is not None:
            self.server.close()
