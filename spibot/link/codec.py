"""App messages <-> standard MAVLink 2 messages (pymavlink common dialect).

Mapping (docs/link_security.md, docs/parameters.md):
- TargetPose      -> TUNNEL (385) addressed to the robot (2, 25), private payload type 32769
                     (`spibot.link.tunnel_pose`). Not LANDING_TARGET: that message has no
                     target ids, so an autopilot on the same radio (PLND_TYPE=1) would take it
                     as its own precision-landing input.
- StartMission, AbortMission, RetryRequest, GraspConfirmed -> COMMAND_LONG MAV_CMD_USER_1..4
                     addressed to the peer, param1 = argument, param2 = mission id,
                     param3 = attempt, param7 = command sequence (`spibot.link.commands`);
                     COMMAND_ACK echoes the sequence in result_param2.
- RobotStatus     -> STATUSTEXT (253), severity INFO, text "RS <action> <load> <tilt_mrad>".
  No standard message carries "current behaviour + load state"; STATUSTEXT is shown by every
  ground station, and NAMED_VALUE_FLOAT/DEBUG_VECT are discouraged for regular traffic. It is
  drone-bound and has no effect on an autopilot.
- Human-readable events: STATUSTEXT whose text does not start with "RS".

Every message with target fields goes to exactly the peer (never broadcast), and the receiver
accepts only frames addressed exactly to itself. Wiring (docs/link_security.md): give the robot
link its own SiK pair, apart from the autopilot's telemetry radio; if a radio must be shared,
route by target ids (mavlink-router or the autopilot's routing) and keep PLND_TYPE at 0.
"""

from __future__ import annotations

import math

from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import (
    AbortMission,
    AppMessage,
    GraspConfirmed,
    RetryRequest,
    RobotStatus,
    StartMission,
    TargetPose,
)
from spibot.link.addresses import (
    DRONE,
    IDENTITIES,
    RADIO_STATUS_MSG_ID,
    ROBOT,
    SIK_SOURCE,
    Identity,
    peer_of,
)
from spibot.link.commands import (
    ABORT_REASON_CODES,
    COMMAND_TYPES,
    MAX_EXACT_FLOAT_INT,
    RETRY_REASON_CODES,
    CodecError,
    Command,
    abort_category,
    command_long,
    command_scope,
    command_seq_of,
    decode_command,
    is_command,
    new_mission_id,
)
from spibot.link.tunnel_pose import TARGET_POSE_PAYLOAD_TYPE, decode_target_pose, target_pose_tunnel

__all__ = [
    "ABORT_REASON_CODES",
    "COMMAND_TYPES",
    "DRONE",
    "IDENTITIES",
    "MAX_EXACT_FLOAT_INT",
    "RADIO_STATUS_MSG_ID",
    "RETRY_REASON_CODES",
    "ROBOT",
    "SENDER_ROLE",
    "SIK_SOURCE",
    "TARGET_POSE_PAYLOAD_TYPE",
    "CodecError",
    "Command",
    "Identity",
    "abort_category",
    "command_ack",
    "command_scope",
    "command_seq_of",
    "from_mavlink",
    "heartbeat",
    "is_command",
    "new_mission_id",
    "peer_of",
    "robot_status_text",
    "status_text",
    "statustext_of",
    "to_mavlink",
]

STATUSTEXT_LEN = 50  # characters in one STATUSTEXT (MAVLink common.xml)
ROBOT_STATUS_PREFIX = "RS"

# Which role sends each app message (the other role receives it).
SENDER_ROLE: dict[type, str] = {
    StartMission: "drone",
    TargetPose: "drone",
    AbortMission: "drone",
    RetryRequest: "robot",
    GraspConfirmed: "robot",
    RobotStatus: "robot",
}


