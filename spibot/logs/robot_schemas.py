"""JSON schemas of the robot's topics (written by `spibot.robot.tick_log`), Foxglove-readable.

`/robot/tick` and `/robot/readings` are the tick's full record; `/robot/selection`,
`/robot/fig5` and `/robot/servos` are flat numeric views of it for Foxglove's Plot panel
(one number per field, named after the paper's variables and the actions).
"""

from __future__ import annotations

from spibot.core.actions import SELECTABLE_ACTIONS, Action
from spibot.core.leg_geometry import JOINT_NAMES
from spibot.logs.json_schema import array, boolean, number, numbers, obj, string

ACTIONS = tuple(a.value for a in Action)  # idle, stabilizing, ..., retry
SELECTABLE = tuple(a.value for a in SELECTABLE_ACTIONS)
ACTION_INDEX = {name: float(i) for i, name in enumerate(ACTIONS)}  # -1: not a planner action
STATE_VARIABLES = ("m", "l", "a", "d", "o", "u")  # s_m ... s_u of the affordance planner

MISSION_STATE_SCHEMA = obj(
    {
        "mission_started": boolean(),
        "landed": boolean(),
        "heading_error_rad": number("bearing of the target in the robot frame, + = left"),
        "distance_m": number("robot to target centre, as the robot estimates it"),
        "over_target": boolean(),
        "unstable": boolean(),
    }
)
PLANNER_PARAMS_SCHEMA = obj(
    {
        "C_a": number(),
        "C_d": number(),
        "T_d_m": number(),
        "D_m": number(),
        "g": numbers(SELECTABLE),
        "tilt_threshold_rad": number(),
        "hysteresis": number(),
    }
)
# The union of the three planners' records (affordance | fsm | bt); each fills its own fields.
DECISION_SCHEMA = obj(
    {
        "planner": string("affordance | fsm | bt"),
        "t": number(),
        "action": string(),
        "state_vars": numbers(STATE_VARIABLES, "affordance: the state variables s_*"),
        "affordances": numbers(SELECTABLE),
        "g": numbers(SELECTABLE),
        "priorities": numbers(SELECTABLE),
        "params": PLANNER_PARAMS_SCHEMA,
        "phase": string("fsm"),
        "phase_entered_t": number("fsm"),
        "time_in_phase_s": number("fsm"),
        "event": string("fsm"),
        "s_a": number("fsm, bt"),
        "s_d": number("fsm, bt"),
        "tip": string("bt"),
        "root_status": string("bt"),
    }
)
TICK_SCHEMA = obj(
    {
        "mode": string("waiting | ground | retrieving | retry_wait"),
        "action": string(),
        "state": MISSION_STATE_SCHEMA,
        "decision": DECISION_SCHEMA,
        "v_mps": number("commanded forward speed"),
        "omega_radps": number("commanded yaw rate"),
        "joints": array(number(), "commanded joint angles, rad, in JOINT_NAMES order"),
        "grasp_phase": string(),
        "link_failsafe": boolean(),
    }
)
READINGS_SCHEMA = obj(
    {
        "ranges": array(
            obj({"sensor": string("front | rear"), "t": number(), "distance_m": number()})
        ),
        "force": array(number(), "[t, adc_counts] of the FSR, or null"),
        "imu": array(number(), "[t, ax, ay, az (m/s2), gx, gy, gz (rad/s)], or null"),
    }
)
SELECTION_SCHEMA = obj(
    {
        "t": number(),
        "planner": string(),
        "mode": string(),
        "action": string(),
        "action_index": number("index in " + ", ".join(ACTIONS) + "; -1 otherwise"),
        **{f"s_{name}": number() for name in STATE_VARIABLES},
        "affordance": numbers(SELECTABLE),
        "priority": numbers(SELECTABLE),
    }
)
FIG5_SCHEMA = obj(
    {
        "t": number(),
        "action": string(),
        "distance_m": number(),
        "heading_error_rad": number(),
        "heading_error_deg": number(),
        "distance_by_action": numbers(ACTIONS, "only the running action's field is present"),
        "heading_error_deg_by_action": numbers(ACTIONS, "only the running action's field"),
    }
)
SERVOS_SCHEMA = obj({"t": number(), "commanded_rad": numbers(JOINT_NAMES)})
