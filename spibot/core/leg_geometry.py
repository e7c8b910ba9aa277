"""SPIBOT leg geometry: dimensions of the 2-DOF legs and their forward kinematics (pure numpy).

The same numbers are written into `spibot/sim/assets/spibot/spibot.xml`; a test checks that the
MuJoCo model and these functions agree. Every dimension and its reason is in docs/parameters.md.

Joint conventions (body frame: x forward, y left, z up; joint zero = servo centre, 500 units):
- `<leg>_coxa`: yaw about body z; 0 = the leg's home yaw (JetHexa: +-45, +-90, +-135 deg);
  positive turns the leg counter-clockwise seen from above.
- `<leg>_lift`: positive raises the femur (foot goes up and out); 0 = femur horizontal, tibia
  vertical (the `open` posture); negative swings the tibia inward (closing, grasping).
"""

from __future__ import annotations

import numpy as np

LEG_NAMES: tuple[str, ...] = ("lf", "lm", "lr", "rf", "rm", "rr")
JOINT_NAMES: tuple[str, ...] = tuple(f"{leg}_{j}" for leg in LEG_NAMES for j in ("coxa", "lift"))
N_LEGS = 6
N_JOINTS = 12

# Coxa mounts in the body frame, m (JetHexa: corners (+-93.2, +-51.0) mm, middle (0, +-73.5) mm).
MOUNT_XY = np.array(
    [
        [0.0932, 0.0510],  # lf
        [0.0, 0.0735],  # lm
        [-0.0932, 0.0510],  # lr
        [0.0932, -0.0510],  # rf
        [0.0, -0.0735],  # rm
        [-0.0932, -0.0510],  # rr
    ]
)
# Home yaw of each leg (JetHexa: +-45, +-90, +-135 deg).
HOME_YAW = np.deg2rad([45.0, 90.0, 135.0, -45.0, -90.0, -135.0])
IS_LEFT = np.array([True, True, True, False, False, False])

COXA_LENGTH = 0.045  # coxa axis -> lift axis, m (JetHexa coxa 45.05 mm)
FEMUR_LENGTH = 0.077  # lift axis -> knee, m (JetHexa femur 77.03 mm)
TIBIA_LENGTH = 0.145  # knee -> foot centre, m (fixed 90 deg to the femur; chosen for the open box)
FOOT_RADIUS = 0.010  # rubber foot sphere, m
LIFT_AXIS_Z = -0.015  # lift axes below the body-frame origin (box centre), m

BODY_SIZE = np.array([0.230, 0.160, 0.080])  # body box L x W x H, m
PLATE_SIZE = np.array([0.220, 0.150, 0.004])  # top plate L x W x thickness, m
PLATE_GAP = 0.011  # brackets: top plate underside above the body box top, m

LEG_REACH = float(np.hypot(FEMUR_LENGTH, TIBIA_LENGTH))  # lift axis -> foot centre, m


def foot_in_leg_plane(lift: np.ndarray | float) -> tuple[np.ndarray, np.ndarray]:
    """Foot centre relative to the lift axis: (outward distance, height) for lift angle(s)."""
    lift = np.asarray(lift, dtype=float)
    outward = FEMUR_LENGTH * np.cos(lift) + TIBIA_LENGTH * np.sin(lift)
    up = FEMUR_LENGTH * np.sin(lift) - TIBIA_LENGTH * np.cos(lift)
    return outward, up


def foot_positions(joints: np.ndarray) -> np.ndarray:
    """Foot centres (6, 3) in the body frame for a 12-vector of joint angles (canonical order)."""
    q = np.asarray(joints, dtype=float).reshape(N_LEGS, 2)
    yaw = HOME_YAW + q[:, 0]
    outward, up = foot_in_leg_plane(q[:, 1])
    radial = COXA_LENGTH + outward
    xy = MOUNT_XY + radial[:, None] * np.stack([np.cos(yaw), np.sin(yaw)], axis=1)
    z = LIFT_AXIS_Z + up
    return np.column_stack([xy, z])


def body_bottom_z() -> float:
    """Height of the body box underside in the body frame, m."""
    return float(-BODY_SIZE[2] / 2)


def top_z() -> float:
    """Height of the top plate's upper face in the body frame, m."""
    return float(BODY_SIZE[2] / 2 + PLATE_GAP + PLATE_SIZE[2])


def ground_clearance(lift: float) -> float:
    """Body-underside height above flat ground when all feet stand at this lift angle, m."""
    _, up = foot_in_leg_plane(lift)
    foot_bottom = LIFT_AXIS_Z + float(up) - FOOT_RADIUS
    return body_bottom_z() - foot_bottom


def lift_for_clearance(clearance_m: float) -> float:
    """Lift angle (>= the deepest-reach angle) that gives this body clearance on flat ground."""
    depth = clearance_m - body_bottom_z() + LIFT_AXIS_Z - FOOT_RADIUS  # foot centre below axis
    if not 0.0 < depth <= LEG_REACH:
        raise ValueError(f"clearance {clearance_m} m is out of the legs' reach")
    # up = f sin(q) - t cos(q) = -depth  ->  L sin(q - phi) = -depth, phi = atan2(t, f)
    phi = np.arctan2(TIBIA_LENGTH, FEMUR_LENGTH)
    return float(phi + np.arcsin(-depth / LEG_REACH))


def foot_radius_from_coxa(lift: float) -> float:
    """Horizontal distance coxa axis -> foot centre at this lift angle, m."""
    outward, _ = foot_in_leg_plane(lift)
    return COXA_LENGTH + float(outward)
