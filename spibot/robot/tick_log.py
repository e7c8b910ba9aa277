"""The robot's MCAP topics: what one runtime tick writes, in the sim mission and onboard alike.

The robot owns its record's schema here; `spibot.logs` owns the file format.

- `/robot/tick`: the decision (mode, action, mission state, planner record), the motion
  commanded from it and whether the link failsafe held the robot;
- `/robot/readings`: the raw device readings that tick consumed;
- `/events` `robot_sent`: every message the robot sent except its periodic RobotStatus.
"""

from __future__ import annotations

from spibot.logs.mcap_log import McapLog
from spibot.robot.runtime import TickRecord

# Sent twice a second: the /link/robot frames carry it, the event journal would only drown.
PERIODIC_MESSAGE = "RobotStatus"


def log_robot_sent(log: McapLog, record: TickRecord, attempt: int) -> None:
    """One `robot_sent` event per message this tick sent (RobotStatus left out)."""
    for name in record.sent:
        if name != PERIODIC_MESSAGE:
            log.mark_event(record.t, "robot_sent", message=name, attempt=attempt)


def log_tick(log: McapLog, record: TickRecord) -> None:
    """The tick's decision and the device readings behind it, on their MCAP topics."""
    log.write(
        "/robot/tick",
        record.t,
        {
            "mode": record.mode,
            "action": record.action,
            "state": record.state,
            "decision": record.decision,
            "v_mps": record.v_mps,
            "omega_radps": record.omega_radps,
            "joints": record.joints,
            "grasp_phase": record.grasp_phase,
            "link_failsafe": record.link_failsafe,
        },
    )
    log.write("/robot/readings", record.t, record.readings)