def robot_status_text(msg: RobotStatus) -> str:
    for name, value in (("action", msg.action), ("load_state", msg.load_state)):
        if not value or any(c.isspace() for c in value) or not value.isascii():
            raise ValueError(f"RobotStatus.{name} must be a non-empty ASCII word, got {value!r}")
    if not math.isfinite(msg.tilt_rad):
        raise ValueError("RobotStatus.tilt_rad must be finite")
    text = f"{ROBOT_STATUS_PREFIX} {msg.action} {msg.load_state} {round(msg.tilt_rad * 1000)}"
    if len(text) > STATUSTEXT_LEN:
        raise ValueError(f"RobotStatus text {text!r} is longer than {STATUSTEXT_LEN} chars")
    return text


def to_mavlink(
    msg: AppMessage, target: Identity, command_seq: int = 0, confirmation: int = 0
) -> mavlink2.MAVLink_message:
    """Build the MAVLink message for an app message addressed to `target`."""
    if isinstance(msg, TargetPose):
        return target_pose_tunnel(msg, target)
    if isinstance(msg, RobotStatus):
        return mavlink2.MAVLink_statustext_message(
            mavlink2.MAV_SEVERITY_INFO, robot_status_text(msg).encode("ascii")
        )
    if isinstance(msg, COMMAND_TYPES):
        return command_long(msg, target, command_seq, confirmation)
    raise TypeError(f"not an app message: {msg!r}")


def statustext_of(m: mavlink2.MAVLink_statustext_message) -> str:
    return m.text if isinstance(m.text, str) else m.text.decode("ascii", "replace")


def _decode_statustext(m: mavlink2.MAVLink_statustext_message) -> RobotStatus | None:
    text = statustext_of(m)
    parts = text.split()
    if not parts or parts[0] != ROBOT_STATUS_PREFIX:
        return None  # a human-readable event, not a status report
    if len(parts) != 4:
        raise CodecError(f"malformed RobotStatus text {text!r}")
    try:
        tilt_mrad = int(parts[3])
    except ValueError:
        raise CodecError(f"malformed RobotStatus tilt in {text!r}") from None
    return RobotStatus(action=parts[1], load_state=parts[2], tilt_rad=tilt_mrad / 1000.0)


def from_mavlink(m: mavlink2.MAVLink_message) -> AppMessage | None:
    """The app message a MAVLink message carries, None if it carries none.

    Raises CodecError when the type is right but the content is not a valid app message.
    """
    msg_id = m.get_msgId()
    if msg_id == mavlink2.MAVLINK_MSG_ID_TUNNEL:
        return decode_target_pose(m)
    if msg_id == mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
        return _decode_statustext(m)
    if msg_id == mavlink2.MAVLINK_MSG_ID_COMMAND_LONG:
        return decode_command(m)
    return None


def heartbeat(identity: Identity) -> mavlink2.MAVLink_heartbeat_message:
    return mavlink2.MAVLink_heartbeat_message(
        identity.mav_type,
        mavlink2.MAV_AUTOPILOT_INVALID,
        0,
        0,
        mavlink2.MAV_STATE_ACTIVE,
        3,  # mavlink_version field: always 3 by the spec
    )


def command_ack(
    m: mavlink2.MAVLink_command_long_message, seq: int, result: int
) -> mavlink2.MAVLink_command_ack_message:
    """ACK naming one command instance: result_param2 echoes its sequence number `seq`."""
    header = m.get_header()
    return mavlink2.MAVLink_command_ack_message(
        command=m.command,
        result=result,
        progress=0,
        result_param2=seq,
        target_system=header.srcSystem,
        target_component=header.srcComponent,
    )


def status_text(text: str, severity: int = mavlink2.MAV_SEVERITY_INFO) -> mavlink2.MAVLink_message:
    """A human-readable event (truncated to one 50-char STATUSTEXT)."""
    data = text.encode("ascii", "replace")[:STATUSTEXT_LEN]
    return mavlink2.MAVLink_statustext_message(severity, data)
