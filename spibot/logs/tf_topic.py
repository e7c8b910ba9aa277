"""`/tf` (`foxglove.FrameTransforms`): the frame tree at one instant, parent -> child poses.

Each link is (parent frame, child frame, translation xyz, rotation wxyz) of the child in its
parent. Foxglove's 3D panel places every frame-locked scene entity by this tree.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence

from foxglove.messages import FrameTransform, FrameTransforms

from spibot.logs.foxglove_msgs import quaternion, vector3
from spibot.logs.mcap_log import McapLog

TF_TOPIC = "/tf"

FrameLink = tuple[str, str, Sequence[float], Sequence[float]]


def log_transforms(log: McapLog, t: float, links: Iterable[FrameLink]) -> None:
    """One FrameTransforms message with every link of the tree at mission time t."""
    stamp = log.clock.timestamp(t)
    transforms = [
        FrameTransform(
            timestamp=stamp,
            parent_frame_id=parent,
            child_frame_id=child,
            translation=vector3(xyz),
            rotation=quaternion(wxyz),
        )
        for parent, child, xyz, wxyz in links
    ]
    log.write_message(TF_TOPIC, t, FrameTransforms(transforms=transforms))
