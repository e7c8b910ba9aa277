"""MAVLink addresses of the two ends of the link and of the SiK radio that joins them.

The drone's companion computer sits on the drone's system id (1) as ONBOARD_COMPUTER (191);
the robot is a system of its own (2) with component USER1 (25) (link.md ids). Everything the
drone sends the robot that has target fields is addressed to exactly (2, 25), so an autopilot
sharing the radio (system 1, component 1) does not take it as its own (docs/link_security.md).
"""

from __future__ import annotations

from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink2


@dataclass(frozen=True)
class Identity:
    """MAVLink address and HEARTBEAT type of one end of the link."""

    role: str  # "drone" | "robot"
    sysid: int
    compid: int
    mav_type: int

    @property
    def address(self) -> tuple[int, int]:
        return (self.sysid, self.compid)


DRONE = Identity(
    "drone", 1, mavlink2.MAV_COMP_ID_ONBOARD_COMPUTER, mavlink2.MAV_TYPE_ONBOARD_CONTROLLER
)
ROBOT = Identity("robot", 2, mavlink2.MAV_COMP_ID_USER1, mavlink2.MAV_TYPE_GRIPPER)
IDENTITIES = {"drone": DRONE, "robot": ROBOT}

SIK_SYSID = ord("3")  # SiK firmware's RADIO_SOURCE_SYSTEM (51)
SIK_COMPID = mavlink2.MAV_COMP_ID_TELEMETRY_RADIO  # 68 = 'D', SiK's RADIO_SOURCE_COMPONENT
SIK_SOURCE = (SIK_SYSID, SIK_COMPID)  # the local radio's RADIO_STATUS sender
RADIO_STATUS_MSG_ID = mavlink2.MAVLINK_MSG_ID_RADIO_STATUS  # 109, injected by SiK radios


def peer_of(role: str) -> Identity:
    """The other end of the link."""
    return IDENTITIES["robot" if role == "drone" else "drone"]
