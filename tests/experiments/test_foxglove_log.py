"""A mission's log.mcap is Foxglove-native: well-known schemas, typed plot topics, Unix-ns times.

One demo-like mission (the demo's pontoon seed 1, cut at 45 s: it lands at ~39 s, so the
ground phase is in the log) is read back with the `mcap` library's reader: each Foxglove
message type by its schema name, one message of each decoded (protobuf from the schema the
file carries), every JSON topic's schema checked against what Foxglove reads and every
message against its schema, the log times in Unix nanoseconds from the chosen epoch, the
replay contract of /sim/state, and the topics and fields the Foxglove layout names.
"""

from __future__ import annotations

import json
import time
from datetime import UTC, datetime
from pathlib import Path

import mujoco
import numpy as np
import pytest
from google.protobuf import descriptor_pb2, descriptor_pool, json_format, message_factory
from jsonschema import Draft202012Validator
from mcap.reader import make_reader

from spibot.experiments.mission import MissionConfig, run_mission
from spibot.experiments.mission.frame_tree import FrameTree
from spibot.logs.json_schema import foxglove_schema_problems
from spibot.logs.mcap_log import read_log
from spibot.sim.world import SimWorld
from spibot.world.scenarios import sample_episode

ROOT = Path(__file__).resolve().parents[2]
LAYOUT = ROOT / "docs" / "foxglove" / "spibot_layout.json"
EPOCH = datetime(2025, 6, 1, 12, 0, tzinfo=UTC)
EPOCH_NS = int(EPOCH.timestamp()) * 10**9
SIM_S = 45.0
# Rendered frames only (video / replay call spibot.logs.camera_topics.log_camera_frame): a
# plain mission has no camera topics, so the layout's image panel stays empty for it.
CAMERA_TOPICS = {"/drone/camera/image", "/drone/camera/calibration"}
PATH_KEYS = ("value", "imageTopic", "calibrationTopic", "topicToRender", "topicPath")
FOXGLOVE_TOPICS = {
    "/tf": "foxglove.FrameTransforms",
    "/scene": "foxglove.SceneUpdate",
    "/scene/terrain": "foxglove.SceneUpdate",
    "/robot/target_estimate": "foxglove.PoseInFrame",
    "/log": "foxglove.Log",
}
JSON_TOPICS = {
    "/sim/state": "spibot.SimState",
    "/robot/tick": "spibot.RobotTick",
    "/robot/readings": "spibot.RobotReadings",
    "/robot/selection": "spibot.RobotSelection",
    "/robot/fig5": "spibot.Fig5",
    "/robot/servos": "spibot.ServoCommand",
    "/drone/tether": "spibot.Tether",
    "/drone/state": "spibot.DroneState",
    "/truth": "spibot.Truth",
    "/link/frames": "spibot.LinkFrame",
    "/link/robot": "spibot.LinkSideFrame",
    "/events": "events",
}


@pytest.fixture(scope="module")
def demo_log(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("foxglove") / "log.mcap"
    config = MissionConfig(max_sim_time_s=SIM_S, log={"epoch": EPOCH})
    run_mission("pontoon", seed=1, config=config, log_path=path)
    return path


@pytest.fixture(scope="module")
def messages(demo_log) -> dict[str, list]:
    """topic -> [(schema, channel, message), ...] in log-time order."""
    by_topic: dict[str, list] = {}
    with open(demo_log, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            by_topic.setdefault(channel.topic, []).append((schema, channel, message))
    return by_topic


def decode(schema, data: bytes) -> dict:
    """A protobuf message as a dict, its class built from the file's own schema."""
    pool = descriptor_pool.DescriptorPool()
    for file in descriptor_pb2.FileDescriptorSet.FromString(schema.data).file:
        pool.Add(file)
    cls = message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))
    return json_format.MessageToDict(cls.FromString(data))


