"""The AprilTag detector is freed in the order the C library needs (no use-after-free)."""

from __future__ import annotations

import gc

import numpy as np

from spibot.drone.perception.camera_model import CameraIntrinsics
from spibot.drone.perception.tag_detector import TagDetector, TagDetectorConfig
from spibot.drone.perception.tags import TagLayout

INTRINSICS = CameraIntrinsics(640, 480, 500.0, 500.0, 320.0, 240.0)


def test_a_collected_detector_frees_the_library_detector_then_its_families():
    detector = TagDetector(TagDetectorConfig(), INTRINSICS, TagLayout())
    inner = detector._detector
    detector.detect(np.zeros((480, 640), dtype=np.uint8))
    assert inner.tag_detector_ptr is not None and inner.tag_families
    del detector
    gc.collect()
    # released by us (the library's own __del__, families first, then does nothing)
    assert inner.tag_detector_ptr is None and inner.tag_families == {}


def test_many_detectors_made_and_dropped_do_not_crash_the_process():
    frame = np.zeros((120, 160), dtype=np.uint8)
    for _ in range(50):
        TagDetector(TagDetectorConfig(), INTRINSICS, TagLayout()).detect(frame)
        gc.collect()
