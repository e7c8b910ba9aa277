"""The SPIBOT MuJoCo model: names, dimensions, masses, servo model, scenes that load and step."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from spibot.config import ConfigError
from spibot.core import leg_geometry as geo
from spibot.core.postures import Posture, posture_joints
from spibot.sim import scene
from spibot.sim.servo_bus import ServoParams, SimServoBus


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return scene.load_model("flat")


def _set_joints(model, data, q):
    data.qpos[[model.jnt_qposadr[model.joint(n).id] for n in geo.JOINT_NAMES]] = q
    mujoco.mj_forward(model, data)


def test_contract_names_exist(model):
    for name in geo.JOINT_NAMES:
        assert model.joint(name).type == mujoco.mjtJoint.mjJNT_HINGE
        assert model.actuator(name).trntype == mujoco.mjtTrn.mjTRN_JOINT
    assert model.joint("spibot_root").type == mujoco.mjtJoint.mjJNT_FREE
    assert model.jnt_bodyid[model.joint("spibot_root").id] == model.body("spibot").id
    for leg in geo.LEG_NAMES:
        model.geom(f"{leg}_foot")
    for site in ("tether_anchor", "us_front", "us_rear", "imu", "winch"):
        model.site(site)
    assert model.sensor("imu_acc").type == mujoco.mjtSensor.mjSENS_ACCELEROMETER
    assert model.sensor("imu_gyro").type == mujoco.mjtSensor.mjSENS_GYRO
    assert model.sensor("tether_force").type == mujoco.mjtSensor.mjSENS_TENDONLIMITFRC
    assert model.tendon_limited[model.tendon("tether").id]
    assert model.body("drone").mocapid[0] >= 0
    assert model.jnt_type[model.body("target").jntadr[0]] == mujoco.mjtJoint.mjJNT_FREE


def test_mass_and_servo_limits(model):
    assert 1.8 <= model.body_subtreemass[model.body("spibot").id] <= 2.5
    assert model.body_subtreemass[model.body("target").id] == pytest.approx(1.0)
    for name in geo.JOINT_NAMES:
        lo, hi = model.actuator(name).forcerange
        assert (lo, hi) == (pytest.approx(-3.4), pytest.approx(3.4))  # HX-35H stall torque
        jlo, jhi = model.joint(name).range
        assert -np.deg2rad(120) <= jlo < 0 < jhi <= np.deg2rad(120)  # servo 0-240 deg
    assert model.opt.timestep == pytest.approx(0.002)


def test_ultrasonic_sites_look_down_inside_body(model):
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    body = model.body("spibot").id
    for site, x in (("us_front", 0.1), ("us_rear", -0.1)):
        s = model.site(site).id
        assert model.site_bodyid[s] == body
        local = model.site_pos[s]
        assert local[0] == pytest.approx(x, abs=0.02)
        assert abs(local[2]) < geo.BODY_SIZE[2] / 2
        assert data.site_xmat[s].reshape(3, 3)[:, 2] @ (0, 0, 1) == pytest.approx(1.0)


def test_feet_match_leg_geometry(model):
    data = mujoco.MjData(model)
    rng = np.random.default_rng(3)
    for _ in range(5):
        q = rng.uniform(-0.6, 0.6, geo.N_JOINTS)
        scene.place_robot(model, data, 0.0, 0.0, 0.0, z=1.0)
        _set_joints(model, data, q)
        feet = np.array([data.geom(f"{leg}_foot").xpos for leg in geo.LEG_NAMES])
        np.testing.assert_allclose(feet, geo.foot_positions(q) + (0, 0, 1.0), atol=1e-6)


def _bounding_box(model, data) -> np.ndarray:
    """Robot extent (L, W, H) from its collision geoms' AABBs, in metres."""
    lo, hi = np.full(3, np.inf), np.full(3, -np.inf)
    root = model.body("spibot").id
    for g in range(model.ngeom):
        body = model.geom_bodyid[g]
        while body not in (0, root):
            body = model.body_parentid[body]
        if body != root:
            continue
        centre = data.geom_xpos[g]
        rot = data.geom_xmat[g].reshape(3, 3)
        half = np.abs(rot) @ model.geom_aabb[g][3:]
        centre = centre + rot @ model.geom_aabb[g][:3]
        lo, hi = np.minimum(lo, centre - half), np.maximum(hi, centre + half)
    return hi - lo


