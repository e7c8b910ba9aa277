"""TargetPose <-> TUNNEL (385), addressed to the robot, with a private payload type.

Why not LANDING_TARGET (149), the natural carrier (link.md)? It has no target_system or
target_component: every autopilot that hears it may take it as its own precision-landing input
(ArduPilot with PLND_TYPE=1 does). On a radio shared with the drone's autopilot, a target pose
"relative to the robot" would then steer the drone. TUNNEL carries target ids, so a MAVLink
router or autopilot leaves a frame for (2, 25) alone, and its payload type 32768-65535 is the
range MAVLink reserves for local/private use, which no autopilot interprets.

Payload (little-endian, PAYLOAD_LAYOUT; the remaining bytes of the 128 are zero):
    version   u8   PAYLOAD_VERSION
    time_usec u64  t_capture in microseconds (drone clock = sim clock)
    x_m       f32  target position in the robot frame (x forward, y left: FLU)
    y_m       f32
    yaw_rad   f32  target yaw in the robot frame (counter-clockwise positive)
Float32 keeps well under a millimetre at the distances involved.
"""

from __future__ import annotations

import math
import struct

from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import TargetPose
from spibot.link.addresses import Identity
from spibot.link.commands import CodecError

TARGET_POSE_PAYLOAD_TYPE = 32769  # MAV_TUNNEL_PAYLOAD_TYPE >= 32768: local/private use
PAYLOAD_VERSION = 1
PAYLOAD_LAYOUT = struct.Struct("<BQfff")
TUNNEL_PAYLOAD_BYTES = 128  # TUNNEL.payload is uint8_t[128]
MAX_TIME_USEC = 2**63  # keeps t_capture an ordinary float


def target_pose_tunnel(msg: TargetPose, target: Identity) -> mavlink2.MAVLink_tunnel_message:
    """The TUNNEL frame carrying `msg`, addressed to exactly `target` (the robot)."""
    values = (float(msg.t_capture), float(msg.x_m), float(msg.y_m), float(msg.yaw_rad))
    if not all(math.isfinite(v) for v in values):
        raise ValueError(f"TargetPose must be finite: {msg}")
    if msg.t_capture < 0:
        raise ValueError("TargetPose.t_capture must be >= 0")
    time_usec = round(msg.t_capture * 1e6)
    if time_usec >= MAX_TIME_USEC:
        raise ValueError(f"TargetPose.t_capture {msg.t_capture} is out of range")
    yaw = math.remainder(values[3], 2.0 * math.pi)
    try:
        body = PAYLOAD_LAYOUT.pack(PAYLOAD_VERSION, time_usec, values[1], values[2], yaw)
    except (OverflowError, struct.error):
        raise ValueError(f"TargetPose does not fit float32: {msg}") from None
    payload = list(body) + [0] * (TUNNEL_PAYLOAD_BYTES - len(body))
    return mavlink2.MAVLink_tunnel_message(
        target.sysid, target.compid, TARGET_POSE_PAYLOAD_TYPE, len(body), payload
    )


def decode_target_pose(m: mavlink2.MAVLink_tunnel_message) -> TargetPose | None:
    """The TargetPose in a TUNNEL frame; None if its payload type is not ours.

    Raises CodecError for our payload type with malformed content (never anything else).
    """
    if m.payload_type != TARGET_POSE_PAYLOAD_TYPE:
        return None
    if m.payload_length != PAYLOAD_LAYOUT.size:
        raise CodecError(
            f"TargetPose payload of {m.payload_length} bytes, not {PAYLOAD_LAYOUT.size}"
        )
    body = bytes(m.payload[: PAYLOAD_LAYOUT.size])
    version, time_usec, x, y, yaw = PAYLOAD_LAYOUT.unpack(body)
    if version != PAYLOAD_VERSION:
        raise CodecError(f"TargetPose payload version {version}, expected {PAYLOAD_VERSION}")
    if not all(math.isfinite(v) for v in (x, y, yaw)) or time_usec >= MAX_TIME_USEC:
        raise CodecError("TargetPose payload is not finite")
    return TargetPose(
        t_capture=time_usec / 1e6,
        x_m=float(x),
        y_m=float(y),
        yaw_rad=math.remainder(float(yaw), 2.0 * math.pi),
    )
