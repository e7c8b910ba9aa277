"""Generate the two AprilTag 36h11 textures of SPIBOT's top plate (run once; PNGs are committed).

Each PNG is the 8x8-cell tag (6x6 data bits inside a black border) from OpenCV's aruco module,
plus one white quiet-zone cell on every side (10x10 cells), nearest-neighbour scaled so the
texture stays sharp in MuJoCo. Tag ids: 0 = front plate half, 1 = rear plate half.

    python -m spibot.sim.make_tags
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

ASSET_DIR = Path(__file__).parent / "assets" / "spibot"
TAG_IDS: tuple[int, ...] = (0, 1)
CELL_PX = 32  # pixels per tag cell
TAG_CELLS = 8  # 6 data cells + 2 border cells (36h11)
QUIET_CELLS = 1  # white margin cells per side


def tag_image(tag_id: int) -> np.ndarray:
    """Grey image (uint8) of one AprilTag 36h11 with its white quiet zone."""
    dictionary = cv2.aruco.getPredefinedDictionary(cv2.aruco.DICT_APRILTAG_36h11)
    marker = cv2.aruco.generateImageMarker(dictionary, tag_id, TAG_CELLS * CELL_PX)
    pad = QUIET_CELLS * CELL_PX
    return cv2.copyMakeBorder(marker, pad, pad, pad, pad, cv2.BORDER_CONSTANT, value=255)


def tag_path(tag_id: int) -> Path:
    return ASSET_DIR / f"tag36h11_{tag_id}.png"


def main() -> None:
    ASSET_DIR.mkdir(parents=True, exist_ok=True)
    for tag_id in TAG_IDS:
        image = cv2.cvtColor(tag_image(tag_id), cv2.COLOR_GRAY2RGB)
        cv2.imwrite(str(tag_path(tag_id)), image)
        print(tag_path(tag_id))


if __name__ == "__main__":
    main()
