"""One full simulated retrieval mission: world + robot runtime + drone manager + radio link.

`run_mission(scenario, seed, planner)` wires the same robot and drone code that would run on
the Jetson and the companion computer to the MuJoCo world through the device protocols and a
simulated SiK radio carrying real MAVLink 2 frames. Success is decided by simulation ground
truth (target lifted >= 0.3 m, held by the robot, robot reeled in), never by what the robot or
the drone believe; their belief is reported beside it as `claimed_success`.

Modules, in the order a mission uses them:
- `config`: `MissionConfig`, the `--config` YAML;
- `rig`: the world and both programs wired together (`build_rig`, `MissionRig.advance`),
  signing with a key file or a seeded key, an intruder's frames scheduled on the radio;
- `runner`: `run_mission` and its loop;
- `recorder`: timeline, trajectory, estimate, messages, switches, tick by tick;
- `mission_log`: the MCAP log of a mission (robot and link topics shared with the robot);
- `hooks`: progress, video and test callbacks;
- `judge`: `SuccessJudge`, the ground-truth success rule and failure reason;
- `link_report`: the report's `link` block (per-side verdicts, link-loss events);
- `report`: `MissionReport`, whose `to_dict()` is report.json.
"""

from spibot.experiments.mission.config import MissionConfig
from spibot.experiments.mission.report import MissionReport
from spibot.experiments.mission.runner import MissionResult, run_mission

__all__ = ["MissionConfig", "MissionReport", "MissionResult", "run_mission"]
