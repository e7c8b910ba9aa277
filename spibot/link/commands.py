"""App commands <-> COMMAND_LONG: command ids, reason codes, and the param layout.

- StartMission   MAV_CMD_USER_1 (31010)
- AbortMission   MAV_CMD_USER_2 (31011), param1 = abort reason code (of its category)
- RetryRequest   MAV_CMD_USER_3 (31012), param1 = retry reason code
- GraspConfirmed MAV_CMD_USER_4 (31013) ("reel in"); MAV_CMD_USER_5 (31014) is reserved.

Param layout, the same for every command (all integers, exact in a float32 below 2**24):
    param1 command argument (reason code; 0 when the command has none)
    param2 mission id: the drone's id of the mission run (0 = unscoped)
    param3 attempt number within that mission (0 = unscoped)
    param4-6 unused (0)
    param7 the sender's command sequence number; COMMAND_ACK.result_param2 echoes it
Mission id and attempt let the application ignore a command of another mission or attempt
even when its signature is valid (e.g. a stale AbortMission). The endpoint only carries them;
the robot runtime and the drone manager decide (docs/link_security.md).
"""

from __future__ import annotations

import math
import secrets
from enum import IntEnum

import numpy as np
from pymavlink.dialects.v20 import common as mavlink2

from spibot.core.messages import (
    AbortMission,
    AppMessage,
    GraspConfirmed,
    RetryReason,
    RetryRequest,
    StartMission,
)
from spibot.link.addresses import Identity

MAX_EXACT_FLOAT_INT = 2**24  # integers carried exactly by a float32 command param
COMMAND_TYPES = (StartMission, AbortMission, RetryRequest, GraspConfirmed)
CommandMessage = StartMission | AbortMission | RetryRequest | GraspConfirmed


class CodecError(ValueError):
    """A MAVLink message has the right type but content that is not a valid app message."""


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
    RetryReason.DEVICE_FAULT: 5,
    RetryReason.TARGET_DROPPED: 6,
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
    "robot_fault": 15,
    "wire_snapped": 16,
    "other": 255,
}
_ABORT_BY_CODE = {code: name for name, code in ABORT_REASON_CODES.items()}
_RETRY_BY_CODE = {code: reason for reason, code in RETRY_REASON_CODES.items()}


def is_command(msg: AppMessage) -> bool:
    """Commands need an ack and are retransmitted; the rest are periodic streams."""
    return isinstance(msg, COMMAND_TYPES)


def abort_category(reason: str) -> str:
    """The part of an abort reason that travels: the text before the first ':'."""
    return reason.split(":", 1)[0]


def command_scope(msg: AppMessage) -> tuple[int, int] | None:
    """(mission_id, attempt) a command belongs to; None for a stream message."""
    if not is_command(msg):
        return None
    return (msg.mission_id, msg.attempt)  # type: ignore[union-attr]


def new_mission_id(rng: np.random.Generator | None = None) -> int:
    """A fresh mission id in [1, 2**24): random per mission run (rng: seeded simulation)."""
    if rng is None:
        return 1 + secrets.randbelow(MAX_EXACT_FLOAT_INT - 1)
    return int(rng.integers(1, MAX_EXACT_FLOAT_INT))


def _check_wire_int(value: int, what: str) -> float:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise ValueError(f"{what} must be an integer, got {value!r}")
    if not 0 <= value < MAX_EXACT_FLOAT_INT:
        raise ValueError(f"{what} {value} does not fit a float32 param exactly")
    return float(value)


def _argument_of(msg: CommandMessage) -> tuple[Command, int]:
    if isinstance(msg, StartMission):
        return Command.START_MISSION, 0
    if isinstance(msg, AbortMission):
        code = ABORT_REASON_CODES.get(abort_category(msg.reason), ABORT_REASON_CODES["other"])
        return Command.ABORT_MISSION, code
    if isinstance(msg, RetryRequest):
        return Command.RETRY_REQUEST, RETRY_REASON_CODES[RetryReason(msg.reason)]
    return Command.GRASP_CONFIRMED, 0


def command_long(
    msg: CommandMessage, target: Identity, seq: int, confirmation: int
) -> mavlink2.MAVLink_command_long_message:
    """The COMMAND_LONG for command `msg`, addressed to exactly `target`."""
    command, argument = _argument_of(msg)
    return mavlink2.MAVLink_command_long_message(
        target.sysid,
        target.compid,
        int(command),
        min(confirmation, 255),
        float(argument),
        _check_wire_int(msg.mission_id, "mission_id"),
        _check_wire_int(msg.attempt, "attempt"),
        0.0,
        0.0,
        0.0,
        _check_wire_int(seq, "command sequence"),
    )


def int_param(value: float, what: str) -> int:
    """A param that must hold a small non-negative integer (CodecError otherwise)."""
    if not math.isfinite(value) or value != int(value) or not 0 <= value < MAX_EXACT_FLOAT_INT:
        raise CodecError(f"{what} must be a small non-negative integer, got {value!r}")
    return int(value)


def command_seq_of(m: mavlink2.MAVLink_command_long_message) -> int:
    return int_param(m.param7, "command sequence (param7)")


def decode_command(m: mavlink2.MAVLink_command_long_message) -> CommandMessage | None:
    """The app command a COMMAND_LONG carries; None for a command id that is not ours."""
    if m.command not in Command._value2member_map_:
        return None
    command = Command(m.command)
    argument = int_param(m.param1, "command argument (param1)")
    scope = {
        "mission_id": int_param(m.param2, "mission id (param2)"),
        "attempt": int_param(m.param3, "attempt (param3)"),
    }
    if command is Command.START_MISSION:
        return StartMission(**scope)
    if command is Command.ABORT_MISSION:
        if argument not in _ABORT_BY_CODE:
            raise CodecError(f"unknown abort reason code {argument}")
        return AbortMission(reason=_ABORT_BY_CODE[argument], **scope)
    if command is Command.RETRY_REQUEST:
        if argument not in _RETRY_BY_CODE:
            raise CodecError(f"unknown retry reason code {argument}")
        return RetryRequest(reason=_RETRY_BY_CODE[argument], **scope)
    return GraspConfirmed(**scope)