def test_open_box_matches_paper_and_clears_case(model):
    data = mujoco.MjData(model)
    scene.place_robot(model, data, z=1.0)
    _set_joints(model, data, posture_joints(Posture.OPEN))
    size = _bounding_box(model, data)
    np.testing.assert_allclose(size, (0.390, 0.410, 0.225), rtol=0.06)  # paper: 390x410x225
    assert geo.ground_clearance(0.0) > 0.098 + 0.025  # straddles the 98 mm case


def test_every_scene_loads_and_steps_without_warnings():
    rng = np.random.default_rng(0)
    for name in scene.bench_scene_names():
        model = scene.load_model(name, seed=1)
        data = mujoco.MjData(model)
        scene.place_robot(model, data)
        bus = SimServoBus(model, data)
        for _ in range(50):  # 1 s of random servo commands at 50 Hz
            bus.move(rng.uniform(-0.6, 0.6, geo.N_JOINTS), 0.02)
            bus.apply()
            mujoco.mj_step(model, data, nstep=10)
        warnings = [data.warning[i].number for i in range(len(data.warning))]
        assert not any(warnings), f"{name}: MuJoCo warnings {warnings}"


def test_export_loads_from_disk(tmp_path):
    path = scene.export_scene("flat", seed=0, out=tmp_path / "flat.xml")
    assert (tmp_path / "spibot.xml").exists()
    model = mujoco.MjModel.from_xml_path(str(path))
    assert model.nu == 12


def test_unknown_scenario_lists_valid_names(tmp_path):
    with pytest.raises(ConfigError, match="flat"):
        scene.build_scene_xml("moon")
    with pytest.raises(ConfigError):
        scene.export_scene("moon", out=tmp_path / "x.xml")
    assert not (tmp_path / "x.xml").exists()


# --- SimServoBus ------------------------------------------------------------------------------


def _hanging_bus():
    """Robot held in the air by a short tether so the legs move freely."""
    model = scene.load_model("flat", options={"with_target": False})
    data = mujoco.MjData(model)
    scene.place_robot(model, data, z=1.0)
    model.opt.gravity[:] = 0.0  # only the servo model matters here
    return model, data, SimServoBus(model, data)


def test_servo_never_faster_than_no_load_speed():
    model, data, bus = _hanging_bus()
    goal = np.zeros(12)
    goal[1] = 1.0  # lf_lift 1 rad with a zero move time
    bus.move(goal, 0.0)
    limit = ServoParams().max_speed_radps
    assert bus.setpoint(data.time + 0.5 / limit)[1] == pytest.approx(0.5, abs=2e-3)
    prev = bus.read_positions()[1]
    for _ in range(40):
        bus.apply()
        mujoco.mj_step(model, data, nstep=5)
        now = bus.read_positions()[1]
        assert (now - prev) / 0.01 <= limit * 1.05
        prev = now
    assert prev == pytest.approx(1.0, abs=np.deg2rad(2))


def test_servo_honours_move_time_and_quantises():
    model, data, bus = _hanging_bus()
    goal = np.full(12, 0.2)
    bus.move(goal, 1.0)  # 0.2 rad over 1 s: much slower than the speed limit
    assert bus.setpoint(data.time + 0.5) == pytest.approx(np.full(12, 0.1), abs=0.003)
    for _ in range(75):
        bus.apply()
        mujoco.mj_step(model, data, nstep=10)
    q = bus.read_positions()
    unit = ServoParams().unit_rad
    np.testing.assert_allclose(q / unit, np.round(q / unit), atol=1e-9)
    np.testing.assert_allclose(q, 0.2, atol=np.deg2rad(1.5))
    with pytest.raises(ValueError):
        bus.move(np.zeros(11), 0.02)
