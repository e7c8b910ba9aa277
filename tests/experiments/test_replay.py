"""`spibot replay`: a logged mission re-rendered from `/sim/state`, poses true to the log.

Most tests use a small log written here with the plain `mcap` writer (the topics a mission log
carries: `/events` mission_start, `/sim/state` at ~30 Hz, `/truth` at 10 Hz, `/robot/tick`,
`/drone/state`) from a few seconds of a real SimWorld; the last one flies a short mission and
replays its own log.
"""

from __future__ import annotations

import json
from dataclasses import asdict
from pathlib import Path

import imageio.v2 as imageio
import numpy as np
import pytest
from mcap.writer import Writer
from typer.testing import CliRunner

from spibot.cli import app
from spibot.experiments.replay.logged import ReplayError, Track, read_logged_mission
from spibot.experiments.replay.render import frame_times, replay_window
from spibot.experiments.replay.scene import ReplayScene, resample_heightfield
from spibot.experiments.replay.state import SIM_STATE_TOPIC, SimState
from spibot.experiments.replay.viewer import play_in_viewer
from spibot.sim.world import SimWorld
from spibot.world.scenarios import sample_episode

runner = CliRunner()
SCENARIO, SEED = "pontoon", 3  # a moving deck: its free joint is in the state too
TICKS = 150  # 3 s: the robot hangs and sways under the drone, the deck rolls
STATE_PERIOD_S, TRUTH_PERIOD_S = 1 / 30, 0.1
POSE_TOLERANCE_M = 1e-3


class JsonLog:
    """The plain mcap writer with JSON channels, one per topic."""

    def __init__(self, path: Path) -> None:
        self._file = open(path, "wb")  # noqa: SIM115 - closed in close()
        self._writer = Writer(self._file)
        self._writer.start(profile="", library="test")
        self._channels: dict[str, int] = {}

    def write(self, topic: str, t: float, payload: dict) -> None:
        if topic not in self._channels:
            schema = self._writer.register_schema(topic.strip("/"), "jsonschema", b"{}")
            self._channels[topic] = self._writer.register_channel(topic, "json", schema)
        stamp = int(t * 1e9)
        self._writer.add_message(self._channels[topic], stamp, json.dumps(payload).encode(), stamp)

    def close(self) -> None:
        self._writer.finish()
        self._file.close()


def write_flight_log(path: Path, with_states: bool = True) -> list[tuple[float, np.ndarray]]:
    """A few seconds of the world in a mission-shaped log; returns (t, robot xpos) at /truth."""
    world = SimWorld(sample_episode(SCENARIO, SEED))
    log = JsonLog(path)
    start = {"t": 0.0, "kind": "mission_start", "scenario": SCENARIO, "seed": SEED}
    log.write("/events", 0.0, start | {"planner": "affordance"})
    robot = world.model.body("spibot").id
    poses: list[tuple[float, np.ndarray]] = []
    next_state = next_truth = 0.0
    for k in range(TICKS):
        t = world.step()
        log.write("/robot/tick", t, {"mode": "waiting", "action": "idle" if k < 100 else "x"})
        if with_states and t + 1e-9 >= next_state:
            next_state += STATE_PERIOD_S
            log.write(SIM_STATE_TOPIC, t, SimState.of_data(world.data).to_message())
        if t + 1e-9 >= next_truth:
            next_truth += TRUTH_PERIOD_S
            log.write("/truth", t, asdict(world.truth()))
            log.write("/drone/state", t, {"phase": "lowering", "attempt": 1})
            poses.append((t, world.data.xpos[robot].copy()))
    log.close()
    return poses


@pytest.fixture(scope="module")
def flight(tmp_path_factory) -> tuple[Path, list[tuple[float, np.ndarray]]]:
    path = tmp_path_factory.mktemp("replay") / "log.mcap"
    return path, write_flight_log(path)


def _pairs(mission) -> list[tuple[SimState, dict]]:
    """(state, truth) logged on the same tick."""
    by_time = {round(s.t, 9): s for s in mission.states}
    return [(by_time[round(r["t"], 9)], r) for r in mission.truth if round(r["t"], 9) in by_time]


