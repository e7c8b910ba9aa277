"""The robot's and the link's MCAP topics, as the sim mission and the onboard loop write them."""

from __future__ import annotations

from spibot.link.endpoint import FrameRecord
from spibot.logs.link_topics import log_link_frames
from spibot.logs.mcap_log import McapLog, read_events, read_log
from spibot.robot.runtime import TickRecord
from spibot.robot.tick_log import log_robot_sent, log_tick


def _record(t: float, sent: list[str]) -> TickRecord:
    return TickRecord(
        t=t,
        mode="ground",
        action="approaching",
        state={"mission_started": True, "unstable": False},
        decision={"action": "approaching"},
        joints=[0.0] * 12,
        v_mps=0.05,
        omega_radps=-0.1,
        sent=sent,
        received=["TargetPose"],
        readings={"ranges": [["front", t, 0.8]], "force": None, "imu": None},
        grasp_phase=None,
    )


def test_tick_readings_sent_events_and_frames_round_trip(tmp_path):
    path = tmp_path / "robot.mcap"
    frame = FrameRecord(1.0, "tx", "HEARTBEAT", 2, 25, bytes.fromhex("fd09"))
    with McapLog(path) as log:
        record = _record(1.0, ["RobotStatus", "GraspConfirmed"])
        log_robot_sent(log, record, attempt=2)
        log_tick(log, record)
        log_link_frames(log, "robot", [frame])
    messages = {topic: (t, payload) for topic, t, payload in read_log(path)}
    t, tick = messages["/robot/tick"]
    assert t == 1.0
    assert list(tick) == [
        "mode",
        "action",
        "state",
        "decision",
        "v_mps",
        "omega_radps",
        "joints",
        "grasp_phase",
        "link_failsafe",
    ]
    assert tick["action"] == "approaching" and tick["grasp_phase"] is None
    assert messages["/robot/readings"][1]["ranges"] == [
        {"sensor": "front", "t": 1.0, "distance_m": 0.8}
    ]
    assert messages["/link/robot"][1] == {
        "direction": "tx",
        "msg_type": "HEARTBEAT",
        "sysid": 2,
        "compid": 25,
        "hex": "fd09",
    }
    # The periodic status is left out of the event journal; every other message is there.
    events = read_events(path)
    assert events == [{"t": 1.0, "kind": "robot_sent", "message": "GraspConfirmed", "attempt": 2}]
