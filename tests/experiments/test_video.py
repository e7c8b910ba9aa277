"""The mission video: streamed to disk frame by frame, sized and timed as asked, captioned."""

from __future__ import annotations

import logging

import imageio.v2 as imageio
import numpy as np
import pytest
from typer.testing import CliRunner

from spibot.cli import app
from spibot.config import ConfigError
from spibot.experiments.video import (
    MissionVideo,
    VideoEncoder,
    VideoSettings,
    draw_caption,
    parse_video_size,
)
from spibot.sim.world import SimWorld
from spibot.world.scenarios import sample_episode

runner = CliRunner()


def _frames(path) -> tuple[list[np.ndarray], dict]:
    reader = imageio.get_reader(path)
    frames = [reader.get_data(i) for i in range(reader.count_frames())]
    meta = reader.get_meta_data()
    reader.close()
    return frames, meta


def test_frames_stream_to_disk_with_both_views_and_a_caption(tmp_path):
    world = SimWorld(sample_episode("flat", 2))
    video = MissionVideo(tmp_path / "m.mp4", VideoSettings(fps=10, width=320, height=180))
    t0 = None
    for _ in range(25):  # 0.5 s of ticks, each offering a frame
        t = world.step()
        t0 = t if t0 is None else t0
        video.capture(world)
    path = video.close()
    frames, meta = _frames(path)
    assert len(frames) == video.frames == int(np.floor((t - t0) * 10 + 1e-6)) + 1
    assert meta["fps"] == 10 and frames[0].shape == (180, 320, 3)
    left, right = frames[-1][30:, :160], frames[-1][30:, 160:]
    assert left.std() > 5 and right.std() > 5  # both views show a scene, not a blank frame
    assert not np.array_equal(left, right)
    assert frames[-1][:12].mean() < frames[-1][40:80].mean()  # the caption's dark band


def test_the_video_clock_is_simulation_time(tmp_path):
    """Frames offered every 0.1 s into a 15 fps video: repeated, so it plays at real speed."""
    world = SimWorld(sample_episode("flat", 2))
    video = MissionVideo(tmp_path / "m.mp4", VideoSettings(fps=15, width=160, height=90))
    times = []
    for k in range(50):
        t = world.step()
        if k % 5 == 0:
            times.append(t)
            video.capture(world)
    video.close()
    expected = int(np.floor((times[-1] - times[0]) * 15 + 1e-6)) + 1
    assert video.frames == expected == len(_frames(video.path)[0])


def test_save_moves_the_streamed_file_into_place(tmp_path):
    world = SimWorld(sample_episode("flat", 2))
    video = MissionVideo(settings=VideoSettings(fps=5, width=128, height=72, view="drone"))
    for _ in range(10):
        world.step()
        video.capture(world)
    path = video.save(tmp_path / "out" / "mission.mp4")
    assert path == tmp_path / "out" / "mission.mp4" and path.stat().st_size > 500
    assert _frames(path)[0][0].shape == (72, 128, 3)


def test_sizes_are_checked_and_frames_never_resized(tmp_path, caplog):
    assert parse_video_size("640x360") == (640, 360)
    assert parse_video_size(" 1280 X 720 ") == (1280, 720)
    for bad, needle in (("641x360", "even"), ("640x361", "even"), ("12x12", "[64"), ("wide", "x")):
        with pytest.raises(ConfigError, match=needle.replace("[", r"\[")):
            parse_video_size(bad)
    with pytest.raises(ConfigError, match="--video-fps"):
        VideoSettings(fps=0.5)
    with pytest.raises(ConfigError, match="view"):
        VideoSettings(view="top")
    caplog.set_level(logging.WARNING)
    encoder = VideoEncoder(tmp_path / "odd16.mp4", VideoSettings(fps=5, width=322, height=182))
    for shade in range(5):
        encoder.write(np.full((182, 322, 3), 40 * shade, dtype=np.uint8))
    encoder.close()
    frames, _ = _frames(tmp_path / "odd16.mp4")
    assert len(frames) == 5 and frames[0].shape == (182, 322, 3)  # not padded to 192 x 336
    assert "resizing" not in caplog.text
    with pytest.raises(ValueError, match="expected"):
        VideoEncoder(tmp_path / "x.mp4", VideoSettings()).write(np.zeros((10, 10, 3), np.uint8))


def test_caption_darkens_a_band_and_writes_on_it():
    frame = np.full((360, 640, 3), 200, dtype=np.uint8)
    draw_caption(frame, ["t  12.34 s   robot: ground / approaching"])
    band = frame[:30]
    assert band.min() < 100 and band.max() > 200  # dark band, white letters
    assert (frame[60:] == 200).all()


def _mission_args(tmp_path) -> list[str]:
    cfg = tmp_path / "short.yaml"
    cfg.write_text("max_sim_time_s: 2\n")
    out = tmp_path / "run"
    return ["mission", "--scenario", "flat", "--seed", "2", "--out", str(out), "--config", str(cfg)]


def test_mission_command_writes_a_video_at_real_speed(tmp_path):
    result = runner.invoke(app, [*_mission_args(tmp_path), "--video"])
    assert result.exit_code == 0, result.output
    frames, meta = _frames(tmp_path / "run" / "mission.mp4")
    assert abs(len(frames) / meta["fps"] - 2.0) <= 2 / meta["fps"]  # 2 s of mission


def test_a_rendered_mission_logs_the_drone_camera_for_foxglove(tmp_path):
    from mcap.reader import make_reader

    result = runner.invoke(app, [*_mission_args(tmp_path), "--video"])
    assert result.exit_code == 0, result.output
    images, calibrations = [], []
    with open(tmp_path / "run" / "log.mcap", "rb") as fh:
        for schema, channel, message in make_reader(fh).iter_messages(
            topics=["/drone/camera/image", "/drone/camera/calibration"]
        ):
            bucket = images if channel.topic.endswith("image") else calibrations
            bucket.append((schema.name, message.data))
    assert images and len(images) == len(calibrations)
    assert {name for name, _ in images} == {"foxglove.CompressedImage"}
    assert {name for name, _ in calibrations} == {"foxglove.CameraCalibration"}
    assert 8 <= len(images) <= 12  # 5 Hz over 2 s of mission
    assert b"\xff\xd8" in images[0][1]  # a JPEG inside the protobuf message


def test_mission_video_options_take_effect(tmp_path):
    options = ["--video", "--video-fps", "5", "--video-size", "320x180", "--video-view", "side"]
    result = runner.invoke(app, [*_mission_args(tmp_path), *options])
    assert result.exit_code == 0, result.output
    frames, meta = _frames(tmp_path / "run" / "mission.mp4")
    assert meta["fps"] == 5 and frames[0].shape == (180, 320, 3)
    assert 9 <= len(frames) <= 11


@pytest.mark.parametrize(
    ("options", "needle"),
    [
        (["--video-size", "641x360"], "even"),
        (["--video-size", "huge"], "WIDTHxHEIGHT"),
        (["--video-fps", "0"], "--video-fps"),
        (["--video-fps", "nan"], "--video-fps"),
        (["--video-view", "top"], "--video-view"),
    ],
)
def test_bad_video_options_exit_2_before_the_mission(tmp_path, monkeypatch, options, needle):
    import spibot.commands.mission as command

    def tripwire(*args, **kwargs):
        raise AssertionError("the mission started")

    monkeypatch.setattr(command, "run_mission", tripwire)
    result = runner.invoke(app, [*_mission_args(tmp_path), "--video", *options])
    assert result.exit_code == 2, result.output
    assert needle in result.output and "Traceback" not in result.output