def test_replayed_poses_match_the_logged_ground_truth(flight):
    path, poses = flight
    mission = read_logged_mission(path)
    assert (mission.scenario, mission.seed, mission.planner) == (SCENARIO, SEED, "affordance")
    assert len(mission.states) >= 85  # ~30 Hz over 3 s
    scene = ReplayScene.for_mission(mission.scenario, mission.seed)
    pairs = _pairs(mission)
    assert len(pairs) >= 8
    moved = np.ptp([p[1] for p in poses], axis=0)
    assert moved.max() > 0.005  # the check means something: the robot did move
    xpos = dict((round(t, 9), p) for t, p in poses)
    physics = SimWorld(sample_episode(SCENARIO, SEED))  # the mission's own model, full terrain
    for state, truth in pairs:
        scene.show(state)
        root = scene.body_position("spibot")
        # /truth reads xpos after mj_step: the kinematics of the state one 2 ms step earlier,
        # so the two differ by velocity x 2 ms (well under 1 mm here).
        assert np.allclose(root[:2], truth["robot_xy"], atol=POSE_TOLERANCE_M, rtol=0)
        assert np.allclose(root, xpos[round(state.t, 9)], atol=POSE_TOLERANCE_M, rtol=0)
        assert np.allclose(scene.body_position("target"), truth["target_xyz"], atol=1e-3, rtol=0)
        state.apply(physics.model, physics.data)  # the picture model poses bodies exactly alike
        exact = physics.data.xpos[physics.model.body("spibot").id]
        assert np.allclose(root, exact, atol=1e-12, rtol=0)


def test_replay_command_renders_the_log_to_mp4(flight, tmp_path):
    path, _ = flight
    out = tmp_path / "replay.mp4"
    args = ["replay", str(path), "--video", str(out), "--view", "side", "--from", "0.5"]
    args += ["--to", "2.0", "--video-fps", "10", "--video-size", "320x180"]
    result = runner.invoke(app, args)
    assert result.exit_code == 0, result.output
    reader = imageio.get_reader(out)
    frames = [reader.get_data(i) for i in range(reader.count_frames())]
    meta = reader.get_meta_data()
    reader.close()
    assert len(frames) == 16  # 0.5 s to 2.0 s at 10 fps, both ends
    assert meta["fps"] == 10 and frames[0].shape == (180, 320, 3)
    assert frames[0][40:].std() > 5  # a scene, not a blank picture
    assert frames[0][:10].mean() < frames[0][40:60].mean()  # the caption's dark band


def test_both_views_and_the_drone_view(flight, tmp_path):
    path, _ = flight
    mission = read_logged_mission(path)
    from spibot.experiments.replay.render import replay_video
    from spibot.experiments.video import VideoSettings

    for view in ("both", "drone"):
        settings = VideoSettings(fps=5, width=256, height=144, view=view)
        result = replay_video(mission, tmp_path / f"{view}.mp4", settings, t_to=1.0)
        assert result.frames == int(np.floor((1.0 - mission.t_first) * 5 + 1e-9)) + 1
        assert (tmp_path / f"{view}.mp4").stat().st_size > 1000


def test_a_log_without_sim_state_is_refused_in_one_line(tmp_path):
    path = tmp_path / "old.mcap"
    write_flight_log(path, with_states=False)
    result = runner.invoke(app, ["replay", str(path), "--video", str(tmp_path / "o.mp4")])
    assert result.exit_code == 2
    assert "/sim/state" in result.output and "Traceback" not in result.output
    assert len(result.output.strip().splitlines()) == 1


@pytest.mark.parametrize(
    ("extra", "needle"),
    [
        ([], "--video FILE.mp4 or --viewer"),
        (["--video", "{dir}/x.avi"], ".mp4"),
        (["--video", "{dir}/x.mp4", "--view", "top"], "--view"),
        (["--video", "{dir}/x.mp4", "--video-size", "641x360"], "even"),
        (["--video", "{dir}/x.mp4", "--video-size", "big"], "WIDTHxHEIGHT"),
        (["--video", "{dir}/x.mp4", "--from", "2", "--to", "1"], "--to"),
        (["--video", "{dir}/x.mp4", "--from", "50"], "nothing to replay"),
        (["--video", "{dir}/x.mp4", "--video-fps", "0"], "--video-fps"),
    ],
)
def test_bad_replay_options_exit_2_with_one_message(flight, tmp_path, extra, needle):
    path, _ = flight
    args = ["replay", str(path), *[a.replace("{dir}", str(tmp_path)) for a in extra]]
    result = runner.invoke(app, args)
    assert result.exit_code == 2, result.output
    assert needle in result.output and "Traceback" not in result.output


def test_missing_log_is_named(tmp_path):
    result = runner.invoke(app, ["replay", str(tmp_path / "no.mcap"), "--video", "x.mp4"])
    assert result.exit_code == 2 and "no such log file" in result.output


def test_viewer_without_a_display_exits_2_with_one_line(flight, monkeypatch):
    path, _ = flight
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    monkeypatch.setattr("sys.platform", "linux")
    result = runner.invoke(app, ["replay", str(path), "--viewer"])
    assert result.exit_code == 2
    assert "needs a display" in result.output
    assert len(result.output.strip().splitlines()) == 1


