"""The files a SITL run gives its two programs, as a lab would write them for the hardware.

The world and the orchestrator agree on the devices through these functions: the robot's servo
calibration (`robot_bus_config`), the ADC's range, the winch (`winch_config`). Once the world
is up (its manifest names the ptys, the autopilot port and the sockets), `write_program_files`
writes into the run folder:

- `robot/robot.yaml`: a `HardwareConfig` with `servo_bus.port` the servo pty, the `emulated`
  GPIO and I2C backends reading the world's sensor block (`emulated.source: sitl:MANIFEST`),
  the HC-SR04 echoes timed from stamped edges (`emulated.echo_timing: edges`, as libgpiod
  would: CPU load on the SITL machine is no range error) and `clock: sitl:MANIFEST`; in
  lock-step, the servo bus's reply timeouts (`reply_timeout_s`, `tick_reply_timeout_s`: 20 and
  8 ms on hardware) raised to 250 ms of wall time: the world answers each request within the
  tick it arrived in and the simulated clock stands still while the robot waits, so a
  hardware-sized timeout would only measure how soon a loaded machine schedules the world
  (a grasp judged from a sweep with timed-out joints fails); paced runs keep the hardware's;
- `robot/params.yaml`: the robot's behaviour sections of the run's `MissionConfig` (`runtime`,
  `selection`: what the in-process mission gives its robot), for `spibot robot --config`;
- `robot/link.key` (and its copy `drone/link.key`: the same 32 bytes, drawn from the seed as
  `spibot mission` draws its run key, each program keeping its own `.state` beside it);
- `drone/drone.yaml`: a `DroneProgramConfig`: the radio pty, the winch pty, the autopilot as
  `udpout:127.0.0.1:PORT` to the world's vehicle emulator, `camera.source: sitl:MANIFEST` with
  `drone/camera.yaml` (the intrinsics of the simulated `drone_cam` at the rendered size), the
  mission's drone parameters and detector settings (`MissionConfig.drone`, `.camera.detector`),
  `clock: sitl:MANIFEST`, `mission_id` (the one `spibot mission` draws from the seed: the same
  seed, the same id, where a real drone draws a random one each run), and the target:
  `fixed` at the position `spibot mission` gives its drone (the truth plus the same seeded 3 cm
  error), with the drop distance that puts the drop point where the mission's first landing
  is; or `camera`: the program finds the case itself.

Every file is validated by loading it with the programs' own loaders before a program starts.
"""

from __future__ import annotations

import math
import os
from pathlib import Path
from typing import Any, Literal

import numpy as np
import yaml

from spibot.experiments.mission.config import MissionConfig
from spibot.experiments.mission.rig import TARGET_GUESS_SIGMA_M
from spibot.hardware.ads1115_fsr import Ads1115Config
from spibot.hardware.hiwonder_bus import HiwonderBusConfig
from spibot.hardware.mx64_winch import Mx64WinchConfig
from spibot.link.commands import new_mission_id
from spibot.link.keys import KEY_BYTES, KEY_FILE_MODE, ephemeral_key
from spibot.world.scenarios import EpisodeSpec

TargetSource = Literal["fixed", "camera"]
LOCKSTEP_SERVO_REPLY_TIMEOUT_S = 0.25  # wall time: see robot_config


def robot_bus_config() -> HiwonderBusConfig:
    """The robot's servo mapping in SITL: the defaults (ids 1..12, no trims)."""
    return HiwonderBusConfig()


def adc_config() -> Ads1115Config:
    return Ads1115Config()


def winch_config() -> Mx64WinchConfig:
    return Mx64WinchConfig()


def target_guess(spec: EpisodeSpec) -> tuple[float, float]:
    """Where `spibot mission` tells its drone the case is (rig.py: truth + seeded error)."""
    rng = np.random.default_rng(spec.seeds.perception + 1)
    return (
        spec.target.x + float(rng.normal(0, TARGET_GUESS_SIGMA_M)),
        spec.target.y + float(rng.normal(0, TARGET_GUESS_SIGMA_M)),
    )


def write_key(path: Path, secret: bytes) -> Path:
    """A key file as `spibot keygen` writes one (32 bytes, mode 0600)."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, KEY_FILE_MODE)
    try:
        os.fchmod(fd, KEY_FILE_MODE)
        os.write(fd, secret)
    finally:
        os.close(fd)
    return path


def _dump(path: Path, data: dict[str, Any], header: str) -> Path:
    path.parent.mkdir(parents=True, exist_ok=True)
    text = yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
    path.write_text(f"# {header}\n{text}", encoding="utf-8")
    return path


def robot_config(manifest: dict[str, Any], spec: str, lockstep: bool = True) -> dict[str, Any]:
    """robot.yaml's content (see the module docstring)."""
    bus = robot_bus_config().model_dump(mode="json")
    bus["port"] = manifest["ptys"]["servo_bus"]
    if lockstep:
        # The world answers every request within the tick it came in; a hardware-sized wait
        # (8 ms per tick) would only measure how soon this machine schedules the world.
        bus["reply_timeout_s"] = bus["tick_reply_timeout_s"] = LOCKSTEP_SERVO_REPLY_TIMEOUT_S
    return {
        "clock": spec,
        "gpio_backend": "emulated",
        "i2c_backend": "emulated",
        # The echo timed from stamped edges (as libgpiod on the robot): exact whatever the
        # machine's load, where polling would turn CPU contention into range error.
        "emulated": {"source": spec, "echo_timing": "edges"},
        "servo_bus": bus,
        "force": adc_config().model_dump(mode="json"),
    }


