"""The drone camera's topics: a JPEG with its pinhole calibration, in the optical frame."""

from __future__ import annotations

import base64
import math

import pytest
from mcap.reader import make_reader

from spibot.logs.camera_topics import (
    CAMERA_CALIBRATION_TOPIC,
    CAMERA_IMAGE_TOPIC,
    log_camera_frame,
    pinhole_from_fovy,
)
from spibot.logs.mcap_log import McapLog


def test_a_frame_and_its_calibration_land_on_their_topics(tmp_path, decode):
    fx, fy, cx, cy = pinhole_from_fovy(640, 480, 67.0)
    assert fx == fy == pytest.approx(240 / math.tan(math.radians(33.5)))
    assert (cx, cy) == (320.0, 240.0)
    jpeg = b"\xff\xd8\xff\xe0fake-jpeg\xff\xd9"
    path = tmp_path / "c.mcap"
    with McapLog(path) as log:
        log_camera_frame(log, 1.0, jpeg, 640, 480, fx, fy, cx, cy)
        log_camera_frame(log, 1.1, jpeg, 640, 480, fx, fy, cx, cy, frame_id="side")
    with open(path, "rb") as f:
        got = [(s, c.topic, m) for s, c, m in make_reader(f).iter_messages()]
    assert [(s.name, topic, m.log_time) for s, topic, m in got[:2]] == [
        ("foxglove.CompressedImage", CAMERA_IMAGE_TOPIC, 1_000_000_000),
        ("foxglove.CameraCalibration", CAMERA_CALIBRATION_TOPIC, 1_000_000_000),
    ]
    image = decode(got[0][0], got[0][2].data)
    assert image["format"] == "jpeg" and image["frameId"] == "camera"
    assert base64.b64decode(image["data"]) == jpeg
    calibration = decode(got[1][0], got[1][2].data)
    assert (calibration["width"], calibration["height"]) == (640, 480)
    assert calibration["K"] == pytest.approx([fx, 0, cx, 0, fy, cy, 0, 0, 1])
    assert calibration["P"][:3] == pytest.approx([fx, 0, cx])
    assert decode(got[2][0], got[2][2].data)["frameId"] == "side"