class FakeViewer:
    """Stands in for mujoco.viewer's handle: runs for a number of syncs."""

    def __init__(self, model, data, syncs: int = 5) -> None:
        self.data, self.left, self.times, self.texts = data, syncs, [], []

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        return False

    def is_running(self) -> bool:
        return self.left > 0

    def lock(self):
        import contextlib

        return contextlib.nullcontext()

    def set_texts(self, texts) -> None:
        self.texts.append(texts)

    def sync(self) -> None:
        self.left -= 1
        self.times.append(float(self.data.time))


def test_viewer_plays_the_logged_states_in_order(flight):
    path, _ = flight
    mission = read_logged_mission(path)
    handles = []

    def launch(model, data):
        handles.append(FakeViewer(model, data))
        return handles[0]

    last = play_in_viewer(mission, t_from=1.0, speed=50.0, launch_passive=launch)
    times = handles[0].times
    assert len(times) == 5 and times == sorted(times) and times[0] >= 1.0 - 1 / 30
    assert 1.0 <= last <= mission.t_last
    assert "robot: waiting" in handles[0].texts[0][2]


def test_window_frame_times_and_captions(flight):
    mission = read_logged_mission(flight[0])
    assert replay_window(mission, None, None) == (mission.t_first, mission.t_last)
    assert replay_window(mission, -5, 99) == (mission.t_first, mission.t_last)
    with pytest.raises(ReplayError):
        replay_window(mission, 10.0, None)
    assert np.allclose(frame_times(1.0, 2.0, 4), [1.0, 1.25, 1.5, 1.75, 2.0])
    assert mission.state_at(0.0) is mission.states[0]
    assert mission.state_at(1.5).t <= 1.5 + 1e-9 < mission.state_at(1.5).t + 1 / 30 + 1e-9
    assert "robot: waiting / x" in mission.caption(2.9)[0]
    track = Track()
    for t, v in ((0.0, "a"), (1.0, "a"), (2.0, "b")):
        track.add(t, v)
    assert track.times == [0.0, 2.0] and track.at(-1) is None and track.at(1.5) == "a"


def test_resampled_terrain_keeps_its_extent_and_corners():
    import struct

    heights = np.random.default_rng(0).random((501, 401)).astype("<f4")
    coarse = resample_heightfield(struct.pack("<ii", 501, 401) + heights.tobytes(), 126)
    nrow, ncol = struct.unpack("<ii", coarse[:8])
    data = np.frombuffer(coarse[8:], "<f4").reshape(nrow, ncol)
    assert (nrow, ncol) == (126, 126)
    assert data[0, 0] == heights[0, 0] and data[-1, -1] == heights[-1, -1]


def test_a_real_mission_log_replays_true_to_its_truth(tmp_path):
    """The mission's own log (once it carries /sim/state): poses at the /truth ticks, 1 mm."""
    from spibot.experiments.mission import MissionConfig, run_mission

    log = tmp_path / "log.mcap"
    result = run_mission("flat", 2, config=MissionConfig(max_sim_time_s=4.0), log_path=log)
    try:
        mission = read_logged_mission(log)
    except ReplayError as error:
        pytest.skip(f"mission logs do not carry /sim/state yet: {error}")
    scene = ReplayScene.for_mission(mission.scenario, mission.seed)
    pairs = _pairs(mission)
    assert len(pairs) >= 10
    model = scene.model
    dof = model.jnt_dofadr[model.joint("spibot_root").id]
    for state, truth in pairs:
        scene.show(state)
        root = scene.body_position("spibot")
        assert np.allclose(root[:2], truth["robot_xy"], atol=POSE_TOLERANCE_M, rtol=0)
        # /truth is the pose before the tick's last 2 ms integration step: exactly that apart.
        stale = root[:2] - state.qvel[dof : dof + 2] * model.opt.timestep
        assert np.allclose(stale, truth["robot_xy"], atol=1e-9, rtol=0)
    cut = tmp_path / "cut.mcap"  # a log whose writer was killed: replay what it holds
    cut.write_bytes(log.read_bytes()[: log.stat().st_size * 2 // 3])
    partial = read_logged_mission(cut)
    assert 0 < len(partial.states) < len(mission.states)
    final = result.world.data.xpos[result.world.model.body("spibot").id]
    scene.show(mission.states[-1])
    if abs(mission.t_last - result.world.data.time) < 1e-9:
        assert np.allclose(scene.body_position("spibot"), final, atol=POSE_TOLERANCE_M, rtol=0)
