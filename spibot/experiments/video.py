"""Mission video: frames rendered offscreen (EGL) and streamed to an H.264 encoder as they come.

Nothing is held in memory but the frame being drawn: each frame goes straight into ffmpeg
(`imageio_ffmpeg.write_frames`), so a long mission costs disk, not RAM. One render context
serves the whole video (`spibot.experiments.replay.views.SceneRenderer`), on a copy of the
world's model whose terrain is resampled for drawing (`spibot.experiments.replay.scene`);
the live `SimWorld` is only read. The video's clock is simulation time: frame k shows the
world at t0 + k / fps, so it plays at real speed whatever rate frames are offered at (a
slower capture repeats frames). A caption (time, the robot's mode and action) is drawn on
every frame.

    video = MissionVideo(out / "mission.mp4", VideoSettings(fps=15, width=640, height=360))
    run_mission(..., frame_callback=video.capture, frame_period_s=video.frame_period_s,
                on_step=video.note)
    video.close()
"""

from __future__ import annotations

import shutil
import tempfile
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from pathlib import Path

import cv2
import imageio_ffmpeg
import numpy as np

from spibot.config import ConfigError
from spibot.experiments.replay.scene import ReplayScene
from spibot.experiments.replay.views import DRONE_CAMERA, VIEWS, SceneRenderer
from spibot.logs.camera_topics import log_camera_frame, pinhole_from_fovy
from spibot.logs.mcap_log import McapLog
from spibot.robot.runtime import TickRecord
from spibot.sim.world import SimWorld

MIN_FPS, MAX_FPS = 1.0, 60.0
MIN_SIDE_PX, MAX_WIDTH_PX, MAX_HEIGHT_PX = 64, 3840, 2160
# H.264 at a quality that keeps the legs readable: ~3 MB per minute at 640x360 and 15 fps.
ENCODER_OPTIONS = ["-preset", "veryfast", "-crf", "26", "-movflags", "+faststart"]
FRAME_TIME_TOLERANCE_S = 1e-6  # ticks land on k / fps up to float rounding


@dataclass(frozen=True)
class VideoSettings:
    """Frame rate, frame size in pixels (both even, for yuv420p) and which view to draw."""

    fps: float = 15.0
    width: int = 640
    height: int = 360
    view: str = "both"

    def __post_init__(self) -> None:
        if not MIN_FPS <= self.fps <= MAX_FPS:  # also refuses NaN
            raise ConfigError(f"--video-fps must be in [{MIN_FPS:g}, {MAX_FPS:g}], not {self.fps}")
        check_video_size(self.width, self.height)
        if self.view not in VIEWS:
            raise ConfigError(f"--view must be one of {', '.join(VIEWS)}, not {self.view!r}")


def check_video_size(width: int, height: int) -> None:
    """ConfigError unless both sides are even and within the limits."""
    for side, value, top in (("width", width, MAX_WIDTH_PX), ("height", height, MAX_HEIGHT_PX)):
        if not MIN_SIDE_PX <= value <= top:
            raise ConfigError(f"--video-size {side} must be in [{MIN_SIDE_PX}, {top}], not {value}")
        if value % 2:
            raise ConfigError(
                f"--video-size {side} must be even (H.264 in yuv420p), not {value}; try {value + 1}"
            )


def parse_video_size(text: str) -> tuple[int, int]:
    """ "640x360" -> (640, 360); ConfigError naming --video-size for anything else."""
    parts = text.lower().replace("×", "x").split("x")
    if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
        raise ConfigError(f"--video-size must look like WIDTHxHEIGHT (e.g. 640x360), not {text!r}")
    width, height = (int(p) for p in parts)
    check_video_size(width, height)
    return width, height


class VideoEncoder:
    """An mp4 file written frame by frame (H.264, yuv420p, no resizing)."""

    def __init__(self, path: Path, settings: VideoSettings) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.settings = settings
        self.frames = 0
        self._writer = imageio_ffmpeg.write_frames(
            str(self.path),
            (settings.width, settings.height),
            fps=Fraction(settings.fps).limit_denominator(1001),
            codec="libx264",
            quality=None,
            macro_block_size=2,  # even sides suffice for yuv420p: ffmpeg never rescales
            ffmpeg_log_level="error",
            output_params=ENCODER_OPTIONS,
        )
        self._writer.send(None)  # start ffmpeg
        self._closed = False

    def write(self, frame: np.ndarray) -> None:
        """Append one (height, width, 3) uint8 RGB frame."""
        expected = (self.settings.height, self.settings.width, 3)
        if frame.shape != expected or frame.dtype != np.uint8:
            raise ValueError(f"frame {frame.shape} {frame.dtype}, expected {expected} uint8")
        self._writer.send(np.ascontiguousarray(frame))
        self.frames += 1

    def close(self) -> Path:
        """Finish the file (idempotent)."""
        if not self._closed:
            self._closed = True
            self._writer.close()
        return self.path