def robot_params(cfg: MissionConfig) -> dict[str, Any]:
    """params.yaml's content: the MissionConfig sections the robot program uses."""
    return {
        "runtime": cfg.runtime.model_dump(mode="json"),
        "selection": cfg.selection.model_dump(mode="json"),
    }


def drone_mission_id(episode: EpisodeSpec) -> int:
    """The drone program's mission id in SITL: the one `spibot mission` draws for the seed
    (rig.py), so a seed gives the same id in both (a real drone draws a random one)."""
    return new_mission_id(np.random.default_rng([episode.seeds.link, 0x1D]))


def camera_calibration(manifest: dict[str, Any]) -> dict[str, Any]:
    """ROS camera_calibration layout of the world's rendered camera."""
    c = manifest["camera"]
    return {
        "image_width": c["width"],
        "image_height": c["height"],
        "camera_name": "sitl_drone_cam",
        "camera_matrix": {
            "rows": 3,
            "cols": 3,
            "data": [c["fx"], 0.0, c["cx"], 0.0, c["fy"], c["cy"], 0.0, 0.0, 1.0],
        },
        "distortion_coefficients": {"rows": 1, "cols": 5, "data": [0.0] * 5},
    }


def drone_config(
    manifest: dict[str, Any],
    spec_text: str,
    episode: EpisodeSpec,
    cfg: MissionConfig,
    target: TargetSource,
) -> dict[str, Any]:
    """drone.yaml's content (see the module docstring)."""
    camera = manifest["camera"]
    winch = winch_config().model_dump(mode="json")
    winch["port"] = manifest["ptys"]["winch"]
    autopilot = cfg.autopilot.model_dump(mode="json")
    autopilot["connection"] = manifest["autopilot"]
    detector = cfg.camera.detector.model_dump(mode="json")
    detector["latency_s"] = None  # the latency is real: the frames go through a process
    guess = target_guess(episode)
    landing = episode.landings[0]
    drop = math.hypot(landing.x - guess[0], landing.y - guess[1])
    target_block: dict[str, Any] = {"source": target, "locator": {"drop_distance_m": drop}}
    if target == "fixed":
        target_block["xy_m"] = list(guess)
    return {
        "link_key": "link.key",
        "clock": spec_text,
        "log_dir": "logs",
        "radio": {"port": manifest["ptys"]["drone_radio"]},
        "camera": {
            "source": spec_text,
            "calibration_file": "camera.yaml",
            "width": camera["width"],
            "height": camera["height"],
            "rate_hz": cfg.camera.detector.rate_hz,
        },
        "detector": detector,
        "autopilot": autopilot,
        "winch": winch,
        "mission": cfg.drone.model_dump(mode="json"),
        "mission_id": drone_mission_id(episode),
        "target": target_block,
    }


def write_program_files(
    run_dir: Path,
    manifest_path: Path,
    manifest: dict[str, Any],
    episode: EpisodeSpec,
    cfg: MissionConfig,
    target: TargetSource = "fixed",
    lockstep: bool = True,
) -> dict[str, Path]:
    """Write both programs' configs, keys and the camera calibration; returns their paths."""
    from spibot.drone.onboard.config import load_drone_config
    from spibot.hardware.robot_devices import load_hardware_config
    from spibot.robot.program_config import load_robot_params

    spec_text = f"sitl:{manifest_path}"
    secret = ephemeral_key(np.random.default_rng([episode.seeds.link, 0x51C])).secret
    assert len(secret) == KEY_BYTES
    files = {
        "robot_key": write_key(run_dir / "robot" / "link.key", secret),
        "drone_key": write_key(run_dir / "drone" / "link.key", secret),
        "robot_config": _dump(
            run_dir / "robot" / "robot.yaml",
            robot_config(manifest, spec_text, lockstep),
            "spibot robot --hardware-config robot.yaml: generated by spibot sitl",
        ),
        "robot_params": _dump(
            run_dir / "robot" / "params.yaml",
            robot_params(cfg),
            "spibot robot --config params.yaml: the runtime and selection of the SITL run's "
            "--config",
        ),
        "camera_calibration": _dump(
            run_dir / "drone" / "camera.yaml",
            camera_calibration(manifest),
            "the SITL world's drone_cam (pinhole, no distortion)",
        ),
        "drone_config": _dump(
            run_dir / "drone" / "drone.yaml",
            drone_config(manifest, spec_text, episode, cfg, target),
            "spibot drone --config drone.yaml: generated by spibot sitl",
        ),
    }
    load_hardware_config(files["robot_config"])  # ConfigError now, not in a child process
    load_robot_params(files["robot_params"])
    load_drone_config(files["drone_config"])
    return files
