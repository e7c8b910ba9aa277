"""App messages <-> standard MAVLink 2 messages (pymavlink common dialect).

Mapping (documented in docs/parameters.md):
- TargetPose      -> LANDING_TARGET (149), frame MAV_FRAME_BODY_FRD, type VISION_FIDUCIAL,
                     position_valid=1, time_usec = t_capture. Robot frame is x fwd, y left,
                     z up (FLU); FRD is x fwd, y right, z down: x_frd = x, y_frd = -y,
                     z_frd = -z, yaw_frd = -yaw. q = (w, x, y, z) of yaw_frd about +z_frd.
- StartMission    -> COMMAND_LONG MAV_CMD_USER_1 (31010), param1 = attempt
- AbortMission    -> COMMAND_LONG MAV_CMD_USER_2 (31011), param1 = abort reason code
- RetryRequest    -> COMMAND_LONG MAV_CMD_USER_3 (31012), param1 = retry reason code
- GraspConfirmed  -> COMMAND_LONG MAV_CMD_USER_4 (31013) ("reel in")
- MAV_CMD_USER_5 (31014) is reserved.
- Every command carries its sender's command sequence number in param7 (exact as float up to
  2**24); COMMAND_ACK echoes it in result_param2 so an ack names one command instance.
- RobotStatus     -> STATUSTEXT (253), severity INFO, text "RS <action> <load> <tilt_mrad>".
  No standard message carries "current behaviour + load state"; STATUSTEXT is shown by every
  ground station, and NAMED_VALUE_FLOAT/DEBUG_VECT are discouraged for regular traffic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import IntEnum

from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import (
    AbortMission,
    AppMessage,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    RobotStatus,
    StartMission,
    TargetPose,
)

STATUSTEXT_LEN = 50  # characters in one STATUSTEXT (MAVLink common.xml)
ROBOT_STATUS_PREFIX = "RS"
RADIO_STATUS_MSG_ID = mavlink2.MAVLINK_MSG_ID_RADIO_STATUS  # injected by SiK radios (109)
MAX_EXACT_FLOAT_INT = 2**24  # integers carried exactly by a float32 command param


class CodecError(ValueError):
    """A MAVLink message has the right type but content that is not a valid app message."""


@dataclass(frozen=True)
class Identity:
    """MAVLink address and HEARTBEAT type of one end of the link."""

    role: str  # "drone" | "robot"
    sysid: int
    compid: int
    mav_type: int


# Drone companion computer on the drone's system id; robot is its own system (a gripper).
DRONE = Identity(
    "drone", 1, mavlink2.MAV_COMP_ID_ONBOARD_COMPUTER, mavlink2.MAV_TYPE_ONBOARD_CONTROLLER
)
ROBOT = Identity("robot", 2, mavlink2.MAV_COMP_ID_USER1, mavlink2.MAV_TYPE_GRIPPER)
IDENTITIES = {"drone": DRONE, "robot": ROBOT}


class Command(IntEnum):
    START_MISSION = mavlink2.MAV_CMD_USER_1  # 31010
    ABORT_MISSION = mavlink2.MAV_CMD_USER_2  # 31011
    RETRY_REQUEST = mavlink2.MAV_CMD_USER_3  # 31012
    GRASP_CONFIRMED = mavlink2.MAV_CMD_USER_4  # 31013


RETRY_REASON_CODES: dict[RetryReason, int] = {
    RetryReason.UNSTABLE: 1,
    RetryReason.GRASP_FAILED: 2,
    RetryReason.TARGET_LOST: 3,
    RetryReason.TIMEOUT: 4,
}
# AbortMission.reason is a free string; the wire carries the code of its category (the text
# before ":", e.g. "grasp_not_verified:1.2N" -> grasp_not_verified). Unknown ones go as OTHER.
ABORT_REASON_CODES: dict[str, int] = {
    "unspecified": 0,
    "operator": 1,
    "link_lost": 2,
    "timeout": 3,
    "unsafe": 4,
    "target_lost": 5,
    "retrieved": 6,
    "max_attempts": 7,
    "low_battery": 8,
    "winch_fault": 9,
    "tether_overload": 10,
    "mission_time": 11,
    "ground_timeout": 12,
    "retry_request": 13,
    "grasp_not_verified": 14,
    "other": 255,
}
_ABORT_BY_CODE = {code: name for name, code in ABORT_REASON_CODES.items()}
_RETRY_BY_CODE = {code: reason for reason, code in RETRY_REASON_CODES.items()}

# Which role sends each app message (the other role receives it).
SENDER_ROLE: dict[type, str] = {
    StartMission: "drone",
    TargetPose: "drone",
    AbortMission: "drone",
    RetryRequest: "robot",
    GraspConfirmed: "robot",
    RobotStatus: "robot",
}
COMMAND_TYPES = (StartMission, AbortMission, RetryRequest, GraspConfirmed)


def is_command(msg: AppMessage) -> bool:
    """Commands need an ack and are retransmitted; the rest are periodic streams."""
    return isinstance(msg, COMMAND_TYPES)


def _command_long(
    command: Command, target: Identity, seq: int, confirmation: int, param1: float = 0.0
) -> mavlink2.MAVLink_command_long_message:
    if not 0 <= seq < MAX_EXACT_FLOAT_INT:
        raise ValueError(f"command sequence {seq} does not fit a float param exactly")
    return mavlink2.MAVLink_command_long_message(
        target.sysid,
        target.compid,
        int(command),
        min(confirmation, 255),
        float(param1),
        0.0,
        0.0,
        0.0,
        0.0,
        0.0,
        float(seq),
    )


def _yaw_quaternion_frd(yaw_flu: float) -> list[float]:
    half = -yaw_flu / 2.0  # yaw about z-up is minus yaw about z-down
    return [math.cos(half), 0.0, 0.0, math.sin(half)]


def abort_category(reason: str) -> str:
    """The part of an abort reason that travels: the text before the first ':'."""
    return reason.split(":", 1)[0]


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
        x, y = float(msg.x_m), float(msg.y_m)
        if not all(math.isfinite(v) for v in (x, y, msg.yaw_rad, msg.t_capture)):
            raise ValueError(f"TargetPose must be finite: {msg}")
        if msg.t_capture < 0:
            raise ValueError("TargetPose.t_capture must be >= 0")
        return mavlink2.MAVLink_landing_target_message(
            time_usec=round(msg.t_capture * 1e6),
            target_num=0,
            frame=mavlink2.MAV_FRAME_BODY_FRD,
            angle_x=0.0,  # no image geometry: the drone sends a metric pose
            angle_y=0.0,
            distance=math.hypot(x, y),
            size_x=0.0,
            size_y=0.0,
            x=x,
            y=-y,
            z=0.0,  # target and robot stand on the same surface
            q=_yaw_quaternion_frd(msg.yaw_rad),
            type=mavlink2.LANDING_TARGET_TYPE_VISION_FIDUCIAL,
            position_valid=1,
        )
    if isinstance(msg, RobotStatus):
        return mavlink2.MAVLink_statustext_message(
            mavlink2.MAV_SEVERITY_INFO, robot_status_text(msg).encode("ascii")
        )
    if isinstance(msg, StartMission):
        if not 0 <= msg.attempt < MAX_EXACT_FLOAT_INT:
            raise ValueError(f"StartMission.attempt out of range: {msg.attempt}")
        return _command_long(Command.START_MISSION, target, command_seq, confirmation, msg.attempt)
    if isinstance(msg, AbortMission):
        code = ABORT_REASON_CODES.get(abort_category(msg.reason), ABORT_REASON_CODES["other"])
        return _command_long(Command.ABORT_MISSION, target, command_seq, confirmation, code)
    if isinstance(msg, RetryRequest):
        code = RETRY_REASON_CODES[RetryReason(msg.reason)]
        return _command_long(Command.RETRY_REQUEST, target, command_seq, confirmation, code)
    if isinstance(msg, GraspConfirmed):
        return _command_long(Command.GRASP_CONFIRMED, target, command_seq, confirmation)
    raise TypeError(f"not an app message: {msg!r}")


def _int_param(value: float, what: str) -> int:
    if not math.isfinite(value) or value != int(value) or not 0 <= value < MAX_EXACT_FLOAT_INT:
        raise CodecError(f"{what} must be a small non-negative integer, got {value!r}")
    return int(value)


def command_seq_of(m: mavlink2.MAVLink_command_long_message) -> int:
    return _int_param(m.param7, "command sequence (param7)")


def _decode_landing_target(m: mavlink2.MAVLink_landing_target_message) -> TargetPose:
    if m.frame != mavlink2.MAV_FRAME_BODY_FRD or m.position_valid != 1:
        raise CodecError(f"LANDING_TARGET frame {m.frame} / position_valid {m.position_valid}")
    w, qx, qy, qz = (float(v) for v in m.q)
    values = (m.x, m.y, w, qx, qy, qz)
    if not all(math.isfinite(v) for v in values) or (w * w + qz * qz) < 1e-6:
        raise CodecError("LANDING_TARGET pose is not finite or its quaternion is degenerate")
    yaw_frd = 2.0 * math.atan2(qz, w)
    yaw = math.remainder(-yaw_frd, 2.0 * math.pi)
    return TargetPose(t_capture=m.time_usec / 1e6, x_m=float(m.x), y_m=-float(m.y), yaw_rad=yaw)


def _decode_statustext(m: mavlink2.MAVLink_statustext_message) -> RobotStatus | None:
    text = m.text if isinstance(m.text, str) else m.text.decode("ascii", "replace")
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


def _decode_command(m: mavlink2.MAVLink_command_long_message) -> AppMessage | None:
    if m.command == Command.START_MISSION:
        return StartMission(attempt=_int_param(m.param1, "StartMission attempt"))
    if m.command == Command.ABORT_MISSION:
        code = _int_param(m.param1, "abort reason")
        if code not in _ABORT_BY_CODE:
            raise CodecError(f"unknown abort reason code {code}")
        return AbortMission(reason=_ABORT_BY_CODE[code])
    if m.command == Command.RETRY_REQUEST:
        code = _int_param(m.param1, "retry reason")
        if code not in _RETRY_BY_CODE:
            raise CodecError(f"unknown retry reason code {code}")
        return RetryRequest(reason=_RETRY_BY_CODE[code])
    if m.command == Command.GRASP_CONFIRMED:
        return GraspConfirmed()
    return None


def from_mavlink(m: mavlink2.MAVLink_message) -> AppMessage | None:
    """The app message a MAVLink message carries, None if it carries none.

    Raises CodecError when the type is right but the content is not a valid app message.
    """
    msg_id = m.get_msgId()
    if msg_id == mavlink2.MAVLINK_MSG_ID_LANDING_TARGET:
        return _decode_landing_target(m)
    if msg_id == mavlink2.MAVLINK_MSG_ID_STATUSTEXT:
        return _decode_statustext(m)
    if msg_id == mavlink2.MAVLINK_MSG_ID_COMMAND_LONG:
        return _decode_command(m)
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