def test_foxglove_message_types_by_schema_name_and_one_of_each_decoded(messages):
    for topic, name in FOXGLOVE_TOPICS.items():
        schema, channel, _ = messages[topic][0]
        assert (schema.name, schema.encoding, channel.message_encoding) == (
            name,
            "protobuf",
            "protobuf",
        ), topic
    tf = decode(*_schema_data(messages["/tf"][0]))["transforms"]
    links = {(t["parentFrameId"], t["childFrameId"]) for t in tf}
    assert {("world", "deck"), ("deck", "target"), ("world", "drone"), ("drone", "camera")} <= links
    assert {("world", "robot"), ("robot", "lf_coxa"), ("lf_coxa", "lf_femur")} <= links
    assert len(links) == 4 + 1 + 12  # deck, target, drone, robot, camera, 6 legs x 2 links
    scene = decode(*_schema_data(messages["/scene"][0]))["entities"]
    entities = {e["id"]: e for e in scene}
    assert {"robot", "target", "drone", "tether", "rr_femur"} <= set(entities)
    assert all(e["frameLocked"] for i, e in entities.items() if i != "tether")
    assert len(entities["robot"]["cubes"]) >= 4  # body, brackets, plate, tags
    assert len(entities["lf_femur"]["cylinders"]) == 2  # femur and tibia capsules
    assert len(entities["tether"]["lines"][0]["points"]) == 2
    ground = {e["id"]: e for e in decode(*_schema_data(messages["/scene/terrain"][0]))["entities"]}
    assert set(ground) == {"ground_world", "ground_deck"}  # the floor; the pontoon's deck
    mesh = ground["ground_deck"]["triangles"][0]
    assert ground["ground_deck"]["frameId"] == "deck" and len(mesh["indices"]) % 3 == 0
    assert len(mesh["colors"]) == len(mesh["points"]) > 1000
    estimate = decode(*_schema_data(messages["/robot/target_estimate"][0]))
    assert estimate["frameId"] == "robot" and estimate["pose"]["position"]["x"] != 0
    lines = [decode(*_schema_data(m))["message"] for m in messages["/log"]]
    assert lines[0] == "mission_start scenario=pontoon seed=1 planner=affordance"


def _schema_data(entry) -> tuple:
    schema, _, message = entry
    return schema, message.data


def _nullable(schema: dict, closed: bool) -> dict:
    """The schema with null allowed wherever a type is named (a value may be missing) and,
    if `closed`, no field the schema does not name."""
    out = {k: v for k, v in schema.items()}
    if isinstance(out.get("type"), str):
        out["type"] = [out["type"], "null"]
    for key in ("properties", "patternProperties"):
        if key in out:
            out[key] = {k: _nullable(v, closed) for k, v in out[key].items()}
    if "items" in out:
        out["items"] = _nullable(out["items"], closed)
    if closed and "properties" in out:
        out["additionalProperties"] = False
    return out


