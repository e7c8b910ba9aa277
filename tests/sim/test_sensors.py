"""Simulated sensors on a small inline MJCF that uses the robot model's site and sensor names."""

import math

import mujoco
import numpy as np
import pytest

from spibot.core import fsr_model
from spibot.sim.force_sensor import SimForceSensor
from spibot.sim.imu import SimImu
from spibot.sim.sensors import make_robot_sensors
from spibot.sim.ultrasonic import HcSr04ModelParams, SimUltrasonic
from spibot.world.faults import FaultSpec, SensorFaults

G = 9.80665
BODY_HALF_H = 0.05
SITE_Z = -0.04  # sensors sit inside the body box, 1 cm above its bottom face
CASE_H = 0.098


def make_model(
    z: float = 0.3,
    free: bool = False,
    euler_deg: str = "0 0 0",
    quat: str | None = None,
    target: bool = False,
    mass: float = 2.0,
    tether_len: float = 2.0,
    drone_z: float = 3.0,
) -> tuple[mujoco.MjModel, mujoco.MjData]:
    joint = '<freejoint name="spibot_root"/>' if free else ""
    case = (
        f"""<body name="target" pos="0 0 {CASE_H / 2}">
             <geom name="target_case" type="box" size="0.107 0.086 {CASE_H / 2}" mass="1.0"/>
           </body>"""
        if target
        else ""
    )
    orientation = f'quat="{quat}"' if quat else f'euler="{euler_deg}"'
    xml = f"""
    <mujoco>
      <option timestep="0.002"/>
      <worldbody>
        <geom name="floor" type="plane" size="10 10 0.1"/>
        <body name="drone" mocap="true" pos="0 0 {drone_z}"><site name="winch" size="0.01"/></body>
        {case}
        <body name="spibot" pos="0 0 {z}" {orientation}>
          {joint}
          <geom name="body_box" type="box" size="0.15 0.134 {BODY_HALF_H}" mass="{mass}"/>
          <body name="sensor_mount" pos="0 0 {SITE_Z - 0.004}">
            <!-- another robot body right under the sensors: the rays must look past it -->
            <geom name="mount_plate" type="box" size="0.1 0.03 0.002" mass="0.01"/>
          </body>
          <site name="tether_anchor" pos="0 0 {BODY_HALF_H}"/>
          <site name="imu" pos="0 0 0"/>
          <site name="us_front" pos="0.05 0 {SITE_Z}"/>
          <site name="us_rear" pos="-0.05 0 {SITE_Z}"/>
        </body>
      </worldbody>
      <tendon>
        <spatial name="tether" limited="true" range="0 {tether_len}">
          <site site="winch"/><site site="tether_anchor"/>
        </spatial>
      </tendon>
      <sensor>
        <accelerometer name="imu_acc" site="imu"/>
        <gyro name="imu_gyro" site="imu"/>
        <tendonlimitfrc name="tether_force" tendon="tether"/>
      </sensor>
    </mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    return model, data


def range_readings(model, data, seconds, seed=0, params=None, sensors=("front", "rear")):
    """Run the ultrasonic schedule on a static scene (kinematics only)."""
    us = {
        s: SimUltrasonic(model, data, s, np.random.default_rng([seed, i]), params)
        for i, s in enumerate(sensors)
    }
    out = []
    for k in range(int(seconds / 0.002) + 1):
        t = k * 0.002
        for sensor in us.values():
            sensor.update(t)
            r = sensor.read()
            if r is not None:
                out.append(r)
    return out


def distances(readings, sensor):
    return [r.distance_m for r in readings if r.sensor == sensor]


# --- ultrasonic ---------------------------------------------------------------------------------


def test_ultrasonic_sees_ground_at_sensor_height():
    z = 0.3
    model, data = make_model(z=z)
    readings = range_readings(model, data, 5.0)
    for sensor in ("front", "rear"):
        d = [x for x in distances(readings, sensor) if x is not None]
        assert len(d) >= 30
        assert np.median(d) == pytest.approx(z + SITE_Z, abs=0.006)


def test_ultrasonic_sees_case_under_body():
    z = 0.2
    model, data = make_model(z=z, target=True)
    d = [x for x in distances(range_readings(model, data, 5.0), "front") if x is not None]
    assert np.median(d) == pytest.approx(z + SITE_Z - CASE_H, abs=0.006)


def test_ultrasonic_rate_and_alternation():
    model, data = make_model()
    readings = range_readings(model, data, 10.0)
    assert len(readings) <= 16 * 10 + 1
    assert 75 <= len(distances(readings, "front")) <= 81
    assert 75 <= len(distances(readings, "rear")) <= 81
    times = sorted((r.t, r.sensor) for r in readings)
    gaps = np.diff([t for t, _ in times])
    assert gaps.min() >= 0.06 - 1e-9
    assert all(a[1] != b[1] for a, b in zip(times, times[1:], strict=False))


def test_ultrasonic_no_echo_out_of_range_or_sky():
    model, data = make_model(z=4.5, drone_z=8.0)
    assert all(d is None for d in distances(range_readings(model, data, 2.0), "front"))
    model, data = make_model(z=0.3, euler_deg="180 0 0")
    assert all(d is None for d in distances(range_readings(model, data, 2.0), "front"))


def test_ultrasonic_blind_zone_reports_no_echo():
    # Site 1 cm above the box bottom, box resting 5 mm above the case: ~1.5 cm < 2 cm.
    model, data = make_model(z=CASE_H + BODY_HALF_H + 0.005, target=True)
    assert all(d is None for d in distances(range_readings(model, data, 2.0), "front"))


def test_ultrasonic_dropout_rate_matches_configuration():
    params = HcSr04ModelParams(dropout_probability=0.1)
    model, data = make_model(z=0.5)
    d = distances(range_readings(model, data, 50.0, params=params, sensors=("front",)), "front")
    frac = sum(x is None for x in d) / len(d)
    assert len(d) == pytest.approx(400, abs=2)
    assert 0.06 < frac < 0.14


def test_ultrasonic_angled_surface_drops_out_more():
    model, data = make_model(z=0.5)
    flat = distances(range_readings(model, data, 20.0, sensors=("front",)), "front")
    model, data = make_model(z=0.5, euler_deg="25 0 0")
    tilted = distances(range_readings(model, data, 20.0, sensors=("front",)), "front")
    drop = [sum(x is None for x in d) / len(d) for d in (flat, tilted)]
    assert drop[1] > drop[0] + 0.1
    hit = [x for x in tilted if x is not None]
    # Slant range along the beam axis is h / cos(tilt); the nearest ray in the cone is shorter.
    h = 0.5 + SITE_Z * math.cos(math.radians(25))
    assert h < np.median(hit) < h / math.cos(math.radians(25)) + 0.01


def test_ultrasonic_same_seed_same_readings():
    model, data = make_model(z=0.4)
    a = range_readings(model, data, 3.0, seed=7)
    b = range_readings(model, data, 3.0, seed=7)
    c = range_readings(model, data, 3.0, seed=8)
    assert a == b
    assert a != c


def test_ultrasonic_dead_fault_gives_no_echo_readings():
    model, data = make_model(z=0.3)
    us = SimUltrasonic(
        model,
        data,
        "rear",
        np.random.default_rng(0),
        faults=SensorFaults(us_rear=FaultSpec(kind="dead", start_s=1.0)),
    )
    got = []
    for k in range(1500):
        us.update(k * 0.002)
        r = us.read()
        if r is not None:
            got.append(r)
    assert all(r.distance_m is not None for r in got if r.t < 0.9)
    assert all(r.distance_m is None for r in got if r.t >= 1.0)
    assert sum(r.t >= 1.0 for r in got) >= 14


# --- FSR ----------------------------------------------------------------------------------------


def hang_and_pay_out(mass: float, seeds, on_ground: bool = False, speed: float = 0.3):
    """Hang `mass` on the tether, then pay out at `speed` (the tendon force chatters).

    A stiff tendon limit (solref 5 ms) makes the chatter as violent as in the full scene
    (0 to several hundred N at ~2 kg) while its mean stays the weight.
    """
    drone_z = 3.0
    z = BODY_HALF_H if on_ground else 1.5
    length = drone_z - (z + BODY_HALF_H) + (0.5 if on_ground else 0.0)
    model, data = make_model(z=z, free=True, mass=mass, tether_len=length, drone_z=drone_z)
    tid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_TENDON, "tether")
    model.tendon_solref_lim[tid] = [0.005, 1.0]
    sensors = [SimForceSensor(model, data, np.random.default_rng(s)) for s in seeds]
    raw, counts = [], {s: [] for s in seeds}
    for k in range(1500):
        if k >= 500:
            model.tendon_range[tid, 1] += speed * model.opt.timestep
        mujoco.mj_step(model, data)
        for s, sensor in zip(seeds, sensors, strict=True):
            sensor.update(data.time)
            r = sensor.read()
            if r is not None and k >= 600:
                counts[s].append(r.adc_counts)
        if k >= 600:
            raw.append(sensors[0].tether_force_n)
    return np.array(raw), {s: np.array(c) for s, c in counts.items()}, sensors


@pytest.fixture(scope="module")
def fsr_runs():
    seeds = list(range(10))
    return {
        "slack": hang_and_pay_out(2.0, seeds, on_ground=True),
        "robot": hang_and_pay_out(2.0, seeds),
        "robot_target": hang_and_pay_out(3.0, seeds),
    }


def test_fsr_raw_tether_force_chatters_but_mean_is_weight(fsr_runs):
    for name, mass in (("robot", 2.0), ("robot_target", 3.0)):
        raw = fsr_runs[name][0]
        assert raw.max() > 8 * mass * G
        assert (raw == 0.0).mean() > 0.2
        assert raw.mean() == pytest.approx(mass * G, rel=0.05)


def test_fsr_separates_slack_robot_and_robot_with_target(fsr_runs):
    slack, robot, both = (fsr_runs[k][1] for k in ("slack", "robot", "robot_target"))
    for s in robot:
        assert slack[s].max() < 100
        assert robot[s].min() > 10000
        # Per unit (what a self-calibrating estimator sees): a wide gap despite the chatter.
        assert both[s].min() - robot[s].max() > 800
        assert len(robot[s]) == pytest.approx(50 * 1.8, abs=2)
    # Across the part-to-part spread (absolute thresholds): still apart.
    assert min(np.median(both[s]) for s in both) - max(np.median(robot[s]) for s in robot) > 300


def test_fsr_readings_follow_the_pure_model(fsr_runs):
    _, counts, sensors = fsr_runs["robot"]
    for s, sensor in zip(counts, sensors, strict=True):
        expected = fsr_model.expected_counts_for_mass(2.0, sensor.params, sensor.part)
        assert np.median(counts[s]) == pytest.approx(expected, rel=0.03)
        nominal = fsr_model.tether_force_from_counts(np.median(counts[s]), sensor.params)
        assert nominal == pytest.approx(2.0 * G, rel=0.25)


# --- IMU ----------------------------------------------------------------------------------------


def imu_readings(model, data, seconds, seed=0, step=True, faults=None):
    imu = SimImu(model, data, np.random.default_rng(seed), faults=faults)
    out = []
    for _ in range(int(seconds / model.opt.timestep)):
        if step:
            mujoco.mj_step(model, data)
        else:
            data.time += model.opt.timestep
            mujoco.mj_forward(model, data)
        imu.update(data.time)
        r = imu.read()
        if r is not None:
            out.append(r)
    return out, imu


def test_imu_at_rest_reads_gravity_and_bias():
    model, data = make_model(z=BODY_HALF_H, free=True, tether_len=5.0)
    readings, imu = imu_readings(model, data, 2.0)
    late = [r for r in readings if r.t > 1.0]
    acc = np.array([r.accel_mps2 for r in late]).mean(axis=0)
    gyro = np.array([r.gyro_radps for r in late]).mean(axis=0)
    assert acc[2] == pytest.approx(G, abs=0.8)
    assert np.abs(acc[:2]).max() < 0.8
    assert np.allclose(gyro, imu.gyro_bias_radps, atol=math.radians(0.05))
    # Datasheet noise densities through the 44 Hz DLPF: ~0.033 m/s^2 and ~0.042 deg/s.
    acc_std = np.array([r.accel_mps2 for r in late]).std(axis=0)
    gyro_std = np.degrees(np.array([r.gyro_radps for r in late]).std(axis=0))
    assert np.all((acc_std > 0.02) & (acc_std < 0.05))
    assert np.all((gyro_std > 0.025) & (gyro_std < 0.065))
    assert len(readings) == pytest.approx(200, abs=2)
    # Quantised to the +-8 g / +-500 deg/s LSBs.
    lsb = 8 * G / 32768
    assert np.allclose(
        np.array(late[0].accel_mps2) / lsb, np.round(np.array(late[0].accel_mps2) / lsb)
    )


@pytest.mark.parametrize(("roll_deg", "pitch_deg"), [(10.0, 0.0), (0.0, -15.0), (20.0, 25.0)])
def test_imu_tilt_from_gravity(roll_deg, pitch_deg):
    # Fixed body (no joint) oriented R = Ry(pitch) Rx(roll), the convention of the formulas.
    r, p = math.radians(roll_deg) / 2, math.radians(pitch_deg) / 2
    q_pitch = np.array([math.cos(p), 0.0, math.sin(p), 0.0])
    q_roll = np.array([math.cos(r), math.sin(r), 0.0, 0.0])
    q = np.zeros(4)
    mujoco.mju_mulQuat(q, q_pitch, q_roll)
    model, data = make_model(z=0.5, quat=" ".join(f"{v:.9f}" for v in q))
    readings, _ = imu_readings(model, data, 1.0, step=False)
    ax, ay, az = np.array([r.accel_mps2 for r in readings]).mean(axis=0)
    roll = math.degrees(math.atan2(ay, az))
    pitch = math.degrees(math.atan2(-ax, math.hypot(ay, az)))
    assert roll == pytest.approx(roll_deg, abs=2.5)
    assert pitch == pytest.approx(pitch_deg, abs=2.5)


def test_imu_stuck_fault_repeats_value():
    model, data = make_model(z=BODY_HALF_H, free=True, tether_len=5.0)
    readings, _ = imu_readings(model, data, 1.0, faults=FaultSpec(kind="stuck", start_s=0.5))
    after = [r.accel_mps2 + r.gyro_radps for r in readings if r.t >= 0.5]
    before = [r.accel_mps2 + r.gyro_radps for r in readings if r.t < 0.5]
    assert len(set(after)) == 1
    assert after[0] == before[-1]
    assert len(set(before)) > 10


def test_make_robot_sensors_is_seeded():
    model, data = make_model(z=0.4, free=True, tether_len=2.55)

    def run(seed):
        mujoco.mj_resetData(model, data)
        sensors = make_robot_sensors(model, data, seed)
        out = []
        for _ in range(300):
            mujoco.mj_step(model, data)
            sensors.update(data.time)
            out.extend(
                r
                for r in (
                    sensors.us_front.read(),
                    sensors.us_rear.read(),
                    sensors.force.read(),
                    sensors.imu.read(),
                )
                if r is not None
            )
        return out

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_ultrasonic_speed_of_sound_error_and_blind_zone_garbage():
    model, data = make_model(z=1.0)
    hot = HcSr04ModelParams(air_temp_c=40.0, assumed_temp_c=20.0, dropout_probability=0.0)
    d = [x for x in distances(range_readings(model, data, 3.0, params=hot), "front") if x]
    # c(40 C) / c(20 C) = 1.034: the driver's fixed 58 us/cm reads 3.4 % long.
    assert np.median(d) == pytest.approx((1.0 + SITE_Z) * 1.034, abs=0.006)
    model, data = make_model(z=CASE_H + BODY_HALF_H + 0.005, target=True)
    junk = HcSr04ModelParams(blind_zone="garbage", dropout_probability=0.0)
    d = distances(range_readings(model, data, 2.0, params=junk), "front")
    assert all(x is not None and 0.02 <= x <= 0.06 for x in d)


@pytest.mark.parametrize("kind", ["dead", "intermittent", "garbage"])
def test_force_sensor_faults(kind):
    model, data = make_model(z=1.5, free=True, tether_len=3.0 - 1.55)
    spec = FaultSpec(kind=kind, start_s=1.0, drop_probability=0.5, mean_burst_len=2.0)
    fsr = SimForceSensor(model, data, np.random.default_rng(0), faults=SensorFaults(force=spec))
    before, after, ticks_after = [], [], 0
    for _ in range(1000):
        mujoco.mj_step(model, data)
        fsr.update(data.time)
        r = fsr.read()
        if data.time >= 1.0 and round(data.time * 1000) % 20 == 0:
            ticks_after += 1
        if r is not None and r.t >= 0.5:  # the wire takes the load in the first ~0.3 s
            (after if r.t >= 1.0 else before).append(r.adc_counts)
    assert len(before) == pytest.approx(25, abs=1)
    assert np.ptp(before) < 1000
    if kind == "dead":
        assert after == []
    elif kind == "intermittent":
        assert 0.3 * ticks_after < len(after) < 0.7 * ticks_after
        assert np.ptp(after) < 1000
    else:
        assert len(after) == pytest.approx(ticks_after, abs=1)
        assert np.std(after) > 10000
