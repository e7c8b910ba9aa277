"""AprilTag 36h11 detection on a grey frame, with each known tag's pose in the camera frame.

The AprilTag 3 library (`pupil_apriltags`) finds and decodes the quads; each tag of the
`TagLayout` then gets its pose from its four corners by `cv2.solvePnP` with IPPE_SQUARE (the
planar-square solver, which also takes the lens distortion the library's own pose does not).
A region of interest (`roi`) restricts the search to part of the frame: the detector of
`camera_detector` searches around where it last saw the tags, and the whole frame when that
fails. Detections keep the library's decision margin and Hamming distance; tags with more bit
errors than `max_hamming`, a margin under `min_decision_margin` or an unknown id are dropped.
"""

from __future__ import annotations

import math
import weakref

import cv2
import numpy as np
import pupil_apriltags
from pydantic import Field

from spibot.config import ParamsModel
from spibot.drone.perception.camera_model import CameraIntrinsics
from spibot.drone.perception.tags import TagDetection, TagLayout

Roi = tuple[int, int, int, int]  # x0, y0, x1, y1 (pixels, x1 and y1 exclusive)


def _release(detector: pupil_apriltags.Detector) -> None:
    """Free the library's detector, then its tag families (the order its own C demo uses).

    pupil_apriltags' `__del__` frees the families first, and destroying the detector then
    reads them: a use-after-free that segfaulted a test worker at garbage collection here
    (pupil-labs/apriltags#46; the same bug fixed in duckietown/lib-dt-apriltags#33). With the
    pointer cleared, its `__del__` does nothing.
    """
    pointer = detector.tag_detector_ptr
    if pointer is None:
        return
    detector.tag_detector_ptr = None
    lib = detector.libc
    lib.apriltag_detector_destroy.restype = None
    lib.apriltag_detector_destroy(pointer)
    for family, handle in detector.tag_families.items():
        destroy = getattr(lib, f"{family}_destroy")
        destroy.restype = None
        destroy(handle)
    detector.tag_families = {}


class TagDetectorConfig(ParamsModel):
    """AprilTag detector settings (docs/parameters.md, Camera perception)."""

    family: str = Field("tag36h11", description="Tag family (SPIBOT's plate tags: 36h11).")
    quad_decimate: float = Field(
        1.0,
        ge=1.0,
        le=4.0,
        description="Quad search on a 1/d image; 1: full resolution (80 mm tags are ~25 px).",
    )
    quad_sigma: float = Field(0.0, ge=0.0, le=2.0, description="Gaussian blur before the search.")
    nthreads: int = Field(1, ge=1, le=16, description="Detector threads (one core budgeted).")
    refine_edges: bool = Field(True, description="Snap quad edges to the full-resolution image.")
    decode_sharpening: float = Field(
        0.25, ge=0.0, le=2.0, description="Sharpening of the decoded bits (library default)."
    )
    max_hamming: int = Field(1, ge=0, le=3, description="Most bit errors a kept tag may have.")
    min_decision_margin: float = Field(
        15.0, ge=0.0, description="Least decision margin a kept tag may have (library units)."
    )


def _object_points(size_m: float) -> np.ndarray:
    """The tag's corners in its own frame, in IPPE_SQUARE's order (bottom-left, bottom-right,
    top-right, top-left as the tag reads, for x right and y down)."""
    h = size_m / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


class TagDetector:
    """Finds the layout's tags in grey frames of one camera."""

    def __init__(
        self, config: TagDetectorConfig, intrinsics: CameraIntrinsics, layout: TagLayout
    ) -> None:
        self.config = config
        self.intrinsics = intrinsics
        self.layout = layout
        self._sizes = layout.sizes()
        self._k = intrinsics.camera_matrix()
        self._dist = intrinsics.distortion_array()
        self._objects = {i: _object_points(s) for i, s in self._sizes.items()}
        self._detector = pupil_apriltags.Detector(
            families=config.family,
            nthreads=config.nthreads,
            quad_decimate=config.quad_decimate,
            quad_sigma=config.quad_sigma,
            refine_edges=int(config.refine_edges),
            decode_sharpening=config.decode_sharpening,
        )
        weakref.finalize(self, _release, self._detector)

    def detect(self, image: np.ndarray, roi: Roi | None = None) -> list[TagDetection]:
        """Known tags in `image` (grey uint8), searched inside `roi` (default: everywhere)."""
        if image.ndim != 2 or image.dtype != np.uint8:
            raise ValueError(f"expected a grey uint8 image, got {image.dtype} {image.shape}")
        x0, y0 = 0, 0
        if roi is not None:
            x0, y0, x1, y1 = roi
            image = image[y0:y1, x0:x1]
        raw = self._detector.detect(np.ascontiguousarray(image))
        found: list[TagDetection] = []
        cfg = self.config
        for det in raw:
            if det.tag_id not in self._sizes or det.hamming > cfg.max_hamming:
                continue
            if det.decision_margin < cfg.min_decision_margin:
                continue
            # AprilTag lists the corners top-right, top-left, bottom-left, bottom-right as the
            # tag reads upright; IPPE_SQUARE's object points then make the tag's x point left.
            # Half a turn round the list: x right, y down as it reads, z into the tag.
            corners = np.asarray(det.corners, dtype=float)[[2, 3, 0, 1]] + (x0, y0)
            pose = self._pose(det.tag_id, corners)
            if pose is None:
                continue
            rotation, translation, rms = pose
            found.append(
                TagDetection(
                    tag_id=int(det.tag_id),
                    corners=corners,
                    center=np.asarray(det.center, dtype=float) + (x0, y0),
                    decision_margin=float(det.decision_margin),
                    hamming=int(det.hamming),
                    size_m=self._sizes[det.tag_id],
                    rotation=rotation,
                    translation=translation,
                    reprojection_px=rms,
                )
            )
        return found

    def _pose(
        self, tag_id: int, corners: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """Tag -> camera rotation, tag centre (camera frame, m), RMS reprojection error (px)."""
        obj = self._objects[tag_id]
        ok, rvec, tvec = cv2.solvePnP(
            obj, corners, self._k, self._dist, flags=cv2.SOLVEPNP_IPPE_SQUARE
        )
        if not ok or not np.all(np.isfinite(tvec)) or float(tvec[2, 0]) <= 0.0:
            return None
        projected, _ = cv2.projectPoints(obj, rvec, tvec, self._k, self._dist)
        rms = math.sqrt(float(np.mean(np.sum((projected[:, 0, :] - corners) ** 2, axis=1))))
        rotation, _ = cv2.Rodrigues(rvec)
        return rotation, tvec[:, 0].astype(float), rms