def test_json_topics_carry_explicit_foxglove_readable_schemas_their_messages_follow(messages):
    for topic, name in JSON_TOPICS.items():
        schema, channel, _ = messages[topic][0]
        assert (schema.name, schema.encoding, channel.message_encoding) == (
            name,
            "jsonschema",
            "json",
        ), topic
    for topic, entries in messages.items():
        schema, channel, _ = entries[0]
        if channel.message_encoding != "json":
            continue
        spec = json.loads(schema.data)
        assert foxglove_schema_problems(spec) == [], topic
        # Derived from a first status, the estimator's schema leaves its event list out.
        validator = Draft202012Validator(_nullable(spec, closed=topic != "/robot/estimator"))
        for _, _, message in entries[:: max(1, len(entries) // 200)]:
            errors = list(validator.iter_errors(json.loads(message.data)))
            assert not errors, (topic, errors[0].message, list(errors[0].path))
    readings = [json.loads(m.data) for _, _, m in messages["/robot/readings"]]
    ranges = [r for reading in readings for r in reading["ranges"]]
    distances = [r["distance_m"] for r in ranges]
    assert all(d is None or isinstance(d, float) for d in distances)  # null: no echo
    assert sum(isinstance(d, float) for d in distances) > 0.8 * len(distances)


def test_plot_topics_name_the_papers_variables(messages):
    selection = [json.loads(m.data) for _, _, m in messages["/robot/selection"]]
    ground = [s for s in selection if s["mode"] == "ground"]
    assert ground, "the mission reached the ground phase"
    for key in ("s_m", "s_l", "s_a", "s_d", "s_o", "s_u", "action_index"):
        assert isinstance(ground[-1][key], float), key
    assert set(ground[-1]["priority"]) == {
        "stabilizing",
        "aligning",
        "approaching",
        "forward_approaching",
        "grasping",
        "retry",
    }
    fig5 = [json.loads(m.data) for _, _, m in messages["/robot/fig5"]]
    assert all(list(f["distance_by_action"]) == [f["action"]] for f in fig5)
    assert {f["action"] for f in fig5} >= {"approaching"}
    servos = json.loads(messages["/robot/servos"][-1][2].data)
    assert len(servos["commanded_rad"]) == 12 and "rr_lift" in servos["commanded_rad"]
    tether = [json.loads(m.data) for _, _, m in messages["/drone/tether"]]
    assert max(t["tension_n"] for t in tether) > 10  # the robot hangs on the wire


def test_log_times_are_unix_nanoseconds_from_the_chosen_epoch(demo_log, messages):
    with open(demo_log, "rb") as f:
        reader = make_reader(f)
        stats = reader.get_summary().statistics
        (meta,) = reader.iter_metadata()
    assert stats.message_start_time == EPOCH_NS  # mission_start at t = 0
    assert EPOCH_NS < stats.message_end_time <= EPOCH_NS + int((SIM_S + 1) * 1e9)
    assert meta.metadata["epoch_unix_ns"] == str(EPOCH_NS)
    assert (meta.metadata["scenario"], meta.metadata["seed"]) == ("pontoon", "1")
    assert MissionConfig.model_validate_json(meta.metadata["config"]).log.epoch == EPOCH
    for entries in messages.values():  # publish time = log time, stamps in the messages too
        assert all(m.publish_time == m.log_time >= EPOCH_NS for _, _, m in entries)
    tf = decode(*_schema_data(messages["/tf"][0]))["transforms"][0]
    stamp = datetime.fromisoformat(tf["timestamp"].replace("Z", "+00:00"))
    assert stamp.timestamp() == pytest.approx(messages["/tf"][0][2].log_time / 1e9)
    ticks = [t for _, t, _ in read_log(demo_log, topics=["/robot/tick"])]
    assert ticks[0] == pytest.approx(0.02) and ticks[-1] <= SIM_S  # read back as mission time


def test_the_default_epoch_is_the_runs_wall_clock_and_the_report_ignores_it(tmp_path):
    config = MissionConfig(max_sim_time_s=2.0)
    before = time.time()
    now = run_mission("flat", seed=3, config=config, log_path=tmp_path / "now.mcap").report
    after = time.time()
    fixed = MissionConfig(max_sim_time_s=2.0, log={"epoch": "2020-01-01T00:00:00Z"})
    then = run_mission("flat", seed=3, config=fixed, log_path=tmp_path / "then.mcap").report
    with open(tmp_path / "now.mcap", "rb") as f:
        start = make_reader(f).get_summary().statistics.message_start_time
    assert before * 1e9 - 1e6 <= start <= after * 1e9
    with open(tmp_path / "then.mcap", "rb") as f:
        assert make_reader(f).get_summary().statistics.message_start_time == 1577836800 * 10**9
    drop = {"wall_time_s"}
    assert {k: v for k, v in now.items() if k not in drop} == {
        k: v for k, v in then.items() if k not in drop
    }


def test_sim_state_is_the_replay_contract_and_reproduces_the_logged_frames(messages):
    states = [json.loads(m.data) for _, _, m in messages["/sim/state"]]
    assert len(states) == pytest.approx(30 * SIM_S, abs=3)  # 30 Hz
    world = SimWorld(sample_episode("pontoon", 1))  # what a replay rebuilds
    m, d = world.model, world.data
    state = states[len(states) // 2]
    assert list(state) == ["t", "qpos", "qvel", "mocap_pos", "mocap_quat"]
    assert (len(state["qpos"]), len(state["qvel"])) == (m.nq, m.nv)
    assert np.shape(state["mocap_pos"]) == (m.nmocap, 3)
    assert np.shape(state["mocap_quat"]) == (m.nmocap, 4)
    d.qpos[:], d.qvel[:] = state["qpos"], state["qvel"]
    d.mocap_pos[:], d.mocap_quat[:] = state["mocap_pos"], state["mocap_quat"]
    mujoco.mj_forward(m, d)
    replayed = {(p, c): (xyz, q) for p, c, xyz, q in FrameTree(m).links(d)}
    stamp = messages["/sim/state"][len(states) // 2][2].log_time
    (tf_entry,) = [e for e in messages["/tf"] if e[2].log_time == stamp]
    for link in decode(*_schema_data(tf_entry))["transforms"]:
        xyz, wxyz = replayed[(link["parentFrameId"], link["childFrameId"])]
        got = link["translation"]
        assert [got.get(k, 0.0) for k in "xyz"] == pytest.approx(xyz, abs=1e-9)
        rot = link["rotation"]
        assert [rot.get(k, 0.0) for k in "wxyz"] == pytest.approx(wxyz, abs=1e-9)


def _layout_paths(node, key: str | None = None):
    """Every message path (topic[.field...]) a layout config names."""
    if isinstance(node, dict):
        for k, v in node.items():
            if k == "topics" and isinstance(v, dict):
                yield from v
            yield from _layout_paths(v, k)
    elif isinstance(node, list):
        for item in node:
            yield from _layout_paths(item, key)
    elif isinstance(node, str) and node.startswith("/") and key in PATH_KEYS:
        yield node


def _field_in_schema(schema: dict, fields: list[str]) -> bool:
    for name in fields:
        schema = schema.get("properties", {}).get(name.split("[")[0])
        if schema is None:
            return False
    return True


def test_every_topic_and_field_the_layout_names_is_in_a_demo_like_log(messages):
    layout = json.loads(LAYOUT.read_text())
    assert {"layout", "configById"} <= set(layout)
    kinds = {panel.split("!")[0] for panel in layout["configById"]}
    assert {"3D", "Image", "Plot", "StateTransitions"} <= kinds
    paths = sorted(set(_layout_paths(layout["configById"])))
    assert any(p.startswith("/robot/fig5.distance_by_action.") for p in paths)
    for path in paths:
        topic, *fields = path.split(".")
        if topic in CAMERA_TOPICS:
            continue  # only in missions whose frames are rendered (see CAMERA_TOPICS)
        assert topic in messages, path
        schema, channel, _ = messages[topic][0]
        if fields:
            assert channel.message_encoding == "json", path
            assert _field_in_schema(json.loads(schema.data), fields), path


def test_status_texts_a_side_sent_become_log_lines_robot_status_does_not():
    from pymavlink.dialects.v20 import common as mavlink2

    from spibot.experiments.mission.status_texts import StatusTexts
    from spibot.link.frames import FrameRecord

    mav = mavlink2.MAVLink(None, srcSystem=2, srcComponent=25)
    mav.signing.secret_key, mav.signing.sign_outgoing = bytes(range(32)), True
    mav.signing.link_id, mav.signing.timestamp = 1, 10**9

    def frame(text: str, direction: str = "tx") -> FrameRecord:
        data = mavlink2.MAVLink_statustext_message(4, text.encode()).pack(mav)
        return FrameRecord(3.5, direction, "STATUSTEXT", 2, 25, data)

    frames = [frame("link lost 3.2 s (ground)"), frame("RS approaching slack 12"), frame("x", "rx")]
    assert StatusTexts().of(frames) == [(3.5, 4, "link lost 3.2 s (ground)")]
