"""The mission video renders the drone camera beside a side view, offscreen."""

from __future__ import annotations

import imageio.v2 as imageio
import numpy as np

from spibot.experiments.video import MissionVideo
from spibot.sim.world import SimWorld
from spibot.world.scenarios import sample_episode


def test_video_frames_show_both_views_and_save_as_mp4(tmp_path):
    world = SimWorld(sample_episode("flat", 2))
    video = MissionVideo(width=320, height=240)  # multiples of 16 for H.264
    for _ in range(3):
        world.step()
        video.capture(world)
    path = video.save(tmp_path / "m.mp4")
    reader = imageio.get_reader(path)
    first = reader.get_data(0)
    reader.close()
    assert first.shape[:2] == (240, 640)
    left, right = first[:, :320], first[:, 320:]
    assert left.std() > 5 and right.std() > 5  # both views show a scene, not a blank frame
    assert not np.array_equal(left, right)
