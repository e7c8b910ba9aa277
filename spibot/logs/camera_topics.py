"""The drone camera's topics, for missions whose frames are rendered (video, replay).

`log_camera_frame` writes one JPEG on `/drone/camera/image` (`foxglove.CompressedImage`) and
its pinhole model on `/drone/camera/calibration` (`foxglove.CameraCalibration`, no
distortion), both in `frame_id` (default `camera`: the optical frame the mission's `/tf`
places under `drone`, z forward, x right, y down). Foxglove's Image panel shows the image;
its 3D panel draws the camera frustum and can project the scene into it.
`pinhole_from_fovy` gives the intrinsics of a MuJoCo camera (square pixels, centred).
"""

from __future__ import annotations

import math

from foxglove.messages import CameraCalibration, CompressedImage

from spibot.logs.mcap_log import McapLog

CAMERA_FRAME = "camera"
CAMERA_IMAGE_TOPIC = "/drone/camera/image"
CAMERA_CALIBRATION_TOPIC = "/drone/camera/calibration"


def pinhole_from_fovy(
    width: int, height: int, fovy_deg: float
) -> tuple[float, float, float, float]:
    """(fx, fy, cx, cy) in pixels of a camera with vertical field of view `fovy_deg`."""
    fy = (height / 2.0) / math.tan(math.radians(fovy_deg) / 2.0)
    return fy, fy, width / 2.0, height / 2.0


def log_camera_frame(
    log: McapLog,
    t: float,
    jpeg_bytes: bytes,
    width: int,
    height: int,
    fx: float,
    fy: float,
    cx: float,
    cy: float,
    frame_id: str = CAMERA_FRAME,
) -> None:
    """One rendered camera frame (JPEG bytes) at mission time t, with its calibration."""
    stamp = log.clock.timestamp(t)
    log.write_message(
        CAMERA_IMAGE_TOPIC,
        t,
        CompressedImage(timestamp=stamp, frame_id=frame_id, data=jpeg_bytes, format="jpeg"),
    )
    log.write_message(
        CAMERA_CALIBRATION_TOPIC,
        t,
        CameraCalibration(
            timestamp=stamp,
            frame_id=frame_id,
            width=int(width),
            height=int(height),
            distortion_model="plumb_bob",
            D=[0.0] * 5,
            K=[fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
            R=[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            P=[fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
        ),
    )
