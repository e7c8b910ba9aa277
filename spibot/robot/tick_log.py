"""The robot's MCAP topics: what one runtime tick writes, in the sim mission and onboard alike.

The robot owns what goes on its topics here; their JSON schemas are in
`spibot.logs.robot_schemas`, the file format in `spibot.logs`.

- `/robot/tick`: the decision (mode, action, mission state, planner record), the motion
  commanded from it and whether the link failsafe held the robot;
- `/robot/readings`: the raw device readings that tick consumed (ranges as
  {sensor, t, distance_m}, force [t, counts], imu [t, acc xyz, gyro xyz]);
- `/robot/selection`: the planner's numbers, flat (s_m ... s_u, affordance.*, priority.*,
  action_index) for plots (the constant weights g stay in `/robot/tick`);
- `/robot/fig5`: distance and heading error while on the ground with a target estimate, also
  split by the running action (the paper's Fig. 5, coloured by action);
- `/robot/servos`: the commanded joint angles by name;
- `/robot/target_estimate` (`foxglove.PoseInFrame` in `robot`): where the robot believes the
  target is, pointing along its bearing;
- `/events` `robot_sent`: every message the robot sent except its periodic RobotStatus.
"""

from __future__ import annotations

import math

from foxglove.messages import PoseInFrame

from spibot.core.leg_geometry import JOINT_NAMES
from spibot.logs.foxglove_msgs import ROBOT_FRAME, pose, yaw_wxyz
from spibot.logs.mcap_log import McapLog
from spibot.logs.robot_schemas import (
    ACTION_INDEX,
    FIG5_SCHEMA,
    READINGS_SCHEMA,
    SELECTION_SCHEMA,
    SERVOS_SCHEMA,
    STATE_VARIABLES,
    TICK_SCHEMA,
)
from spibot.robot.runtime import Mode, TickRecord

# Sent twice a second: the /link/robot frames carry it, the event journal would only drown.
PERIODIC_MESSAGE = "RobotStatus"
TARGET_ESTIMATE_TOPIC = "/robot/target_estimate"
ROBOT_TOPICS = {
    "/robot/tick": (TICK_SCHEMA, "spibot.RobotTick"),
    "/robot/readings": (READINGS_SCHEMA, "spibot.RobotReadings"),
    "/robot/selection": (SELECTION_SCHEMA, "spibot.RobotSelection"),
    "/robot/fig5": (FIG5_SCHEMA, "spibot.Fig5"),
    "/robot/servos": (SERVOS_SCHEMA, "spibot.ServoCommand"),
}


def declare_robot_topics(log: McapLog) -> None:
    """Register the robot's topics with their schemas (once; later calls do nothing)."""
    for topic, (schema, name) in ROBOT_TOPICS.items():
        log.add_topic(topic, schema, name)
    log.add_message_topic(TARGET_ESTIMATE_TOPIC, PoseInFrame)


def log_robot_sent(log: McapLog, record: TickRecord, attempt: int) -> None:
    """One `robot_sent` event per message this tick sent (RobotStatus left out)."""
    for name in record.sent:
        if name != PERIODIC_MESSAGE:
            log.mark_event(record.t, "robot_sent", message=name, attempt=attempt)


def readings_message(readings: dict) -> dict:
    """`/robot/readings`: the runtime's readings with each range as a named object."""
    ranges = [
        {"sensor": sensor, "t": t, "distance_m": distance}
        for sensor, t, distance in readings.get("ranges", [])
    ]
    return {"ranges": ranges, "force": readings.get("force"), "imu": readings.get("imu")}


def selection_message(record: TickRecord) -> dict:
    """`/robot/selection`: the decision's numbers, one field each."""
    decision = record.decision
    state_vars = decision.get("state_vars", {})
    message = {
        "t": record.t,
        "planner": decision.get("planner"),
        "mode": record.mode,
        "action": record.action,
        "action_index": ACTION_INDEX.get(record.action, -1.0),
    }
    for name in STATE_VARIABLES:
        value = state_vars.get(name, decision.get(f"s_{name}"))
        if value is not None:
            message[f"s_{name}"] = value
    for key, field in (("affordances", "affordance"), ("priorities", "priority")):
        if key in decision:
            message[field] = decision[key]
    return message


def fig5_message(record: TickRecord) -> dict:
    """`/robot/fig5`: distance and heading error, also under the running action's name."""
    distance = record.state["distance_m"]
    heading = record.state["heading_error_rad"]
    heading_deg = math.degrees(heading)
    return {
        "t": record.t,
        "action": record.action,
        "distance_m": distance,
        "heading_error_rad": heading,
        "heading_error_deg": heading_deg,
        "distance_by_action": {record.action: distance},
        "heading_error_deg_by_action": {record.action: heading_deg},
    }


def log_target_estimate(log: McapLog, record: TickRecord) -> None:
    """The target as the robot estimates it, in its body frame, pointing along the bearing."""
    distance = record.state["distance_m"]
    heading = record.state["heading_error_rad"]
    xyz = (distance * math.cos(heading), distance * math.sin(heading), 0.0)
    message = PoseInFrame(
        timestamp=log.clock.timestamp(record.t),
        frame_id=ROBOT_FRAME,
        pose=pose(xyz, yaw_wxyz(heading)),
    )
    log.write_message(TARGET_ESTIMATE_TOPIC, record.t, message)


def log_tick(log: McapLog, record: TickRecord, target_known: bool | None = None) -> None:
    """The tick's decision and the device readings behind it, on their MCAP topics.

    `target_known`: whether the robot has a target estimate (None: assume it has one once
    the mission started); `/robot/target_estimate` and `/robot/fig5` (on the ground) are
    written only then.
    """
    declare_robot_topics(log)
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
    log.write("/robot/readings", record.t, readings_message(record.readings))
    log.write("/robot/selection", record.t, selection_message(record))
    joints = dict(zip(JOINT_NAMES, record.joints, strict=False))
    log.write("/robot/servos", record.t, {"t": record.t, "commanded_rad": joints})
    state = record.state
    started = bool(state.get("mission_started")) and "distance_m" in state
    known = started and "heading_error_rad" in state and target_known is not False
    if known and record.mode == Mode.GROUND:
        log.write("/robot/fig5", record.t, fig5_message(record))
    if known:
        log_target_estimate(log, record)