def draw_caption(frame: np.ndarray, lines: Sequence[str]) -> np.ndarray:
    """Write `lines` in white on a dark band across the top of `frame` (in place)."""
    if not lines:
        return frame
    height = frame.shape[0]
    scale = max(0.35, height / 720.0)
    line_px = int(30 * scale) + 4
    band = min(height, line_px * len(lines) + 8)
    frame[:band] = (frame[:band].astype(np.uint16) * 2 // 5).astype(np.uint8)
    for i, line in enumerate(lines):
        origin = (8, 4 + line_px * (i + 1) - int(8 * scale))
        cv2.putText(
            frame, line, origin, cv2.FONT_HERSHEY_SIMPLEX, scale, (255, 255, 255), 1, cv2.LINE_AA
        )
    return frame


def mission_caption(t: float, record: TickRecord | None) -> list[str]:
    """The caption of a live mission's frame: time, the robot's mode and action."""
    head = f"t {t:6.2f} s"
    if record is None:
        return [head]
    robot = f"robot: {record.mode} / {record.action}"
    if record.grasp_phase:
        robot += f" ({record.grasp_phase})"
    if record.link_failsafe:
        robot += " - link failsafe"
    return [f"{head}   {robot}"]


CAMERA_LOG_RATE_HZ = 5.0  # drone camera frames into the log: enough to follow, ~1 MB/min


class MissionVideo:
    """A mission's video, streamed to `path` while the mission runs.

    `capture(world)` (the mission's frame callback) draws the frames due up to the world's
    time, `note(world, record)` (its on_step hook) keeps the caption current, `close()`
    finishes the file. Without a path the video goes to a temporary file that `save(path)`
    moves into place.
    """

    def __init__(self, path: Path | None = None, settings: VideoSettings | None = None) -> None:
        self.settings = settings or VideoSettings()
        self._tmpdir: str | None = None
        if path is None:
            self._tmpdir = tempfile.mkdtemp(prefix="spibot-video-")
            path = Path(self._tmpdir) / "mission.mp4"
        self.path = Path(path)
        self._encoder: VideoEncoder | None = None
        self._scene: ReplayScene | None = None
        self._renderer: SceneRenderer | None = None
        self._record: TickRecord | None = None
        self._t0: float | None = None
        self._camera_log: McapLog | None = None
        self._t_next_camera = 0.0

    @property
    def frame_period_s(self) -> float:
        """How often the mission should offer a frame (simulated seconds)."""
        return 1.0 / self.settings.fps

    @property
    def frames(self) -> int:
        """Frames written so far."""
        return 0 if self._encoder is None else self._encoder.frames

    def attach_log(self, log: McapLog) -> None:
        """Also write the drone camera's view into `log` (foxglove.CompressedImage with its
        CameraCalibration) at CAMERA_LOG_RATE_HZ, when the video shows the drone view."""
        self._camera_log = log

    def note(self, world: SimWorld, record: TickRecord) -> None:
        """The robot's latest tick (for the caption)."""
        self._record = record

    def capture(self, world: SimWorld) -> None:
        """Draw the world now and write it for every frame time reached since the last one."""
        t = float(world.data.time)
        if self._encoder is None:
            self._start(world, t)
        assert self._encoder is not None and self._t0 is not None
        due = int(np.floor((t - self._t0) * self.settings.fps + FRAME_TIME_TOLERANCE_S)) + 1
        if due <= self._encoder.frames:
            return
        frame = self.draw(world)
        while self._encoder.frames < due:
            self._encoder.write(frame)

    def draw(self, world: SimWorld) -> np.ndarray:
        """One captioned frame of the world as it is now."""
        assert self._scene is not None and self._renderer is not None
        self._scene.show_world(world)
        frame = self._renderer.render(self._scene.data)
        self._log_camera(float(world.data.time))
        return draw_caption(frame, mission_caption(float(world.data.time), self._record))

    def _log_camera(self, t: float) -> None:
        """The uncaptioned drone view into the log, as the drone's camera would see it."""
        assert self._renderer is not None and self._scene is not None
        view = self._renderer.last_drone_view
        if self._camera_log is None or view is None or t < self._t_next_camera:
            return
        self._t_next_camera = t + 1.0 / CAMERA_LOG_RATE_HZ
        ok, jpeg = cv2.imencode(".jpg", cv2.cvtColor(view, cv2.COLOR_RGB2BGR))
        if not ok:
            return
        height, width = view.shape[:2]
        fovy = float(self._scene.model.cam(DRONE_CAMERA).fovy[0])
        fx, fy, cx, cy = pinhole_from_fovy(width, height, fovy)
        log_camera_frame(self._camera_log, t, jpeg.tobytes(), width, height, fx, fy, cx, cy)

    def _start(self, world: SimWorld, t: float) -> None:
        self._scene = ReplayScene.for_world(world)
        s = self.settings
        self._renderer = SceneRenderer(self._scene.model, s.width, s.height, s.view)
        self._encoder = VideoEncoder(self.path, s)
        self._t0 = t

    def close(self) -> Path:
        """Finish the file and free the render context; returns the video's path."""
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        if self._encoder is not None:
            self._encoder.close()
        return self.path

    def save(self, path: Path | None = None) -> Path:
        """Close, and move the video to `path` if given (the old collect-then-save interface)."""
        self.close()
        if path is None or Path(path) == self.path:
            return self.path
        Path(path).parent.mkdir(parents=True, exist_ok=True)
        shutil.move(str(self.path), str(path))
        if self._tmpdir is not None:
            shutil.rmtree(self._tmpdir, ignore_errors=True)
        self.path = Path(path)
        return self.path
